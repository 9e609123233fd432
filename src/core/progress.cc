#include "kinrepair/core/progress.h"

#include <algorithm>
#include <cmath>
#include <unistd.h>

#include <fmt/format.h>

#include "kinrepair/core/error.h"

namespace kinrepair {
namespace {

std::string format_rate(double per_second) {
  if (per_second >= 100) return fmt::format("{:.0f}/s", per_second);
  if (per_second >= 1) return fmt::format("{:.1f}/s", per_second);
  return fmt::format("{:.2f}/s", per_second);
}

}  // namespace

std::string format_duration(double seconds) {
  if (!std::isfinite(seconds) || seconds < 0) return "?";
  const auto s = static_cast<std::int64_t>(std::llround(seconds));
  if (s < 60) return fmt::format("{} s", s);
  if (s < 3600) return fmt::format("{} min {:02d} s", s / 60, s % 60);
  return fmt::format("{} h {:02d} min", s / 3600, (s % 3600) / 60);
}

Progress::Progress(std::string label, std::int64_t total, ProgressOptions options)
    : label_(std::move(label)), total_(total), options_(std::move(options)) {
  if (total < 0) throw Error("progress: the total must not be negative (" + std::to_string(total) + ")");
  if (!options_.stream) options_.style = ProgressOptions::Style::kQuiet;
  if (options_.style == ProgressOptions::Style::kAuto)
    options_.style = ::isatty(::fileno(options_.stream)) ? ProgressOptions::Style::kBar : ProgressOptions::Style::kLines;
  steady_start_ = std::chrono::steady_clock::now();
  start_ = now();
  next_draw_ = start_ + (options_.style == ProgressOptions::Style::kLines ? options_.line_interval_s : 0.0);
}

Progress::~Progress() { finish(); }

double Progress::now() const {
  if (options_.clock) return options_.clock();
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - steady_start_).count();
}

void Progress::advance(std::int64_t n) {
  done_.fetch_add(n, std::memory_order_relaxed);
  maybe_draw(false);
}

void Progress::set(std::int64_t done) {
  done_.store(done, std::memory_order_relaxed);
  maybe_draw(false);
}

void Progress::set_total(std::int64_t total) {
  if (total < 0) throw Error("progress: the total must not be negative (" + std::to_string(total) + ")");
  total_.store(total, std::memory_order_relaxed);
}

ProgressCallback Progress::callback() {
  return [this](std::int64_t done, std::int64_t total) {
    if (total != this->total()) set_total(total);
    set(done);
  };
}

std::string Progress::bar_text(std::int64_t done, double elapsed) const {
  const std::int64_t total_ = total();
  const double rate = elapsed > 0 ? static_cast<double>(done) / elapsed : 0.0;
  std::string text = label_ + " ";
  if (total_ > 0) {
    const double fraction = std::clamp(static_cast<double>(done) / static_cast<double>(total_), 0.0, 1.0);
    const int filled = static_cast<int>(fraction * options_.width);
    // Appended piece by piece: for the one-expression form ("[" + std::string(..) + ..), GCC 12 gave a
    // false -Wrestrict warning from the inlined string copies.
    text += '[';
    text.append(static_cast<std::size_t>(filled), '#');
    text.append(static_cast<std::size_t>(options_.width - filled), '.');
    text += "] ";
    text += fmt::format("{:3.0f}%  {}/{} {}", 100 * fraction, done, total_, options_.unit);
  } else {
    text += fmt::format("{} {}", done, options_.unit);
  }
  if (rate > 0) text += "  " + format_rate(rate);
  if (total_ > 0 && rate > 0 && done < total_)
    text += "  " + format_duration(static_cast<double>(total_ - done) / rate) + " left";
  return text;
}

std::string Progress::line_text(std::int64_t done, double elapsed) const {
  const std::int64_t total_ = total();
  const double rate = elapsed > 0 ? static_cast<double>(done) / elapsed : 0.0;
  std::string text = label_ + ": ";
  if (total_ > 0) {
    text += fmt::format("{}/{} {} ({:.0f}%)", done, total_, options_.unit,
                        100 * std::clamp(static_cast<double>(done) / static_cast<double>(total_), 0.0, 1.0));
  } else {
    text += fmt::format("{} {}", done, options_.unit);
  }
  if (rate > 0) text += ", " + format_rate(rate);
  if (total_ > 0 && rate > 0 && done < total_)
    text += ", " + format_duration(static_cast<double>(total_ - done) / rate) + " left";
  return text;
}

void Progress::maybe_draw(bool force) {
  if (options_.style == ProgressOptions::Style::kQuiet) return;
  const double t = now();
  if (!force && t < next_draw_.load(std::memory_order_relaxed)) return;
  std::unique_lock lock(mutex_, std::try_to_lock);
  if (!lock.owns_lock() || finished_) return;  // another thread is drawing: skip, it is only progress
  draw_locked(done(), t);
}

void Progress::draw_locked(std::int64_t done, double t) {
  if (options_.style == ProgressOptions::Style::kBar) {
    std::fprintf(options_.stream, "\r\033[2K%s", bar_text(done, t - start_).c_str());
    bar_shown_ = true;
    next_draw_ = t + options_.bar_interval_s;
  } else {
    std::fprintf(options_.stream, "%s\n", line_text(done, t - start_).c_str());
    line_shown_ = true;
    next_draw_ = t + options_.line_interval_s;
  }
  std::fflush(options_.stream);
}

void Progress::message(const std::string& text) {
  if (options_.style == ProgressOptions::Style::kQuiet) return;
  std::lock_guard lock(mutex_);
  if (options_.style == ProgressOptions::Style::kBar && bar_shown_) {
    std::fprintf(options_.stream, "\r\033[2K%s\n", text.c_str());
    if (!finished_) std::fprintf(options_.stream, "%s", bar_text(done(), now() - start_).c_str());
  } else {
    std::fprintf(options_.stream, "%s\n", text.c_str());
  }
  std::fflush(options_.stream);
}

void Progress::print(std::FILE* stream, const std::string& text) {
  std::lock_guard lock(mutex_);
  const bool bar = options_.style == ProgressOptions::Style::kBar && bar_shown_ && !finished_;
  if (bar) {
    std::fputs("\r\033[2K", options_.stream);
    std::fflush(options_.stream);
  }
  std::fprintf(stream, "%s\n", text.c_str());
  std::fflush(stream);
  if (bar) {
    std::fputs(bar_text(done(), now() - start_).c_str(), options_.stream);
    std::fflush(options_.stream);
  }
}

void Progress::finish() {
  std::lock_guard lock(mutex_);
  if (finished_) return;
  finished_ = true;
  if (options_.style == ProgressOptions::Style::kQuiet) return;
  const double elapsed = now() - start_;
  const std::int64_t n = done();
  if (options_.style == ProgressOptions::Style::kBar) {
    std::fprintf(options_.stream, "\r\033[2K%s  %s\n", bar_text(n, elapsed).c_str(), format_duration(elapsed).c_str());
  } else if (line_shown_) {
    std::string text = fmt::format("{}: {} {} in {}", label_, n, options_.unit, format_duration(elapsed));
    if (elapsed > 0 && n > 0) text += " (" + format_rate(static_cast<double>(n) / elapsed) + ")";
    std::fprintf(options_.stream, "%s\n", text.c_str());
  }
  std::fflush(options_.stream);
}

ProgressParts::ProgressParts(ProgressCallback out, std::int64_t total) : out_(std::move(out)), total_(total) {
  if (total < 0) throw Error("progress: the total must not be negative (" + std::to_string(total) + ")");
}

void ProgressParts::report(std::int64_t done) {
  done = std::clamp<std::int64_t>(done, 0, total_);
  if (!out_ || done <= reported_) return;
  reported_ = done;
  out_(done, total_);
}

ProgressCallback ProgressParts::next(std::int64_t units) {
  report(part_end_);
  part_begin_ = part_end_;
  part_end_ = std::min(total_, part_begin_ + std::max<std::int64_t>(0, units));
  if (!out_) return {};
  const std::int64_t begin = part_begin_, size = part_end_ - part_begin_;
  return [this, begin, size](std::int64_t done, std::int64_t total) {
    if (total <= 0) return;
    const std::int64_t d = std::clamp<std::int64_t>(done, 0, total);
    // The part's share, in floating point (no overflow); exact at the part's end (d == total).
    report(begin + static_cast<std::int64_t>(static_cast<double>(size) * static_cast<double>(d) / static_cast<double>(total)));
  };
}

void ProgressParts::finish() {
  report(part_end_);
  report(total_);
}

}  // namespace kinrepair
