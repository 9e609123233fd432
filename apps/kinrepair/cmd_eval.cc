// PLACEHOLDER while the command is being written in parallel; replaced by its implementation.
#include "commands.h"

namespace kinrepair::cli {

void add_eval_command(CLI::App& app) {
  auto* cmd = app.add_subcommand("eval", "Evaluate repair methods on corrupted clean takes (not built yet)");
  cmd->allow_extras();
  cmd->callback([] { throw Error("`kinrepair eval` is not built yet"); });
}

}  // namespace kinrepair::cli
