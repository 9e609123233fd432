// kinrepair info FILE [--json] [--skeleton ASF]
#include <cstdio>

#include "commands.h"
#include "kinrepair/core/text.h"
#include "kinrepair/io/file_info.h"

namespace kinrepair::cli {

void add_info_command(CLI::App& app) {
  struct Args {
    std::string path, skeleton;
    bool json = false;
  };
  auto args = std::make_shared<Args>();
  CLI::App* sub = app.add_subcommand("info", "Summarise a C3D, TRC, BVH, ASF or AMC file");
  sub->add_option("file", args->path, "The file to describe")->required();
  sub->add_option("--skeleton", args->skeleton, "ASF skeleton of an AMC file");
  sub->add_flag("--json", args->json, "Print JSON instead of a table");
  sub->footer("Example:\n  kinrepair info take.c3d\n  kinrepair info 135_02.amc --skeleton 135.asf --json");
  sub->callback([args] {
    DescribeOptions options;
    options.skeleton = args->skeleton;
    const FileInfo info = describe_file(args->path, options);
    if (args->json) {
      std::printf("%s\n", to_json_text(info, 2).c_str());
    } else {
      std::fputs(printable_terminal(to_text(info)).c_str(), stdout);
    }
  });
}

}  // namespace kinrepair::cli
