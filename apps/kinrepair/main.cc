// kinrepair command-line tool: thin subcommands over the library.
#include <cstdio>
#include <exception>

#include "commands.h"

namespace kinrepair::cli {

void print_warnings(const std::string& path, const Diagnostics& diag) {
  for (const auto& w : diag.warnings) {
    const std::string where = w.where.to_string();
    std::fprintf(stderr, "kinrepair: warning: %s: %s%s%s\n", path.c_str(), where.c_str(), where.empty() ? "" : ": ",
                 w.message.c_str());
  }
}

void note(const std::string& message) { std::fprintf(stderr, "kinrepair: note: %s\n", message.c_str()); }

}  // namespace kinrepair::cli

int main(int argc, char** argv) {
  CLI::App app{"kinrepair: repair optical motion-capture marker data (C3D, TRC, BVH, ASF/AMC)"};
  app.set_version_flag("--version", std::string("kinrepair ") + KINREPAIR_VERSION);
  app.require_subcommand(1);
  app.footer("Run `kinrepair COMMAND --help` for the options and an example of each command.");
  kinrepair::cli::add_info_command(app);
  kinrepair::cli::add_convert_command(app);
  kinrepair::cli::add_synth_command(app);
  kinrepair::cli::add_calibrate_command(app);
  kinrepair::cli::add_solve_command(app);
  kinrepair::cli::add_corrupt_command(app);
  kinrepair::cli::add_fill_command(app);
  kinrepair::cli::add_eval_command(app);
  kinrepair::cli::add_repair_command(app);
  kinrepair::cli::add_report_command(app);
  kinrepair::cli::add_demo_command(app);
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e);
  } catch (const kinrepair::Error& e) {
    std::fprintf(stderr, "kinrepair: error: %s\n", e.what());
    return 1;
  } catch (const std::bad_alloc&) {
    std::fprintf(stderr, "kinrepair: error: out of memory\n");
    return 1;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "kinrepair: internal error: %s\n", e.what());
    return 2;
  }
  return 0;
}
