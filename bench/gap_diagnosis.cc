// Where the repair's gap error comes from (docs/notes/repair-experiments.md, "What limits the method"): every
// corrupted sample of one gap bucket of corrupted copies of a clean take, grouped by how many markers of
// its joint (the marker's attachment of largest weight) and of that joint's parent were in view in its
// frame, and by the gap's source (P parametric, T transplanted real pattern). Each group's mean error
// for the default repair, the repair with the oracle reference (the clean take's solve) and the
// marker's own spline fill, and its share of the default repair's error; with --joints the groups where
// the joint and its parent were both hidden, split by joint and by how many markers the frame lacked;
// with --fills each group split by the fill the repair used there (RepairInterval::fill); with --intervals
// a row for each corrupted interval (seed, marker, joint, frames).
//   build/bench/gap_diagnosis CLEAN.c3d SUBJECT.json SEEDS [PROFILE [BUCKET [PATTERN_DATA_DIR]]] [--joints] [--fills]
//   e.g. gap_diagnosis 135_02.c3d 135.json 2 default medium ../shared/data
// Not a benchmark: a measuring tool, with figures in docs/notes/repair-experiments.md.
#include <algorithm>
#include <array>
#include <cstdio>
#include <cstdlib>
#include <map>
#include <string>
#include <vector>

#include "kinrepair/calibrate/inputs.h"
#include "kinrepair/core/error.h"
#include "kinrepair/corrupt/corrupt.h"
#include "kinrepair/fill/fill.h"
#include "kinrepair/repair/repair.h"
#include "kinrepair/solve/solver.h"
#include "oracle_reference.h"

namespace kinrepair {
namespace {

struct Sums {
  std::array<double, 3> error{};  // default repair, oracle reference, spline
  long samples = 0;
};

int run(int argc, char** argv) {
  std::vector<std::string> args;
  bool by_joint = false, by_fill = false, by_interval = false;
  for (int i = 1; i < argc; ++i) {
    if (std::string(argv[i]) == "--joints") by_joint = true;
    else if (std::string(argv[i]) == "--fills") by_fill = true;
    else if (std::string(argv[i]) == "--intervals") by_interval = true;
    else args.emplace_back(argv[i]);
  }
  if (args.size() < 3) {
    std::fprintf(stderr, "usage: %s CLEAN.c3d SUBJECT.json SEEDS [PROFILE [BUCKET [PATTERN_DATA_DIR]]] [--joints] [--fills] [--intervals]\n", argv[0]);
    return 2;
  }
  const MarkerTake clean = read_marker_take(args[0]);
  const Subject subject = read_subject(args[1]);
  const int seeds = std::atoi(args[2].c_str());
  const std::string profile = args.size() > 3 ? args[3] : "default";
  const GapBucket bucket = parse_gap_bucket(args.size() > 4 ? args[4] : "medium");
  GapPatternLibrary patterns;
  if (args.size() > 5) patterns = GapPatternLibrary::load_default(args[5]);

  SolveOptions clean_solve;
  clean_solve.allow_missing_markers = true;
  const OracleReference oracle(joint_trajectory(subject.skeleton, solve_take(subject, clean, clean_solve).motion));
  MatchOptions mo;
  mo.allow_missing = true;
  const MarkerMatch match = match_markers(subject.layout, clean, mo);
  const int layout_markers = subject.layout.num_markers();
  const std::vector<int> joint_of = subject.layout.main_joints();
  std::vector<int> layout_of(static_cast<std::size_t>(clean.num_markers()), -1);
  for (int k = 0; k < layout_markers; ++k)
    if (match.take_column[k] >= 0) layout_of[match.take_column[k]] = k;

  std::map<std::string, Sums> groups;
  Sums all;
  for (int seed = 1; seed <= seeds; ++seed) {
    const Corruption c = corrupt_take(clean, CorruptionProfile::named(profile), seed, args.size() > 5 ? &patterns : nullptr);
    RepairOptions o;
    o.final_solve = false;
    o.run.num_threads = 2;
    const RepairResult result = repair_take(subject, c.take, o);
    const MarkerTake& repaired = result.repaired;
    auto fill_at = [&](int column, int f) -> std::string {
      for (const RepairInterval& r : result.intervals)
        if (r.marker == column && r.first <= f && f <= r.last) return r.fill;
      return "none";
    };
    const MarkerTake with_oracle = repair_take(subject, c.take, o, &oracle).repaired;
    MarkerTake spline = c.take;
    fill_gaps(spline, FillMethod::kSpline);
    for (const CorruptedInterval& iv : c.intervals) {
      if (iv.kind != CorruptionKind::kGap || iv.bucket != bucket || layout_of[iv.marker] < 0) continue;
      const int joint = joint_of[layout_of[iv.marker]];
      const int parent = subject.skeleton.joint(joint).parent;
      const std::string source = iv.source.rfind("transplant", 0) == 0 ? "T " : "P ";
      for (int f = iv.first; f <= iv.last; ++f) {
        int seen = 0, parent_seen = 0, missing = 0;
        for (int k = 0; k < layout_markers; ++k) {
          const int col = match.take_column[k];
          if (col < 0) continue;
          const bool valid = c.take.valid(f, col);
          missing += !valid;
          if (joint_of[k] == joint) seen += valid;
          if (joint_of[k] == parent) parent_seen += valid;
        }
        const std::string view = seen == 0 ? (parent_seen == 0 ? "joint and parent hidden" : "joint hidden")
                                           : (seen < 3 ? "1-2 of the joint's seen" : "3+ of the joint's seen");
        const std::array<double, 3> e = {(repaired.position(f, iv.marker) - clean.position(f, iv.marker)).norm(),
                                         (with_oracle.position(f, iv.marker) - clean.position(f, iv.marker)).norm(),
                                         (spline.position(f, iv.marker) - clean.position(f, iv.marker)).norm()};
        auto add = [&](Sums& s) {
          for (int i = 0; i < 3; ++i) s.error[i] += e[i];
          ++s.samples;
        };
        add(all);
        add(groups[source + view]);
        if (by_fill) add(groups["  " + source + view + ", fill " + fill_at(iv.marker, f)]);
        if (by_interval)
          add(groups["  seed " + std::to_string(seed) + " " + c.take.labels[iv.marker] + " (" +
                     subject.skeleton.joint(joint).name + ") frames " + std::to_string(iv.first) + "-" +
                     std::to_string(iv.last)]);
        if (by_joint && seen == 0 && parent_seen == 0)
          add(groups["  " + source + subject.skeleton.joint(joint).name + ", " + std::to_string(missing / 5 * 5) + "+ markers missing"]);
      }
    }
  }
  if (all.samples == 0) throw Error("gap_diagnosis: no corrupted samples in that bucket");
  std::printf("| group | samples | default (cm) | oracle reference (cm) | spline (cm) | share of the default's error |\n");
  std::printf("|---|---:|---:|---:|---:|---:|\n");
  auto row = [&](const std::string& name, const Sums& s) {
    std::printf("| %s | %ld | %.2f | %.2f | %.2f | %.0f %% |\n", name.c_str(), s.samples, 100 * s.error[0] / s.samples,
                100 * s.error[1] / s.samples, 100 * s.error[2] / s.samples, 100 * s.error[0] / all.error[0]);
  };
  for (const auto& [name, s] : groups) row(name, s);
  row("all", all);
  return 0;
}

}  // namespace
}  // namespace kinrepair

int main(int argc, char** argv) {
  int status = 1;
  try {
    status = kinrepair::run(argc, argv);
  } catch (const std::exception& e) {  // bad input: one line, non-zero exit
    std::fprintf(stderr, "gap_diagnosis: %s\n", e.what());
  }
  return status;
}
