// kinrepair calibrate --markers TAKE (--motion MOTION [--skeleton ASF] | --template NAME) -o SUBJECT.json
#include <cstdio>

#include <fmt/format.h>

#include "commands.h"
#include "kinrepair/core/text.h"
#include "kinrepair/calibrate/auto_subject.h"
#include "kinrepair/calibrate/from_markers.h"
#include "kinrepair/calibrate/from_motion.h"
#include "kinrepair/calibrate/template.h"
#include "kinrepair/calibrate/inputs.h"
#include "kinrepair/core/file_io.h"

namespace kinrepair::cli {

void add_calibrate_command(CLI::App& app) {
  struct Args {
    std::string markers, motion, skeleton, output, name, template_name;
    int sample_frames = 40, rounds = 30;
    bool no_symmetry = false;
    std::vector<std::string> exclude;
    int frame_offset = 0;
    bool have_offset = false, skip_never_valid = false, no_blends = false, automatic = false;
    double bvh_unit = 0.0;
  };
  auto args = std::make_shared<Args>();
  CLI::App* sub = app.add_subcommand(
      "calibrate", "Make a subject (lab transform, marker attachments) from a take and its existing solve");
  sub->add_option("--markers", args->markers, "Labelled marker take (.c3d, .trc)")->required();
  auto* motion = sub->add_option("--motion", args->motion,
                                 "Skeleton solve of the same take (.amc with --skeleton, or .bvh)");
  auto* tmpl = sub->add_option("--template", args->template_name,
                               "Calibrate from the markers alone, starting from this built-in template "
                               "(e.g. cmu41): bone scales, marker offsets");
  auto* automatic = sub->add_flag("--auto", args->automatic,
                                  "Build the subject from the markers alone, for any marker set: rigid segments, "
                                  "functional joint centres, the tree (docs/auto-subject.md)");
  motion->excludes(tmpl);
  automatic->excludes(motion);
  automatic->excludes(tmpl);
  sub->add_option("--sample-frames", args->sample_frames, "--template: frames sampled from the take (40)");
  sub->add_option("--rounds", args->rounds, "--template: at most this many rounds (30)");
  sub->add_flag("--no-symmetry", args->no_symmetry, "--template: separate scales for left and right bones");
  sub->add_option("--skeleton", args->skeleton, "ASF skeleton of an AMC motion");
  sub->add_option("-o,--output", args->output, "Subject JSON to write (never one of the inputs)")->required();
  auto* off = sub->add_option("--frame-offset", args->frame_offset,
                              "Take frame = motion frame + N; calibrates on the overlap (needed when the frame "
                              "counts differ)");
  sub->add_flag("--skip-never-valid", args->skip_never_valid,
                "Leave out markers that are (almost) never valid, with a warning, instead of failing");
  sub->add_option("--exclude", args->exclude, "Labels to leave out (repeatable)");
  sub->add_flag("--no-blends", args->no_blends, "Attach every marker to a single joint");
  sub->add_option("--bvh-unit", args->bvh_unit, "Metres per unit of a BVH motion (default: estimated)");
  sub->add_option("--name", args->name, "Subject name (default: the skeleton file's stem)");
  sub->footer(
      "Estimates the lab transform (scale, rotation, translation) and, per marker, the joint(s) it rides on\n"
      "with their offsets and blend weights, so that the given solve skinned with the subject fits the\n"
      "markers; prints the per-marker residual table. See docs/calibration.md.\n"
      "With --template instead of --motion: scales the template's bones and refits its marker offsets to\n"
      "this person from well-covered frames of the take (docs/calibration.md, \"From markers alone\").\n"
      "Examples:\n"
      "  kinrepair calibrate --markers 135_02.c3d --motion 135_02.amc --skeleton 135.asf -o 135.json\n"
      "  kinrepair calibrate --markers 01_01.c3d --template cmu41 -o 01.json\n"
      "  kinrepair calibrate --markers Walking_Hybrid_1_1.c3d --auto -o walking.json");
  sub->callback([args, off, tmpl] {
    Diagnostics diag;
    // Model outputs and unlabelled points never calibrate; never-valid markers are named by the calibration.
    const MarkerTake take = read_marker_take(args->markers, TakePoints::kLabelled, &diag);
    print_warnings(args->markers, diag);
    if (args->automatic) {
      if (!args->skeleton.empty()) throw Error("calibrate: --skeleton goes with --motion, not --auto");
      AutoSubjectOptions options;
      options.name = !args->name.empty() ? args->name : std::filesystem::path(args->markers).stem().string();
      const AutoSubject found = build_auto_subject(take, options);
      std::fputs(found.report.to_text().c_str(), stdout);
      std::fflush(stdout);
      Subject subject = found.subject;
      subject.calibration_rms_m = found.report.marker_rms;  // the repair's bar for this subject
      write_file_atomically(args->output, subject_file_text(subject), {args->markers});
      status(fmt::format("wrote {} ({} markers, {} joints)", args->output, found.subject.layout.num_markers(),
                         found.subject.skeleton.num_joints()));
      return;
    }
    if (tmpl->count() > 0) {
      if (!args->skeleton.empty()) throw Error("calibrate: --skeleton goes with --motion, not --template");
      const Subject start = load_template(args->template_name);
      MarkerCalibrateOptions options;
      options.sample_frames = args->sample_frames;
      options.max_rounds = args->rounds;
      options.symmetric = !args->no_symmetry;
      options.name = !args->name.empty() ? args->name : std::filesystem::path(args->markers).stem().string();
      const TemplateCalibration cal = calibrate_from_markers(take, start, options);
      std::fputs(cal.report.to_text().c_str(), stdout);
      std::fflush(stdout);
      Subject subject = cal.subject;
      subject.calibration_rms_m = cal.report.rms;  // the repair's bar for this subject
      write_file_atomically(args->output, subject_file_text(subject), {args->markers});
      status(fmt::format("wrote {} ({} markers, {} joints)", args->output, cal.subject.layout.num_markers(),
                         cal.subject.skeleton.num_joints()));
      return;
    }
    if (args->motion.empty()) throw Error("calibrate: give --motion (the take's solve), --template or --auto");
    Diagnostics mdiag;
    const SkeletonMotion sm = read_skeleton_motion(args->motion, args->skeleton, args->bvh_unit, &mdiag);
    print_warnings(args->motion, mdiag);

    CalibrateOptions options;
    if (off->count() > 0) options.frame_offset = args->frame_offset;
    options.skip_never_valid = args->skip_never_valid;
    options.exclude = args->exclude;
    options.allow_blends = !args->no_blends;
    options.name = !args->name.empty() ? args->name
                   : std::filesystem::path(args->skeleton.empty() ? args->motion : args->skeleton).stem().string();
    const Calibration cal = calibrate_from_motion(take, sm.skeleton, sm.motion, options);
    for (const auto& w : cal.report.diagnostics.warnings)
      if (!verbosity().quiet) std::fprintf(stderr, "kinrepair: warning: %s: %s\n", args->markers.c_str(), w.message.c_str());
    std::fputs(cal.report.to_text(cal.subject).c_str(), stdout);
    std::fflush(stdout);

    std::vector<std::filesystem::path> inputs = {args->markers, args->motion};
    if (!args->skeleton.empty()) inputs.emplace_back(args->skeleton);
    Subject subject = cal.subject;
    subject.calibration_rms_m = cal.report.rms;  // the repair's bar for this subject
    write_file_atomically(args->output, subject_file_text(subject), inputs);
    status(fmt::format("wrote {} ({} markers, {} joints)", args->output, cal.subject.layout.num_markers(),
                       cal.subject.skeleton.num_joints()));
  });
}

}  // namespace kinrepair::cli
