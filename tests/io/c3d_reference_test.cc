// Every C3D file of the data folder against its reading by ezc3d (reference/ezc3d-summary.jsonl).
//
// The sums are recomputed here from the parsed samples with ezc3d's definitions (see SOURCES.md):
// valid = residual >= 0, finite and not all-zero; invalid = residual < 0 or NaN; zero = all-zero.
// Where ezc3d is wrong or refuses the file, the test asserts our value and says why (the same
// cases are in docs/c3d.md).
#include <cmath>
#include <fstream>
#include <map>
#include <set>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "kinrepair/io/c3d.h"
#include "test_support.h"

namespace kinrepair::c3d {
namespace {

namespace fs = std::filesystem;
using kinrepair::testing::data_dir;
using kinrepair::testing::data_file;

struct Counts {
  long valid = 0, invalid = 0, zero = 0;
  double sum = 0.0, sumabs = 0.0;
};

Counts count_points(const C3dFile& f) {
  Counts c;
  for (int fr = 0; fr < f.points.frames; ++fr) {
    for (int p = 0; p < f.points.points; ++p) {
      const float* x = f.points.position(fr, p);
      if (!f.points.valid(fr, p) || !std::isfinite(x[0]) || !std::isfinite(x[1]) || !std::isfinite(x[2])) {
        ++c.invalid;
      } else if (x[0] == 0.0f && x[1] == 0.0f && x[2] == 0.0f) {
        ++c.zero;
      } else {
        ++c.valid;
        c.sum += static_cast<double>(x[0]) + x[1] + x[2];
        c.sumabs += std::fabs(static_cast<double>(x[0])) + std::fabs(static_cast<double>(x[1])) +
                    std::fabs(static_cast<double>(x[2]));
      }
    }
  }
  return c;
}

// Sum of |scaled analog| from our raw values with ezc3d's rule, which takes |OFFSET| (checked:
// it reproduces ezc3d's figure for shd01.c3d, FORMAT UNSIGNED with offsets -32752, to 1e-9).
double ezc3d_analog_sumabs(const C3dFile& f) {
  const auto& a = f.analog;
  double s = 0.0;
  for (std::size_t i = 0; i < a.raw.size(); ++i) {
    const std::size_t c = i % static_cast<std::size_t>(a.channels);
    double offset = std::fabs(a.offset[c]);
    if (offset > 32768.0) offset = 65536.0 - offset;  // our unsigned reading of a negative int16
    s += std::fabs((a.raw[i] - offset) * a.scale[c] * a.gen_scale);
  }
  return s;
}

double our_analog_sumabs(const C3dFile& f) {
  double s = 0.0;
  for (double v : f.analog.values) s += std::fabs(v);
  return s;
}

std::map<std::string, nlohmann::json> load_reference() {
  std::map<std::string, nlohmann::json> ref;
  std::ifstream in(data_file("reference/ezc3d-summary.jsonl"));
  std::string line;
  while (std::getline(in, line)) {
    if (line.empty()) continue;
    auto j = nlohmann::json::parse(line);
    std::string file = j["file"];
    if (file.rfind("./", 0) == 0) file = file.substr(2);
    ref[file] = j;
  }
  return ref;
}

std::vector<fs::path> all_c3d_files() {
  std::vector<fs::path> files;
  for (const auto& e : fs::recursive_directory_iterator(data_dir())) {
    if (!e.is_regular_file()) continue;
    std::string ext = e.path().extension().string();
    for (auto& ch : ext) ch = static_cast<char>(std::tolower(static_cast<unsigned char>(ch)));
    if (ext == ".c3d") files.push_back(e.path());
  }
  std::sort(files.begin(), files.end());
  return files;
}

std::string data_relative(const fs::path& p) { return fs::relative(p, data_dir()).generic_string(); }

void expect_rel(double ours, double theirs, double tol, const std::string& what) {
  EXPECT_LE(std::fabs(ours - theirs), tol * std::max(std::fabs(theirs), 1.0))
      << what << ": ours " << ours << ", ezc3d " << theirs;
}

// ezc3d adds the parameters it considers mandatory when a file lacks them, so its counts are
// ours + the missing ones of these lists.
const std::map<std::string, std::vector<std::string>>& ezc3d_mandatory() {
  static const std::map<std::string, std::vector<std::string>> m = {
      {"POINT", {"USED", "SCALE", "RATE", "FRAMES", "LABELS", "DESCRIPTIONS", "UNITS", "DATA_START"}},
      {"ANALOG",
       {"USED", "LABELS", "DESCRIPTIONS", "GEN_SCALE", "SCALE", "OFFSET", "UNITS", "RATE", "FORMAT", "BITS"}},
      {"FORCE_PLATFORM", {"USED", "TYPE", "ZERO", "CORNERS", "ORIGIN", "CHANNEL", "CAL_MATRIX"}},
  };
  return m;
}

// "NAME/count,..." of ezc3d, normalised: its empty placeholder groups for unused ids and the
// mandatory groups it appends when absent are dropped; same-named groups and parameters merge.
void expect_groups(const C3dFile& f, const std::string& ezc3d_groups, const std::string& file) {
  std::vector<std::pair<std::string, int>> theirs;
  std::stringstream ss(ezc3d_groups);
  std::string item;
  while (std::getline(ss, item, ',')) {
    const auto slash = item.rfind('/');
    theirs.emplace_back(item.substr(0, slash), std::stoi(item.substr(slash + 1)));
  }
  std::vector<std::pair<std::string, int>> ours;
  std::set<std::string> seen;
  for (const auto& g : f.groups) {
    // Expected ezc3d count: all parameters of same-named groups, plus its mandatory additions.
    if (seen.count(g.name)) {
      ours.emplace_back(g.name, 0);
      continue;
    }
    seen.insert(g.name);
    int n = 0;
    std::set<std::string> names;
    for (const auto& other : f.groups) {
      if (other.name != g.name) continue;
      for (const auto& p : other.parameters) names.insert(p.name);
    }
    // ezc3d also keeps one parameter per name: the PiG PROCESSING groups list each twice.
    n = static_cast<int>(names.size());
    auto it = ezc3d_mandatory().find(g.name);
    if (it != ezc3d_mandatory().end()) {
      for (const auto& m : it->second) n += names.count(m) ? 0 : 1;
    }
    ours.emplace_back(g.name, n);
  }
  std::vector<std::pair<std::string, int>> kept;
  for (const auto& t : theirs) {
    const bool placeholder = t.first.empty() && t.second == 0;
    const bool appended = ezc3d_mandatory().count(t.first) && !f.find_group(t.first);
    if (!placeholder && !appended) kept.push_back(t);
  }
  ASSERT_EQ(ours.size(), kept.size()) << file << ": groups " << ezc3d_groups;
  for (std::size_t i = 0; i < ours.size(); ++i) {
    EXPECT_EQ(ours[i].first, kept[i].first) << file << " group " << i;
    EXPECT_EQ(ours[i].second, kept[i].second) << file << " group " << ours[i].first;
  }
}

TEST(C3dReference, EveryDataFileAgreesWithEzc3dOrIsExplained) {
  KINREPAIR_REQUIRE_DATA();
  const auto ref = load_reference();
  const auto files = all_c3d_files();
  ASSERT_GE(files.size(), 70u);
  int compared = 0;
  for (const auto& path : files) {
    const std::string rel = data_relative(path);
    SCOPED_TRACE(rel);
    ASSERT_TRUE(ref.count(rel)) << "no reference line for " << rel;
    const auto& r = ref.at(rel);
    Diagnostics diag;
    if (rel == "c3d/btk/others/Empty.c3d") {
      // 0 bytes: a clear FileError (ezc3d: "File is empty").
      EXPECT_THROW(read(path, &diag), FileError);
      continue;
    }
    C3dFile f;
    ASSERT_NO_THROW(f = read(path, &diag)) << rel;
    if (!r["ok"].get<bool>()) continue;  // ezc3d refused: checked in C3dReferenceRefused below

    const Counts c = count_points(f);
    if (rel == "c3d/btk/c3d.org/sample20/phasespace_sample.c3d") {
      // No parameter section: ezc3d reports nothing; we read the data the header describes.
      // Independent check: 40 points x 701 frames x 16 bytes fill the file after 2 blocks.
      EXPECT_EQ(f.points.points, 40);
      EXPECT_EQ(f.points.frames, 701);
      EXPECT_EQ(2 * 512 + 701 * 40 * 16, static_cast<long>(fs::file_size(path)));
      EXPECT_EQ(c.valid + c.invalid + c.zero, 40 * 701);
      EXPECT_DOUBLE_EQ(f.point_rate, 30.0);
      EXPECT_TRUE(f.groups.empty());
      continue;
    }
    if (rel == "c3d/btk/c3d.org/sample28/type1.C3D") {
      // ezc3d loses ANALOG:USED here (the file has no group id 1) and then reads the frames
      // misaligned. The readme says type1 was made from dynamic.C3D: our reading equals ezc3d's
      // reading of dynamic.C3D (whose 6 extra duplicate points are all invalid).
      const auto& d = ref.at("c3d/btk/c3d.org/sample28/dynamic.C3D");
      EXPECT_EQ(f.analog.channels, 6);
      EXPECT_EQ(c.valid, d["valid"].get<long>());
      EXPECT_EQ(c.invalid, 28 * 296 - d["valid"].get<long>());
      expect_rel(c.sum, d["sum"], 1e-9, "sum");
      expect_rel(c.sumabs, d["sumabs"], 1e-9, "sumabs");
      expect_rel(our_analog_sumabs(f), d["analog_sumabs"], 1e-9, "analog_sumabs");
      ++compared;
      continue;
    }
    EXPECT_EQ(f.points.points, r["points"].get<int>());
    EXPECT_EQ(f.points.frames, r["frames"].get<int>());
    EXPECT_EQ(f.first_frame - 1, r["first"].get<int>());  // ezc3d counts frames from 0
    expect_rel(f.point_rate, r["rate"], 1e-6, "rate");
    EXPECT_EQ(f.analog.channels, r["analogs"].get<int>());
    // ezc3d's "analog_rate" is analog rate / channels (e.g. 1000 Hz / 38 = 26.3158 for PiG).
    if (f.analog.channels > 0)
      expect_rel(f.analog_rate / f.analog.channels, r["analog_rate"], 1e-5, "analog_rate");
    EXPECT_EQ(c.valid, r["valid"].get<long>());
    EXPECT_EQ(c.invalid, r["invalid"].get<long>());
    EXPECT_EQ(c.zero, r["zero"].get<long>());
    expect_rel(c.sum, r["sum"], 1e-6, "sum");
    expect_rel(c.sumabs, r["sumabs"], 1e-6, "sumabs");
    if (f.analog.channels > 0) expect_rel(ezc3d_analog_sumabs(f), r["analog_sumabs"], 1e-6, "analog_sumabs");
    // ezc3d lists every string of LABELS, LABELS2, ... (also beyond POINT:USED).
    std::vector<std::string> labels;
    for (const char* name : {"LABELS", "LABELS2", "LABELS3"}) {
      if (const Parameter* p = f.find("POINT", name)) {
        for (auto& l : p->strings()) labels.push_back(l);
      }
    }
    if (rel == "c3d/btk/c3d.org/sample24/MotionMonitorC3D.c3d") {
      // LABELS is [4, 8] and its first string is 4 NUL bytes: an unnamed first point. ezc3d
      // drops it and lists 7 labels for 8 points.
      ASSERT_EQ(labels.size(), 8u);
      EXPECT_EQ(labels[0], "");
      labels.erase(labels.begin());
    }
    std::string joined;
    for (std::size_t i = 0; i < labels.size(); ++i) joined += (i ? "|" : "") + labels[i];
    EXPECT_EQ(joined, r["labels"].get<std::string>());
    EXPECT_EQ(f.point_labels().size(), static_cast<std::size_t>(f.points.points));
    expect_groups(f, r["groups"], rel);
    ++compared;
  }
  EXPECT_GE(compared, 55);
}

TEST(C3dReference, AnalogOffsetsFollowFormat) {
  KINREPAIR_REQUIRE_DATA();
  // shd01: FORMAT UNSIGNED, OFFSET[0] stored as int16 -32752 = 32784 unsigned (ezc3d uses 32752).
  C3dFile f = read(data_file("c3d/btk/others/shd01.c3d"));
  ASSERT_EQ(f.analog.channels, 6);
  EXPECT_DOUBLE_EQ(f.analog.offset[0], 32784.0);
  EXPECT_DOUBLE_EQ(f.analog.offset[1], 32767.0);
  // First sample of Fz by hand: raw 36818 (from a hex dump of the file), offset -32701 -> 32835,
  // scale 0.175087 -> about 697 N (body weight on the plate; the signed reading gives 12 kN).
  EXPECT_FLOAT_EQ(f.analog.raw[2], 36818.0f);
  EXPECT_NEAR(f.analog.value(0, 0, 2), (36818.0 - 32835.0) * 0.17508700489997864, 1e-6);
  // Analysis.c3d: FORMAT SIGNED, OFFSET -32768, every raw value 32768.0 (dummy channels). The
  // spec formula gives 65536 for each of 101 x 16 values; ezc3d's |OFFSET| gives 0.
  C3dFile a = read(data_file("c3d/btk/others/Analysis.c3d"));
  ASSERT_EQ(a.analog.channels, 16);
  EXPECT_DOUBLE_EQ(our_analog_sumabs(a), 101.0 * 16 * 65536);
}

TEST(C3dReferenceRefused, FilesEzc3dRefusesAreReadWithTheirCounts) {
  KINREPAIR_REQUIRE_DATA();
  struct Expect {
    const char* file;
    int points, frames, analogs;
  };
  // Counts from the headers/parameters, each checked against the file size below.
  const Expect cases[] = {
      {"c3d/btk/c3d.org/sample01/Eb015si.c3d", 26, 450, 16},  // SGI/MIPS: twin test checks values
      {"c3d/btk/c3d.org/sample01/Eb015sr.c3d", 26, 450, 16},
      {"c3d/btk/c3d.org/sample02/sgi_int.c3d", 36, 89, 16},
      {"c3d/btk/c3d.org/sample02/sgi_real.c3d", 36, 89, 16},
      {"c3d/btk/c3d.org/sample06/MACsample.c3d", 33, 180, 16},  // SGI int, 17 samples per frame
      {"c3d/btk/c3d.org/sample13/Dance.c3d", 40, 499, 8},       // float ANALOG:OFFSET, DATA_START 0
      {"c3d/btk/c3d.org/sample13/golfswing.c3d", 29, 514, 8},
      {"c3d/btk/c3d.org/sample18/bad_parameter_section.c3d", 45, 332, 32},  // corrupt last group
      {"c3d/btk/c3d.org/sample22/BKINtechnologies.c3d", 2, 5065, 20},
      {"c3d/btk/others/badParameterOffset.c3d", 41, 111, 0},
      {"c3d/btk/others/mocap36.c3d", 36, 1380, 0},  // missing description length byte
  };
  for (const auto& e : cases) {
    SCOPED_TRACE(e.file);
    Diagnostics diag;
    C3dFile f;
    ASSERT_NO_THROW(f = read(data_file(e.file), &diag));
    EXPECT_EQ(f.points.points, e.points);
    EXPECT_EQ(f.points.frames, e.frames);
    EXPECT_EQ(f.analog.channels, e.analogs);
    // The data section holds exactly these frames (up to the block padding).
    const std::size_t word = f.storage == Storage::kFloat ? 4 : 2;
    const std::size_t bytes = static_cast<std::size_t>(f.points.frames) *
                              (4 * f.points.points + f.analog.channels * f.analog.samples_per_frame) * word;
    const std::size_t available = fs::file_size(data_file(e.file)) - (f.header.data_start - 1) * 512;
    EXPECT_LE(bytes, available);
    EXPECT_LT(available - bytes, 512u + bytes / 100);
    // Labels are readable text.
    for (const auto& l : f.point_labels()) {
      for (unsigned char ch : l) EXPECT_TRUE(ch >= 0x20 && ch < 0x7F) << l;
    }
  }
}

}  // namespace
}  // namespace kinrepair::c3d
