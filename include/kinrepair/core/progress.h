// Progress of long work (solving many frames, repairing many takes, training) on stderr.
//
// Two halves. The library never prints: its long calls (solve_take, repair_take, evaluate) take an
// optional ProgressCallback in their options and report counts through it. The CLI turns those counts
// into a Progress display:
//
// On a terminal: one bar redrawn in place, "solve [#####.....] 52%  2600/5000 frames  870/s  3 s left".
// Elsewhere (logs, CI): plain lines now and then, "solve: 2600/5000 frames (52%), 870/s, 3 s left".
// Quiet: nothing. advance() may be called from several threads; drawing is rate-limited so that
// it costs nothing measurable.
#pragma once

#include <atomic>
#include <chrono>
#include <cstdint>
#include <cstdio>
#include <functional>
#include <mutex>
#include <string>

namespace kinrepair {

// Progress hook of a long library call: `done` units of `total` (frames solved, seed x method runs...)
// are finished. Calls never overlap (the caller serialises them, also when the work runs on several
// threads), `done` never decreases, and the last call has done == total; there is no call when there
// is nothing to do. Called from whichever thread finished the work; it must be cheap and must not throw.
// An empty function means no progress reporting (the default everywhere).
using ProgressCallback = std::function<void(std::int64_t done, std::int64_t total)>;

// How a long library call runs, apart from what it computes: its threads and its progress hook. One
// per call (repair_take's RepairOptions::run, a reference's solve); the options of the solves such a
// call makes inside leave theirs unset (their validate() says so), so nothing is overridden unseen.
struct RunContext {
  int num_threads = 0;        // 0: all hardware threads
  ProgressCallback progress;  // frames (or the call's own unit) done of its total; empty: none
};

// Progress of a call made of consecutive parts (e.g. the repair's solves) reported as one count:
// part k's own (done, total) reaches `out` as (units of the parts before + done scaled to its units,
// the sum of all parts' units). Starting the next part (or finish) first reports the previous one as
// complete, so a part whose work reports nothing (a hook it ignored) still advances the count.
// Parts run one after the other; the hooks keep a pointer to this object and must not outlive it.
class ProgressParts {
 public:
  ProgressParts(ProgressCallback out, std::int64_t total);
  ProgressParts(const ProgressParts&) = delete;
  ProgressParts& operator=(const ProgressParts&) = delete;

  // The hook of the next part, worth `units` of the total (empty when there is no `out`).
  ProgressCallback next(std::int64_t units);
  // Reports everything up to the end of the current part and then the whole total as done.
  void finish();

 private:
  void report(std::int64_t done);

  ProgressCallback out_;
  std::int64_t total_ = 0;
  std::int64_t part_begin_ = 0, part_end_ = 0;  // the current part's range of the total
  std::int64_t reported_ = 0;  // nothing is reported for 0 done
};

struct ProgressOptions {
  enum class Style { kAuto, kBar, kLines, kQuiet };
  // kAuto: kBar when the stream is a terminal, else kLines.
  Style style = Style::kAuto;
  std::FILE* stream = stderr;
  std::string unit = "items";     // what is counted, plural ("frames", "takes")
  int width = 30;                 // bar characters
  double bar_interval_s = 0.1;    // least time between redraws of the bar
  double line_interval_s = 10.0;  // least time between plain lines (the first comes after this long)
  // Seconds since some fixed point; steady_clock when empty (tests pass their own).
  std::function<double()> clock;
};

class Progress {
 public:
  // `total` = 0: unknown (no percentage, no time left). Throws kinrepair::Error when total < 0.
  Progress(std::string label, std::int64_t total, ProgressOptions options = {});
  // Finishes (see finish) if not done yet.
  ~Progress();
  Progress(const Progress&) = delete;
  Progress& operator=(const Progress&) = delete;

  // Adds n to the count done and redraws when it is time.
  void advance(std::int64_t n = 1);
  // Sets the count done.
  void set(std::int64_t done);
  // Changes the total (e.g. once a library call has said it through its ProgressCallback).
  void set_total(std::int64_t total);
  // A hook that shows a library call's progress here: each call sets the total and the count done.
  ProgressCallback callback();
  // A line of text above the bar (or among the lines); silent when quiet.
  void message(const std::string& text);
  // A line of text (a newline is added) on `stream` even when quiet, e.g. a command's own output on
  // stdout or an error: a bar on the terminal is cleared first and redrawn after, so they do not mix.
  void print(std::FILE* stream, const std::string& text);
  // Final state: the bar completed and a newline, or a closing line "solve: 5000 frames in 5.7 s
  // (870/s)" (lines: only when an earlier line was printed, so short runs stay silent). Later calls
  // do nothing.
  void finish();

  std::int64_t done() const { return done_.load(std::memory_order_relaxed); }
  std::int64_t total() const { return total_.load(std::memory_order_relaxed); }
  // The style in use (kAuto resolved).
  ProgressOptions::Style style() const { return options_.style; }

  // The text of one state (no escape codes): exposed for tests.
  std::string bar_text(std::int64_t done, double elapsed_s) const;
  std::string line_text(std::int64_t done, double elapsed_s) const;

 private:
  double now() const;
  void maybe_draw(bool force);
  void draw_locked(std::int64_t done, double t);

  std::string label_;
  std::atomic<std::int64_t> total_{0};
  ProgressOptions options_;
  std::atomic<std::int64_t> done_{0};
  std::atomic<double> next_draw_{0.0};
  double start_ = 0.0;
  bool finished_ = false;
  bool bar_shown_ = false;
  bool line_shown_ = false;
  std::mutex mutex_;
  std::chrono::steady_clock::time_point steady_start_;
};

// "3 s", "2 min 05 s", "1 h 02 min": a duration for people.
std::string format_duration(double seconds);

}  // namespace kinrepair
