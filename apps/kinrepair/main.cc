// kinrepair command-line tool: thin subcommands over the library.
#include <chrono>
#include <cstdio>
#include <exception>
#include <filesystem>

#include <fmt/format.h>

#include "commands.h"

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
  // --quiet and --verbose before the command or among its options.
  kinrepair::cli::add_output_flags(app);
  for (CLI::App* sub : app.get_subcommands({})) kinrepair::cli::add_output_flags(*sub);
  const auto start = std::chrono::steady_clock::now();
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e);
  } catch (const kinrepair::Error& e) {
    kinrepair::cli::print_error(e.what());
    return 1;
  } catch (const std::bad_alloc&) {
    kinrepair::cli::print_error("out of memory");
    return 1;
  } catch (const std::filesystem::filesystem_error& e) {
    // A path the library did not check first: still the path and the system's reason.
    kinrepair::cli::print_error(fmt::format("{}: {}", e.path1().string(), e.code().message()));
    return 1;
  } catch (const std::exception& e) {
    kinrepair::cli::print_error(std::string("internal error: ") + e.what());
    return 2;
  }
  for (const CLI::App* sub : app.get_subcommands())
    kinrepair::cli::detail(fmt::format("kinrepair {}: done in {:.2f} s", sub->get_name(),
                                       std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count()));
  return 0;
}
