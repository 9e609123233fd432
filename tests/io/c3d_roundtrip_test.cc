// parse -> serialize -> parse keeps everything, for every readable data file; long takes.
#include <cmath>
#include <cstring>
#include <set>

#include <gtest/gtest.h>

#include "kinrepair/core/file_io.h"
#include "kinrepair/io/c3d.h"
#include "test_support.h"

namespace kinrepair::c3d {
namespace {

namespace fs = std::filesystem;
using kinrepair::testing::data_dir;

// Parameters the writer sets from the data (docs/c3d.md "Writing").
bool written_by_us(const std::string& group, const std::string& name) {
  static const std::set<std::string> w = {"POINT:USED",
                                          "POINT:FRAMES",
                                          "POINT:SCALE",
                                          "POINT:RATE",
                                          "POINT:DATA_START",
                                          "POINT:LONG_FRAMES",
                                          "ANALOG:USED",
                                          "ANALOG:RATE",
                                          "TRIAL:ACTUAL_START_FIELD",
                                          "TRIAL:ACTUAL_END_FIELD"};
  return w.count(group + ":" + name) > 0;
}

const Group* find_group(const C3dFile& f, const std::string& name, int id) {
  for (const auto& g : f.groups)
    if (g.name == name && g.id == id) return &g;
  return nullptr;
}

void expect_same_parameter(const Parameter& a, const Parameter& b, const std::string& where) {
  EXPECT_EQ(a.name, b.name) << where;
  EXPECT_EQ(a.locked, b.locked) << where;
  EXPECT_EQ(a.description.substr(0, 255), b.description) << where;
  EXPECT_EQ(a.type, b.type) << where;
  EXPECT_EQ(a.dimensions, b.dimensions) << where;
  EXPECT_EQ(a.data, b.data) << where;  // host-order bytes: floats bit for bit
}

// b (re-read) holds everything of a (original).
void expect_round_trip(const C3dFile& a, const C3dFile& b, const std::string& file) {
  SCOPED_TRACE(file);
  EXPECT_EQ(b.processor, Processor::kIntel);
  EXPECT_EQ(b.storage, Storage::kFloat);
  // Groups: every original group with its parameters in the same order; named groups keep
  // their order. Only parameters the writer sets may be added or changed.
  std::vector<std::string> order_a, order_b;
  for (const auto& g : a.groups)
    if (!g.name.empty()) order_a.push_back(g.name + "#" + std::to_string(g.id));
  for (const auto& g : b.groups)
    if (!g.name.empty()) order_b.push_back(g.name + "#" + std::to_string(g.id));
  ASSERT_GE(order_b.size(), order_a.size());
  EXPECT_EQ(std::vector<std::string>(order_b.begin(), order_b.begin() + order_a.size()), order_a);
  for (std::size_t i = order_a.size(); i < order_b.size(); ++i) {
    EXPECT_TRUE(order_b[i].rfind("POINT#", 0) == 0 || order_b[i].rfind("ANALOG#", 0) == 0 ||
                order_b[i].rfind("TRIAL#", 0) == 0)
        << "unexpected new group " << order_b[i];
  }
  for (const auto& ga : a.groups) {
    const Group* gb = find_group(b, ga.name, ga.id);
    ASSERT_TRUE(gb) << "group " << ga.name << " lost";
    EXPECT_EQ(ga.locked, gb->locked) << ga.name;
    EXPECT_EQ(ga.description.substr(0, 255), gb->description) << ga.name;
    ASSERT_GE(gb->parameters.size(), ga.parameters.size()) << ga.name;
    for (std::size_t k = 0; k < ga.parameters.size(); ++k) {
      const auto& pa = ga.parameters[k];
      const auto& pb = gb->parameters[k];
      EXPECT_EQ(pa.name, pb.name) << ga.name << " parameter " << k;
      if (written_by_us(ga.name, pa.name)) continue;
      expect_same_parameter(pa, pb, ga.name + ":" + pa.name);
    }
    for (std::size_t k = ga.parameters.size(); k < gb->parameters.size(); ++k) {
      EXPECT_TRUE(written_by_us(ga.name, gb->parameters[k].name)) << ga.name << ":" << gb->parameters[k].name;
    }
  }
  // The parameters written by us describe the data.
  EXPECT_EQ(b.find("POINT", "USED")->as_uint(), static_cast<std::uint32_t>(a.points.points));
  EXPECT_EQ(b.find("POINT", "DATA_START")->as_int(), b.header.data_start);
  EXPECT_FLOAT_EQ(b.find("POINT", "SCALE")->as_float(), -std::abs(a.point_scale));
  EXPECT_EQ(b.find("ANALOG", "USED")->as_uint(), static_cast<std::uint32_t>(a.analog.channels));
  // Header fields and events.
  EXPECT_EQ(b.first_frame, a.first_frame);
  EXPECT_EQ(static_cast<float>(b.point_rate), static_cast<float>(a.point_rate));
  EXPECT_FLOAT_EQ(static_cast<float>(b.analog_rate), static_cast<float>(a.analog_rate));
  EXPECT_EQ(b.header.max_gap, a.header.max_gap);
  EXPECT_FLOAT_EQ(std::abs(b.point_scale), std::abs(a.point_scale));
  EXPECT_EQ(b.point_units, a.point_units);
  EXPECT_EQ(b.point_labels(), a.point_labels());
  EXPECT_EQ(b.analog_labels(), a.analog_labels());
  ASSERT_EQ(b.events.size(), a.events.size());
  for (std::size_t i = 0; i < a.events.size(); ++i) {
    EXPECT_EQ(b.events[i].label, a.events[i].label);
    EXPECT_EQ(b.events[i].context, a.events[i].context);
    EXPECT_EQ(static_cast<float>(b.events[i].time), static_cast<float>(a.events[i].time));
    EXPECT_EQ(b.events[i].displayed, a.events[i].displayed);
  }
  // Points: valid samples bit for bit (integer files were converted to float when read),
  // missing ones stay missing.
  ASSERT_EQ(b.points.frames, a.points.frames);
  ASSERT_EQ(b.points.points, a.points.points);
  long differ = 0;
  for (std::size_t i = 0; i < a.points.residual.size(); ++i) {
    const bool va = a.points.residual[i] >= 0, vb = b.points.residual[i] >= 0;
    if (va != vb) {
      ++differ;
      continue;
    }
    if (!va) continue;
    if (a.points.residual[i] != b.points.residual[i] || a.points.cameras[i] != b.points.cameras[i] ||
        std::memcmp(&a.points.xyz[3 * i], &b.points.xyz[3 * i], 12) != 0) {
      ++differ;
    }
  }
  EXPECT_EQ(differ, 0);
  // Analog: raw values exactly, hence the same scaled values.
  ASSERT_EQ(b.analog.channels, a.analog.channels);
  ASSERT_EQ(b.analog.samples_per_frame, a.analog.samples_per_frame);
  EXPECT_EQ(b.analog.raw, a.analog.raw);
  ASSERT_EQ(b.analog.values.size(), a.analog.values.size());
  for (std::size_t i = 0; i < a.analog.values.size(); ++i) {
    if (a.analog.values[i] != b.analog.values[i]) {
      ADD_FAILURE() << "analog value " << i << ": " << a.analog.values[i] << " != " << b.analog.values[i];
      break;
    }
  }
}

// A file we wrote must not need any of the reader's repairs.
void expect_clean(const Diagnostics& diag, const std::string& file) {
  for (const auto& w : diag.warnings) {
    const bool benign = w.message.find("duplicate point labels") != std::string::npos ||
                        w.message.find("ANALOG:OFFSET has") != std::string::npos ||
                        w.message.find("ANALOG:SCALE has") != std::string::npos ||
                        w.message.find("ANALOG:GEN_SCALE missing") != std::string::npos ||
                        w.message.find("POINT:UNITS missing") != std::string::npos ||
                        w.message.find("has no group record") != std::string::npos;  // kept verbatim
    EXPECT_TRUE(benign) << file << ": written file warns: " << w.message;
  }
}

TEST(C3dRoundTrip, EveryReadableDataFileSurvivesSerializeAndParse) {
  KINREPAIR_REQUIRE_DATA();
  int files = 0;
  for (const auto& e : fs::recursive_directory_iterator(data_dir())) {
    std::string ext = e.path().extension().string();
    for (auto& ch : ext) ch = static_cast<char>(std::tolower(static_cast<unsigned char>(ch)));
    if (!e.is_regular_file() || ext != ".c3d" || e.file_size() == 0) continue;
    const std::string name = fs::relative(e.path(), data_dir()).generic_string();
    const C3dFile a = read(e.path());
    const std::string bytes = serialize(a);
    EXPECT_EQ(bytes.size() % 512, 0u) << name;
    Diagnostics diag;
    const C3dFile b = parse(bytes, name + " (rewritten)", &diag);
    expect_round_trip(a, b, name);
    expect_clean(diag, name);
    // Writing what we read back gives the same bytes.
    EXPECT_TRUE(serialize(b) == bytes) << name << ": second write differs";
    ++files;
  }
  EXPECT_GE(files, 70);
}

TEST(C3dRoundTrip, WriteGoesThroughAFileAndRefusesToOverwriteItsInput) {
  KINREPAIR_REQUIRE_DATA();
  kinrepair::testing::TempDir dir;
  const auto in = kinrepair::testing::data_file("c3d/btk/others/MyCube.c3d");
  const C3dFile a = read(in);
  write(dir / "cube.c3d", a, {in});
  const C3dFile b = read(dir / "cube.c3d");
  expect_round_trip(a, b, "MyCube.c3d");
  // Overwriting the input file is refused.
  EXPECT_THROW(write(dir / "cube.c3d", b, {dir / "cube.c3d"}), FileError);
}

// A take longer than 65535 frames: header words saturate, FRAMES is a float, LONG_FRAMES and
// the TRIAL fields carry the count.
C3dFile long_take(int frames) {
  MarkerTake take(frames, 2);
  take.labels = {"A", "B"};
  take.rate = 1000.0;
  take.first_frame = 1;
  take.source_units = "mm";
  for (int f = 0; f < frames; ++f) {
    take.set(f, 0, Eigen::Vector3d(f * 1e-3, 0.5, 1.0));
    if (f % 7 != 0) take.set(f, 1, Eigen::Vector3d(-1.0, f * 1e-4, 0.25));
  }
  return from_marker_take(take);
}

// Byte offset of the data of parameter GROUP:NAME in an Intel file written by serialize().
std::size_t parameter_data_offset(const std::string& bytes, const C3dFile& f, const std::string& group,
                                  const std::string& name, std::size_t* name_at = nullptr) {
  const Group* g = f.find_group(group);
  std::size_t pos = 512 + 4;
  for (;;) {
    const int len = std::abs(static_cast<int>(static_cast<std::int8_t>(bytes[pos])));
    const int id = static_cast<std::int8_t>(bytes[pos + 1]);
    if (len == 0) return 0;
    std::uint16_t off;
    std::memcpy(&off, &bytes[pos + 2 + len], 2);
    if (id == g->id && bytes.compare(pos + 2, len, name) == 0 &&
        static_cast<std::size_t>(len) == name.size()) {
      if (name_at) *name_at = pos + 2;
      const std::size_t body = pos + 2 + len + 2;
      return body + 2 + static_cast<unsigned char>(bytes[body + 1]);
    }
    if (off == 0) return 0;
    pos += 2 + len + off;
  }
}

TEST(C3dLongTake, MoreThan65535FramesRoundTrip) {
  const int frames = 70001;
  const C3dFile a = long_take(frames);
  const std::string bytes = serialize(a);
  Diagnostics diag;
  const C3dFile b = parse(bytes, "long.c3d", &diag);
  EXPECT_TRUE(diag.empty()) << diag.warnings.front().message;
  ASSERT_EQ(b.points.frames, frames);
  EXPECT_EQ(b.header.last_frame, 65535);  // saturated
  EXPECT_EQ(b.find("POINT", "FRAMES")->type, ParameterType::kFloat);
  EXPECT_EQ(b.find("POINT", "LONG_FRAMES")->as_uint(), static_cast<std::uint32_t>(frames));
  const Parameter* end = b.find("TRIAL", "ACTUAL_END_FIELD");
  ASSERT_TRUE(end);
  EXPECT_EQ(end->as_uint(0) + 65536u * end->as_uint(1), static_cast<std::uint32_t>(frames));
  EXPECT_FLOAT_EQ(b.points.position(frames - 1, 0)[0], (frames - 1) * 1.0f);  // mm
  EXPECT_FALSE(b.points.valid(70000, 1));                                     // 70000 % 7 == 0
  EXPECT_TRUE(b.points.valid(69999, 1));
}

TEST(C3dLongTake, EachLongFrameCountSourceIsReadAlone) {
  const int frames = 70001;
  const C3dFile a = long_take(frames);
  const std::string bytes = serialize(a);
  std::size_t long_name = 0, end_name = 0, frames_name = 0;
  ASSERT_NE(parameter_data_offset(bytes, a, "POINT", "LONG_FRAMES", &long_name), 0u);
  ASSERT_NE(parameter_data_offset(bytes, a, "TRIAL", "ACTUAL_END_FIELD", &end_name), 0u);
  const std::size_t frames_data = parameter_data_offset(bytes, a, "POINT", "FRAMES", &frames_name);
  ASSERT_NE(frames_data, 0u);
  // Only the TRIAL fields (Vicon): LONG_FRAMES renamed away, FRAMES an int16 that wrapped.
  {
    std::string v = bytes;
    v[long_name] = 'X';
    const std::size_t type_at = frames_name + 6 + 2;  // name, offset -> type byte
    ASSERT_EQ(static_cast<int>(static_cast<std::int8_t>(v[type_at])), 4);
    v[frames_name] = 'X';  // FRAMES gone too
    EXPECT_EQ(parse(v, "trial.c3d").points.frames, frames);
  }
  // Only FRAMES as a float.
  {
    std::string v = bytes;
    v[long_name] = 'X';
    v[end_name] = 'X';
    EXPECT_EQ(parse(v, "float-frames.c3d").points.frames, frames);
  }
  // Only LONG_FRAMES.
  {
    std::string v = bytes;
    v[end_name] = 'X';
    v[frames_name] = 'X';
    EXPECT_EQ(parse(v, "long-frames.c3d").points.frames, frames);
  }
  // Nothing but the saturated header: the frames it can count (first 1 to last 65535).
  {
    std::string v = bytes;
    v[long_name] = 'X';
    v[end_name] = 'X';
    v[frames_name] = 'X';
    EXPECT_EQ(parse(v, "header-only.c3d").points.frames, 65535);
  }
}

// Word 4 values the encoding would not reproduce (Vicon's -32748 for a missing sample, a float
// residual) are written back as stored while the sample is unchanged, and re-encoded once it is.
TEST(C3dRoundTrip, KeepsTheStoredResidualWordOfUnchangedSamples) {
  MarkerTake t(3, 2);
  t.labels = {"A", "B"};
  t.rate = 100;
  t.source_units = "mm";
  for (int f = 0; f < 3; ++f) t.set(f, 0, Eigen::Vector3d(0.1, 0.2, 0.3)), t.set(f, 1, Eigen::Vector3d(0.4, 0.5, 0.6));
  std::string bytes = serialize(from_marker_take(t));
  auto word4_at = [&](const std::string& b, int f, int p) {
    const std::size_t start = (static_cast<unsigned char>(b[16]) | (static_cast<unsigned char>(b[17]) << 8)) - 1;
    return 512 * start + 16 * (2 * static_cast<std::size_t>(f) + p) + 12;  // no analog: 2 points per frame
  };
  const float odd_missing = -32748.0f, odd_residual = 3.6f;
  std::memcpy(&bytes[word4_at(bytes, 0, 0)], &odd_missing, 4);
  std::memcpy(&bytes[word4_at(bytes, 1, 1)], &odd_residual, 4);
  C3dFile file = parse(bytes, "odd.c3d");
  EXPECT_FALSE(file.points.valid(0, 0));
  EXPECT_TRUE(file.points.valid(1, 1));
  const std::string again = serialize(file);
  float w = 0;
  std::memcpy(&w, &again[word4_at(again, 0, 0)], 4);
  EXPECT_EQ(w, odd_missing);
  std::memcpy(&w, &again[word4_at(again, 1, 1)], 4);
  EXPECT_EQ(w, odd_residual);
  // Changed samples get the encoding: a filled one residual 0, a removed one -1.
  MarkerTake changed = to_marker_take(file);
  changed.set(0, 0, Eigen::Vector3d(0.1, 0.2, 0.3));
  changed.set_valid(1, 1, false);
  replace_points(file, changed);
  const std::string out = serialize(file);
  std::memcpy(&w, &out[word4_at(out, 0, 0)], 4);
  EXPECT_EQ(w, 0.0f);
  std::memcpy(&w, &out[word4_at(out, 1, 1)], 4);
  EXPECT_EQ(w, -1.0f);
}

// replace_points writes only the samples the take changes: a missing sample with coordinates left in
// it and an odd residual word (as some systems write gaps), and valid samples at the file's own
// positions, keep their 16 bytes; the header words stay the input's.
TEST(C3dRoundTrip, ReplacePointsLeavesSamplesItDoesNotWriteByteIdentical) {
  MarkerTake t(3, 2);
  t.labels = {"A", "B"};
  t.rate = 100;
  t.source_units = "mm";
  for (int f = 0; f < 3; ++f) t.set(f, 0, Eigen::Vector3d(0.1, 0.2, 0.3)), t.set(f, 1, Eigen::Vector3d(0.4, 0.5, 0.6));
  std::string bytes = serialize(from_marker_take(t));
  const std::size_t data = 512 * ((static_cast<unsigned char>(bytes[16]) | (static_cast<unsigned char>(bytes[17]) << 8)) - 1);
  auto sample_at = [&](int f, int p) { return data + 16 * (2 * static_cast<std::size_t>(f) + p); };
  const float gap[4] = {7.5f, -3.25f, 1e6f, -32748.0f}, odd = 3.6f;
  std::memcpy(&bytes[sample_at(0, 0)], gap, 16);
  std::memcpy(&bytes[sample_at(2, 1) + 12], &odd, 4);
  C3dFile file = parse(bytes, "odd.c3d");
  ASSERT_FALSE(file.points.valid(0, 0));
  MarkerTake same = to_marker_take(file);
  replace_points(file, same);
  const std::string out = serialize(file);
  ASSERT_EQ(out.size(), bytes.size());
  EXPECT_EQ(out.compare(0, 512, bytes, 0, 512), 0);  // header
  for (int f = 0; f < 3; ++f)
    for (int p = 0; p < 2; ++p) EXPECT_EQ(out.compare(sample_at(f, p), 16, bytes, sample_at(f, p), 16), 0) << f << " " << p;
  // A written sample changes, nothing else does.
  same.set(1, 1, Eigen::Vector3d(0.01, 0.02, 0.03));
  replace_points(file, same);
  const std::string again = serialize(file);
  for (int f = 0; f < 3; ++f)
    for (int p = 0; p < 2; ++p)
      EXPECT_EQ(again.compare(sample_at(f, p), 16, bytes, sample_at(f, p), 16) == 0, !(f == 1 && p == 1)) << f << " " << p;
}

}  // namespace
}  // namespace kinrepair::c3d
