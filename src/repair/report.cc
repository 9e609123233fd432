// The repair's summary figures and its report JSON (repair/report.h).
#include "kinrepair/repair/report.h"

#include <nlohmann/json.hpp>

#include "core/json_text.h"
#include "kinrepair/core/text.h"

namespace kinrepair {
namespace {

nlohmann::json to_json(const std::vector<Setting>& settings) {
  nlohmann::json j = nlohmann::json::object();
  for (const Setting& s : settings) std::visit([&](const auto& v) { j[s.name] = v; }, s.value);
  return j;
}

}  // namespace

RepairSummary summarize_repair(const RepairResult& result, const MarkerTake& input) {
  RepairSummary s;
  s.frames = input.num_frames();
  s.intervals = result.intervals.size();
  for (const auto& iv : result.intervals) {
    ++s.intervals_by_reason[static_cast<std::size_t>(iv.reason)];
    s.filled_samples += static_cast<std::size_t>(iv.last - iv.first + 1);
    s.filled_missing_samples += static_cast<std::size_t>(iv.frames_missing);
  }
  for (const auto& iv : result.left_gaps) s.left_gap_samples += static_cast<std::size_t>(iv.frames_missing);
  for (const auto& left : result.left_intervals) ++(left.why == LeftReason::kRejected ? s.left_rejected : s.left_low_confidence);
  for (int f = 0; f < result.repaired.num_frames(); ++f)
    for (int c = 0; c < result.repaired.num_markers(); ++c) s.missing_samples_left += !result.repaired.valid(f, c);
  s.invented = find_invented(input, result.changed);
  s.input_solve_rms_m = result.input_solve.marker_rms;
  if (result.final) s.output_solve_rms_m = result.final->summary.marker_rms;
  s.frames_per_second = result.seconds.total > 0 ? input.num_frames() / result.seconds.total : 0.0;
  return s;
}

std::vector<Setting> repair_settings(const RepairOptions& options, const RepairResult& result) {
  const auto& d = options.detect;
  const auto& f = options.fill;
  return {{"joint_position_threshold_m", d.joint_position_threshold_m},
          {"joint_rotation_threshold_deg", d.joint_rotation_threshold_deg},
          {"marker_distance_threshold_m", d.marker_distance_threshold_m},
          {"marker_distance_factor", d.marker_distance_factor},
          {"relabel_swaps", d.relabel_swaps},
          {"path_swap_min_jump_m", d.path_swap.min_jump_m},
          {"path_swap_max_cross_ratio", d.path_swap.max_cross_ratio},
          {"path_swap_max_s", d.path_swap.max_span_s},
          {"path_swap_min_far_fraction", d.path_swap_min_far_fraction},
          {"evidence_rule", options.evidence.enabled},
          {"evidence_rigid_spread_m", options.evidence.rigid_spread_m},
          {"evidence_rigid_break_m", options.evidence.rigid_break_m},
          {"evidence_rigid_break_factor", options.evidence.rigid_break_factor},
          {"evidence_jump_accel_m_per_s2", options.evidence.jump_accel_m_per_s2},
          {"evidence_far_factor", options.evidence.far_factor},
          {"evidence_dilate_frames", options.evidence.dilate_frames},
          {"evidence_bracket_s", options.evidence.bracket_s},
          {"blend", std::string(blend_name(f.blend))},
          {"padding_frames", f.padding_frames},
          {"merge_gap_frames", f.merge_gap_frames},
          {"search_window", f.search_window},
          {"max_velocity_offset_m_per_s", f.max_velocity_offset_m_per_s},
          {"interpolate_frames", f.interpolate_frames},
          {"donor_check_m", f.donor_check_m},
          {"donor_rigidity_m", f.donor_rigidity_m},
          {"donor_window_frames", f.donor_window_frames},
          {"donor_check_max_s", f.donor_check_max_s},
          {"donor_check_max_deviation_m", f.donor_check_max_deviation_m},
          {"donor_check_max_spread_m", f.donor_check_max_spread_m},
          {"donor_check_min_validation_frames", f.donor_check_min_validation_frames},
          {"donor_check_short_span_max_distance_m", f.donor_check_short_span_max_distance_m},
          {"blend_in_joint_frame", f.blend_in_joint_frame},
          {"limb_check_factor", f.limb_check_factor},
          {"limb_check_max_s", f.limb_check_max_s},
          {"limb_check_search", f.limb_check_search},
          {"limb_check_min_validation_frames", f.limb_check_min_validation_frames},
          {"limb_check_hidden_root_factor", f.limb_check_hidden_root_factor},
          {"limb_check_any_view_max_s", f.limb_check_any_view_max_s},
          {"limb_check_pca_factor", f.limb_check_pca_factor},
          {"limb_check_pca_max_s", f.limb_check_pca_max_s},
          {"filled_neighbours_factor", f.filled_neighbours_factor},
          {"filled_neighbours_min_seen", f.filled_neighbours_min_seen},
          {"speed_check_factor", f.speed_check_factor},
          {"speed_check_min_seen_lengths", f.speed_check_min_seen_lengths},
          {"speed_check_max_error_factor", f.speed_check_max_error_factor},
          {"pose_offset_ridge", f.pose_offset_ridge},
          {"pose_offset_reach", f.pose_offset_reach},
          {"body_fit_min_markers", f.body_fit_min_markers},
          {"body_fit_max_residual_m", f.body_fit_max_residual_m},
          {"distance_constraint_max_spread_m", f.distance_constraint_max_spread_m},
          {"distance_constraint_spread_factor", f.distance_constraint_spread_factor},
          {"distance_constraint_floor_m", f.distance_constraint_floor_m},
          {"distance_constraint_fill_sigma_m", f.distance_constraint_fill_sigma_m},
          {"distance_constraint_fill_sigma_per_s", f.distance_constraint_fill_sigma_per_s},
          {"distance_constraint_neighbours", f.distance_constraint_neighbours},
          {"refine_passes", options.refine_passes},
          {"gaps_only", options.gaps_only},
          {"only_markers", options.only_markers},
          {"exclude_markers", options.exclude_markers},
          {"max_gap_frames", options.max_gap_frames},
          {"max_gap_s", options.max_gap_s},
          {"min_confidence", options.min_confidence},
          {"decisions", static_cast<int>(options.decisions.size())},
          {"refill_passes", options.refill_passes},
          {"refill_min_frames", options.refill_min_frames},
          {"refill_tolerance", options.refill_tolerance},
          {"reference", result.reference_name}};
}

namespace {

nlohmann::json settings_object(const RepairOptions& options, const RepairResult& result) {
  nlohmann::json j = to_json(repair_settings(options, result));
  // The reference's own settings, when it has any (the robust solve's).
  if (!result.reference_settings.empty()) j["robust"] = to_json(result.reference_settings);
  return j;
}

}  // namespace

std::string repair_settings_json(const RepairOptions& options, const RepairResult& result) {
  return dump_json(settings_object(options, result));
}

std::string repair_report_json(const RepairResult& result, const MarkerTake& input, const RepairOptions& options,
                               const RepairReportContext& context, int indent) {
  const RepairSummary summary = summarize_repair(result, input);
  nlohmann::json j;
  j["format"] = "kinrepair-repair-report";
  j["version"] = 1;
  j["input"] = context.input_path;
  j["output"] = context.output_path;
  if (!context.subject.empty()) j["subject"] = context.subject;
  j["frames"] = input.num_frames();
  j["markers"] = input.num_markers();
  j["rate"] = input.rate;
  j["first_frame"] = input.first_frame;
  // A person's decision on an interval, when options.decisions has one (matched as the repair matches
  // them: the label as in the take, as written here, or without its subject prefix).
  auto decision_of = [&](const RepairInterval& iv) -> const IntervalDecision* {
    for (const IntervalDecision& d : options.decisions)
      if (d.first == iv.first && d.last == iv.last &&
          (d.marker == input.labels[iv.marker] || d.marker == printable_utf8(input.labels[iv.marker]) ||
           d.marker == strip_subject_prefix(input.labels[iv.marker])))
        return &d;
    return nullptr;
  };
  auto interval_object = [&](const RepairInterval& iv) {
    nlohmann::json o{{"marker", input.labels[iv.marker]},
                          {"first", iv.first},
                          {"last", iv.last},
                          {"reason", interval_reason_name(iv.reason)},
                          {"fill", iv.fill},
                          {"frames_missing", iv.frames_missing},
                          {"confidence", iv.confidence},
                          {"evidence", evidence_names(iv.evidence)}};
    if (!iv.partners.empty()) {
      nlohmann::json partners = nlohmann::json::array();
      for (int q : iv.partners) partners.push_back(input.labels[q]);
      o["partners"] = std::move(partners);
    }
    if (!options.decisions.empty())
      if (const IntervalDecision* d = decision_of(iv)) o["decision"] = decision_name(d->decision);
    return o;
  };
  nlohmann::json intervals = nlohmann::json::array();
  for (const auto& iv : result.intervals) intervals.push_back(interval_object(iv));
  j["intervals"] = std::move(intervals);
  // Intervals left as they were in the input (below --min-confidence, or rejected by a person), each
  // as the repair found it, with why; "fill" names the fill that was not written.
  nlohmann::json left_intervals = nlohmann::json::array();
  for (const auto& left : result.left_intervals) {
    nlohmann::json o = interval_object(left.interval);
    o["why"] = left_reason_name(left.why);
    left_intervals.push_back(std::move(o));
  }
  j["left_intervals"] = std::move(left_intervals);
  // Gaps longer than --max-gap: left missing for a person (marker, frames, how many missing).
  nlohmann::json left = nlohmann::json::array();
  for (const auto& iv : result.left_gaps)
    left.push_back({{"marker", input.labels[iv.marker]}, {"first", iv.first}, {"last", iv.last},
                    {"frames_missing", iv.frames_missing}});
  j["gaps_left"] = std::move(left);
  nlohmann::json per_reason = nlohmann::json::object();
  for (IntervalReason r : {IntervalReason::kMissing, IntervalReason::kFarFromReference, IntervalReason::kJointDisagreement,
                           IntervalReason::kRelabelled})
    per_reason[interval_reason_name(r)] = summary.by_reason(r);
  nlohmann::json s;
  s["intervals"] = summary.intervals;
  s["intervals_by_reason"] = per_reason;
  s["filled_samples"] = summary.filled_samples;
  s["filled_missing_samples"] = summary.filled_missing_samples;
  s["missing_samples_left"] = summary.missing_samples_left;
  s["intervals_left"] = {{"low-confidence", summary.left_low_confidence}, {"rejected", summary.left_rejected}};
  s["accepted_below_confidence"] = result.accepted_below_confidence;
  s["untouched_markers"] = result.untouched_markers;
  s["missing_layout_markers"] = result.missing_layout_markers;
  s["input_solve_rms_mm"] = summary.input_solve_rms_m * 1000.0;
  if (summary.output_solve_rms_m) s["output_solve_rms_mm"] = *summary.output_solve_rms_m * 1000.0;
  s["seconds"] = {{"ordinary_solve", result.seconds.ordinary_solve}, {"reference", result.seconds.reference},
                  {"detect", result.seconds.detect},                 {"fill", result.seconds.fill},
                  {"refill_solve", result.seconds.refill_solve},     {"final_solve", result.seconds.final_solve},
                  {"total", result.seconds.total}};
  s["refill_passes"] = result.refill_passes;
  // Invented data (invented.h): filled samples with no observation near them, per marker.
  s["invented_samples"] = summary.invented.samples;
  s["invented_max_fraction"] = summary.invented.max_fraction;
  nlohmann::json inv = nlohmann::json::array();
  for (const InventedMarker& im : summary.invented.markers)
    inv.push_back({{"marker", input.labels[im.column]}, {"frames", im.frames}, {"fraction", im.fraction}});
  s["invented_markers"] = std::move(inv);
  s["frames_per_second"] = summary.frames_per_second;
  if (context.subject_fit) {
    const SubjectFit& fit = *context.subject_fit;
    s["subject_fit"] = {{"marker_distance_q25_mm", 1e3 * fit.marker_distance_q25_m},
                        {"bound_mm", 1e3 * fit.bound_m},
                        {"from_calibration", fit.from_calibration},
                        {"fits", fit.fits}};
  }
  j["summary"] = std::move(s);
  j["settings"] = settings_object(options, result);
  if (!context.decisions_path.empty()) j["settings"]["decisions_file"] = context.decisions_path;
  return dump_json(j, indent);
}

}  // namespace kinrepair
