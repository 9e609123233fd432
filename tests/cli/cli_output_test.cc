// --quiet, --verbose and the progress display of the CLI (not on a terminal here: plain lines, and
// none for runs shorter than the first line's 10 s), and every command's --help.
#include <chrono>
#include <regex>
#include <set>
#include <sstream>

#include <gtest/gtest.h>

#include "kinrepair/calibrate/template.h"
#include "kinrepair/corrupt/corrupt.h"
#include "kinrepair/io/c3d.h"
#include "kinrepair/subject/skinning.h"
#include "kinrepair/synth/template_motion.h"
#include "test_support.h"

namespace kinrepair {
namespace {

using testing::quoted;
using testing::run_cli;

// A short walk of the cmu41 subject, broken, and the subject itself: small inputs for the commands.
struct Inputs {
  testing::TempDir dir;
  std::filesystem::path clean, broken, broken2, subject;
  Inputs() {
    const Subject s = load_template("cmu41");
    synth::TemplateMotionOptions o;
    o.frames = 240;
    MarkerTake take = skin_markers(s, synth::make_template_motion(s, o));
    take.rate = o.rate;
    clean = dir / "clean.c3d";
    broken = dir / "broken.c3d";
    broken2 = dir / "broken2.c3d";
    subject = dir / "subject.json";
    c3d::write(clean, c3d::from_marker_take(take));
    c3d::write(broken, c3d::from_marker_take(corrupt_take(take, CorruptionProfile::named("default"), 1).take));
    c3d::write(broken2, c3d::from_marker_take(corrupt_take(take, CorruptionProfile::named("default"), 2).take));
    write_subject(subject, s);
  }
};

int count_lines(const std::string& text) { return static_cast<int>(std::count(text.begin(), text.end(), '\n')); }

TEST(CliOutput, QuietLeavesStderrEmpty) {
  const Inputs in;
  const std::vector<std::string> runs = {
      "solve " + quoted(in.clean) + " --subject " + quoted(in.subject) + " -o " + quoted(in.dir / "a.bvh") + " --quiet",
      "--quiet solve " + quoted(in.clean) + " --subject " + quoted(in.subject) + " -o " + quoted(in.dir / "b.bvh"),
      "repair " + quoted(in.broken) + " --subject " + quoted(in.subject) + " -o " + quoted(in.dir / "r.c3d") + " -q",
      "repair " + quoted(in.broken) + " " + quoted(in.broken2) + " --subject " + quoted(in.subject) + " --out-dir " +
          quoted(in.dir / "many") + " --quiet --threads 2",
      "corrupt " + quoted(in.clean) + " -o " + quoted(in.dir / "c.c3d") + " --truth " + quoted(in.dir / "t.json") +
          " --seed 4 --quiet",
      "synth -o " + quoted(in.dir / "w.c3d") + " --frames 50 --quiet",
  };
  for (const std::string& args : runs) {
    const auto r = run_cli(args);
    EXPECT_EQ(r.exit_code, 0) << args << "\n" << r.err;
    EXPECT_EQ(r.err, "") << args;
  }
  // The command's own output on stdout stays: one summary line per take.
  const auto r = run_cli(runs[3]);
  EXPECT_EQ(count_lines(r.out), 2) << r.out;
  // Errors still show.
  const auto bad = run_cli("solve " + quoted(in.dir / "nope.c3d") + " --subject " + quoted(in.subject) + " -o " +
                           quoted(in.dir / "x.bvh") + " --quiet");
  EXPECT_EQ(bad.exit_code, 1);
  EXPECT_NE(bad.err.find("kinrepair: error:"), std::string::npos) << bad.err;
}

TEST(CliOutput, ShortRunsOffATerminalShowNoProgress) {
  const Inputs in;
  auto r = run_cli("solve " + quoted(in.clean) + " --subject " + quoted(in.subject) + " -o " + quoted(in.dir / "a.bvh"));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_EQ(r.err, "wrote " + (in.dir / "a.bvh").string() + "\n");
  EXPECT_EQ(count_lines(r.out), 1) << r.out;
  const auto start = std::chrono::steady_clock::now();
  r = run_cli("repair " + quoted(in.broken) + " " + quoted(in.broken2) + " --subject " + quoted(in.subject) +
              " --out-dir " + quoted(in.dir / "many") + " --threads 2");
  const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_EQ(count_lines(r.out), 2) << r.out;
  if (seconds < 9.5) {
    EXPECT_EQ(r.err, "") << "took " << seconds << " s";
  } else {
    // Under the sanitizers on a loaded machine the two takes can pass the first line's 10 s: then
    // stderr holds progress lines and one closing line (or, near 10 s, nothing), nothing else.
    const std::regex progress_line(R"(repair: [0-2]/2 takes \([0-9]+%\)(, [0-9.]+/s)?(, .+ left)?|repair: 2 takes in .+ \([0-9.]+/s\))");
    std::istringstream lines(r.err);
    int closing = 0;
    for (std::string line; std::getline(lines, line);) {
      EXPECT_TRUE(std::regex_match(line, progress_line)) << line;
      closing += line.find(" takes in ") != std::string::npos;
    }
    EXPECT_EQ(closing, r.err.empty() ? 0 : 1) << r.err;
  }
}

TEST(CliOutput, VerboseShowsStageTimings) {
  const Inputs in;
  const std::string base =
      "repair " + quoted(in.broken) + " --subject " + quoted(in.subject) + " -o " + quoted(in.dir / "r.c3d");
  const auto plain = run_cli(base);
  const auto r = run_cli(base + " --verbose");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  for (const char* stage : {"ordinary solve", "reference", "detection", "fill", "final solve", "writing"})
    EXPECT_TRUE(std::regex_search(r.err, std::regex(std::string(stage) + " [0-9]+\\.[0-9]{2} s"))) << stage << "\n" << r.err;
  EXPECT_NE(r.err.find("kinrepair repair: done in"), std::string::npos) << r.err;
  // stdout is the same summary line (its timings aside).
  EXPECT_EQ(count_lines(r.out), count_lines(plain.out));
  EXPECT_EQ(r.out.substr(0, r.out.find(" samples filled")), plain.out.substr(0, plain.out.find(" samples filled")));

  // -v before the command; solve says how it split the work.
  const auto s = run_cli("-v solve " + quoted(in.clean) + " --subject " + quoted(in.subject) + " -o " +
                         quoted(in.dir / "a.bvh") + " --threads 2");
  ASSERT_EQ(s.exit_code, 0) << s.err;
  EXPECT_NE(s.err.find("240 frames in chunks of 256 frames on 2 threads"), std::string::npos) << s.err;
}

TEST(CliOutput, VerboseEvalListsEveryRun) {
  const Inputs in;
  const auto r = run_cli("eval --clean " + quoted(in.clean) + " --subject " + quoted(in.subject) +
                         " --methods original,linear --seeds 1-2 --threads 2 --verbose");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.err.find("eval: seed 2:"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("eval: run 1/4: original on seed 1 done"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("eval: run 4/4: linear on seed 2 done"), std::string::npos) << r.err;
  const auto q = run_cli("eval --clean " + quoted(in.clean) + " --subject " + quoted(in.subject) +
                         " --methods original --seeds 1 --threads 2 --quiet");
  EXPECT_EQ(q.exit_code, 0);
  EXPECT_EQ(q.err, "");
  EXPECT_NE(q.out.find("| original |"), std::string::npos) << q.out;
}

// The commands the tool lists in its own --help.
std::vector<std::string> registered_commands() {
  const auto r = run_cli("--help");
  EXPECT_EQ(r.exit_code, 0);
  std::vector<std::string> names;
  std::istringstream lines(r.out);
  bool in_list = false;
  for (std::string line; std::getline(lines, line);) {
    if (line.rfind("Subcommands:", 0) == 0 || line.rfind("SUBCOMMANDS:", 0) == 0) {  // CLI11 1.x / 2.x
      in_list = true;
      continue;
    }
    if (!in_list) continue;
    std::smatch m;
    if (std::regex_match(line, m, std::regex(R"(\s+([a-z]+)\s+.*)"))) {
      names.push_back(m[1]);
    } else if (!line.empty() && line[0] != ' ') {
      break;
    }
  }
  return names;
}

TEST(CliHelp, EveryCommandHasAnExampleAndTheOutputFlags) {
  const std::vector<std::string> commands = registered_commands();
  // The list parsed is the real one (all of them, at least the ones this test was written with).
  const std::set<std::string> have(commands.begin(), commands.end());
  for (const char* known : {"info", "convert", "synth", "calibrate", "solve", "corrupt", "fill", "eval", "repair",
                            "report", "demo"})
    EXPECT_TRUE(have.count(known)) << known << " is not in `kinrepair --help`";
  for (const std::string& cmd : commands) {
    const auto r = run_cli(cmd + " --help");
    EXPECT_EQ(r.exit_code, 0) << cmd;
    EXPECT_NE(r.out.find("Example"), std::string::npos) << cmd;
    EXPECT_NE(r.out.find("  kinrepair " + cmd + " "), std::string::npos) << cmd << ": the example runs the command";
    EXPECT_NE(r.out.find("--quiet"), std::string::npos) << cmd;
    EXPECT_NE(r.out.find("--verbose"), std::string::npos) << cmd;
  }
}

}  // namespace
}  // namespace kinrepair
