// Subcommands of the kinrepair tool. Each registers its options on the app and does its work in
// a callback that calls the library; errors are kinrepair::Error exceptions caught in main().
#pragma once

#include <CLI/CLI.hpp>
#include <cstdint>
#include <memory>
#include <string>

#include "kinrepair/core/error.h"
#include "kinrepair/core/marker_take.h"
#include "kinrepair/core/progress.h"
#include "kinrepair/subject/subject.h"

namespace kinrepair::cli {

void add_info_command(CLI::App& app);
void add_convert_command(CLI::App& app);
void add_synth_command(CLI::App& app);
void add_calibrate_command(CLI::App& app);
void add_solve_command(CLI::App& app);
void add_corrupt_command(CLI::App& app);
void add_fill_command(CLI::App& app);
void add_eval_command(CLI::App& app);
void add_score_command(CLI::App& app);
void add_repair_command(CLI::App& app);
void add_report_command(CLI::App& app);
void add_demo_command(CLI::App& app);
void add_batch_command(CLI::App& app);

// --quiet and --verbose, options of the tool and of every command (add_output_flags).
struct Verbosity {
  bool quiet = false;    // no progress, no warnings, notes or "wrote ..." lines: errors and stdout only
  bool verbose = false;  // more detail on stderr: stage timings, per-take and per-run lines
};
Verbosity& verbosity();
// Adds -q,--quiet and -v,--verbose to `app` (the tool itself and each command).
void add_output_flags(CLI::App& app);

// Messages to the user on stderr (above the progress bar while one is shown): warnings of a read,
// notes about what a format cannot hold, status lines ("wrote ..."); all three silent with --quiet.
void print_warnings(const std::string& path, const Diagnostics& diag);
void note(const std::string& message);
void status(const std::string& message);
// Only with --verbose.
void detail(const std::string& message);
// "kinrepair: error: ...", always.
void print_error(const std::string& message);
// A line of the command's own output on stdout (flushed), above the progress bar while one is shown.
void output_line(const std::string& line);

// The subject of `solve`, `eval` and `score`: the subject file, the bare built-in template (--template), or, with
// neither, choose_subject's choice for the take (a calibrated template or the automatic subject), said
// in a note. `how` (optional) gets the file, "template:NAME" or the choice's line.
Subject subject_for_command(const std::string& subject_path, const std::string& template_name, bool force_auto,
                            const MarkerTake& take, const std::string& take_path, int threads, std::string* how);

// The subject options of `eval` and `score`, which work on a clean take: --subject FILE, --template NAME (the
// bare template) and --auto-subject, each excluding the others.
void add_clean_take_subject_options(CLI::App& sub, std::string& subject, std::string& template_name,
                                    bool& auto_subject);

// The progress of a command's long part on stderr: a bar on a terminal, a plain line every 10 s
// otherwise (nothing at all for shorter runs), nothing with --quiet. While it lives the messages above
// are printed above it. `total` 0: set later by callback().
class ProgressDisplay {
 public:
  ProgressDisplay(std::string label, std::int64_t total, std::string unit);
  ~ProgressDisplay();
  ProgressDisplay(const ProgressDisplay&) = delete;
  ProgressDisplay& operator=(const ProgressDisplay&) = delete;
  Progress& progress() { return *progress_; }
  // For a library call's ProgressCallback (its total and count become the display's).
  ProgressCallback callback() { return progress_->callback(); }
  // The final state now (the destructor does it otherwise).
  void finish();

 private:
  std::unique_ptr<Progress> progress_;
};

}  // namespace kinrepair::cli
