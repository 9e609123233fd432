// PLACEHOLDER while the command is being written in parallel; replaced by its implementation.
#include "commands.h"

namespace kinrepair::cli {

void add_repair_command(CLI::App& app) {
  auto* cmd = app.add_subcommand("repair", "Repair a take (the paper's method) (not built yet)");
  cmd->allow_extras();
  cmd->callback([] { throw Error("`kinrepair repair` is not built yet"); });
}

}  // namespace kinrepair::cli
