// PLACEHOLDER while the command is being written in parallel; replaced by its implementation.
#include "commands.h"

namespace kinrepair::cli {

void add_corrupt_command(CLI::App& app) {
  auto* cmd = app.add_subcommand("corrupt", "Corrupt a clean take the way real sessions break (not built yet)");
  cmd->allow_extras();
  cmd->callback([] { throw Error("`kinrepair corrupt` is not built yet"); });
}

}  // namespace kinrepair::cli
