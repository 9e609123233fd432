// The repair's unpublished constants on the evaluation harness (docs/notes/repair-experiments.md): each
// variant of RepairOptions as one row, on corrupted copies of a clean take (profile "default").
//   build/bench/repair_constants_bench CLEAN.c3d SUBJECT.json [SEEDS [all|oracle [PROFILE]]]
// prints the harness's markdown tables (docs/accuracy.md explains the columns). Not a Google
// Benchmark: the figure of merit is accuracy, the seconds column is only indicative.
// `oracle`: only the defaults and the two oracle rows (also in `all`, the default), whose reference is
// the solve of the CLEAN take: what the method gives when its reference is as good as the subject's body
// model allows (docs/notes/repair-experiments.md).
#include <cstdio>
#include <cstdlib>
#include <functional>

#include "kinrepair/calibrate/inputs.h"
#include "kinrepair/corrupt/corrupt.h"
#include "kinrepair/eval/evaluate.h"
#include "kinrepair/repair/reference.h"
#include "kinrepair/repair/repair.h"
#include "kinrepair/solve/solver.h"
#include "oracle_reference.h"

namespace kinrepair {
namespace {

class Variant : public RepairMethod {
 public:
  Variant(std::string name, RepairOptions options, const KinematicReference* reference = nullptr)
      : name_(std::move(name)), options_(std::move(options)), reference_(reference) {}
  std::string name() const override { return name_; }
  MarkerTake repair(const MarkerTake& corrupted, const RepairContext& context) const override {
    RepairOptions o = options_;
    o.final_solve = false;
    o.run.num_threads = context.num_threads;
    return repair_take(*context.subject, corrupted, o, reference_).repaired;
  }

 private:
  std::string name_;
  RepairOptions options_;
  const KinematicReference* reference_;
};

int run(int argc, char** argv) {
  if (argc < 3) {
    std::fprintf(stderr, "usage: %s CLEAN.c3d SUBJECT.json [SEEDS [all|oracle [PROFILE]]]\n", argv[0]);
    return 2;
  }
  const Subject subject = read_subject(argv[2]);
  const MarkerTake clean = read_marker_take(argv[1]);
  const int seeds = argc > 3 ? std::atoi(argv[3]) : 1;
  const bool oracle_only = argc > 4 && std::string(argv[4]) == "oracle";
  const std::string profile = argc > 5 ? argv[5] : "default";
  std::vector<Corruption> corruptions;
  for (int s = 1; s <= seeds; ++s) corruptions.push_back(corrupt_take(clean, CorruptionProfile::named(profile), s));
  std::vector<RepairMethodPtr> rows;
  auto add = [&](const char* name, const std::function<void(RepairOptions&)>& change) {
    RepairOptions o;
    change(o);
    rows.push_back(std::make_unique<Variant>(name, o));
  };
  SolveOptions clean_solve;
  clean_solve.allow_missing_markers = true;
  const OracleReference oracle(joint_trajectory(subject.skeleton, solve_take(subject, clean, clean_solve).motion));
  add("defaults", [](RepairOptions&) {});
  {
    RepairOptions o;
    rows.push_back(std::make_unique<Variant>("oracle reference, kinematic fill", o, &oracle));
    o.fill.blend = BlendKind::kNone;
    o.fill.interpolate_frames = 0;
    o.fill.donor_check_m = 0;
    o.fill.limb_check_factor = 0;
    rows.push_back(std::make_unique<Variant>("oracle reference alone (X-hat in the intervals)", o, &oracle));
  }
  if (oracle_only) {
    EvalOptions eo;
    const EvalReport report = evaluate(clean, &subject, corruptions, rows, eo);
    std::printf("%s\n", report_to_markdown(report, true).c_str());
    return 0;
  }
  add("no donor check", [](RepairOptions& o) { o.fill.donor_check_m = 0; });
  add("donor check of any length", [](RepairOptions& o) { o.fill.donor_check_max_s = 1e9; });
  add("donor check bar 4 cm", [](RepairOptions& o) { o.fill.donor_check_m = 0.04; });
  add("no limb check", [](RepairOptions& o) { o.fill.limb_check_factor = 0; });
  add("no limb interpolation", [](RepairOptions& o) { o.robust.interpolate_unobserved = false; });
  add("neither", [](RepairOptions& o) {
    o.fill.donor_check_m = 0;
    o.robust.interpolate_unobserved = false;
  });
  add("no partly-observed prior", [](RepairOptions& o) { o.robust.prior_weight = 0; });
  add("prior 3e-4", [](RepairOptions& o) { o.robust.prior_weight = 3e-4; });
  add("prior 3e-3", [](RepairOptions& o) { o.robust.prior_weight = 3e-3; });
  add("no relabelling", [](RepairOptions& o) { o.detect.relabel_swaps = false; });
  add("interpolate < 15", [](RepairOptions& o) { o.fill.interpolate_frames = 15; });
  add("interpolate < 30", [](RepairOptions& o) { o.fill.interpolate_frames = 30; });
  add("interpolate < 60", [](RepairOptions& o) { o.fill.interpolate_frames = 60; });
  add("interpolate < 120", [](RepairOptions& o) { o.fill.interpolate_frames = 120; });
  add("vmax 0.05 m/s", [](RepairOptions& o) { o.fill.max_velocity_offset_m_per_s = 0.05; });
  add("vmax 0.5, no padding/search", [](RepairOptions& o) {
    o.fill.max_velocity_offset_m_per_s = 0.5;
    o.fill.padding_frames = 0;
    o.fill.search_window = 0;
  });
  add("vmax 0.5, padding 2/search 4", [](RepairOptions& o) {
    o.fill.max_velocity_offset_m_per_s = 0.5;
    o.fill.padding_frames = 2;
    o.fill.search_window = 4;
  });
  add("padding 2/search 4", [](RepairOptions& o) {
    o.fill.padding_frames = 2;
    o.fill.search_window = 4;
  });
  add("padding 1", [](RepairOptions& o) { o.fill.padding_frames = 1; });
  add("search 4", [](RepairOptions& o) { o.fill.search_window = 4; });
  add("quintic", [](RepairOptions& o) { o.fill.blend = BlendKind::kQuintic; });
  add("refine 1 pass", [](RepairOptions& o) { o.refine_passes = 1; });
  add("far 10 cm", [](RepairOptions& o) { o.detect.marker_distance_threshold_m = 0.10; });
  add("cauchy 2 cm", [](RepairOptions& o) { o.robust.solve.loss_scale = 0.02; });
  add("cauchy 3 cm", [](RepairOptions& o) { o.robust.solve.loss_scale = 0.03; });
  add("cauchy 4 cm", [](RepairOptions& o) { o.robust.solve.loss_scale = 0.04; });
  add("outlier margin 1.5 cm", [](RepairOptions& o) { o.robust.outliers.margin_m = 0.015; });
  add("no pose offsets", [](RepairOptions& o) { o.fill.pose_offset_ridge = 0; });
  add("no own-body alignment", [](RepairOptions& o) { o.fill.body_fit_min_markers = 0; });
  add("blend in lab axes", [](RepairOptions& o) { o.fill.blend_in_joint_frame = false; });
  add("no refill", [](RepairOptions& o) { o.refill_passes = 0; });
  add("none of the four", [](RepairOptions& o) {
    o.fill.pose_offset_ridge = 0;
    o.fill.body_fit_min_markers = 0;
    o.fill.blend_in_joint_frame = false;
    o.refill_passes = 0;
  });
  EvalOptions eo;
  const EvalReport report = evaluate(clean, &subject, corruptions, rows, eo);
  std::printf("%s\n", report_to_markdown(report, true).c_str());
  return 0;
}

}  // namespace
}  // namespace kinrepair

int main(int argc, char** argv) {
  try {
    return kinrepair::run(argc, argv);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "repair_constants_bench: %s\n", e.what());
    return 1;
  }
}
