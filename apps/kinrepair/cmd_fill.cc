// PLACEHOLDER while the command is being written in parallel; replaced by its implementation.
#include "commands.h"

namespace kinrepair::cli {

void add_fill_command(CLI::App& app) {
  auto* cmd = app.add_subcommand("fill", "Fill marker gaps with a marker-level method (not built yet)");
  cmd->allow_extras();
  cmd->callback([] { throw Error("`kinrepair fill` is not built yet"); });
}

}  // namespace kinrepair::cli
