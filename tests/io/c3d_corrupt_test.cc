// Broken input: truncation at every length, random corruption, lying counts, and the broken
// sample files. Each either reads (with warnings) or throws FileError; never anything else.
#include <algorithm>
#include <cmath>
#include <cstring>
#include <random>

#include <gtest/gtest.h>

#include "kinrepair/core/file_io.h"
#include "kinrepair/io/c3d.h"
#include "test_support.h"

namespace kinrepair::c3d {
namespace {

using kinrepair::testing::data_file;

// Parses; on success also serializes and re-parses (as the fuzzer does). Returns whether it read.
bool parse_or_file_error(const std::string& bytes, const std::string& what) {
  try {
    Diagnostics diag;
    const C3dFile f = parse(bytes, "corrupt.c3d", &diag);
    const C3dFile again = parse(serialize(f), "rewritten.c3d");
    EXPECT_EQ(again.points.frames, f.points.frames) << what;
    EXPECT_EQ(again.points.points, f.points.points) << what;
    return true;
  } catch (const FileError& e) {
    EXPECT_EQ(std::string(e.what()).rfind("corrupt.c3d: ", 0), 0u) << what << ": " << e.what();
    return false;
  } catch (const std::exception& e) {
    ADD_FAILURE() << what << ": unexpected exception " << e.what();
    return false;
  }
}

TEST(C3dCorrupt, EveryPrefixOfASmallFileParsesOrThrowsFileError) {
  KINREPAIR_REQUIRE_DATA();
  const std::string bytes = read_file(data_file("c3d/btk/others/MyCube.c3d"));
  ASSERT_EQ(bytes.size(), 1760u);
  int read_ok = 0;
  for (std::size_t n = 0; n <= bytes.size(); ++n)
    read_ok += parse_or_file_error(bytes.substr(0, n), "prefix " + std::to_string(n));
  // The single frame (14 points x 16 bytes) starts at byte 1536 and ends at 1760.
  EXPECT_EQ(read_ok, 1);
}

TEST(C3dCorrupt, PrefixesOfLargerFilesReadTheWholeFramesThere) {
  KINREPAIR_REQUIRE_DATA();
  for (const char* name : {"c3d/btk/c3d.org/sample01/Eb015vr.c3d", "c3d/btk/c3d.org/sample01/Eb015si.c3d",
                           "c3d/btk/others/badParameterOffset.c3d"}) {
    const std::string bytes = read_file(data_file(name));
    const C3dFile full = parse(bytes, name);
    const std::size_t data = (full.header.data_start - 1) * 512;
    const std::size_t word = full.storage == Storage::kFloat ? 4 : 2;
    const std::size_t frame =
        (4 * full.points.points + full.analog.channels * full.analog.samples_per_frame) * word;
    const std::size_t step = bytes.size() / 120 + 1;  // about 120 cuts per file
    for (std::size_t n = 0; n < bytes.size(); n += step) {
      const bool ok =
          parse_or_file_error(bytes.substr(0, n), std::string(name) + " prefix " + std::to_string(n));
      if (n >= data + frame) {
        EXPECT_TRUE(ok) << name << " " << n;
        Diagnostics diag;
        const C3dFile f = parse(bytes.substr(0, n), "cut.c3d", &diag);
        EXPECT_EQ(static_cast<std::size_t>(f.points.frames),
                  std::min<std::size_t>((n - data) / frame, full.points.frames));
        bool warned = false;
        for (const auto& w : diag.warnings) warned |= w.message.find("truncated") != std::string::npos;
        EXPECT_TRUE(warned || f.points.frames == full.points.frames);
        // The kind says so too: the repair refuses a take by it, not by the message's words.
        EXPECT_EQ(diag.truncated(), f.points.frames < full.points.frames) << name << " " << n;
      }
    }
  }
}

TEST(C3dCorrupt, RandomByteDamageNeverCrashes) {
  KINREPAIR_REQUIRE_DATA();
  std::mt19937 rng(12345);
  const std::string files[] = {read_file(data_file("c3d/btk/others/MyCube.c3d")),
                               read_file(data_file("c3d/btk/c3d.org/sample02/DEC_INT.C3D")),
                               read_file(data_file("c3d/btk/c3d.org/sample02/sgi_real.c3d"))};
  for (int iter = 0; iter < 1500; ++iter) {
    std::string bytes = files[iter % 3];
    // Damage the header and parameter blocks, where the structure lives.
    const std::size_t span = std::min<std::size_t>(bytes.size(), 6144);
    const int flips = 1 + static_cast<int>(rng() % 8);
    for (int k = 0; k < flips; ++k) bytes[rng() % span] = static_cast<char>(rng() & 0xFF);
    parse_or_file_error(bytes, "mutation " + std::to_string(iter));
  }
}

// A 1 KiB file whose header claims 65535 points x 65535 frames (1 GB of data) and has an empty
// parameter section.
std::string lying_header() {
  std::string b(1024, '\0');
  auto w16 = [&](std::size_t word, std::uint16_t v) {
    b[2 * (word - 1)] = static_cast<char>(v & 0xFF);
    b[2 * (word - 1) + 1] = static_cast<char>(v >> 8);
  };
  b[0] = 2;
  b[1] = 0x50;
  w16(2, 65535);
  w16(4, 1);
  w16(5, 65535);
  const float scale = -1.0f, rate = 100.0f;
  std::memcpy(&b[12], &scale, 4);
  std::memcpy(&b[20], &rate, 4);
  w16(9, 3);
  b[512 + 1] = 0x50;
  b[512 + 2] = 0;  // no parameter blocks
  b[512 + 3] = 84;
  return b;
}

TEST(C3dCorrupt, LyingCountsGiveAFileErrorNotAnAllocation) {
  std::string b = lying_header();
  try {
    parse(b, "liar.c3d");
    FAIL() << "parsed";
  } catch (const FileError& e) {
    EXPECT_EQ(e.where().kind, FileLocation::Kind::kByte);
    EXPECT_NE(std::string(e.what()).find("frame"), std::string::npos) << e.what();
  }
  // Analog count lying instead: 65535 analog values per frame of 1 sample.
  std::string a = lying_header();
  a[2] = 0;
  a[3] = 0;  // 0 points
  a[4] = static_cast<char>(0xFF);
  a[5] = static_cast<char>(0xFF);
  a[18] = 1;  // word 10: 1 sample per frame
  EXPECT_THROW(parse(a, "liar.c3d"), FileError);
  // Data start past the end of the file.
  std::string d = lying_header();
  d[16] = static_cast<char>(0xF0);
  EXPECT_THROW(parse(d, "liar.c3d"), FileError);
}

TEST(C3dCorrupt, NotAC3dFileOrEmpty) {
  EXPECT_THROW(parse("", "empty.c3d"), FileError);
  try {
    parse(std::string(600, 'x'), "text.c3d");
    FAIL();
  } catch (const FileError& e) {
    EXPECT_NE(std::string(e.what()).find("0x50"), std::string::npos) << e.what();
    EXPECT_EQ(e.where().value, 1);
  }
  std::string bad_proc = lying_header();
  bad_proc[512 + 3] = 99;
  try {
    parse(bad_proc, "proc.c3d");
    FAIL();
  } catch (const FileError& e) {
    EXPECT_EQ(e.where().value, 515);
    EXPECT_NE(std::string(e.what()).find("processor"), std::string::npos);
  }
  KINREPAIR_REQUIRE_DATA();
  try {
    read(data_file("c3d/btk/others/Empty.c3d"));
    FAIL();
  } catch (const FileError& e) {
    EXPECT_NE(std::string(e.what()).find("Empty.c3d: byte 0: file is empty"), std::string::npos) << e.what();
  }
}

bool has_warning(const Diagnostics& d, const std::string& text) {
  for (const auto& w : d.warnings)
    if (w.message.find(text) != std::string::npos) return true;
  return false;
}

TEST(C3dCorrupt, BrokenSampleFilesAreReadWithWarnings) {
  KINREPAIR_REQUIRE_DATA();
  {
    // sample18: the parameter records run past the data start (block 12, byte 5632, which the
    // file size confirms: 11 x 512 + 332 frames x 1000 bytes fit, 13 x 512 + ... do not). From
    // byte 5632 on, EVENT:LABELS and the 9-byte "group" after it are point data.
    Diagnostics d;
    const C3dFile f = read(data_file("c3d/btk/c3d.org/sample18/bad_parameter_section.c3d"), &d);
    std::vector<std::string> names;
    for (const auto& g : f.groups) names.push_back(g.name);
    EXPECT_EQ(names, (std::vector<std::string>{"POINT", "ANALOG", "FORCE_PLATFORM", "EMG", "EVENT"}));
    EXPECT_TRUE(has_warning(d, "record LABELS runs into the data section (byte 5632)"));
    EXPECT_EQ(f.point_labels().size(), 45u);
    EXPECT_EQ(f.find("EVENT", "LABELS"), nullptr);
    ASSERT_TRUE(f.find("EVENT", "CONTEXTS"));
    EXPECT_EQ(f.find("EVENT", "CONTEXTS")->string_count(), 6u);
  }
  {
    // badParameterOffset: ANALOG:UNITS claims 128 bytes that are not there.
    Diagnostics d;
    const C3dFile f = read(data_file("c3d/btk/others/badParameterOffset.c3d"), &d);
    EXPECT_TRUE(has_warning(d, "parameter UNITS"));
    EXPECT_EQ(f.find("ANALOG", "UNITS"), nullptr);
    EXPECT_TRUE(f.find("ANALOG", "LABELS"));  // the records after it are read
    EXPECT_EQ(f.points.points, 41);
  }
  {
    // mocap36: POINT:LABELS has no description length byte; the next record is still found.
    Diagnostics d;
    const C3dFile f = read(data_file("c3d/btk/others/mocap36.c3d"), &d);
    EXPECT_TRUE(has_warning(d, "LABELS: no description length byte"));
    const auto labels = f.point_labels();
    ASSERT_EQ(labels.size(), 36u);
    for (const auto& l : labels) EXPECT_FALSE(l.empty());
  }
  {
    // parameterOverflow: ANALYSIS:VALUES lies past the declared parameter blocks.
    Diagnostics d;
    const C3dFile f = read(data_file("c3d/btk/others/parameterOverflow.c3d"), &d);
    EXPECT_TRUE(has_warning(d, "run past"));
    const Parameter* v = f.find("ANALYSIS", "VALUES");
    ASSERT_TRUE(v);
    EXPECT_EQ(v->size(), 32u);
  }
  {
    // sample13: POINT:DATA_START 0 (the header's block 8 is right), float ANALOG:OFFSET.
    Diagnostics d;
    const C3dFile f = read(data_file("c3d/btk/c3d.org/sample13/Dance.c3d"), &d);
    EXPECT_TRUE(has_warning(d, "POINT:DATA_START 0"));
    EXPECT_EQ(f.header.data_start, 8);
    EXPECT_EQ(f.points.frames, 499);
    ASSERT_TRUE(f.find("ANALOG", "OFFSET"));
    EXPECT_EQ(f.find("ANALOG", "OFFSET")->type, ParameterType::kFloat);
  }
  {
    // sample28 (BTS): no POINT:SCALE/RATE/DATA_START, duplicate labels.
    Diagnostics d;
    const C3dFile f = read(data_file("c3d/btk/c3d.org/sample28/standing.C3D"), &d);
    EXPECT_TRUE(has_warning(d, "POINT:SCALE missing"));
    EXPECT_TRUE(has_warning(d, "POINT:RATE missing"));
    EXPECT_TRUE(has_warning(d, "POINT:DATA_START missing"));
    EXPECT_TRUE(has_warning(d, "duplicate point labels"));
    EXPECT_DOUBLE_EQ(f.point_rate, 100.0);
    const auto labels = f.point_labels();
    EXPECT_EQ(std::count(labels.begin(), labels.end(), "r should"), 2);  // both kept
  }
  {
    // MACsample (SGI integer): POINT:SCALE 0.0215 disagrees with the header's 0.0551. The header
    // is right: with it the shoulders are about 1.46 m high and 0.40 m apart (an adult); with
    // POINT:SCALE they would be 0.57 m high and 0.16 m apart.
    Diagnostics d;
    const C3dFile f = read(data_file("c3d/btk/c3d.org/sample06/MACsample.c3d"), &d);
    EXPECT_TRUE(has_warning(d, "differs from the header scale"));
    EXPECT_FLOAT_EQ(f.point_scale, f.header.scale);
    const auto labels = f.point_labels();
    const int rsho = static_cast<int>(std::find(labels.begin(), labels.end(), "RSHO") - labels.begin());
    const int lsho = static_cast<int>(std::find(labels.begin(), labels.end(), "LSHO") - labels.begin());
    ASSERT_LT(lsho, f.points.points);
    int frame = 0;
    while (frame < f.points.frames && !(f.points.valid(frame, rsho) && f.points.valid(frame, lsho))) ++frame;
    ASSERT_LT(frame, f.points.frames);
    const float* r = f.points.position(frame, rsho);
    const float* l = f.points.position(frame, lsho);
    const double width = std::hypot(r[0] - l[0], r[1] - l[1], r[2] - l[2]);
    EXPECT_GT(width, 300.0);
    EXPECT_LT(width, 500.0);
    EXPECT_GT(r[2], 1300.0);  // Z up (Y_SCREEN +Z)
    EXPECT_LT(r[2], 1700.0);
  }
  {
    // sample20: no parameter section at all.
    Diagnostics d;
    const C3dFile f = read(data_file("c3d/btk/c3d.org/sample20/phasespace_sample.c3d"), &d);
    EXPECT_TRUE(has_warning(d, "no parameter section"));
    EXPECT_EQ(f.points.points, 40);
  }
  {
    // MotionMonitor: header word 3 holds the channel count instead of channels x samples.
    Diagnostics d;
    const C3dFile f = read(data_file("c3d/btk/c3d.org/sample24/MotionMonitorC3D.c3d"), &d);
    EXPECT_TRUE(has_warning(d, "analog layout"));
    EXPECT_EQ(f.analog.samples_per_frame, 7);
    EXPECT_DOUBLE_EQ(f.analog_rate, 980.0);  // = ANALOG:RATE
  }
}

}  // namespace
}  // namespace kinrepair::c3d
