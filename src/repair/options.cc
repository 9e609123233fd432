// validate() of the repair's options: each names the first setting out of its range, with the range
// and the value it got ("repair options: fill.padding_frames must be >= 0, got -1").
#include <cmath>
#include <string>

#include <fmt/format.h>

#include "kinrepair/core/error.h"
#include "kinrepair/repair/reference.h"
#include "kinrepair/repair/repair.h"

namespace kinrepair {
namespace {

// Range checks of one options struct; `prefix` names where it sits ("fill.", "robust.outliers.").
class Checker {
 public:
  Checker(std::string who, std::string prefix) : who_(std::move(who)), prefix_(std::move(prefix)) {}

  // >= 0, not NaN (infinity allowed: "never").
  void at_least_zero(const char* name, double v) const {
    if (!(v >= 0.0)) fail(name, ">= 0", v);
  }
  void finite_at_least_zero(const char* name, double v) const {
    if (!(v >= 0.0) || !std::isfinite(v)) fail(name, "finite and >= 0", v);
  }
  void positive(const char* name, double v) const {
    if (!(v > 0.0)) fail(name, "> 0", v);
  }
  void at_least(const char* name, int v, int lo) const {
    if (v < lo) fail(name, fmt::format(">= {}", lo), v);
  }
  void within(const char* name, double v, double lo, double hi) const {
    if (!(v >= lo && v <= hi)) fail(name, fmt::format("in [{}, {}]", lo, hi), v);
  }

  [[noreturn]] void fail(const char* name, const std::string& range, double v) const {
    throw Error(fmt::format("{}: {}{} must be {}, got {}", who_, prefix_, name, range, v));
  }
  [[noreturn]] void fail_text(const std::string& what) const { throw Error(fmt::format("{}: {}{}", who_, prefix_, what)); }

 private:
  std::string who_, prefix_;
};

// A solve nested in a run: its threads and progress are the run's (RunContext).
void check_nested_solve(const SolveOptions& o, const Checker& c, const char* name) {
  try {
    o.validate();
  } catch (const Error& e) {
    c.fail_text(fmt::format("{}: {}", name, e.what()));
  }
  if (o.num_threads != 0)
    c.fail_text(fmt::format("{}.num_threads must be left 0: the threads are the run's (RunContext::num_threads)", name));
  if (o.progress)
    c.fail_text(fmt::format("{}.progress must be left empty: progress is the run's (RunContext::progress)", name));
  if (!o.allow_missing_markers)
    c.fail_text(fmt::format("{}.allow_missing_markers must stay true: a take with gaps is what it solves", name));
}

void validate_evidence(const EvidenceOptions& o, const Checker& c) {
  c.positive("rigid_spread_m", o.rigid_spread_m);
  c.positive("rigid_break_m", o.rigid_break_m);
  c.finite_at_least_zero("rigid_break_factor", o.rigid_break_factor);
  c.positive("jump_accel_m_per_s2", o.jump_accel_m_per_s2);
  c.positive("far_factor", o.far_factor);
  c.at_least("dilate_frames", o.dilate_frames, 0);
}

void validate_detect(const DetectOptions& d, const Checker& c) {
  c.at_least_zero("joint_position_threshold_m", d.joint_position_threshold_m);
  c.at_least_zero("joint_rotation_threshold_deg", d.joint_rotation_threshold_deg);
  c.at_least_zero("marker_distance_threshold_m", d.marker_distance_threshold_m);
  c.finite_at_least_zero("marker_distance_factor", d.marker_distance_factor);
  c.positive("path_swap.min_jump_m", d.path_swap.min_jump_m);
  c.within("path_swap.max_cross_ratio", d.path_swap.max_cross_ratio, 0.0, 1.0);
  c.positive("path_swap.max_pair_distance_m", d.path_swap.max_pair_distance_m);
  c.positive("path_swap.max_span_s", d.path_swap.max_span_s);
  c.at_least_zero("path_swap_min_far_fraction", d.path_swap_min_far_fraction);
}

void validate_fill(const IntervalFillOptions& f, const Checker& c) {
  c.at_least("padding_frames", f.padding_frames, 0);
  c.at_least("merge_gap_frames", f.merge_gap_frames, 0);
  c.at_least("search_window", f.search_window, 0);
  c.finite_at_least_zero("max_velocity_offset_m_per_s", f.max_velocity_offset_m_per_s);
  c.at_least("interpolate_frames", f.interpolate_frames, 0);
  c.finite_at_least_zero("donor_check_m", f.donor_check_m);
  c.finite_at_least_zero("donor_rigidity_m", f.donor_rigidity_m);
  c.at_least("donor_window_frames", f.donor_window_frames, 1);
  c.at_least_zero("donor_check_max_s", f.donor_check_max_s);
  c.at_least_zero("donor_check_max_deviation_m", f.donor_check_max_deviation_m);
  c.at_least_zero("donor_check_max_spread_m", f.donor_check_max_spread_m);
  c.at_least("donor_check_min_validation_frames", f.donor_check_min_validation_frames, 0);
  c.at_least_zero("donor_check_short_span_max_distance_m", f.donor_check_short_span_max_distance_m);
  c.at_least_zero("limb_check_factor", f.limb_check_factor);
  c.at_least_zero("limb_check_max_s", f.limb_check_max_s);
  c.at_least("limb_check_search", f.limb_check_search, 0);
  c.at_least("limb_check_min_validation_frames", f.limb_check_min_validation_frames, 0);
  c.at_least_zero("limb_check_hidden_root_factor", f.limb_check_hidden_root_factor);
  c.at_least_zero("limb_check_any_view_max_s", f.limb_check_any_view_max_s);
  c.at_least_zero("limb_check_pca_factor", f.limb_check_pca_factor);
  c.at_least_zero("limb_check_pca_max_s", f.limb_check_pca_max_s);
  c.finite_at_least_zero("filled_neighbours_factor", f.filled_neighbours_factor);
  c.within("filled_neighbours_min_seen", f.filled_neighbours_min_seen, 0.0, 1.0);
  c.finite_at_least_zero("speed_check_factor", f.speed_check_factor);
  c.finite_at_least_zero("speed_check_min_seen_lengths", f.speed_check_min_seen_lengths);
  c.finite_at_least_zero("speed_check_max_error_factor", f.speed_check_max_error_factor);
  c.finite_at_least_zero("pose_offset_ridge", f.pose_offset_ridge);
  c.at_least("pose_offset_reach", f.pose_offset_reach, 0);
  c.at_least("body_fit_min_markers", f.body_fit_min_markers, 0);
  c.at_least_zero("body_fit_max_residual_m", f.body_fit_max_residual_m);
  c.finite_at_least_zero("distance_constraint_max_spread_m", f.distance_constraint_max_spread_m);
  c.finite_at_least_zero("distance_constraint_spread_factor", f.distance_constraint_spread_factor);
  c.finite_at_least_zero("distance_constraint_floor_m", f.distance_constraint_floor_m);
  c.positive("distance_constraint_fill_sigma_m", f.distance_constraint_fill_sigma_m);
  if (!std::isfinite(f.distance_constraint_fill_sigma_m)) c.fail("distance_constraint_fill_sigma_m", "finite", f.distance_constraint_fill_sigma_m);
  c.finite_at_least_zero("distance_constraint_fill_sigma_per_s", f.distance_constraint_fill_sigma_per_s);
  c.at_least("distance_constraint_neighbours", f.distance_constraint_neighbours, 1);
}

void validate_outliers(const OutlierOptions& o, const Checker& c) {
  c.finite_at_least_zero("margin_fraction", o.margin_fraction);
  c.finite_at_least_zero("margin_m", o.margin_m);
  c.finite_at_least_zero("jump_m", o.jump_m);
  c.finite_at_least_zero("jump_max_s", o.jump_max_s);
}

void validate_robust(const RobustSolveOptions& r, const Checker& c, const std::string& who, const std::string& prefix) {
  validate_outliers(r.outliers, Checker(who, prefix + "outliers."));
  check_nested_solve(r.solve, c, "solve");
  c.at_least("smoothing_window", r.smoothing_window, 0);
  if (r.smoothing_window > 1 && r.smoothing_window % 2 == 0) c.fail("smoothing_window", "odd (or 0 or 1: none)", r.smoothing_window);
  c.finite_at_least_zero("prior_weight", r.prior_weight);
  c.at_least("prior_max_markers", r.prior_max_markers, 0);
  c.at_least("prior_trunk_min_markers", r.prior_trunk_min_markers, 0);
  c.at_least_zero("hidden_fill_max_s", r.hidden_fill_max_s);
  c.at_least_zero("hidden_fill_pca_max_s", r.hidden_fill_pca_max_s);
  c.at_least("hidden_fill_min_own_markers", r.hidden_fill_min_own_markers, 0);
  c.at_least_zero("hidden_fill_max_error_m", r.hidden_fill_max_error_m);
  c.at_least("hidden_fill_pca_window_lengths", r.hidden_fill_pca_window_lengths, 0);
  c.at_least("hidden_fill_pca_window_frames", r.hidden_fill_pca_window_frames, 0);
  c.at_least_zero("hidden_fill_spline_good_m", r.hidden_fill_spline_good_m);
}

}  // namespace

void DetectOptions::validate() const { validate_detect(*this, Checker("detect options", "")); }
void EvidenceOptions::validate() const { validate_evidence(*this, Checker("evidence options", "")); }
void IntervalFillOptions::validate() const { validate_fill(*this, Checker("fill options", "")); }
void OutlierOptions::validate() const { validate_outliers(*this, Checker("outlier options", "")); }
void RobustSolveOptions::validate() const {
  validate_robust(*this, Checker("robust solve options", ""), "robust solve options", "");
}

void RepairOptions::validate() const {
  const std::string who = "repair options";
  validate_detect(detect, Checker(who, "detect."));
  validate_evidence(evidence, Checker(who, "evidence."));
  validate_fill(fill, Checker(who, "fill."));
  const Checker here(who, "");
  check_nested_solve(ordinary_solve, here, "ordinary_solve");
  validate_robust(robust, Checker(who, "robust."), who, "robust.");
  here.at_least("refine_passes", refine_passes, 0);
  here.at_least("refill_passes", refill_passes, 0);
  here.at_least("refill_min_frames", refill_min_frames, 0);
  here.finite_at_least_zero("refill_tolerance", refill_tolerance);
  here.at_least("max_gap_frames", max_gap_frames, 0);
  here.finite_at_least_zero("max_gap_s", max_gap_s);
  here.at_least("run.num_threads", run.num_threads, 0);
  here.within("min_confidence", min_confidence, 0.0, 1.0);
  for (std::size_t i = 0; i < decisions.size(); ++i) {
    const IntervalDecision& d = decisions[i];
    if (d.marker.empty()) here.fail_text(fmt::format("decisions[{}] names no marker", i));
    if (d.first < 0 || d.last < d.first)
      here.fail_text(fmt::format("decisions[{}] (\"{}\") has frames {}-{}: first must be >= 0 and last >= first", i,
                                 d.marker, d.first, d.last));
  }
}

}  // namespace kinrepair
