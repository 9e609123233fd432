// Tests of the TRC reader and writer: every real file, hand-read values, round trips, bad input.
#include "kinrepair/io/trc.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>
#include <string>
#include <vector>

#include "kinrepair/core/error.h"
#include "test_support.h"

namespace kinrepair::trc {
namespace {

namespace fs = std::filesystem;
using kinrepair::testing::data_dir;
using kinrepair::testing::data_file;
using kinrepair::testing::TempDir;

// ---- A deliberately simple, independent reading of a tab-separated TRC file ---------------

std::string strip(const std::string& s) {
  const auto b = s.find_first_not_of(" \r");
  if (b == std::string::npos) return {};
  return s.substr(b, s.find_last_not_of(" \r") - b + 1);
}

std::vector<std::string> split_tabs(const std::string& line) {
  std::vector<std::string> out;
  std::string cell;
  std::istringstream in(line);
  while (std::getline(in, cell, '\t')) out.push_back(strip(cell));
  if (!line.empty() && line.back() == '\t') out.emplace_back();
  return out;
}

struct PlainTrc {
  std::map<std::string, std::string> header;
  std::vector<std::string> labels;  // by marker, from the label line grid
  std::vector<std::vector<std::string>> rows;
  int markers = 0;
  int blank_cells = 0;  // blank coordinate cells of the `markers` markers, rows padded
};

PlainTrc read_plain(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  std::vector<std::string> lines;
  for (std::string line; std::getline(in, line);) {
    if (!line.empty() && line.back() == '\r') line.pop_back();
    lines.push_back(line);
  }
  PlainTrc t;
  std::vector<std::string> keys, values;
  for (const auto& c : split_tabs(lines.at(1)))
    if (!c.empty()) keys.push_back(c);
  for (const auto& c : split_tabs(lines.at(2)))
    if (!c.empty()) values.push_back(c);
  for (std::size_t i = 0; i < std::min(keys.size(), values.size()); ++i) t.header[keys[i]] = values[i];
  const auto label_cells = split_tabs(lines.at(3));
  for (std::size_t i = 2; i < label_cells.size(); ++i) {
    if (label_cells[i].empty()) continue;
    const std::size_t m = (i - 2) / 3;
    if (t.labels.size() <= m) t.labels.resize(m + 1);
    t.labels[m] = label_cells[i];
  }
  int data_markers = 0;
  for (std::size_t l = 5; l < lines.size(); ++l) {
    auto cells = split_tabs(lines[l]);
    if (std::all_of(cells.begin(), cells.end(), [](const std::string& c) { return c.empty(); })) continue;
    int last = -1;
    for (int i = 0; i < static_cast<int>(cells.size()); ++i)
      if (!cells[i].empty()) last = i;
    if (last >= 2) data_markers = std::max(data_markers, (last - 2) / 3 + 1);
    t.rows.push_back(std::move(cells));
  }
  t.markers = std::max<int>(static_cast<int>(t.labels.size()), data_markers);
  for (auto& row : t.rows) {
    row.resize(std::max<std::size_t>(row.size(), 2 + 3 * static_cast<std::size_t>(t.markers)));
    for (int i = 0; i < 3 * t.markers; ++i) t.blank_cells += row[2 + i].empty() ? 1 : 0;
  }
  return t;
}

std::vector<fs::path> all_trc_files() {
  std::vector<fs::path> out;
  const fs::path root = data_dir() / "trc";
  if (!fs::exists(root)) return out;
  for (const auto& e : fs::recursive_directory_iterator(root))
    if (e.is_regular_file() && e.path().extension() == ".trc") out.push_back(e.path());
  std::sort(out.begin(), out.end());
  return out;
}

bool is_broken(const fs::path& p) { return p.filename() == "Empty.trc" || p.filename() == "Truncated.trc"; }

int invalid_samples(const MarkerTake& t) {
  return static_cast<int>(std::count(t.valid_mask().begin(), t.valid_mask().end(), 0));
}

// ---- Real files --------------------------------------------------------------------------

TEST(TrcRealFiles, EveryFileParsesOrFailsClearly) {
  KINREPAIR_REQUIRE_DATA();
  const auto files = all_trc_files();
  ASSERT_GE(files.size(), 20u);
  for (const auto& path : files) {
    SCOPED_TRACE(path.string());
    if (is_broken(path)) {
      try {
        read(path, nullptr);
        ADD_FAILURE() << "expected a FileError";
      } catch (const FileError& e) {
        EXPECT_EQ(e.path(), path.string());
        EXPECT_EQ(e.where().kind, FileLocation::Kind::kLine);
      }
      continue;
    }
    Diagnostics diag;
    const TrcFile file = read(path, &diag);
    const PlainTrc plain = read_plain(path);
    const MarkerTake& take = file.take;
    EXPECT_EQ(take.num_frames(), static_cast<int>(plain.rows.size()));
    EXPECT_EQ(take.num_markers(), plain.markers);
    EXPECT_DOUBLE_EQ(take.rate, std::stod(plain.header.at("DataRate")));
    EXPECT_EQ(file.units, plain.header.at("Units"));
    EXPECT_EQ(take.source_units, "mm");
    EXPECT_EQ(take.first_frame, std::stoi(plain.rows.at(0).at(0)));
    // Every marker is all-or-nothing in these files, so blank cells = 3 x invalid samples.
    EXPECT_EQ(3 * invalid_samples(take), plain.blank_cells);
    for (std::size_t m = 0; m < plain.labels.size(); ++m)
      if (!plain.labels[m].empty()) EXPECT_EQ(take.labels[m], plain.labels[m]);
    // Spot checks: first, middle and last row, each of a few markers, against std::stod.
    const int n = take.num_frames();
    for (int f : {0, n / 2, n - 1}) {
      for (int m : {0, take.num_markers() / 3, take.num_markers() - 1}) {
        const auto& row = plain.rows[f];
        const std::string& x = row[2 + 3 * m];
        ASSERT_EQ(take.valid(f, m), !x.empty()) << "frame " << f << " marker " << m;
        if (x.empty()) continue;
        for (int k = 0; k < 3; ++k)
          EXPECT_NEAR(take.position(f, m)[k], std::stod(row[2 + 3 * m + k]) / 1000.0, 1e-12);
      }
      EXPECT_EQ(file.frame_numbers[f], std::stoi(plain.rows[f][0]));
      EXPECT_DOUBLE_EQ(file.times[f], std::stod(plain.rows[f][1]));
    }
    // The header counts disagree exactly when a warning says so.
    const bool frames_agree = std::stoll(plain.header.at("NumFrames")) == n;
    const bool markers_agree = std::stoll(plain.header.at("NumMarkers")) == take.num_markers();
    const bool warned_frames = std::any_of(diag.warnings.begin(), diag.warnings.end(), [](const Warning& w) {
      return w.message.find("NumFrames") != std::string::npos;
    });
    const bool warned_markers = std::any_of(diag.warnings.begin(), diag.warnings.end(), [](const Warning& w) {
      return w.message.find("NumMarkers") != std::string::npos;
    });
    EXPECT_EQ(warned_frames, !frames_agree);
    EXPECT_EQ(warned_markers, !markers_agree);
  }
}

TEST(TrcRealFiles, HandReadValues) {
  KINREPAIR_REQUIRE_DATA();
  // SprintCalib.trc, line 7: "1 0.000 -104.45724 89.31086 1479.24023 ..." (C7), CRLF; the data
  // rows hold 70 markers but the label line only 65.
  Diagnostics diag;
  TrcFile f = read(data_file("trc/btk/SprintCalib.trc"), &diag);
  EXPECT_TRUE(f.crlf);
  EXPECT_EQ(f.file_name, "C:\\Users\\JDoe\\SprintCalib.trc");
  EXPECT_EQ(f.take.labels[0], "C7");
  EXPECT_EQ(f.take.num_frames(), 337);
  EXPECT_EQ(f.take.num_markers(), 70);
  EXPECT_EQ(f.take.labels[65], "Marker66");
  EXPECT_NEAR(f.take.position(0, 0).x(), -0.10445724, 1e-15);
  EXPECT_NEAR(f.take.position(0, 0).y(), 0.08931086, 1e-15);
  EXPECT_NEAR(f.take.position(0, 0).z(), 1.47924023, 1e-15);
  EXPECT_DOUBLE_EQ(f.take.rate, 250.0);
  EXPECT_EQ(*f.num_markers, 65);

  // motion_capture_run.trc starts at frame 23 (time "  0.230000"); OrigNumFrames 128 is kept.
  f = read(data_file("trc/opensim/Rajagopal/ExpData/motion_capture_run.trc"), nullptr);
  EXPECT_EQ(f.take.first_frame, 23);
  EXPECT_EQ(f.take.num_frames(), 510);
  EXPECT_EQ(f.take.num_markers(), 42);
  EXPECT_DOUBLE_EQ(f.times[0], 0.23);
  EXPECT_EQ(*f.orig_data_start_frame, 23);
  EXPECT_EQ(*f.orig_num_frames, 128);
  EXPECT_EQ(f.take.labels[0], "LPSI");
  EXPECT_NEAR(f.take.position(0, 0).x(), 0.878948715, 1e-15);

  // static_walk_2.trc: "  100.0\t\t  100.0\t\t    153\t\t     41\t\t mm..." (blank cells between values);
  // "PathFileType  4\t(X/Y/Z) C:\..." with spaces.
  f = read(data_file("trc/opensim/Rajagopal/ExpData/static_walk_2.trc"), nullptr);
  EXPECT_DOUBLE_EQ(f.take.rate, 100.0);
  EXPECT_EQ(*f.num_frames, 153);
  EXPECT_EQ(f.take.num_markers(), 41);
  EXPECT_EQ(f.path_file_type, "4");
  EXPECT_EQ(f.coordinate_format, "(X/Y/Z)");
  EXPECT_EQ(f.file_name, "C:\\Inversekin\\DARPA\\DARPA11\\Files_W_HJCs\\");
  EXPECT_FALSE(f.crlf);

  // Knee.trc: labels with inner and outer spaces; markers 60..71 have no data at all.
  f = read(data_file("trc/btk/Knee.trc"), nullptr);
  EXPECT_EQ(f.take.labels[0], "genou1_ NewMarker");
  EXPECT_EQ(f.take.labels[3], "genou1_NewMarker3");
  EXPECT_EQ(f.take.num_markers(), 71);
  EXPECT_EQ(f.take.missing_frames(70), 200);

  // 10002-20130626160334-Unnamed.trc: NumMarkers 0, no labels, rows of varying length (row 1 is
  // "1\t0.000\t"), the widest reaching 10 markers.
  diag = {};
  f = read(data_file("trc/btk/10002-20130626160334-Unnamed.trc"), &diag);
  EXPECT_EQ(f.take.num_markers(), 10);
  EXPECT_EQ(f.take.labels[9], "Marker10");
  EXPECT_EQ(f.take.missing_frames(0), 317);  // rows whose third cell is blank or absent (counted by script)
  EXPECT_FALSE(diag.empty());
  // Last row "882 2.203 -799.76202 801.21472 -391.54608 (blank) (blank) -1837.97595 ...".
  EXPECT_NEAR(f.take.position(881, 0).x(), -0.79976202, 1e-15);
  EXPECT_FALSE(f.take.valid(881, 1));
  EXPECT_FALSE(f.take.valid(881, 2));
  EXPECT_NEAR(f.take.position(881, 3).z(), -1.18205762, 1e-15);

  // Leg39: time starts before zero, seven decimals.
  f = read(data_file("trc/opensim/Leg39/leg39_swing.trc"), nullptr);
  EXPECT_DOUBLE_EQ(f.times[0], -0.033333333);
  EXPECT_NEAR(f.take.position(0, 0).x(), -0.0264161319, 1e-15);
}

// ---- Round trips --------------------------------------------------------------------------

void expect_same(const TrcFile& a, const TrcFile& b, double tolerance_m) {
  ASSERT_EQ(a.take.num_frames(), b.take.num_frames());
  ASSERT_EQ(a.take.num_markers(), b.take.num_markers());
  EXPECT_EQ(a.take.labels, b.take.labels);
  EXPECT_EQ(a.take.rate, b.take.rate);
  EXPECT_EQ(a.take.first_frame, b.take.first_frame);
  EXPECT_EQ(a.take.source_units, b.take.source_units);
  EXPECT_EQ(a.take.valid_mask(), b.take.valid_mask());
  EXPECT_EQ(a.frame_numbers, b.frame_numbers);
  EXPECT_EQ(a.times, b.times);
  EXPECT_EQ(a.file_name, b.file_name);
  EXPECT_EQ(a.crlf, b.crlf);
  double worst = 0.0;
  for (int f = 0; f < a.take.num_frames(); ++f)
    for (int m = 0; m < a.take.num_markers(); ++m)
      if (a.take.valid(f, m))
        worst = std::max(worst, (a.take.position(f, m) - b.take.position(f, m)).cwiseAbs().maxCoeff());
  EXPECT_LE(worst, tolerance_m);
}

TEST(TrcRoundTrip, EveryRealFile) {
  KINREPAIR_REQUIRE_DATA();
  for (const auto& path : all_trc_files()) {
    if (is_broken(path)) continue;
    SCOPED_TRACE(path.string());
    const TrcFile a = read(path, nullptr);
    Diagnostics diag;
    const TrcFile b = parse(serialize(a), "round trip", &diag);
    // 1e-6 mm; the written file also agrees with its own header.
    expect_same(a, b, 1e-9);
    EXPECT_TRUE(diag.empty()) << diag.warnings.front().message;
    EXPECT_EQ(b.units, a.units);
    EXPECT_EQ(*b.num_frames, a.take.num_frames());
  }
}

TEST(TrcRoundTrip, FromMarkerTakeConvertsUnits) {
  MarkerTake take(3, 2);
  take.labels = {"male:LFHD", ""};
  take.rate = 120.0;
  take.first_frame = 40;
  take.source_units = "in";
  take.set(0, 0, {0.1234567891, -1.0, 2.5});
  take.set(2, 1, {1e-7, 0.0, -3.25});
  const TrcFile file = from_marker_take(take);
  EXPECT_EQ(file.units, "mm");
  const std::string text = serialize(file);
  EXPECT_NE(text.find("\n40\t0.325\t123.4567891\t-1000\t2500\t\t\t\n"), std::string::npos) << text;
  const TrcFile back = parse(text, "mem", nullptr);
  EXPECT_EQ(back.take.first_frame, 40);
  EXPECT_EQ(back.take.labels, (std::vector<std::string>{"male:LFHD", "Marker2"}));
  EXPECT_EQ(back.take.valid_mask(), take.valid_mask());
  EXPECT_NEAR((back.take.position(0, 0) - take.position(0, 0)).norm(), 0.0, 1e-12);
  EXPECT_NEAR((back.take.position(2, 1) - take.position(2, 1)).norm(), 0.0, 1e-12);
  EXPECT_DOUBLE_EQ(back.take.rate, 120.0);

  MarkerTake cm = take;
  cm.source_units = "cm";
  EXPECT_EQ(from_marker_take(cm).units, "cm");
  EXPECT_NE(serialize(from_marker_take(cm)).find("\t12.34567891\t-100\t250\t"), std::string::npos);
}

TEST(TrcRoundTrip, WriteAndReadBack) {
  const std::string text =
      "PathFileType\t4\t(X/Y/Z)\t\r\nDataRate\tCameraRate\tNumFrames\tNumMarkers\tUnits\tOrigDataRate\t"
      "OrigDataStartFrame\tOrigNumFrames\tVendor\r\n60\t120\t2\t1\tm\t60\t5\t2\tacme\r\n"
      "Frame#\tTime\tA\t\t\r\n\t\tX1\tY1\tZ1\r\n\r\n5\t0\t1\t2\t3\r\n6\t0.0166667\tNaN\tNaN\tNaN\r\n";
  const TrcFile a = parse(text, "mem", nullptr);
  EXPECT_EQ(a.take.source_units, "m");
  EXPECT_TRUE(a.crlf);
  ASSERT_EQ(a.extra_header.size(), 1u);
  EXPECT_EQ(a.extra_header[0].second, "acme");
  EXPECT_FALSE(a.take.valid(1, 0));
  TempDir dir;
  write(dir / "out.trc", a);
  const TrcFile b = read(dir / "out.trc", nullptr);
  EXPECT_EQ(b.file_name, "out.trc");
  EXPECT_EQ(*b.camera_rate, 120.0);
  EXPECT_EQ(b.extra_header, a.extra_header);
  EXPECT_EQ(b.take.position(0, 0), Eigen::Vector3d(1, 2, 3));
  // Never over an input.
  EXPECT_THROW(write(dir / "out.trc", b, {dir / "out.trc"}), FileError);
}

TEST(TrcRoundTrip, StrayCarriageReturnInLabelBecomesSpace) {
  // Found by the fuzzer: a CR inside a line of an LF file must not change the label on rewrite.
  const std::string text =
      "PathFileType\t4\t(X/Y/Z)\tx\nDataRate\tUnits\n30\tcm\nFrame#\tTime\ta\rb\t\t\n\t\tX1\tY1\tZ1\n"
      "\n1\t0\t1\t2\t3\n";
  const TrcFile a = parse(text, "mem", nullptr);
  EXPECT_EQ(a.take.labels[0], "a b");
  EXPECT_NEAR(a.take.position(0, 0).z(), 0.03, 1e-15);
  const TrcFile b = parse(serialize(a), "mem", nullptr);
  EXPECT_EQ(b.take.labels, a.take.labels);
  EXPECT_EQ(b.take.source_units, "cm");
}

// ---- Bad input ----------------------------------------------------------------------------

const std::string kHeader =
    "PathFileType\t4\t(X/Y/Z)\tmem.trc\n"
    "DataRate\tCameraRate\tNumFrames\tNumMarkers\tUnits\tOrigDataRate\tOrigDataStartFrame\tOrigNumFrames\n"
    "100\t100\t2\t2\tmm\t100\t1\t2\n"
    "Frame#\tTime\tA\t\t\tB\t\t\n"
    "\t\tX1\tY1\tZ1\tX2\tY2\tZ2\n"
    "\n";

// Parses `text`, expecting a FileError at `line` whose message contains `needle`.
void expect_error(const std::string& text, int line, const std::string& needle) {
  try {
    parse(text, "bad.trc", nullptr);
    ADD_FAILURE() << "no error for:\n" << text;
  } catch (const FileError& e) {
    EXPECT_EQ(e.path(), "bad.trc");
    EXPECT_EQ(e.where().kind, FileLocation::Kind::kLine) << e.what();
    EXPECT_EQ(e.where().value, line) << e.what();
    EXPECT_NE(std::string(e.what()).find(needle), std::string::npos) << e.what();
  }
}

TEST(TrcBadInput, GoodBaseline) {
  const TrcFile f = parse(kHeader + "1\t0\t1\t2\t3\t4\t5\t6\n2\t0.01\t\t\t\t7\t8\t9\n", "mem", nullptr);
  EXPECT_EQ(f.take.num_frames(), 2);
  EXPECT_EQ(f.take.num_markers(), 2);
  EXPECT_FALSE(f.take.valid(1, 0));
  EXPECT_NEAR(f.take.position(1, 1).z(), 0.009, 1e-15);
}

TEST(TrcBadInput, BrokenHeaders) {
  expect_error("", 1, "empty file");
  expect_error("hello world\n", 1, "PathFileType");
  expect_error("PathFileType\t4\t(X/Y/Z)\tBTK\t\nDataRate\tCameraRate\tNumFrames\n", 3, "header values");
  expect_error("PathFileType\t4\nUnits\nmm\nFrame#\tTime\n", 2, "DataRate");
  std::string zero_rate = kHeader;
  zero_rate.replace(zero_rate.find("100\t100"), 3, "0");
  expect_error(zero_rate, 3, "DataRate");
  std::string furlongs = kHeader;
  furlongs.replace(furlongs.find("\tmm\t"), 4, "\tfurlong\t");
  expect_error(furlongs, 3, "'furlong'");
}

TEST(TrcBadInput, BrokenRows) {
  expect_error(kHeader + "1\t0\t1\t2\tabc\t4\t5\t6\n", 7, "column 5 (Z of marker 'A')");
  expect_error(kHeader + "1\t0\t1\t2\t3\t4\t5\t6\nx\t0.01\n", 8, "Frame#");
  expect_error(kHeader + "1\t0\t1\t2\t3\t4\t5\t6\n2\n", 8, "Time");
  expect_error(kHeader + "1\t0\t1\t2\n2\t0.01\t1\t2\t3\n", 7, "only 2 of X, Y, Z");
  expect_error(kHeader + "1\t0\t1\t2\t3\t4\tinf\t6\n", 7, "out of range");
  expect_error(kHeader + "1\t0\t1\t2\t3\t4\t1e400\t6\n", 7, "expected a number");
  expect_error(kHeader + "1.5\t0\t1\t2\t3\n", 7, "frame number");
  expect_error(kHeader + "99999999999\t0\t1\t2\t3\n", 7, "out of range");
}

TEST(TrcBadInput, TruncatedLastRowIsDroppedWithWarning) {
  Diagnostics diag;
  const TrcFile f = parse(kHeader + "1\t0\t1\t2\t3\t4\t5\t6\n2\t0.01\t1\t2\t3\t4\t5", "mem", &diag);
  EXPECT_EQ(f.take.num_frames(), 1);
  const auto w = std::find_if(diag.warnings.begin(), diag.warnings.end(), [](const Warning& x) {
    return x.message.find("truncated") != std::string::npos;
  });
  ASSERT_NE(w, diag.warnings.end());
  EXPECT_EQ(w->where.value, 8);
  EXPECT_EQ(w->kind, WarningKind::kTruncated);
  EXPECT_TRUE(diag.truncated());
  // A complete last row without a line end is kept.
  const TrcFile g = parse(kHeader + "1\t0\t1\t2\t3\t4\t5\t6\n2\t0.01\t1\t2\t3\t4\t5\t6", "mem", nullptr);
  EXPECT_EQ(g.take.num_frames(), 2);
}

TEST(TrcBadInput, HugeHeaderCountsDoNotAllocate) {
  std::string text = kHeader;
  text.replace(text.find("100\t100\t2\t2"), 11, "100\t100\t2000000000\t900000000");
  Diagnostics diag;
  const TrcFile f = parse(text + "1\t0\t1\t2\t3\n", "mem", &diag);
  EXPECT_EQ(f.take.num_frames(), 1);
  EXPECT_EQ(f.take.num_markers(), 2);
  EXPECT_EQ(*f.num_frames, 2000000000);
  EXPECT_EQ(diag.warnings.size(), 2u);  // NumFrames and NumMarkers
}

TEST(TrcBadInput, OneEnormousRowIsRefused) {
  // 3000 short rows and one row of 300k cells would need 3001 x 100k samples from ~620 KB.
  std::string text = kHeader;
  for (int i = 1; i <= 3000; ++i) text += std::to_string(i) + "\t0\n";
  text += "3001\t0";
  for (int i = 0; i < 300000; ++i) text += "\t1";
  text += "\n";
  expect_error(text, 4, "far more data");
}

TEST(TrcBadInput, TooManyColumnsMakeUnlabelledMarkers) {
  Diagnostics diag;
  const TrcFile f = parse(kHeader + "1\t0\t1\t2\t3\t4\t5\t6\t7\t8\t9\n", "mem", &diag);
  EXPECT_EQ(f.take.num_markers(), 3);
  EXPECT_EQ(f.take.labels[2], "Marker3");
  EXPECT_NEAR(f.take.position(0, 2).x(), 0.007, 1e-15);
  EXPECT_FALSE(diag.empty());
}

TEST(TrcBadInput, OddButReadable) {
  // Space-separated, no Units (mm assumed), NaN gaps, frames that jump.
  const std::string text =
      "PathFileType 4 (X/Y/Z) spaced.trc\nDataRate NumFrames NumMarkers\n50 3 2\n"
      "Frame# Time P Q\nX1 Y1 Z1 X2 Y2 Z2\n"
      "10 0 1 2 3 NaN NaN NaN\n11 0.02 4 5 6 7 8 9\n13 0.06 +1e3 -2 .5\n";
  Diagnostics diag;
  const TrcFile f = parse(text, "mem", &diag);
  EXPECT_EQ(f.take.labels, (std::vector<std::string>{"P", "Q"}));
  EXPECT_EQ(f.take.first_frame, 10);
  EXPECT_FALSE(f.take.valid(0, 1));
  EXPECT_FALSE(f.take.valid(2, 1));
  EXPECT_NEAR(f.take.position(2, 0).x(), 1.0, 1e-15);
  EXPECT_NEAR(f.take.position(2, 0).z(), 0.0005, 1e-15);
  EXPECT_EQ(f.units, "mm");
  const auto has = [&](const char* s) {
    return std::any_of(diag.warnings.begin(), diag.warnings.end(),
                       [&](const Warning& w) { return w.message.find(s) != std::string::npos; });
  };
  EXPECT_TRUE(has("no Units"));
  EXPECT_TRUE(has("count up by one"));
  // Old-Mac CR-only line ends read the same.
  std::string cr = text;
  std::replace(cr.begin(), cr.end(), '\n', '\r');
  EXPECT_EQ(parse(cr, "mem", nullptr).take.valid_mask(), f.take.valid_mask());
}

}  // namespace
}  // namespace kinrepair::trc
