// corrupt_take: events of each kind placed on free clean samples until the profile's fraction is reached.
#include "kinrepair/corrupt/corrupt.h"

#include <algorithm>
#include <cmath>
#include <string>

#include <fmt/format.h>

#include "corrupt/random.h"
#include "kinrepair/core/error.h"
#include "kinrepair/core/runs.h"

namespace kinrepair {

using corrupt_detail::Random;

std::string_view corruption_kind_name(CorruptionKind kind) {
  switch (kind) {
    case CorruptionKind::kGap: return "gap";
    case CorruptionKind::kSwap: return "swap";
    case CorruptionKind::kSpike: return "spike";
    case CorruptionKind::kShift: return "shift";
    case CorruptionKind::kNoise: return "noise";
  }
  return "?";
}

CorruptionKind parse_corruption_kind(std::string_view name) {
  for (int k = 0; k < kNumCorruptionKinds; ++k)
    if (corruption_kind_name(static_cast<CorruptionKind>(k)) == name) return static_cast<CorruptionKind>(k);
  throw Error(fmt::format("unknown corruption kind \"{}\" (gap, swap, spike, shift, noise)", name));
}

std::string_view gap_bucket_name(GapBucket bucket) {
  switch (bucket) {
    case GapBucket::kNone: return "";
    case GapBucket::kShort: return "short";
    case GapBucket::kMedium: return "medium";
    case GapBucket::kLong: return "long";
  }
  return "?";
}

GapBucket parse_gap_bucket(std::string_view name) {
  for (GapBucket b : {GapBucket::kNone, GapBucket::kShort, GapBucket::kMedium, GapBucket::kLong})
    if (gap_bucket_name(b) == name) return b;
  throw Error(fmt::format("unknown gap bucket \"{}\" (short, medium, long)", name));
}

GapBucket gap_bucket(int frames, double rate) {
  // Compared in frames so that a gap of exactly 0.25 s (30 frames at 120 Hz) is medium on every platform.
  if (frames < 0.25 * rate) return GapBucket::kShort;
  if (frames < 1.0 * rate) return GapBucket::kMedium;
  return GapBucket::kLong;
}

// --- Body regions --------------------------------------------------------------------------------

namespace {

std::string upper_bare(std::string_view label) {
  std::string s(strip_subject_prefix(label));
  for (char& c : s) c = static_cast<char>(std::toupper(static_cast<unsigned char>(c)));
  return s;
}

// Side prefix: "L_"/"R_", "LEFT"/"RIGHT", or a leading L/R before a body-part abbreviation (LFHD, RKNE).
int side_and_rest(const std::string& s, std::string& rest) {
  auto starts = [&](const char* p) { return s.rfind(p, 0) == 0; };
  if (starts("LEFT")) return rest = s.substr(4), -1;
  if (starts("RIGHT")) return rest = s.substr(5), 1;
  if (starts("L_") || starts("L.") || starts("L-")) return rest = s.substr(2), -1;
  if (starts("R_") || starts("R.") || starts("R-")) return rest = s.substr(2), 1;
  if (s.size() >= 3 && (s[0] == 'L' || s[0] == 'R') && std::isalpha(static_cast<unsigned char>(s[1])))
    return rest = s.substr(1), s[0] == 'L' ? -1 : 1;
  rest = s;
  return 0;
}

bool contains_any(const std::string& s, std::initializer_list<const char*> words) {
  for (const char* w : words)
    if (s.find(w) != std::string::npos) return true;
  return false;
}

}  // namespace

std::string_view body_region_name(BodyRegion region) {
  switch (region) {
    case BodyRegion::kUnknown: return "unknown";
    case BodyRegion::kHead: return "head";
    case BodyRegion::kTorso: return "torso";
    case BodyRegion::kPelvis: return "pelvis";
    case BodyRegion::kLeftArm: return "left-arm";
    case BodyRegion::kRightArm: return "right-arm";
    case BodyRegion::kLeftLeg: return "left-leg";
    case BodyRegion::kRightLeg: return "right-leg";
  }
  return "?";
}

BodyRegion body_region(std::string_view label) {
  const std::string s = upper_bare(label);
  if (s.empty() || s[0] == '*') return BodyRegion::kUnknown;
  std::string rest;
  const int side = side_and_rest(s, rest);
  // Checked in this order: "LSHN" is a shin, not a shoulder; "RBAC" is the back.
  if (contains_any(rest, {"HD", "HEAD", "EAR", "TEMPL"})) return BodyRegion::kHead;
  if (contains_any(rest, {"ASI", "PSI", "SACR", "WT", "PELV", "HIP", "ILI"})) return BodyRegion::kPelvis;
  if (contains_any(rest, {"THI", "KNE", "SHN", "SHANK", "TIB", "ANK", "HEE", "TOE", "MT", "FOOT", "FEM", "MAL"}))
    return side < 0 ? BodyRegion::kLeftLeg : side > 0 ? BodyRegion::kRightLeg : BodyRegion::kUnknown;
  if (contains_any(rest, {"SHO", "UPA", "ELB", "FRM", "WR", "FIN", "HAND", "ARM", "HUM", "RAD", "ULN", "ACR"}))
    return side < 0 ? BodyRegion::kLeftArm : side > 0 ? BodyRegion::kRightArm : BodyRegion::kUnknown;
  if (contains_any(rest, {"C7", "T10", "T8", "CLAV", "STRN", "STER", "BAC", "CHEST", "XIPH", "SPINE", "NECK"}))
    return BodyRegion::kTorso;
  return BodyRegion::kUnknown;
}

int body_side(std::string_view label) {
  const std::string s = upper_bare(label);
  if (s.empty() || s[0] == '*') return 0;
  std::string rest;
  return side_and_rest(s, rest);
}

// --- Profiles ------------------------------------------------------------------------------------

void CorruptionProfile::validate() const {
  auto fraction = [](double v, const char* what) {
    if (!(v >= 0.0 && v <= 1.0)) throw Error(fmt::format("corruption profile: {} must be in [0, 1], not {}", what, v));
  };
  auto range = [](const double* r, const char* what) {
    if (!(r[0] > 0.0 && r[1] >= r[0] && std::isfinite(r[1])))
      throw Error(fmt::format("corruption profile: {} must be 0 < min <= max seconds, not [{}, {}]", what, r[0], r[1]));
  };
  auto positive = [](double v, const char* what) {
    if (!(v >= 0.0 && std::isfinite(v))) throw Error(fmt::format("corruption profile: {} must be >= 0, not {}", what, v));
  };
  fraction(gap_fraction, "gap_fraction");
  fraction(transplant_share, "transplant_share");
  fraction(group_probability, "group_probability");
  fraction(swap_fraction, "swap_fraction");
  fraction(spike_fraction, "spike_fraction");
  fraction(shift_fraction, "shift_fraction");
  fraction(noise_fraction, "noise_fraction");
  fraction(holden_sigma, "holden_sigma");
  double weights = 0.0;
  for (double w : bucket_weights) positive(w, "bucket_weights"), weights += w;
  if (gap_fraction > 0.0 && !(weights > 0.0)) throw Error("corruption profile: bucket_weights are all 0");
  if (max_group < 1) throw Error(fmt::format("corruption profile: max_group must be >= 1, not {}", max_group));
  if (spike_max_frames < 1)
    throw Error(fmt::format("corruption profile: spike_max_frames must be >= 1, not {}", spike_max_frames));
  range(swap_seconds, "swap_seconds");
  range(shift_seconds, "shift_seconds");
  range(noise_seconds, "noise_seconds");
  positive(swap_max_distance_m, "swap_max_distance_m");
  positive(spike_beta_m, "spike_beta_m");
  positive(shift_beta_m, "shift_beta_m");
  positive(noise_sigma_m, "noise_sigma_m");
}

std::vector<std::string> CorruptionProfile::names() { return {"default", "gaps", "swaps", "holden", "none"}; }

CorruptionProfile CorruptionProfile::named(std::string_view name) {
  CorruptionProfile p;
  p.name = std::string(name);
  if (name == "default") {
    // A session that needs cleaning: mostly occlusion, a few swaps, spikes, shifts and noisy stretches.
    p.gap_fraction = 0.04;
    p.swap_fraction = 0.01;
    p.spike_fraction = 0.002;
    p.shift_fraction = 0.005;
    p.noise_fraction = 0.01;
  } else if (name == "gaps") {
    // Occlusion only, more of it: what the marker-level fills are made for.
    p.gap_fraction = 0.08;
  } else if (name == "swaps") {
    // Label trouble: swaps and shifted markers, a little occlusion.
    p.gap_fraction = 0.01;
    p.swap_fraction = 0.04;
    p.shift_fraction = 0.01;
  } else if (name == "holden") {
    // Holden 2018's training corruption as published: per-frame occlusion and 50 cm shifts.
    p.holden_per_frame = true;
  } else if (name == "none") {
    // Nothing: the take as it is, for what a method changes in a clean take (the evaluation's damage).
  } else {
    throw Error(fmt::format("unknown corruption profile \"{}\" (default, gaps, swaps, holden, none)", name));
  }
  return p;
}

// --- Gap patterns --------------------------------------------------------------------------------

void GapPatternLibrary::add(const MarkerTake& take, std::string source) {
  GapPattern pattern;
  pattern.source = std::move(source);
  pattern.rate = take.rate;
  pattern.frames = take.num_frames();
  for (int m = 0; m < take.num_markers(); ++m) {
    const std::string_view bare = strip_subject_prefix(take.labels[m]);
    if (bare.empty() || bare[0] == '*') continue;
    if (2 * take.missing_frames(m) > take.num_frames()) continue;
    std::vector<Gap> gaps = find_gaps(take, m);
    if (gaps.empty()) continue;
    pattern.markers.push_back({std::string(bare), body_region(bare), std::move(gaps)});
  }
  if (!pattern.markers.empty() && pattern.rate > 0.0) patterns.push_back(std::move(pattern));
}

// --- corrupt_take --------------------------------------------------------------------------------

namespace {

// splitmix64: independent streams per kind from one seed, so that changing one kind's fraction does
// not move the events of the others.
std::uint64_t mix_seed(std::uint64_t seed, std::uint64_t stream) {
  std::uint64_t z = seed + 0x9E3779B97F4A7C15ull * (stream + 1);
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
  return z ^ (z >> 31);
}

struct Event {
  CorruptionKind kind;
  int partner = -1;
  std::string source;
};

class Corrupter {
 public:
  Corrupter(const MarkerTake& clean, const CorruptionProfile& profile, std::uint64_t seed,
            const GapPatternLibrary* patterns)
      : clean_(clean), p_(profile), seed_(seed), patterns_(patterns), n_(clean.num_frames()), m_(clean.num_markers()) {
    out_ = clean;
    event_.assign(static_cast<std::size_t>(n_) * m_, -1);
    eligible_.assign(static_cast<std::size_t>(n_) * m_, 0);
    for (int k = 0; k < m_; ++k) {
      const std::string_view bare = strip_subject_prefix(clean.labels[k]);
      if (bare.empty() || bare[0] == '*') continue;
      int valid = 0;
      for (int f = 0; f < n_; ++f)
        if (clean.valid(f, k)) eligible_[idx(f, k)] = 1, ++valid;
      if (valid > 0) markers_.push_back(k);
      eligible_count_ += valid;
    }
  }

  Corruption run() {
    if (p_.holden_per_frame) holden();
    const bool transplant = patterns_ != nullptr && !patterns_->empty() && p_.transplant_share > 0.0;
    const double gap_target = p_.gap_fraction * eligible_count_;
    if (transplant) fill_to(CorruptionKind::kGap, p_.transplant_share * gap_target, 1, [&](Random& r) { transplanted(r); });
    fill_to(CorruptionKind::kGap, gap_target, 2, [&](Random& r) { parametric_gap(r); });
    fill_to(CorruptionKind::kSwap, p_.swap_fraction * eligible_count_, 3, [&](Random& r) { swap(r); });
    fill_to(CorruptionKind::kShift, p_.shift_fraction * eligible_count_, 4, [&](Random& r) {
      interval_event(r, CorruptionKind::kShift, seconds_to_frames(r, p_.shift_seconds));
    });
    fill_to(CorruptionKind::kSpike, p_.spike_fraction * eligible_count_, 5, [&](Random& r) {
      interval_event(r, CorruptionKind::kSpike, r.integer(1, p_.spike_max_frames));
    });
    fill_to(CorruptionKind::kNoise, p_.noise_fraction * eligible_count_, 6, [&](Random& r) {
      interval_event(r, CorruptionKind::kNoise, seconds_to_frames(r, p_.noise_seconds));
    });
    return finish();
  }

 private:
  std::size_t idx(int f, int k) const { return static_cast<std::size_t>(f) * m_ + k; }
  bool free(int f, int k) const { return eligible_[idx(f, k)] && event_[idx(f, k)] < 0; }
  // [a, b] free and a free sample on each side (so events never touch each other or a clean gap).
  bool range_free(int k, int a, int b) const {
    if (a < 1 || b > n_ - 2 || b < a) return false;
    for (int f = a - 1; f <= b + 1; ++f)
      if (!free(f, k)) return false;
    return true;
  }
  int seconds_to_frames(Random& r, const double* range) const {
    const int frames = static_cast<int>(std::lround(r.uniform(range[0], range[1]) * clean_.rate));
    return std::clamp(frames, 1, std::max(1, n_ - 2));
  }
  int new_event(CorruptionKind kind, std::string source, int partner = -1) {
    events_.push_back({kind, partner, std::move(source)});
    return static_cast<int>(events_.size()) - 1;
  }
  void mark(int f, int k, int event) {
    event_[idx(f, k)] = event;
    ++count_[static_cast<int>(events_[event].kind)];
  }
  void make_gap(int f, int k, int event) {
    out_.set_valid(f, k, false);
    out_.position(f, k).setZero();
    mark(f, k, event);
  }

  // Places events until `target` samples of `kind` are corrupted or events stop fitting.
  template <typename Place>
  void fill_to(CorruptionKind kind, double target, std::uint64_t stream, Place place) {
    if (target <= 0.0 || markers_.empty()) return;
    Random rng(mix_seed(seed_, stream));
    const int k = static_cast<int>(kind);
    int tries = 0, idle = 0;
    while (count_[k] < target && tries < 100000 && idle < 2000) {
      const long before = count_[k];
      place(rng);
      ++tries;
      idle = count_[k] > before ? 0 : idle + 1;
    }
  }

  // Holden 2018: per frame alpha_o, alpha_s ~ |N(0, sigma)| clipped at 2 sigma.
  void holden() {
    Random rng(mix_seed(seed_, 0));
    const int gap = new_event(CorruptionKind::kGap, "holden");
    const int spike = new_event(CorruptionKind::kSpike, "holden");
    const double cap = 2.0 * p_.holden_sigma;
    for (int f = 0; f < n_; ++f) {
      const double alpha_o = std::min(std::abs(p_.holden_sigma * rng.normal()), cap);
      const double alpha_s = std::min(std::abs(p_.holden_sigma * rng.normal()), cap);
      for (int k : markers_) {
        const bool occlude = rng.chance(alpha_o);
        const bool shift = rng.chance(alpha_s);
        const Eigen::Vector3d offset = rng.uniform_box(p_.spike_beta_m);  // drawn always: stable streams
        if (!free(f, k)) continue;
        if (occlude) {
          make_gap(f, k, gap);
        } else if (shift) {
          out_.position(f, k) += offset;
          mark(f, k, spike);
        }
      }
    }
  }

  int random_marker(Random& r) const { return markers_[r.integer(0, static_cast<int>(markers_.size()) - 1)]; }

  // A parametric gap of one bucket on one marker or on a group of one region or side.
  void parametric_gap(Random& r) {
    const double total = p_.bucket_weights[0] + p_.bucket_weights[1] + p_.bucket_weights[2];
    const double u = r.uniform() * total;
    const int bucket = u < p_.bucket_weights[0] ? 0 : u < p_.bucket_weights[0] + p_.bucket_weights[1] ? 1 : 2;
    const double rate = clean_.rate;
    const int lo = bucket == 0 ? 1 : static_cast<int>(std::ceil(bucket == 1 ? 0.25 * rate : 1.0 * rate));
    int hi = bucket == 0 ? static_cast<int>(std::ceil(0.25 * rate)) - 1
             : bucket == 1 ? static_cast<int>(std::ceil(1.0 * rate)) - 1
                           : static_cast<int>(std::floor(4.0 * rate));
    hi = std::min(hi, n_ - 2);
    if (hi < lo) return;
    const int length = r.integer(lo, hi);
    const int start = r.integer(1, n_ - 1 - length);

    // The group: the first marker, then others of its region or its side (an actor turning away).
    const int first = random_marker(r);
    std::vector<int> group = {first};
    if (p_.max_group > 1 && r.chance(p_.group_probability)) {
      const bool by_side = r.chance(0.5) && body_side(clean_.labels[first]) != 0;
      const BodyRegion region = body_region(clean_.labels[first]);
      const int side = body_side(clean_.labels[first]);
      std::vector<int> candidates;
      for (int k : markers_) {
        if (k == first) continue;
        if (by_side ? body_side(clean_.labels[k]) == side
                    : region != BodyRegion::kUnknown && body_region(clean_.labels[k]) == region)
          candidates.push_back(k);
      }
      const int size = r.integer(2, p_.max_group);
      for (int i = 0; i + 1 < size && !candidates.empty(); ++i) {
        const int pick = r.integer(0, static_cast<int>(candidates.size()) - 1);
        group.push_back(candidates[pick]);
        candidates.erase(candidates.begin() + pick);
      }
    }
    const int event = new_event(CorruptionKind::kGap, "parametric");
    const int jitter = length / 10;
    for (std::size_t i = 0; i < group.size(); ++i) {
      int a = start, len = length;
      if (i > 0 && jitter > 0) {  // markers of a group do not vanish on the same frame
        len = std::clamp(length + r.integer(-jitter, jitter), lo, hi);
        a = std::clamp(start + r.integer(-jitter, jitter), 1, n_ - 1 - len);
      }
      if (!range_free(group[i], a, a + len - 1)) continue;
      for (int f = a; f < a + len; ++f) make_gap(f, group[i], event);
    }
  }

  // The gaps of a window of a real take, on the markers of the same label or else of the same region.
  void transplanted(Random& r) {
    const GapPattern& pat = patterns_->patterns[r.integer(0, static_cast<int>(patterns_->patterns.size()) - 1)];
    const double source_s = pat.frames / pat.rate, target_s = n_ / clean_.rate;
    double source_start = 0.0, target_start = 0.0;
    if (source_s > target_s) source_start = r.uniform(0.0, source_s - target_s);
    else target_start = r.uniform(0.0, target_s - source_s);
    const int event = new_event(CorruptionKind::kGap, "transplant:" + pat.source);
    std::vector<int> used;
    for (const GapPattern::MarkerGaps& mg : pat.markers) {
      int target = clean_.find_marker(mg.label);
      const bool usable = target >= 0 && std::find(markers_.begin(), markers_.end(), target) != markers_.end() &&
                          std::find(used.begin(), used.end(), target) == used.end();
      if (!usable) {
        target = -1;
        std::vector<int> candidates;
        for (int k : markers_)
          if (mg.region != BodyRegion::kUnknown && body_region(clean_.labels[k]) == mg.region &&
              std::find(used.begin(), used.end(), k) == used.end())
            candidates.push_back(k);
        if (!candidates.empty()) target = candidates[r.integer(0, static_cast<int>(candidates.size()) - 1)];
      }
      if (target < 0) continue;
      used.push_back(target);
      for (const Gap& g : mg.gaps) {
        const double t0 = g.first / pat.rate - source_start + target_start;
        const double t1 = (g.last + 1) / pat.rate - source_start + target_start;
        const int a = std::max(1, static_cast<int>(std::lround(t0 * clean_.rate)));
        const int b = std::min(n_ - 2, static_cast<int>(std::lround(t1 * clean_.rate)) - 1);
        for (int f = a; f <= b; ++f)
          if (free(f, target)) make_gap(f, target, event);
      }
    }
  }

  // Two nearby markers trade labels for an interval.
  void swap(Random& r) {
    const int length = seconds_to_frames(r, p_.swap_seconds);
    if (length > n_ - 2) return;
    const int a = random_marker(r);
    const int start = r.integer(1, n_ - 1 - length), end = start + length - 1;
    if (!range_free(a, start, end)) return;
    int best = -1;
    double best_distance = p_.swap_max_distance_m;
    for (int b : markers_) {
      if (b == a || !range_free(b, start, end)) continue;
      double sum = 0.0;
      for (int f = start; f <= end; ++f) sum += (clean_.position(f, a) - clean_.position(f, b)).norm();
      const double mean = sum / length;
      if (mean < best_distance) best_distance = mean, best = b;
    }
    if (best < 0) return;
    const int ea = new_event(CorruptionKind::kSwap, "parametric", best);
    const int eb = new_event(CorruptionKind::kSwap, "parametric", a);
    for (int f = start; f <= end; ++f) {
      out_.position(f, a) = clean_.position(f, best);
      out_.position(f, best) = clean_.position(f, a);
      mark(f, a, ea);
      mark(f, best, eb);
    }
  }

  // Spikes (a new U(-beta, beta)^3 offset per frame), shifts (one offset) or noise (Gaussian per frame).
  void interval_event(Random& r, CorruptionKind kind, int length) {
    if (length > n_ - 2) return;
    const int k = random_marker(r);
    const int start = r.integer(1, n_ - 1 - length), end = start + length - 1;
    const Eigen::Vector3d shift = r.uniform_box(p_.shift_beta_m);
    if (!range_free(k, start, end)) return;
    const int event = new_event(kind, "parametric");
    for (int f = start; f <= end; ++f) {
      if (kind == CorruptionKind::kSpike) out_.position(f, k) += r.uniform_box(p_.spike_beta_m);
      else if (kind == CorruptionKind::kShift) out_.position(f, k) += shift;
      else out_.position(f, k) += r.normal3(p_.noise_sigma_m);
      mark(f, k, event);
    }
  }

  // Runs of samples of one event on one marker become the intervals.
  Corruption finish() {
    Corruption c;
    c.profile = p_.name;
    c.seed = seed_;
    for (int k = 0; k < m_; ++k) {
      for (const auto& [run, e] : find_equal_runs(n_, [&](int f) { return event_[idx(f, k)]; })) {
        if (e < 0) continue;
        CorruptedInterval iv;
        iv.marker = k;
        iv.first = run.first;
        iv.last = run.last;
        iv.kind = events_[e].kind;
        iv.partner = events_[e].partner;
        iv.source = events_[e].source;
        if (iv.kind == CorruptionKind::kGap) iv.bucket = gap_bucket(iv.length(), clean_.rate);
        c.intervals.push_back(std::move(iv));
      }
    }
    c.take = std::move(out_);
    return c;
  }

  const MarkerTake& clean_;
  const CorruptionProfile& p_;
  std::uint64_t seed_;
  const GapPatternLibrary* patterns_;
  int n_, m_;
  MarkerTake out_;
  std::vector<int> event_;
  std::vector<std::uint8_t> eligible_;
  std::vector<int> markers_;  // eligible markers
  long eligible_count_ = 0;
  long count_[kNumCorruptionKinds] = {};
  std::vector<Event> events_;
};

}  // namespace

Corruption corrupt_take(const MarkerTake& clean, const CorruptionProfile& profile, std::uint64_t seed,
                        const GapPatternLibrary* patterns) {
  profile.validate();
  if (clean.num_frames() < 3 || clean.num_markers() < 1)
    throw Error(fmt::format("corrupt: the take needs at least 3 frames and 1 marker ({} frames, {} markers)",
                            clean.num_frames(), clean.num_markers()));
  if (!(clean.rate > 0.0)) throw Error("corrupt: the take has no frame rate");
  return Corrupter(clean, profile, seed, patterns).run();
}

std::vector<int> interval_index_map(const std::vector<CorruptedInterval>& intervals, int frames, int markers) {
  std::vector<int> map(static_cast<std::size_t>(frames) * markers, 0);
  for (std::size_t i = 0; i < intervals.size(); ++i) {
    const CorruptedInterval& iv = intervals[i];
    for (int f = std::max(0, iv.first); f <= std::min(frames - 1, iv.last); ++f)
      map[static_cast<std::size_t>(f) * markers + iv.marker] = static_cast<int>(i) + 1;
  }
  return map;
}

}  // namespace kinrepair
