// kinrepair convert IN OUT [--skeleton ASF]
#include <cmath>
#include <cstdio>
#include <string>

#include <fmt/format.h>

#include "commands.h"
#include "kinrepair/io/convert.h"

namespace kinrepair::cli {
namespace {

// "m", "cm", "mm", "in" or a number of metres per unit (> 0).
double parse_length_unit(const std::string& text, const char* option) {
  if (text == "m") return 1.0;
  if (text == "cm") return 0.01;
  if (text == "mm") return 0.001;
  if (text == "in") return 0.0254;
  double value = 0.0;
  std::size_t used = 0;
  try {
    value = std::stod(text, &used);
  } catch (const std::exception&) {
    used = 0;
  }
  if (used != text.size() || !(value > 0.0) || !std::isfinite(value))
    throw Error(fmt::format("{} {}: give m, cm, mm, in or metres per unit (a number > 0)", option, text));
  return value;
}

}  // namespace

void add_convert_command(CLI::App& app) {
  struct Args {
    std::string input, output, skeleton, unit;
  };
  auto args = std::make_shared<Args>();
  CLI::App* sub = app.add_subcommand("convert", "Convert between C3D, TRC, BVH and ASF/AMC");
  sub->add_option("input", args->input, "Input file (.c3d, .trc, .bvh, .amc, .asf)")->required();
  sub->add_option("output", args->output, "Output file (.c3d, .trc, .bvh, .glb); never the input")->required();
  sub->add_option("--skeleton", args->skeleton, "ASF skeleton of an AMC input");
  sub->add_option("--bvh-unit", args->unit,
                  "Unit of a BVH input for a .glb output: m, cm, mm, in, or metres per unit (default: guessed "
                  "from the skeleton's size)");
  sub->footer(
      "Pairs: C3D->C3D (Intel float), C3D<->TRC, TRC->TRC, AMC+ASF->BVH, BVH->BVH, ASF->BVH,\n"
      "BVH, AMC+ASF and ASF -> glTF binary (.glb: the skeleton animated, with a stick figure).\n"
      "What the target format cannot hold is listed on stderr.\n"
      "Example:\n  kinrepair convert take.c3d take.trc\n  kinrepair convert 135_02.amc 135_02.bvh --skeleton 135.asf\n"
      "  kinrepair convert take.bvh take.glb --bvh-unit cm");
  sub->callback([args] {
    ConvertOptions options;
    options.skeleton = args->skeleton;
    if (!args->unit.empty()) options.bvh_metres_per_unit = parse_length_unit(args->unit, "--bvh-unit");
    const ConvertReport report = convert_file(args->input, args->output, options);
    print_warnings(args->input, report.diagnostics);
    for (const auto& n : report.notes) note(n);
    for (const auto& lost : report.not_kept) note(report.to + " cannot hold " + lost + ": not written");
    status("wrote " + args->output + " (" + report.from + " -> " + report.to + ")");
  });
}

}  // namespace kinrepair::cli
