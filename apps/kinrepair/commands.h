// Subcommands of the kinrepair tool. Each registers its options on the app and does its work in
// a callback that calls the library; errors are kinrepair::Error exceptions caught in main().
#pragma once

#include <CLI/CLI.hpp>
#include <string>

#include "kinrepair/core/error.h"

namespace kinrepair::cli {

void add_info_command(CLI::App& app);
void add_convert_command(CLI::App& app);
void add_synth_command(CLI::App& app);
void add_calibrate_command(CLI::App& app);
void add_solve_command(CLI::App& app);
void add_corrupt_command(CLI::App& app);
void add_fill_command(CLI::App& app);
void add_eval_command(CLI::App& app);
void add_repair_command(CLI::App& app);
void add_report_command(CLI::App& app);
void add_demo_command(CLI::App& app);

// Messages to the user on stderr: warnings of a read, notes about what a format cannot hold.
void print_warnings(const std::string& path, const Diagnostics& diag);
void note(const std::string& message);

}  // namespace kinrepair::cli
