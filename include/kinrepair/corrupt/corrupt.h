// Corruption of a clean take the way real capture sessions break, with the truth of what was done.
//
// corrupt_take() turns a clean MarkerTake into a broken one and records every corrupted
// marker-interval: occlusion gaps (parametric, in three length buckets, several markers at once as
// when an actor turns away, or real gap patterns transplanted from takes with real gaps), label
// swaps between nearby markers, spikes and shifted markers (Holden 2018's corruption) and bursts of
// sensor noise. Only samples that are valid in the clean take are touched, each at most once, and
// unlabelled points (labels starting with '*') never. The same clean take, profile, seed and pattern
// library give the same result bit for bit on every compiler and standard library (own PRNG
// distributions on std::mt19937_64). See docs/accuracy.md for the model and the profiles.
#pragma once

#include <cstdint>
#include <filesystem>
#include <string>
#include <string_view>
#include <vector>

#include "kinrepair/core/marker_take.h"

namespace kinrepair {

enum class CorruptionKind : std::uint8_t { kGap, kSwap, kSpike, kShift, kNoise };
// "gap", "swap", "spike", "shift", "noise".
std::string_view corruption_kind_name(CorruptionKind kind);
// Throws kinrepair::Error for an unknown name.
CorruptionKind parse_corruption_kind(std::string_view name);
inline constexpr int kNumCorruptionKinds = 5;

// Length bucket of a gap (the run of corrupted frames): short < 0.25 s, medium 0.25-1 s, long >= 1 s
// (parametric long gaps are 1-4 s; transplanted real ones may be longer). kNone for other kinds.
enum class GapBucket : std::uint8_t { kNone, kShort, kMedium, kLong };
// "", "short", "medium", "long".
std::string_view gap_bucket_name(GapBucket bucket);
GapBucket parse_gap_bucket(std::string_view name);  // "" -> kNone; Error for unknown names
GapBucket gap_bucket(int frames, double rate);      // bucket of a gap of `frames` frames at `rate` Hz

// Body region of a marker, from its label (CMU/Vicon, Plug-in Gait, Qualisys-style names): used to
// corrupt markers of one region or side together and to match transplanted gap patterns.
enum class BodyRegion : std::uint8_t { kUnknown, kHead, kTorso, kPelvis, kLeftArm, kRightArm, kLeftLeg, kRightLeg };
std::string_view body_region_name(BodyRegion region);  // "unknown", "head", "torso", "pelvis", "left-arm", ...
BodyRegion body_region(std::string_view label);         // subject prefix ignored
// -1 left, +1 right, 0 centre or unknown (from the L/R prefix of the label or the region).
int body_side(std::string_view label);

// One corrupted run of frames of one marker.
struct CorruptedInterval {
  int marker = 0;     // column in the take
  int first = 0;      // frame indices, 0-based, inclusive
  int last = 0;
  CorruptionKind kind = CorruptionKind::kGap;
  GapBucket bucket = GapBucket::kNone;  // gaps only
  int partner = -1;                     // swaps: the column whose samples this marker carries
  std::string source;                   // "parametric", "holden", or "transplant:<take>" for real gap patterns
  int length() const { return last - first + 1; }
};

// Gaps of real takes, to transplant onto clean ones.
struct GapPattern {
  std::string source;  // e.g. "takes/cmu-01_01/01_01.c3d"
  double rate = 0.0;
  int frames = 0;
  struct MarkerGaps {
    std::string label;  // without subject prefix
    BodyRegion region = BodyRegion::kUnknown;
    std::vector<Gap> gaps;  // frame indices of the source take
  };
  std::vector<MarkerGaps> markers;  // only markers with gaps
};

struct GapPatternLibrary {
  std::vector<GapPattern> patterns;
  bool empty() const { return patterns.empty(); }
  // Adds the gaps of a real take. Markers missing in more than half of the frames (a marker that is
  // not there, not an occlusion) and unlabelled points are left out; a take without gaps adds nothing.
  void add(const MarkerTake& take, std::string source);
  // The library of the shared data folder: takes/cmu-01_01/01_01.c3d and the Qualisys gait files of
  // c3d/c3dorg-sample26 (Walking_Hybrid_1_{1,2,3}.c3d, Capture000{2,3,4}.c3d, zero-coded gaps).
  // Files that are absent are skipped; an empty library when none is there.
  static GapPatternLibrary load_default(const std::filesystem::path& data_dir);
};

// How much of each corruption a take gets. Fractions are of the eligible samples (valid in the clean
// take, labelled marker); corrupt_take keeps placing events of a kind until its fraction is reached
// (an event may overshoot a little; a kind whose events no longer fit stops after many tries).
struct CorruptionProfile {
  std::string name = "custom";

  // Occlusion gaps.
  double gap_fraction = 0.0;
  double transplant_share = 0.3;  // part of gap_fraction from real patterns (when a library is given)
  double bucket_weights[3] = {0.4, 0.4, 0.2};  // short, medium, long: chance of each parametric gap
  double group_probability = 0.5;  // chance that a parametric gap hits a group (one region or side)
  int max_group = 6;               // markers in such a group, at most
  // Label swaps between markers closer than swap_max_distance_m (mean over the interval).
  double swap_fraction = 0.0;
  double swap_seconds[2] = {0.1, 1.0};
  double swap_max_distance_m = 0.3;
  // Spikes: 1..spike_max_frames frames moved by U(-spike_beta_m, spike_beta_m)^3 per frame (Holden's beta).
  double spike_fraction = 0.0;
  int spike_max_frames = 3;
  double spike_beta_m = 0.5;
  // Shifted markers: an interval moved by one constant offset U(-shift_beta_m, shift_beta_m)^3.
  double shift_fraction = 0.0;
  double shift_seconds[2] = {0.1, 1.0};
  double shift_beta_m = 0.1;
  // Noise bursts: Gaussian noise of noise_sigma_m per coordinate over an interval.
  double noise_fraction = 0.0;
  double noise_seconds[2] = {0.25, 2.0};
  double noise_sigma_m = 0.004;
  // Holden 2018's per-frame model, applied first when on: per frame alpha_o, alpha_s ~ |N(0, sigma)|
  // clipped at 2 sigma; each marker occluded with probability alpha_o (a gap) or else moved by
  // U(-spike_beta_m, spike_beta_m)^3 with probability alpha_s (a spike).
  bool holden_per_frame = false;
  double holden_sigma = 0.1;

  // Throws kinrepair::Error naming the first bad setting.
  void validate() const;
  // The named profiles: "default", "gaps", "swaps", "holden", "none" (docs/accuracy.md). Error for other names.
  static CorruptionProfile named(std::string_view name);
  static std::vector<std::string> names();
};

struct Corruption {
  MarkerTake take;                          // the corrupted take (labels, rate, first frame as the clean one)
  std::vector<CorruptedInterval> intervals;  // sorted by marker, then first frame; disjoint
  std::string profile;
  std::uint64_t seed = 0;
};

// Corrupts `clean` (see the file comment). Eligible samples: valid in `clean`, label not starting with
// '*'. Parametric gaps lie wholly on clean-valid samples and never touch the first or last frame;
// transplanted ones are clipped to them. Throws kinrepair::Error for an invalid profile or a take
// without frames, markers or rate.
Corruption corrupt_take(const MarkerTake& clean, const CorruptionProfile& profile, std::uint64_t seed,
                        const GapPatternLibrary* patterns = nullptr);

// Per-sample view of the intervals (frame-major like MarkerTake): 0 = clean, otherwise 1 + the index
// of the interval covering the sample.
std::vector<int> interval_index_map(const std::vector<CorruptedInterval>& intervals, int frames, int markers);

// truth.json ("kinrepair-truth", version 1; format in docs/accuracy.md).
struct Truth {
  std::string profile;
  std::uint64_t seed = 0;
  int frames = 0;
  int first_frame = 1;
  double rate = 0.0;
  std::vector<std::string> labels;
  std::vector<CorruptedInterval> intervals;
};
Truth truth_of(const Corruption& corruption);
// The text of a truth file, ending in a newline.
std::string truth_file_text(const Truth& truth);
// Throws FileError(path, ..., "<JSON pointer>: <what was expected>") for text that is not JSON, another
// format or version, missing fields, intervals out of range or overlapping.
Truth read_truth(const std::filesystem::path& path);
// truth_file_text written atomically (write_file_atomically).
void write_truth(const std::filesystem::path& path, const Truth& truth,
                 const std::vector<std::filesystem::path>& inputs = {});

}  // namespace kinrepair
