// kinrepair synth -o take.c3d: writes the built-in procedural walker take.
#include <fmt/format.h>

#include "commands.h"
#include "kinrepair/io/c3d.h"
#include "kinrepair/synth/walker.h"

namespace kinrepair::cli {

void add_synth_command(CLI::App& app) {
  auto options = std::make_shared<synth::WalkerOptions>();
  auto output = std::make_shared<std::string>();
  CLI::App* sub = app.add_subcommand("synth", "Write a synthetic take (a procedural walker with gaps) made by kinrepair");
  sub->add_option("-o,--output", *output, "Output C3D file")->required();
  sub->add_option("--frames", options->frames, "Number of frames")->capture_default_str();
  sub->add_option("--rate", options->rate, "Frames per second")->capture_default_str();
  sub->add_option("--gaps", options->gap_fraction, "Fraction of samples removed as occlusion gaps")->capture_default_str();
  sub->add_option("--max-gap", options->max_gap_frames, "Longest gap, frames")->capture_default_str();
  sub->add_option("--noise", options->noise_sigma, "Sensor noise sigma, metres")->capture_default_str();
  sub->add_option("--seed", options->seed, "Seed of every random draw")->capture_default_str();
  sub->footer("Example:\n  kinrepair synth -o walker.c3d --frames 2400 --seed 7 && kinrepair info walker.c3d");
  sub->callback([options, output] {
    const MarkerTake take = synth::make_walker_take(*options);
    c3d::write(*output, c3d::from_marker_take(take));
    status(fmt::format("wrote {}: {} markers, {} frames at {:g} Hz", *output, take.num_markers(), take.num_frames(),
                       take.rate));
  });
}

}  // namespace kinrepair::cli
