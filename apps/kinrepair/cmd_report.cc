// PLACEHOLDER while the command is being written in parallel; replaced by its implementation.
#include "commands.h"

namespace kinrepair::cli {

void add_report_command(CLI::App& app) {
  auto* cmd = app.add_subcommand("report", "Write an HTML report of a take and its repair (not built yet)");
  cmd->allow_extras();
  cmd->callback([] { throw Error("`kinrepair report` is not built yet"); });
}

}  // namespace kinrepair::cli
