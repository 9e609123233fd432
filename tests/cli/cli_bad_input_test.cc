// Bad input never costs data: damaged subjects refused before anything is written, labels that are
// not UTF-8 kept in the files and escaped where shown, path errors said truly, outputs written as a
// set, invented tracks reported and refused on request (docs/repair.md).
#include <filesystem>
#include <map>
#include <regex>
#include <sys/wait.h>

#include <fmt/format.h>
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "kinrepair/calibrate/inputs.h"
#include "kinrepair/calibrate/template.h"
#include "kinrepair/core/file_io.h"
#include "kinrepair/io/c3d.h"
#include "kinrepair/io/file_info.h"
#include "kinrepair/subject/subject.h"
#include "test_support.h"
#include "subject/subject_json.h"

namespace kinrepair {
namespace {

namespace fs = std::filesystem;
using testing::data_file;
using testing::quoted;
using testing::run_cli;

const char* kHdm = "takes/hdm05-dg/HDM_dg_06-03_03_120.c3d";

std::vector<std::string> names_in(const fs::path& dir) {
  std::vector<std::string> out;
  for (const auto& e : fs::directory_iterator(dir)) out.push_back(e.path().filename().string());
  std::sort(out.begin(), out.end());
  return out;
}

TEST(CliBadInput, ADamagedSubjectIsRefusedBeforeAnythingIsWritten) {
  KINREPAIR_REQUIRE_DATA();
  testing::TempDir dir;
  nlohmann::json j = subject_to_json(load_template("cmu41"));
  j["markers"][3]["attachments"][0]["offset"][1] = 1e20;
  write_file_atomically(dir / "bad.json", j.dump());
  auto r = run_cli("repair " + quoted(data_file(kHdm)) + " --subject " + quoted(dir / "bad.json") + " -o " +
                   quoted(dir / "out.c3d") + " --json " + quoted(dir / "out.json"));
  EXPECT_EQ(r.exit_code, 1) << r.err;
  EXPECT_NE(r.err.find((dir / "bad.json").string() + ": /markers/3/attachments/0/offset: |offset|"), std::string::npos)
      << r.err;
  // A number too large for a double: an error naming the file, not an internal one.
  std::string text = subject_to_json(load_template("cmu41")).dump();
  text.insert(text.find("\"scale\":") + 8, "1e400,\"y\":");
  write_file_atomically(dir / "overflow.json", text);
  r = run_cli("repair " + quoted(data_file(kHdm)) + " --subject " + quoted(dir / "overflow.json") + " -o " +
              quoted(dir / "out.c3d"));
  EXPECT_EQ(r.exit_code, 1) << r.err;
  EXPECT_NE(r.err.find("overflow.json: invalid JSON"), std::string::npos) << r.err;
  EXPECT_EQ(r.err.find("internal error"), std::string::npos) << r.err;
  EXPECT_EQ(names_in(dir.path()), (std::vector<std::string>{"bad.json", "overflow.json"}));
}

// The HDM05 take with its labels' subject prefix in Latin-1 ("Daniel:LFHD" -> "José:LFHD", é the byte
// 0xE9), under a Latin-1 file name.
fs::path latin1_take(const testing::TempDir& dir) {
  c3d::C3dFile file = c3d::read(data_file(kHdm));
  c3d::Parameter* labels = file.find("POINT", "LABELS");
  EXPECT_NE(labels, nullptr);
  std::vector<std::string> renamed;
  for (const std::string& l : labels->strings())
    renamed.push_back(l.rfind("Daniel:", 0) == 0 ? "Jos\xE9:" + l.substr(7) : l);
  c3d::Parameter p = c3d::Parameter::chars("LABELS", renamed);
  p.group_id = labels->group_id;
  p.description = "Etiquettes des marqueurs (cr\xE9\xE9" "es)";
  *labels = p;
  const fs::path path = dir / "prise_\xE9t\xE9.c3d";
  c3d::write(path, file);
  return path;
}

TEST(CliBadInput, LabelsThatAreNotUtf8AreKeptInTheFilesAndEscapedWhereShown) {
  KINREPAIR_REQUIRE_DATA();
  testing::TempDir dir;
  const fs::path take = latin1_take(dir);
  const std::string before = read_file(take);
  const std::vector<std::string> raw_labels = c3d::read(take).find("POINT", "LABELS")->strings();

  // info --json: valid JSON, the labels with \xE9.
  auto r = run_cli("info --json " + quoted(take));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const nlohmann::json info = nlohmann::json::parse(r.out);
  std::vector<std::string> shown;
  for (const auto& mk : info["markers"]) shown.push_back(mk["label"].get<std::string>());
  ASSERT_EQ(shown.size(), raw_labels.size());
  EXPECT_EQ(raw_labels[3], "Jos\xE9:LFHD");
  EXPECT_EQ(shown[3], "Jos\\xE9:LFHD");
  r = run_cli("info " + quoted(take));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.out.find("Jos\\xE9:"), std::string::npos);
  EXPECT_EQ(r.out.find("Jos\xE9:"), std::string::npos);

  // repair with every output: exit 0, the markers found through the prefix.
  r = run_cli("repair " + quoted(take) + " --template cmu41 -o " + quoted(dir / "out.c3d") + " --bvh " +
              quoted(dir / "out.bvh") + " --json " + quoted(dir / "out.json") + " --report " +
              quoted(dir / "out.html") + " --threads 2");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  // The terminal shows the escaped file name.
  EXPECT_NE(r.out.find("prise_\\xE9t\\xE9.c3d"), std::string::npos) << r.out;
  EXPECT_EQ(r.out.find("\xE9"), std::string::npos);
  EXPECT_EQ(read_file(take), before);
  // The written C3D keeps the bytes: labels and the description exactly.
  const c3d::C3dFile out = c3d::read(dir / "out.c3d");
  EXPECT_EQ(out.find("POINT", "LABELS")->strings(), raw_labels);
  EXPECT_EQ(out.find("POINT", "LABELS")->description, "Etiquettes des marqueurs (cr\xE9\xE9" "es)");
  // The report JSON: valid, the interval labels and the input path escaped.
  const nlohmann::json report = nlohmann::json::parse(read_file(dir / "out.json"));
  ASSERT_FALSE(report["intervals"].empty());
  EXPECT_EQ(report["intervals"][0]["marker"].get<std::string>().rfind("Jos\\xE9:", 0), 0u);
  EXPECT_NE(report["input"].get<std::string>().find("prise_\\xE9t\\xE9.c3d"), std::string::npos);
  // The HTML page: valid UTF-8 throughout, with the same escapes.
  const std::string html = read_file(dir / "out.html");
  EXPECT_NE(html.find("Jos\\\\xE9:"), std::string::npos);  // inside JSON: the backslash is escaped
  EXPECT_EQ(html.find("\xE9"), std::string::npos);
  EXPECT_EQ(html.find("\xEF\xBF\xBD"), std::string::npos);  // no U+FFFD either
}

TEST(CliBadInput, PathErrorsAreSaidTrulyAndAFailedLaterOutputLeavesNoEarlierOne) {
  KINREPAIR_REQUIRE_DATA();
  testing::TempDir dir;
  fs::create_directory(dir / "folder");
  const std::string take = quoted(data_file(kHdm));
  auto r = run_cli("repair " + take + " --template cmu41 -o " + quoted(dir / "folder"));
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.err.find("folder: is a folder, not a file"), std::string::npos) << r.err;
  EXPECT_EQ(r.err.find("Success"), std::string::npos) << r.err;
  // The BVH cannot be written: the C3D is not left behind either.
  r = run_cli("repair " + take + " --template cmu41 -o " + quoted(dir / "out.c3d") + " --json " +
              quoted(dir / "out.json") + " --bvh " + quoted(dir / "nowhere" / "out.bvh"));
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.err.find("nowhere/out.bvh: the folder"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("does not exist"), std::string::npos) << r.err;
  EXPECT_EQ(names_in(dir.path()), std::vector<std::string>{"folder"});
  // A disk that fills up on the last output (a file size limit of 600 KiB: the HTML page is larger):
  // none of the outputs is left, the error is the system's.
  const std::string limited = "sh -c \"trap '' XFSZ; ulimit -f 600; exec '" + std::string(KINREPAIR_CLI_PATH) +
                              "' repair " + take + " --template cmu41 -o " + quoted(dir / "out.c3d") + " --bvh " +
                              quoted(dir / "out.bvh") + " --json " + quoted(dir / "out.json") + " --report " +
                              quoted(dir / "out.html") + " -q 2>" + quoted(dir / "err.txt") + "\"";
  const int status = std::system(limited.c_str());
  EXPECT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) == 1) << status;
  const std::string err = read_file(dir / "err.txt");
  EXPECT_NE(err.find("out.html: write failed: File too large"), std::string::npos) << err;
  fs::remove(dir / "err.txt");
  EXPECT_EQ(names_in(dir.path()), std::vector<std::string>{"folder"});
  // --out-dir naming a file.
  write_file_atomically(dir / "plain", "x");
  r = run_cli("repair " + take + " --template cmu41 --out-dir " + quoted(dir / "plain"));
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.err.find("plain: --out-dir names a file, not a folder"), std::string::npos) << r.err;
  EXPECT_EQ(read_file(dir / "plain"), "x");
}

TEST(CliBadInput, InventedTracksAreReportedAndRefusedOnRequest) {
  KINREPAIR_REQUIRE_DATA();
  testing::TempDir dir;
  // The HDM05 take with LELB seen in its first frame only (a marker never seen at all is not a marker of
  // the take: docs/c3d.md, point roles) and frames 40..139 (100) with every marker gone.
  MarkerTake t = read_marker_take(data_file(kHdm));
  const int n = t.num_frames();
  ASSERT_GT(n, 180);
  const int elbow = t.find_marker("LELB");
  ASSERT_GE(elbow, 0);
  for (int f = 1; f < n; ++f) t.set_valid(f, elbow, false);
  // RELB never seen at all: not a marker of the take (a never-valid point), left missing and said so.
  const int relb = t.find_marker("RELB");
  ASSERT_GE(relb, 0);
  for (int f = 0; f < n; ++f) t.set_valid(f, relb, false);
  for (int f = 40; f < 140; ++f)
    for (int m = 0; m < t.num_markers(); ++m) t.set_valid(f, m, false);
  c3d::write(dir / "holes.c3d", c3d::from_marker_take(t));

  auto r = run_cli("repair " + quoted(dir / "holes.c3d") + " --template cmu41 -o " + quoted(dir / "out.c3d") +
                   " --json " + quoted(dir / "out.json") + " --report " + quoted(dir / "out.html") + " --threads 2");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const nlohmann::json s = nlohmann::json::parse(read_file(dir / "out.json"))["summary"];
  // Every marker the repair filled in the 100 bare frames has them invented; LELB those and every frame
  // more than 1 s (120 frames) after its only one: 40..201.
  std::map<std::string, int> invented;
  for (const auto& im : s["invented_markers"]) invented[im["marker"].get<std::string>()] = im["frames"].get<int>();
  const std::string elbow_label = t.labels[elbow];  // "Daniel:LELB"
  ASSERT_TRUE(invented.count(elbow_label)) << s.dump();
  EXPECT_EQ(invented[elbow_label], n - 40);
  EXPECT_DOUBLE_EQ(s["invented_max_fraction"].get<double>(), (n - 40.0) / n);
  const std::string percent = fmt::format("{:.1f} %", 100.0 * (n - 40) / n);
  const MarkerTake out = read_marker_take(dir / "out.c3d");
  int filled_bare = 0;
  for (int m = 0; m < out.num_markers(); ++m) {
    if (!out.valid(40, m) || m == elbow) continue;
    ++filled_bare;
    EXPECT_GE(invented[out.labels[m]], 100) << out.labels[m];
  }
  EXPECT_GT(filled_bare, 20);
  std::size_t total = 0;
  for (const auto& [label, frames] : invented) total += static_cast<std::size_t>(frames);
  EXPECT_EQ(s["invented_samples"].get<std::size_t>(), total);
  // The summary line and the HTML page say it too.
  EXPECT_NE(r.out.find("(" + std::to_string(total) + " invented)"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("invented (no observation near them):"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find(elbow_label + " " + percent), std::string::npos) << r.out;
  EXPECT_NE(read_file(dir / "out.html").find("\"invented_markers\""), std::string::npos);
  EXPECT_EQ(invented.count(t.labels[relb]), 0u);
  EXPECT_NE(r.out.find("subject markers not in the take (never seen), left out rather than made up: RELB"),
            std::string::npos)
      << r.out;

  // --max-invented refuses, writing nothing.
  fs::remove(dir / "out.c3d");
  r = run_cli("repair " + quoted(dir / "holes.c3d") + " --template cmu41 -o " + quoted(dir / "out.c3d") +
              " --max-invented 0.5 --threads 2");
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.err.find(percent + " of marker " + elbow_label + "'s track would be invented"), std::string::npos) << r.err;
  EXPECT_FALSE(fs::exists(dir / "out.c3d"));
  // The clean take has nothing invented and passes --max-invented 0.
  r = run_cli("repair " + quoted(data_file(kHdm)) + " --template cmu41 -o " + quoted(dir / "clean.c3d") +
              " --max-invented 0 --threads 2");
  EXPECT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.out.find("(0 invented)"), std::string::npos) << r.out;
}

}  // namespace
}  // namespace kinrepair
