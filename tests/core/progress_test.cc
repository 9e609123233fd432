#include "kinrepair/core/progress.h"

#include <cstdio>
#include <string>
#include <thread>
#include <vector>

#include <gtest/gtest.h>

#include "kinrepair/core/error.h"

namespace kinrepair {
namespace {

// Everything written to a temporary FILE*.
class Capture {
 public:
  Capture() : file_(std::tmpfile()) {}
  ~Capture() { std::fclose(file_); }
  std::FILE* file() const { return file_; }
  std::string text() const {
    std::fflush(file_);
    std::rewind(file_);
    std::string out;
    char buf[4096];
    std::size_t n;
    while ((n = std::fread(buf, 1, sizeof buf, file_)) > 0) out.append(buf, n);
    return out;
  }

 private:
  std::FILE* file_;
};

ProgressOptions options_with(std::FILE* f, ProgressOptions::Style style, double* clock) {
  ProgressOptions o;
  o.style = style;
  o.stream = f;
  o.unit = "frames";
  o.width = 10;
  o.clock = [clock] { return *clock; };
  return o;
}

TEST(Progress, BarShowsFractionRateAndTimeLeft) {
  double t = 0;
  Capture out;
  Progress p("solve", 1000, options_with(out.file(), ProgressOptions::Style::kBar, &t));
  EXPECT_EQ(p.bar_text(500, 2.0), "solve [#####.....]  50%  500/1000 frames  250/s  2 s left");
  t = 1.0;
  p.advance(250);
  const std::string text = out.text();
  EXPECT_NE(text.find("\r\033[2Ksolve [##........]  25%  250/1000 frames  250/s  3 s left"), std::string::npos) << text;
  t = 4.0;
  p.set(1000);
  p.finish();
  const std::string done = out.text();
  EXPECT_NE(done.find("[##########] 100%  1000/1000 frames  250/s  4 s\n"), std::string::npos) << done;
  p.finish();  // a second finish writes nothing
  EXPECT_EQ(out.text(), done);
}

TEST(Progress, BarRedrawsAtMostEveryInterval) {
  double t = 0;
  Capture out;
  Progress p("x", 100, options_with(out.file(), ProgressOptions::Style::kBar, &t));
  for (int i = 0; i < 50; ++i) p.advance();  // same instant: one draw
  t = 0.05;
  p.advance();  // inside 0.1 s: none
  t = 0.2;
  p.advance();  // one more
  const std::string text = out.text();
  int draws = 0;
  for (std::size_t k = text.find('\r'); k != std::string::npos; k = text.find('\r', k + 1)) ++draws;
  EXPECT_EQ(draws, 2) << text;
}

TEST(Progress, PlainLinesWhenNotATerminal) {
  double t = 0;
  Capture out;
  {
    Progress p("repair", 4, options_with(out.file(), ProgressOptions::Style::kAuto, &t));  // tmpfile: no tty
    EXPECT_EQ(p.style(), ProgressOptions::Style::kLines);
    p.advance();  // before the first interval: no line
    t = 12;
    p.advance();  // a line
    p.message("take 2: 3 gaps");
    t = 13;
    p.advance();  // within the interval: none
  }  // destructor finishes
  const std::string text = out.text();
  EXPECT_EQ(text,
            "repair: 2/4 frames (50%), 0.17/s, 12 s left\n"
            "take 2: 3 gaps\n"
            "repair: 3 frames in 13 s (0.23/s)\n")
      << text;
  EXPECT_EQ(text.find('\r'), std::string::npos);
  EXPECT_EQ(text.find('\033'), std::string::npos);
}

TEST(Progress, QuietWritesNothing) {
  double t = 0;
  Capture out;
  {
    Progress p("eval", 10, options_with(out.file(), ProgressOptions::Style::kQuiet, &t));
    t = 100;
    p.advance(10);
    p.message("hello");
  }
  EXPECT_EQ(out.text(), "");
}

TEST(Progress, UnknownTotalAndErrors) {
  double t = 0;
  Capture out;
  Progress p("train", 0, options_with(out.file(), ProgressOptions::Style::kBar, &t));
  EXPECT_EQ(p.bar_text(42, 2.0), "train 42 frames  21.0/s");
  EXPECT_EQ(p.line_text(42, 0.0), "train: 42 frames");
  EXPECT_THROW(Progress("bad", -1, options_with(out.file(), ProgressOptions::Style::kQuiet, &t)), Error);
}

TEST(Progress, CountsFromManyThreads) {
  Capture out;
  ProgressOptions o;
  o.stream = out.file();
  o.style = ProgressOptions::Style::kBar;
  o.bar_interval_s = 0.0;
  o.unit = "frames";
  Progress p("solve", 40000, o);
  std::vector<std::thread> threads;
  for (int k = 0; k < 4; ++k)
    threads.emplace_back([&p] {
      for (int i = 0; i < 10000; ++i) p.advance();
    });
  for (auto& th : threads) th.join();
  EXPECT_EQ(p.done(), 40000);
  p.finish();
  EXPECT_NE(out.text().find("40000/40000 frames"), std::string::npos);
}

TEST(Progress, ShortRunsLeaveNoLines) {
  double t = 0;
  Capture out;
  {
    Progress p("solve", 100, options_with(out.file(), ProgressOptions::Style::kLines, &t));
    t = 3;
    p.advance(100);  // done within the first interval: no line, and no closing line either
  }
  EXPECT_EQ(out.text(), "");
}

TEST(Progress, CallbackSetsTotalAndCount) {
  double t = 0;
  Capture out;
  Progress p("repair", 0, options_with(out.file(), ProgressOptions::Style::kQuiet, &t));
  const ProgressCallback hook = p.callback();
  hook(30, 120);
  EXPECT_EQ(p.total(), 120);
  EXPECT_EQ(p.done(), 30);
  hook(120, 120);
  EXPECT_EQ(p.done(), 120);
  EXPECT_THROW(p.set_total(-2), Error);
}

TEST(Progress, PrintClearsAndRedrawsTheBar) {
  double t = 0;
  Capture bar, output;
  Progress p("repair", 4, options_with(bar.file(), ProgressOptions::Style::kBar, &t));
  p.print(output.file(), "before any bar");
  p.advance();  // draws the bar
  p.print(output.file(), "take 1: 3 gaps");
  EXPECT_EQ(output.text(), "before any bar\ntake 1: 3 gaps\n");
  const std::string text = bar.text();
  // The bar, then its line cleared, then the bar again.
  const std::size_t first = text.find("repair [##");
  const std::size_t clear = text.find("\r\033[2K", first);
  ASSERT_NE(first, std::string::npos) << text;
  ASSERT_NE(clear, std::string::npos) << text;
  EXPECT_NE(text.find("repair [##", clear), std::string::npos) << text;
}

TEST(Progress, PrintWritesEvenWhenQuiet) {
  double t = 0;
  Capture bar, output;
  Progress p("repair", 4, options_with(bar.file(), ProgressOptions::Style::kQuiet, &t));
  p.advance(4);
  p.print(output.file(), "the command's own line");
  p.finish();
  EXPECT_EQ(output.text(), "the command's own line\n");
  EXPECT_EQ(bar.text(), "");
}

// Records every call of a ProgressCallback.
struct Calls {
  std::vector<std::pair<std::int64_t, std::int64_t>> seen;
  ProgressCallback hook() {
    return [this](std::int64_t done, std::int64_t total) { seen.emplace_back(done, total); };
  }
};

TEST(ProgressParts, PartsAddUpToOneCount) {
  Calls calls;
  ProgressParts parts(calls.hook(), 300);
  ProgressCallback a = parts.next(100);
  a(50, 100);
  a(100, 100);
  ProgressCallback b = parts.next(100);  // a part reporting on its own scale
  b(1, 4);
  b(4, 4);
  parts.next(100);  // a part that reports nothing
  parts.finish();
  const std::vector<std::pair<std::int64_t, std::int64_t>> want = {{50, 300}, {100, 300}, {125, 300}, {200, 300}, {300, 300}};
  EXPECT_EQ(calls.seen, want);
}

TEST(ProgressParts, SkippedPartsStillAdvanceAndNothingRepeats) {
  Calls calls;
  ProgressParts parts(calls.hook(), 30);
  parts.next(10);         // never reports
  ProgressCallback b = parts.next(10);  // reports the first part complete when it starts
  b(0, 10);               // nothing new
  b(10, 10);
  b(10, 10);              // a repeat is not reported again
  parts.finish();
  parts.finish();
  const std::vector<std::pair<std::int64_t, std::int64_t>> want = {{10, 30}, {20, 30}, {30, 30}};
  EXPECT_EQ(calls.seen, want);
}

TEST(ProgressParts, NoOutputMeansNoHooks) {
  ProgressParts parts({}, 10);
  EXPECT_FALSE(parts.next(10));
  parts.finish();
  EXPECT_THROW(ProgressParts({}, -1), Error);
}

TEST(Progress, DurationsForPeople) {
  EXPECT_EQ(format_duration(3.4), "3 s");
  EXPECT_EQ(format_duration(125), "2 min 05 s");
  EXPECT_EQ(format_duration(3720), "1 h 02 min");
  EXPECT_EQ(format_duration(-1), "?");
}

}  // namespace
}  // namespace kinrepair
