// kinrepair corrupt CLEAN.c3d -o BROKEN.c3d --truth TRUTH.json --seed N [--profile P] [--patterns DATA_DIR]
#include <cstdio>
#include <filesystem>

#include <fmt/format.h>

#include "commands.h"
#include "kinrepair/core/file_io.h"
#include "kinrepair/core/text.h"
#include "kinrepair/corrupt/corrupt.h"
#include "kinrepair/io/c3d.h"

namespace kinrepair::cli {

void add_corrupt_command(CLI::App& app) {
  struct Args {
    std::string input, output, truth, profile = "default", patterns;
    std::uint64_t seed = 0;
  };
  auto args = std::make_shared<Args>();
  CLI::App* sub = app.add_subcommand("corrupt", "Corrupt a clean take the way real sessions break, with the truth");
  sub->add_option("input", args->input, "Clean take (.c3d)")->required();
  sub->add_option("-o,--output", args->output, "Corrupted C3D to write (never the input)")->required();
  sub->add_option("--truth", args->truth, "truth.json to write: every corrupted marker-interval and its kind")
      ->required();
  sub->add_option("--seed", args->seed, "Seed of every random draw (same seed, same result)")->required();
  sub->add_option("--profile", args->profile, "Corruption profile: default, gaps, swaps, holden, none (the clean take as it is)")
      ->capture_default_str();
  sub->add_option("--patterns", args->patterns,
                  "Data folder (../shared/data) whose takes with real gaps give transplanted gap patterns");
  sub->footer(
      "Occlusion gaps (short < 0.25 s, medium 0.25-1 s, long 1-4 s; groups of markers of one body region or\n"
      "side; real gap patterns with --patterns), label swaps of nearby markers, spikes, shifted markers and\n"
      "noise bursts, only on samples valid in the input. Everything else in the file is kept. See\n"
      "docs/accuracy.md for the profiles and the truth.json format.\n"
      "Example:\n  kinrepair corrupt 135_02.c3d -o broken.c3d --truth truth.json --seed 1 --profile gaps");
  sub->callback([args] {
    const CorruptionProfile profile = CorruptionProfile::named(args->profile);
    if (std::filesystem::path(args->output) == std::filesystem::path(args->truth))
      throw Error("corrupt: --output and --truth name the same file");
    // Checked before anything is written, so that a refused truth path leaves no output behind.
    for (const std::string& out : {args->output, args->truth}) {
      std::error_code ec;
      if (std::filesystem::exists(out, ec) && std::filesystem::equivalent(out, args->input, ec))
        throw Error("corrupt: refusing to overwrite the input " + args->input);
    }
    Diagnostics diag;
    c3d::C3dFile file = c3d::read(args->input, &diag);
    print_warnings(args->input, diag);
    // Only markers are corrupted; every other point is written back as read.
    c3d::TakeOptions markers_only;
    markers_only.markers_only = true;
    const MarkerTake clean = c3d::to_marker_take(file, markers_only);
    GapPatternLibrary library;
    if (!args->patterns.empty()) {
      if (!std::filesystem::is_directory(args->patterns))
        throw Error("corrupt: --patterns " + args->patterns + " is not a folder");
      library = GapPatternLibrary::load_default(args->patterns);
      if (library.empty()) note("no take with real gaps found under " + args->patterns + ": parametric gaps only");
    }
    const Corruption corruption = corrupt_take(clean, profile, args->seed, library.empty() ? nullptr : &library);
    c3d::replace_points(file, corruption.take);
    const std::vector<std::filesystem::path> inputs = {args->input};
    // The take and its truth as a set: one without the other is worthless.
    OutputSet outputs(inputs);
    outputs.add(args->output, c3d::serialize(file));
    outputs.add(args->truth, truth_file_text(truth_of(corruption)));
    outputs.commit();
    long samples = 0;
    for (const CorruptedInterval& iv : corruption.intervals) samples += iv.length();
    std::printf("%zu corrupted intervals, %ld samples (profile %s, seed %llu)\n", corruption.intervals.size(), samples,
                profile.name.c_str(), static_cast<unsigned long long>(args->seed));
    int per_kind[kNumCorruptionKinds] = {};
    for (const CorruptedInterval& iv : corruption.intervals) ++per_kind[static_cast<int>(iv.kind)];
    std::string kinds;
    for (int k = 0; k < kNumCorruptionKinds; ++k)
      kinds += fmt::format("{}{} {}", k ? ", " : "", per_kind[k], corruption_kind_name(static_cast<CorruptionKind>(k)));
    detail("corrupt: " + kinds + " intervals" + (library.empty() ? "" : " (real gap patterns from " + args->patterns + ")"));
        status("wrote " + args->output + " and " + args->truth);
  });
}

}  // namespace kinrepair::cli
