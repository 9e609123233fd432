// Point roles end to end on a Plug-in Gait take: `info` says them, and repair, fill and corrupt
// change markers only, leaving every other point's stored bytes as they were; the same for TRC.
#include <gtest/gtest.h>

#include <cstdint>
#include <cstring>
#include <filesystem>
#include <set>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "kinrepair/calibrate/inputs.h"
#include "kinrepair/core/file_io.h"
#include "kinrepair/io/c3d.h"
#include "kinrepair/io/trc.h"
#include "test_support.h"

namespace kinrepair {
namespace {

using testing::data_file;
using testing::quoted;
using testing::run_cli;
using testing::TempDir;

const char* kPig = "c3d/btk/PiG/PiG_Motion-FlatFoot-Full.c3d";

std::uint16_t word(const std::string& bytes, std::size_t i) {
  return static_cast<std::uint16_t>(static_cast<unsigned char>(bytes[2 * i]) |
                                    (static_cast<unsigned char>(bytes[2 * i + 1]) << 8));
}

// The stored bytes of every point of an Intel float C3D, read straight from the data section
// (header words: 2 points, 3 analog values per frame, 4-5 first and last frame, 9 data start):
// one string per point, its 16-byte records (X, Y, Z, word 4) of every frame after each other.
std::vector<std::string> point_records(const std::filesystem::path& path) {
  const std::string b = read_file(path);
  EXPECT_GE(b.size(), 512u);
  EXPECT_EQ(static_cast<unsigned char>(b[1]), 0x50);
  const std::size_t points = word(b, 1), analog = word(b, 2), frames = word(b, 4) - word(b, 3) + 1u;
  const std::size_t start = (word(b, 8) - 1u) * 512u, frame_bytes = 16 * points + 4 * analog;
  EXPECT_GE(b.size(), start + frames * frame_bytes) << path;
  std::vector<std::string> out(points);
  for (std::size_t f = 0; f < frames; ++f)
    for (std::size_t p = 0; p < points; ++p) out[p] += b.substr(start + f * frame_bytes + 16 * p, 16);
  return out;
}

// The points of the PiG take that are not markers, by the file's own lists and names: everything
// but the 35 markers of the Plug-in Gait marker set.
std::set<std::string> pig_markers() {
  return {"LFHD", "RFHD", "LBHD", "RBHD", "C7",   "T10",  "CLAV", "STRN", "RBAK", "LSHO", "LELB", "LWRA",
          "LWRB", "LFIN", "RSHO", "RELB", "RWRA", "RWRB", "RFIN", "LASI", "RASI", "LPSI", "RPSI", "LTHI",
          "LKNE", "LTIB", "LANK", "LHEE", "LTOE", "RTHI", "RKNE", "RTIB", "RANK", "RHEE", "RTOE"};
}

// Checks that `out` holds every non-marker point of the PiG take byte for byte, and returns how
// many marker points differ (so a caller can see that the command did change markers).
int check_non_markers_unchanged(const std::filesystem::path& out) {
  const auto labels = c3d::read(data_file(kPig)).point_labels();
  const auto a = point_records(data_file(kPig));
  const auto b = point_records(out);
  EXPECT_EQ(a.size(), b.size());
  if (a.size() != b.size()) return 0;
  const auto markers = pig_markers();
  int changed_markers = 0, kept = 0;
  for (std::size_t p = 0; p < a.size(); ++p) {
    if (markers.count(labels[p])) {
      changed_markers += a[p] != b[p];
    } else {
      EXPECT_TRUE(a[p] == b[p]) << labels[p] << " (point " << p << ") changed in " << out;
      ++kept;
    }
  }
  EXPECT_EQ(kept, 158);
  return changed_markers;
}

TEST(CliRoles, InfoJsonGivesEveryPointItsRole) {
  KINREPAIR_REQUIRE_DATA();
  const auto r = run_cli("info --json " + quoted(data_file(kPig)));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const auto j = nlohmann::json::parse(r.out);
  ASSERT_EQ(j["markers"].size(), 193u);
  const c3d::C3dFile file = c3d::read(data_file(kPig));
  std::set<std::string> listed;
  for (const char* list : {"ANGLES", "FORCES", "MOMENTS", "POWERS"})
    for (const std::string& s : file.find("POINT", list)->strings()) listed.insert(s);
  ASSERT_EQ(listed.size(), 80u);
  const auto markers = pig_markers();
  int n_markers = 0, n_listed = 0;
  for (const auto& m : j["markers"]) {
    const std::string label = m["label"], role = m["role"];
    if (markers.count(label)) {
      EXPECT_EQ(role, "marker") << label;
      ++n_markers;
    } else {
      // The listed model outputs, Plug-in Gait's segment axes (LFEO ...) and the centre of mass.
      EXPECT_EQ(role, "model-output") << label;
    }
    n_listed += listed.count(label) > 0;
  }
  EXPECT_EQ(n_markers, 35);
  EXPECT_EQ(n_listed, 80);
  EXPECT_EQ(j["roles"], nlohmann::json({{"marker", 35}, {"model-output", 158}, {"unlabelled", 0}, {"never-valid", 0}}));
  const auto text = run_cli("info " + quoted(data_file(kPig)));
  EXPECT_NE(text.out.find("roles     35 marker, 158 model-output"), std::string::npos) << text.out;
}

TEST(CliRoles, RepairChangesMarkersOnly) {
  KINREPAIR_REQUIRE_DATA();
  TempDir tmp;
  const auto out = tmp / "repaired.c3d";
  const auto r = run_cli("repair " + quoted(data_file(kPig)) + " --template cmu41 -o " + quoted(out));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_GT(check_non_markers_unchanged(out), 0) << "the repair filled no marker: nothing was tested";
}

TEST(CliRoles, FillChangesMarkersOnly) {
  KINREPAIR_REQUIRE_DATA();
  TempDir tmp;
  const auto out = tmp / "filled.c3d";
  // The model's powers have interior gaps a fill of every point would close; LFHD's gap is at the start.
  const auto r = run_cli("fill " + quoted(data_file(kPig)) + " --method linear --fill-edges -o " + quoted(out));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.out.find("filled 1 of 1 gaps (30 samples)"), std::string::npos) << r.out;
  EXPECT_EQ(check_non_markers_unchanged(out), 1);
}

TEST(CliRoles, CorruptionNeverTouchesANonMarker) {
  KINREPAIR_REQUIRE_DATA();
  TempDir tmp;
  for (const char* seed : {"1", "2"}) {
    const auto out = tmp / (std::string("broken") + seed + ".c3d");
    const auto r = run_cli("corrupt " + quoted(data_file(kPig)) + " -o " + quoted(out) + " --truth " +
                           quoted(tmp / (std::string("truth") + seed + ".json")) + " --seed " + seed);
    ASSERT_EQ(r.exit_code, 0) << r.err;
    EXPECT_GT(check_non_markers_unchanged(out), 5) << seed;
    // The truth names markers only.
    const auto truth = nlohmann::json::parse(read_file(tmp / (std::string("truth") + seed + ".json")));
    for (const auto& iv : truth["intervals"]) EXPECT_TRUE(pig_markers().count(iv["label"].get<std::string>())) << iv;
  }
}

TEST(CliRoles, FillOfATrcLeavesUnlabelledAndNeverValidColumnsAlone) {
  TempDir tmp;
  MarkerTake t(20, 3);
  t.labels = {"LFHD", "*1", "RFHD"};
  t.rate = 100;
  t.source_units = "mm";
  for (int f = 0; f < 20; ++f)
    for (int m = 0; m < 2; ++m)
      if (f < 8 || f > 11) t.set(f, m, Eigen::Vector3d(0.01 * f, 0.1 * m, 1.0));
  trc::write(tmp / "in.trc", trc::from_marker_take(t));
  for (const char* ext : {"trc", "c3d"}) {
    const auto out = tmp / (std::string("out.") + ext);
    const auto r = run_cli("fill " + quoted(tmp / "in.trc") + " --method linear -o " + quoted(out));
    ASSERT_EQ(r.exit_code, 0) << r.err;
    const MarkerTake o = read_marker_take(out);
    ASSERT_EQ(o.num_markers(), 3) << ext;
    EXPECT_EQ(o.labels, t.labels) << ext;
    for (int f = 0; f < 20; ++f) {
      EXPECT_TRUE(o.valid(f, 0)) << ext << " LFHD filled, frame " << f;
      EXPECT_EQ(o.valid(f, 1), t.valid(f, 1)) << ext << " *1 as it was, frame " << f;
      EXPECT_FALSE(o.valid(f, 2)) << ext;
    }
    EXPECT_NEAR(o.position(9, 0).x(), 0.09, 1e-6) << ext;
  }
}

}  // namespace
}  // namespace kinrepair
