// Messages, --quiet/--verbose and the progress display of the kinrepair tool (commands.h).
#include <atomic>
#include <cstdio>
#include <mutex>

#include "commands.h"
#include "kinrepair/core/text.h"

namespace kinrepair::cli {
namespace {

// The display shown now (one at a time), so that messages go above it.
std::mutex active_mutex;
Progress* active = nullptr;

// Writes a line to `stream`, above the progress bar when one is shown.
void write_line(std::FILE* stream, const std::string& raw) {
  // Labels and paths are the files' bytes: escaped so that they cannot garble the terminal.
  const std::string text = printable_terminal(raw);
  std::lock_guard lock(active_mutex);
  if (active != nullptr) {
    active->print(stream, text);
  } else {
    std::fprintf(stream, "%s\n", text.c_str());
    std::fflush(stream);
  }
}

}  // namespace

Verbosity& verbosity() {
  static Verbosity v;
  return v;
}

void add_output_flags(CLI::App& app) {
  app.add_flag("-q,--quiet", verbosity().quiet, "No progress, warnings or notes: only errors and the output on stdout");
  app.add_flag("-v,--verbose", verbosity().verbose, "More detail on stderr (stage timings, per-take lines)");
}

void print_warnings(const std::string& path, const Diagnostics& diag) {
  if (verbosity().quiet) return;
  for (const auto& w : diag.warnings) {
    const std::string where = w.where.to_string();
    write_line(stderr, "kinrepair: warning: " + path + ": " + where + (where.empty() ? "" : ": ") + w.message);
  }
}

void note(const std::string& message) {
  if (!verbosity().quiet) write_line(stderr, "kinrepair: note: " + message);
}

void status(const std::string& message) {
  if (!verbosity().quiet) write_line(stderr, message);
}

void detail(const std::string& message) {
  if (verbosity().verbose && !verbosity().quiet) write_line(stderr, message);
}

void print_error(const std::string& message) { write_line(stderr, "kinrepair: error: " + message); }

void output_line(const std::string& line) { write_line(stdout, line); }

ProgressDisplay::ProgressDisplay(std::string label, std::int64_t total, std::string unit) {
  ProgressOptions o;
  o.unit = std::move(unit);
  if (verbosity().quiet) o.style = ProgressOptions::Style::kQuiet;
  progress_ = std::make_unique<Progress>(std::move(label), total, std::move(o));
  std::lock_guard lock(active_mutex);
  active = progress_.get();
  progress_->set(0);  // on a terminal the bar shows from the start
}

ProgressDisplay::~ProgressDisplay() { finish(); }

void ProgressDisplay::finish() {
  std::lock_guard lock(active_mutex);
  if (active == progress_.get()) active = nullptr;
  progress_->finish();
}

}  // namespace kinrepair::cli
