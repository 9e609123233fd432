// kinrepair synth -o take.c3d: writes the built-in procedural walker take, or (--template) a
// template's markers skinned onto a motion: the procedural one or a given AMC/BVH (--motion).
#include <fmt/format.h>

#include "commands.h"
#include "kinrepair/calibrate/inputs.h"
#include "kinrepair/calibrate/template.h"
#include "kinrepair/io/c3d.h"
#include "kinrepair/synth/template_motion.h"
#include "kinrepair/synth/walker.h"

namespace kinrepair::cli {

void add_synth_command(CLI::App& app) {
  struct Args {
    synth::WalkerOptions walker;
    std::string output, template_name, motion, skeleton;
  };
  auto a = std::make_shared<Args>();
  CLI::App* sub = app.add_subcommand(
      "synth", "Write a synthetic take made by kinrepair: a procedural walker, or a template's markers on a motion");
  sub->add_option("-o,--output", a->output, "Output C3D file")->required();
  auto* frames = sub->add_option("--frames", a->walker.frames, "Number of frames (--motion: at most this many)")
                     ->capture_default_str();
  auto* rate = sub->add_option("--rate", a->walker.rate, "Frames per second (not with --motion: its own)")->capture_default_str();
  auto* gaps = sub->add_option("--gaps", a->walker.gap_fraction, "Walker: fraction of samples removed as occlusion gaps")
                   ->capture_default_str();
  auto* max_gap = sub->add_option("--max-gap", a->walker.max_gap_frames, "Walker: longest gap, frames")
                      ->capture_default_str();
  sub->add_option("--noise", a->walker.noise_sigma, "Sensor noise sigma, metres")->capture_default_str();
  sub->add_option("--seed", a->walker.seed, "Seed of every random draw (and of the procedural motion)")
      ->capture_default_str();
  auto* tmpl = sub->add_option("--template", a->template_name,
                               "Skin this built-in template's markers (e.g. pig-full, cluster-lower) onto the motion; "
                               "every sample valid");
  auto* motion = sub->add_option("--motion", a->motion, "--template: the motion (.amc with --skeleton, or .bvh); "
                                                        "default the procedural walk");
  sub->add_option("--skeleton", a->skeleton, "ASF skeleton of an AMC --motion");
  motion->needs(tmpl);
  tmpl->excludes(gaps);
  tmpl->excludes(max_gap);
  sub->footer(
      "With --template the take is ground truth for a marker set: the template (uncalibrated: the\n"
      "proportions of the person it was made from) moved by the procedural walk of `kinrepair demo`\n"
      "or by --motion, whose channels are copied to the template's skeleton by joint name (root\n"
      "translation scaled by the leg lengths); break it with `kinrepair corrupt`.\n"
      "Examples:\n"
      "  kinrepair synth -o walker.c3d --frames 2400 --seed 7 && kinrepair info walker.c3d\n"
      "  kinrepair synth --template pig-full -o pig.c3d --frames 2400\n"
      "  kinrepair synth --template cluster-lower --motion 07_01.amc --skeleton 07.asf -o clusters.c3d");
  sub->callback([a, frames, rate] {
    if (a->template_name.empty()) {
      const MarkerTake take = synth::make_walker_take(a->walker);
      c3d::write(a->output, c3d::from_marker_take(take));
      status(fmt::format("wrote {}: {} markers, {} frames at {:g} Hz", a->output, take.num_markers(),
                         take.num_frames(), take.rate));
      return;
    }
    if (!a->skeleton.empty() && a->motion.empty()) throw Error("synth: --skeleton goes with --motion");
    if (!a->motion.empty() && rate->count() > 0) throw Error("synth: --rate goes with the procedural walk (--motion has its own)");
    const Subject subject = load_template(a->template_name);
    Motion m;
    std::string what;
    if (a->motion.empty()) {
      synth::TemplateMotionOptions mo;
      mo.frames = a->walker.frames;
      mo.rate = a->walker.rate;
      mo.seed = a->walker.seed;
      m = synth::make_template_motion(subject, mo);
      what = "the procedural walk";
    } else {
      Diagnostics diag;
      const SkeletonMotion sm = read_skeleton_motion(a->motion, a->skeleton, 0.0, &diag);
      print_warnings(a->motion, diag);
      try {
        m = synth::retarget_by_name(sm.skeleton, sm.motion, subject.skeleton);
      } catch (const Error& e) {
        throw Error(fmt::format("{}: template {}: {}", a->motion, a->template_name, e.what()));
      }
      if (frames->count() > 0 && a->walker.frames < m.num_frames) {
        if (a->walker.frames < 1) throw Error("synth: --frames must be >= 1");
        m.num_frames = a->walker.frames;
        m.values.resize(static_cast<std::size_t>(m.num_frames) * static_cast<std::size_t>(m.num_channels));
      }
      what = a->motion;
    }
    const MarkerTake take = synth::make_template_take(subject, m, a->walker.noise_sigma, a->walker.seed);
    c3d::write(a->output, c3d::from_marker_take(take));
    status(fmt::format("wrote {}: template {} on {}, {} markers, {} frames at {:g} Hz", a->output,
                       a->template_name, what, take.num_markers(), take.num_frames(), take.rate));
  });
}

}  // namespace kinrepair::cli
