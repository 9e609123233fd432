// kinrepair command-line tool: thin subcommands over the library.
#include <chrono>
#include <cstdio>
#include <exception>
#include <filesystem>

#include <fmt/format.h>
#if defined(__has_include)
#if __has_include(<malloc.h>)
#include <malloc.h>
#endif
#endif

#include "commands.h"

int main(int argc, char** argv) {
#if defined(__GLIBC__) && defined(M_MMAP_THRESHOLD)
  // Buffers of 1 MiB and more (a take's per-frame arrays) always come from mmap, so one freed goes back
  // to the system at once. glibc's default threshold rises to the size of each mmapped buffer freed, and
  // the next ones of that size then stay in the heap after they are freed: the repair's peak RSS was
  // 135 MB on a 12,000-frame take whose heap peaked at ~108 MB (113 MB with this; docs/notes/memory.md).
  // A fixed mmap threshold also fixes the heap's trim threshold at 128 KiB, and trimming and faulting
  // the heap's top back in cost the repair 6x the system time: 16 MiB of free top are kept instead.
  mallopt(M_MMAP_THRESHOLD, 1 << 20);
  mallopt(M_TRIM_THRESHOLD, 16 << 20);
#endif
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
  kinrepair::cli::add_score_command(app);
  kinrepair::cli::add_repair_command(app);
  kinrepair::cli::add_report_command(app);
  kinrepair::cli::add_demo_command(app);
  kinrepair::cli::add_batch_command(app);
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
