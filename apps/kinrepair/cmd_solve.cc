// kinrepair solve TAKE [--subject S.json | --template NAME] (-o OUT.bvh | --gltf OUT.glb) [--json STATS] [--threads N]
#include <chrono>
#include <cstdio>

#include <fmt/format.h>
#include <fmt/ranges.h>

#include <nlohmann/json.hpp>

#include "commands.h"
#include "core/json_text.h"
#include "kinrepair/core/text.h"
#include "kinrepair/calibrate/from_motion.h"
#include "kinrepair/calibrate/inputs.h"
#include "kinrepair/calibrate/template.h"
#include "kinrepair/core/file_io.h"
#include "kinrepair/io/bvh.h"
#include "kinrepair/io/gltf.h"
#include "kinrepair/solve/solver.h"

namespace kinrepair::cli {
namespace {

nlohmann::json flag_names(std::uint8_t flags) {
  nlohmann::json out = nlohmann::json::array();
  if (flags & kFrameBridged) out.push_back("bridged");
  if (flags & kFrameNotConverged) out.push_back("not_converged");
  if (flags & kFrameColdStart) out.push_back("cold_start");
  return out;
}

}  // namespace

void add_solve_command(CLI::App& app) {
  struct Args {
    std::string take, subject, template_name, output, json, compare_motion, compare_skeleton, compare_subject, gltf;
    int threads = 0, compare_offset = 0;
    bool allow_missing = false, gltf_no_markers = false;
  };
  auto args = std::make_shared<Args>();
  CLI::App* sub = app.add_subcommand("solve", "Solve a skeleton motion from a labelled marker take");
  sub->add_option("take", args->take, "Labelled marker take (.c3d, .trc)")->required();
  auto* subj = sub->add_option("--subject", args->subject, "Subject JSON (kinrepair calibrate)");
  auto* tmpl = sub->add_option("--template", args->template_name, "Built-in template instead, e.g. cmu41");
  subj->excludes(tmpl);
  sub->add_option("-o,--output", args->output, "BVH to write, in the skeleton's units (never an input)");
  sub->add_option("--gltf", args->gltf,
                                   "glTF binary (.glb) of the solve in the lab, in metres, with the take's markers "
                                   "(docs/skeleton.md)");
  sub->add_flag("--gltf-no-markers", args->gltf_no_markers, "Leave the markers out of the .glb");
  sub->add_option("--json", args->json, "Statistics JSON to write (summary and per-frame residuals)");
  sub->add_option("--threads", args->threads, "Worker threads (0: all; the result does not depend on it)")
      ->check(CLI::NonNegativeNumber);
  sub->add_flag("--allow-missing", args->allow_missing, "Treat subject markers absent from the take as unseen");
  sub->add_option("--compare-motion", args->compare_motion,
                  "Another solve of the take (.amc with --compare-skeleton, or .bvh) to compare with");
  sub->add_option("--compare-skeleton", args->compare_skeleton, "ASF skeleton of --compare-motion");
  sub->add_option("--compare-offset", args->compare_offset, "Take frame = compared motion frame + N");
  sub->add_option("--compare-subject", args->compare_subject,
                  "Subject of --compare-motion (e.g. calibrate --motion of it): its skeleton and lab transform place "
                  "that motion, joints are matched by name (for a subject from calibrate --template)");
  sub->footer(
      "Per-frame Levenberg-Marquardt solve (plain least squares, the solver's defaults) of the subject's\n"
      "skeleton to the take's markers (labels matched with or without subject prefix).\n"
      "A template's bone lengths and marker offsets are those of the person it was made from: --template\n"
      "solves with the bare template. With neither --subject nor --template the best-fitting built-in\n"
      "template is calibrated to the take, or, when none fits its labels, the automatic subject is built\n"
      "from it (docs/auto-subject.md); a note says which.\n"
      "Example:\n  kinrepair solve 135_02.c3d --template cmu41 -o 135_02.bvh --json stats.json");
  sub->callback([args] {
    if (args->output.empty() && args->gltf.empty()) throw Error("solve: give -o OUT.bvh, --gltf OUT.glb or both");
    using Clock = std::chrono::steady_clock;
    auto since = [](Clock::time_point t) { return std::chrono::duration<double>(Clock::now() - t).count(); };
    auto t0 = Clock::now();
    Diagnostics diag;
    const MarkerTake take = read_marker_take(args->take, TakePoints::kMarkers, &diag);
    print_warnings(args->take, diag);
    // No subject or template: the best-fitting template calibrated to the take, or the automatic subject.
    const Subject subject =
        subject_for_command(args->subject, args->template_name, false, take, args->take, args->threads, nullptr);

    SolveOptions options;
    options.num_threads = args->threads;
    options.allow_missing_markers = args->allow_missing;
    const double read_seconds = since(t0);
    SolveResult result;
    {
      ProgressDisplay progress("solve", take.num_frames(), "frames");
      options.progress = progress.callback();
      result = solve_take(subject, take, options);
    }
    detail(fmt::format("solve: read {:.2f} s; {} frames in chunks of {} frames on {} threads, {:.2f} s; {} chunks "
                       "handed over",
                       read_seconds, take.num_frames(), options.chunk_frames, result.summary.threads,
                       result.summary.seconds, result.summary.handovers));
    t0 = Clock::now();
    if (!result.match.missing.empty() || !result.match.extra.empty())
      note(result.match.describe(subject.layout, take.labels));

    std::vector<std::filesystem::path> inputs = {args->take};
    if (!args->subject.empty()) inputs.emplace_back(args->subject);
    if (!args->compare_motion.empty()) inputs.emplace_back(args->compare_motion);
    if (!args->compare_subject.empty()) inputs.emplace_back(args->compare_subject);
    // The BVH and the statistics as a set (committed below).
    OutputSet outputs(inputs);
    if (!args->output.empty()) outputs.add(args->output, format_bvh(subject.skeleton, result.motion));
    if (!args->gltf.empty())
      outputs.add(args->gltf, format_glb(subject.skeleton, result.motion,
                                         gltf_options_in_lab(subject, std::filesystem::path(args->take).stem().string()),
                                         args->gltf_no_markers ? nullptr : &take));
    std::printf("%s\n", result.summary.to_string().c_str());

    // Statistics: summary, per-marker and per-frame residuals.
    const SolveSummary& s = result.summary;
    nlohmann::json stats;
    stats["summary"] = {{"marker_rms", s.marker_rms},       {"max_frame_rms", s.max_frame_rms},
                        {"frames", s.frames},               {"bridged_frames", s.bridged_frames},
                        {"unconverged_frames", s.unconverged_frames}, {"iterations", s.mean_iterations},
                        {"seconds", s.seconds},             {"threads", s.threads},
                        {"marker_distance_q25", s.marker_distance_q25},
                        {"take", args->take},
                        {"subject", !args->subject.empty() ? args->subject : "template:" + args->template_name}};
    const SkinnedResiduals ours = skinned_residuals(subject, take, result.motion);
    nlohmann::json markers = nlohmann::json::array();
    for (int m = 0; m < subject.layout.num_markers(); ++m)
      markers.push_back({{"label", subject.layout.markers[m].label},
                         {"rms", ours.marker_rms[m]},
                         {"samples", ours.marker_samples[m]}});
    stats["markers"] = std::move(markers);
    nlohmann::json frames = nlohmann::json::array();
    for (int f = 0; f < s.frames; ++f)
      frames.push_back(
          {{"residual", result.rms[f]}, {"iterations", result.iterations[f]}, {"flags", flag_names(result.flags[f])}});
    stats["frames"] = std::move(frames);

    // Optional comparison with another solve of the same take (e.g. the commercial one).
    if (!args->compare_motion.empty()) {
      Diagnostics cdiag;
      const SkeletonMotion ref = read_skeleton_motion(args->compare_motion, args->compare_skeleton, 0.0, &cdiag);
      print_warnings(args->compare_motion, cdiag);
      if (!args->compare_subject.empty()) {
        const Subject cs = read_subject(args->compare_subject);
        const SkinnedResiduals theirs = skinned_residuals(cs, take, ref.motion, args->compare_offset);
        Motion mine(ref.motion.num_frames, result.motion.num_channels, ref.motion.frame_time);
        std::vector<std::uint8_t> use(static_cast<std::size_t>(ref.motion.num_frames), 1);
        for (int k = 0; k < ref.motion.num_frames; ++k) {
          const int f = std::clamp(k + args->compare_offset, 0, result.motion.num_frames - 1);
          std::copy_n(result.motion.frame(f), mine.num_channels, mine.frame(k));
          use[static_cast<std::size_t>(k)] = (result.flags[static_cast<std::size_t>(f)] & kFrameBridged) ? 0 : 1;
        }
        const LabMotionDifference d =
            compare_motions_in_lab(subject.skeleton, mine, subject.lab, cs.skeleton, ref.motion, cs.lab, use);
        std::printf("compared with %s on %s: its marker RMS %.2f mm (ours %.2f mm); joints differ by %.2f cm "
                    "(max %.2f cm) and %.2f deg (max %.2f deg) on average; %.2f cm and %.2f deg after removing a "
                    "constant per joint\n",
                    args->compare_motion.c_str(), args->compare_subject.c_str(), 1e3 * theirs.rms, 1e3 * s.marker_rms,
                    100 * d.overall.mean_position, 100 * d.overall.max_position, d.overall.mean_angle * 180 / M_PI,
                    d.overall.max_angle * 180 / M_PI, 100 * d.position_after_constant, d.angle_after_constant * 180 / M_PI);
        nlohmann::json joints = nlohmann::json::array();
        for (const JointDifference& j : d.joints)
          joints.push_back({{"joint", j.joint},
                            {"mean_position", j.mean_position},
                            {"mean_offset", {j.mean_offset.x(), j.mean_offset.y(), j.mean_offset.z()}},
                            {"position_after_constant", j.position_after_constant},
                            {"mean_angle", j.mean_angle},
                            {"constant_angle", j.constant_angle},
                            {"angle_after_constant", j.angle_after_constant}});
        stats["comparison"] = {{"motion", args->compare_motion},
                               {"subject", args->compare_subject},
                               {"reference_marker_rms", theirs.rms},
                               {"mean_joint_position_difference", d.overall.mean_position},
                               {"max_joint_position_difference", d.overall.max_position},
                               {"mean_joint_angle_difference", d.overall.mean_angle},
                               {"max_joint_angle_difference", d.overall.max_angle},
                               {"position_difference_after_constant", d.position_after_constant},
                               {"angle_difference_after_constant", d.angle_after_constant},
                               {"joints", std::move(joints)}};
      } else {
      if (ref.skeleton.num_joints() != subject.skeleton.num_joints() ||
          ref.skeleton.num_channels() != subject.skeleton.num_channels())
        throw Error(args->compare_motion + ": its skeleton (" + std::to_string(ref.skeleton.num_joints()) +
                    " joints) is not the subject's (" + std::to_string(subject.skeleton.num_joints()) + ")");
      const SkinnedResiduals theirs = skinned_residuals(subject, take, ref.motion, args->compare_offset);
      // Our motion over the same frames as the reference.
      Motion mine(ref.motion.num_frames, ref.motion.num_channels, ref.motion.frame_time);
      for (int k = 0; k < ref.motion.num_frames; ++k) {
        const int f = std::clamp(k + args->compare_offset, 0, result.motion.num_frames - 1);
        std::copy_n(result.motion.frame(f), mine.num_channels, mine.frame(k));
      }
      const MotionDifference d = compare_motions(subject.skeleton, mine, ref.motion, subject.lab.scale);
      std::printf("compared with %s: its marker RMS %.2f mm (ours %.2f mm); joints differ by %.2f cm "
                  "(max %.2f cm) and %.2f deg (max %.2f deg) on average\n",
                  args->compare_motion.c_str(), 1e3 * theirs.rms, 1e3 * s.marker_rms, 100 * d.mean_position,
                  100 * d.max_position, d.mean_angle * 180 / M_PI, d.max_angle * 180 / M_PI);
      stats["comparison"] = {{"motion", args->compare_motion},
                             {"reference_marker_rms", theirs.rms},
                             {"mean_joint_position_difference", d.mean_position},
                             {"max_joint_position_difference", d.max_position},
                             {"mean_joint_angle_difference", d.mean_angle},
                             {"max_joint_angle_difference", d.max_angle}};
      }
    }
    if (!args->json.empty()) outputs.add(args->json, dump_json(stats, 1) + "\n");
    outputs.commit();
    detail(fmt::format("solve: statistics, comparison and writing {:.2f} s", since(t0)));
    std::vector<std::string> written;
    for (const std::string* path : {&args->output, &args->gltf})
      if (!path->empty()) written.push_back(*path);
    status(fmt::format("wrote {}", fmt::join(written, " and ")));
  });
}

}  // namespace kinrepair::cli
