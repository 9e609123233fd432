// kinrepair convert IN OUT [--skeleton ASF]
#include <cstdio>

#include "commands.h"
#include "kinrepair/io/convert.h"

namespace kinrepair::cli {

void add_convert_command(CLI::App& app) {
  struct Args {
    std::string input, output, skeleton;
  };
  auto args = std::make_shared<Args>();
  CLI::App* sub = app.add_subcommand("convert", "Convert between C3D, TRC, BVH and ASF/AMC");
  sub->add_option("input", args->input, "Input file (.c3d, .trc, .bvh, .amc, .asf)")->required();
  sub->add_option("output", args->output, "Output file (.c3d, .trc, .bvh); never the input")->required();
  sub->add_option("--skeleton", args->skeleton, "ASF skeleton of an AMC input");
  sub->footer(
      "Pairs: C3D->C3D (Intel float), C3D<->TRC, TRC->TRC, AMC+ASF->BVH, BVH->BVH, ASF->BVH.\n"
      "What the target format cannot hold is listed on stderr.\n"
      "Example:\n  kinrepair convert take.c3d take.trc\n  kinrepair convert 135_02.amc 135_02.bvh --skeleton 135.asf");
  sub->callback([args] {
    ConvertOptions options;
    options.skeleton = args->skeleton;
    const ConvertReport report = convert_file(args->input, args->output, options);
    print_warnings(args->input, report.diagnostics);
    for (const auto& lost : report.not_kept) note(report.to + " cannot hold " + lost + ": not written");
    status("wrote " + args->output + " (" + report.from + " -> " + report.to + ")");
  });
}

}  // namespace kinrepair::cli
