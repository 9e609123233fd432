// Processor types and storage: the same trial written as Intel/DEC/SGI x integer/float must
// read the same; VAX F-float decoding; header and EVENT group events.
#include <cmath>
#include <cstring>

#include <gtest/gtest.h>

#include "io/c3d_binary.h"
#include "kinrepair/core/file_io.h"
#include "kinrepair/io/c3d.h"
#include "test_support.h"

namespace kinrepair::c3d {
namespace {

using kinrepair::testing::data_file;

TEST(C3dVax, FloatDecodingMatchesHandValues) {
  // VAX F-float 1.0: first word 0x4080 (sign 0, exponent 129, fraction .1000...), second 0.
  EXPECT_EQ(detail::vax_bits_to_float(0x40800000u), 1.0f);
  EXPECT_EQ(detail::vax_bits_to_float(0xC0800000u), -1.0f);
  // 0.5: exponent 128.  3.0: exponent 130, fraction .11 -> 0x4140.
  EXPECT_EQ(detail::vax_bits_to_float(0x40000000u), 0.5f);
  EXPECT_EQ(detail::vax_bits_to_float(0x41400000u), 3.0f);
  EXPECT_EQ(detail::vax_bits_to_float(0u), 0.0f);
  // Exponent 1 (smallest VAX number 2^-128 * 1.0) is an IEEE denormal: still exact.
  EXPECT_EQ(detail::vax_bits_to_float(0x00800000u), std::ldexp(1.0f, -128));
  // Largest VAX number (exponent 255) is finite: 2^126 * (2 - 2^-23).
  EXPECT_EQ(detail::vax_bits_to_float(0x7FFFFFFFu), std::ldexp(2.0f - std::ldexp(1.0f, -23), 126));
  // Bytes as they lie in a DEC file: words swapped and little-endian.
  const unsigned char one[4] = {0x80, 0x40, 0x00, 0x00};
  EXPECT_EQ(detail::Decoder{Processor::kDec}.f32(one), 1.0f);
  const unsigned char be_one[4] = {0x3F, 0x80, 0x00, 0x00};
  EXPECT_EQ(detail::Decoder{Processor::kSgi}.f32(be_one), 1.0f);
}

// Two readings of the same trial agree: same sizes, labels, validity, camera masks, analog;
// coordinates within `tolerance` (file units).
void expect_same_trial(const C3dFile& a, const C3dFile& b, double tolerance, const std::string& what) {
  SCOPED_TRACE(what);
  ASSERT_EQ(a.points.frames, b.points.frames);
  ASSERT_EQ(a.points.points, b.points.points);
  EXPECT_EQ(a.point_labels(), b.point_labels());
  EXPECT_EQ(a.first_frame, b.first_frame);
  EXPECT_FLOAT_EQ(static_cast<float>(a.point_rate), static_cast<float>(b.point_rate));
  EXPECT_FLOAT_EQ(std::abs(a.point_scale), std::abs(b.point_scale));
  double worst = 0.0;
  long mismatched_validity = 0, mismatched_residual = 0, mismatched_cameras = 0;
  for (int f = 0; f < a.points.frames; ++f) {
    for (int p = 0; p < a.points.points; ++p) {
      if (a.points.valid(f, p) != b.points.valid(f, p)) ++mismatched_validity;
      if (!a.points.valid(f, p) || !b.points.valid(f, p)) continue;
      const std::size_t i = a.points.index(f, p);
      if (a.points.cameras[i] != b.points.cameras[i]) ++mismatched_cameras;
      if (std::abs(a.points.residual[i] - b.points.residual[i]) > 1e-5) ++mismatched_residual;
      for (int k = 0; k < 3; ++k) {
        worst = std::max(
            worst, std::abs(static_cast<double>(a.points.position(f, p)[k]) - b.points.position(f, p)[k]));
      }
    }
  }
  EXPECT_EQ(mismatched_validity, 0);
  EXPECT_EQ(mismatched_cameras, 0);
  EXPECT_EQ(mismatched_residual, 0);
  EXPECT_LE(worst, tolerance);
  ASSERT_EQ(a.analog.channels, b.analog.channels);
  ASSERT_EQ(a.analog.samples_per_frame, b.analog.samples_per_frame);
  ASSERT_EQ(a.analog.values.size(), b.analog.values.size());
  double analog_worst = 0.0;
  for (std::size_t i = 0; i < a.analog.values.size(); ++i) {
    analog_worst = std::max(analog_worst, std::abs(a.analog.values[i] - b.analog.values[i]));
  }
  EXPECT_LE(analog_worst, 1e-9);
  EXPECT_EQ(a.analog_labels(), b.analog_labels());
  // Header events.
  ASSERT_EQ(a.header.events.size(), b.header.events.size());
  for (std::size_t i = 0; i < a.header.events.size(); ++i) {
    EXPECT_EQ(a.header.events[i].label, b.header.events[i].label);
    EXPECT_FLOAT_EQ(static_cast<float>(a.header.events[i].time), static_cast<float>(b.header.events[i].time));
  }
  // Every group and parameter, value by value (the SGI writer of sample02 orders them differently).
  ASSERT_EQ(a.groups.size(), b.groups.size());
  for (std::size_t g = 0; g < a.groups.size(); ++g) {
    ASSERT_EQ(a.groups[g].name, b.groups[g].name);
    ASSERT_EQ(a.groups[g].parameters.size(), b.groups[g].parameters.size()) << a.groups[g].name;
    for (std::size_t k = 0; k < a.groups[g].parameters.size(); ++k) {
      const auto& pa = a.groups[g].parameters[k];
      const Parameter* found = b.groups[g].find(pa.name);
      ASSERT_TRUE(found) << a.groups[g].name << ":" << pa.name;
      const auto& pb = *found;
      EXPECT_EQ(pa.type, pb.type) << pa.name;
      EXPECT_EQ(pa.dimensions, pb.dimensions) << pa.name;
      if (pa.name == "SCALE" && a.groups[g].name == "POINT") continue;  // sign differs (int/float)
      if (pa.type == ParameterType::kFloat) {
        for (std::size_t i = 0; i < pa.size() && i < pb.size(); ++i) {
          EXPECT_FLOAT_EQ(pa.as_float(i), pb.as_float(i))
              << a.groups[g].name << ":" << pa.name << "[" << i << "]";
        }
      } else {
        EXPECT_EQ(pa.data, pb.data) << a.groups[g].name << ":" << pa.name;
      }
    }
  }
}

TEST(C3dVariants, Sample01IntelDecSgiIntegerFloatAgree) {
  KINREPAIR_REQUIRE_DATA();
  const std::string dir = "c3d/btk/c3d.org/sample01/";
  const C3dFile pi = read(data_file(dir + "Eb015pi.c3d"));
  const C3dFile vi = read(data_file(dir + "Eb015vi.c3d"));
  const C3dFile si = read(data_file(dir + "Eb015si.c3d"));
  const C3dFile pr = read(data_file(dir + "Eb015pr.c3d"));
  const C3dFile vr = read(data_file(dir + "Eb015vr.c3d"));
  const C3dFile sr = read(data_file(dir + "Eb015sr.c3d"));
  EXPECT_EQ(pi.processor, Processor::kIntel);
  EXPECT_EQ(vi.processor, Processor::kDec);
  EXPECT_EQ(si.processor, Processor::kSgi);
  EXPECT_EQ(pi.storage, Storage::kInteger);
  EXPECT_EQ(sr.storage, Storage::kFloat);
  // Same storage: identical numbers whatever the processor.
  expect_same_trial(pi, vi, 0.0, "pi/vi");
  expect_same_trial(pi, si, 0.0, "pi/si");
  expect_same_trial(pr, vr, 0.0, "pr/vr");
  expect_same_trial(pr, sr, 0.0, "pr/sr");
  // Integer against float: within half a scale step (0.0833 mm) plus float rounding.
  const double step = std::abs(pi.point_scale);
  expect_same_trial(pi, pr, 0.5 * step + 1e-3, "pi/pr");
  expect_same_trial(vi, sr, 0.5 * step + 1e-3, "vi/sr");
  // Hand-checked header facts: 26 points, 450 frames at 50 Hz, 3 header events.
  EXPECT_EQ(pi.points.points, 26);
  EXPECT_EQ(pi.points.frames, 450);
  EXPECT_EQ(pi.header.events.size(), 3u);
}

TEST(C3dVariants, Sample02PcDecSgiIntegerRealAgree) {
  KINREPAIR_REQUIRE_DATA();
  const std::string dir = "c3d/btk/c3d.org/sample02/";
  const C3dFile pc_int = read(data_file(dir + "pc_int.c3d"));
  const C3dFile dec_int = read(data_file(dir + "DEC_INT.C3D"));
  const C3dFile sgi_int = read(data_file(dir + "sgi_int.c3d"));
  const C3dFile pc_real = read(data_file(dir + "pc_real.c3d"));
  const C3dFile dec_real = read(data_file(dir + "Dec_real.c3d"));
  const C3dFile sgi_real = read(data_file(dir + "sgi_real.c3d"));
  expect_same_trial(pc_int, sgi_int, 0.0, "pc_int/sgi_int");
  expect_same_trial(pc_real, dec_real, 0.0, "pc_real/dec_real");
  expect_same_trial(pc_real, sgi_real, 0.0, "pc_real/sgi_real");
  // The writer of sample02 truncated rather than rounded: integers within one scale step.
  const double step = std::abs(pc_int.point_scale);
  expect_same_trial(pc_int, pc_real, step + 1e-3, "pc_int/pc_real");
  expect_same_trial(sgi_int, dec_real, step + 1e-3, "sgi_int/dec_real");
  // DEC_INT.C3D was written by another program: one header event fewer (8 vs 9) and the
  // integer values differ from pc_int by at most one scale step. Points and analog still agree.
  ASSERT_EQ(dec_int.points.frames, pc_int.points.frames);
  double worst = 0.0;
  for (std::size_t i = 0; i < dec_int.points.xyz.size(); ++i) {
    if (dec_int.points.residual[i / 3] < 0 || pc_int.points.residual[i / 3] < 0) continue;
    worst = std::max(worst, std::abs(static_cast<double>(dec_int.points.xyz[i]) - pc_int.points.xyz[i]));
  }
  EXPECT_LE(worst, step + 1e-3);
  EXPECT_EQ(dec_int.header.events.size(), 8u);
  EXPECT_EQ(pc_int.header.events.size(), 9u);
}

TEST(C3dEvents, HeaderEventsMatchTheRawHeaderWords) {
  KINREPAIR_REQUIRE_DATA();
  const auto path = data_file("c3d/btk/c3d.org/sample01/Eb015pi.c3d");
  const std::string bytes = read_file(path);
  const C3dFile f = parse(bytes, path.string());
  ASSERT_TRUE(f.header.events_key);
  ASSERT_EQ(f.header.events.size(), 3u);
  for (std::size_t i = 0; i < 3; ++i) {
    float t;
    std::memcpy(&t, bytes.data() + 304 + 4 * i, 4);  // Intel file on a little-endian host
    EXPECT_EQ(f.header.events[i].time, t);
    EXPECT_EQ(f.header.events[i].label,
              std::string(bytes.data() + 396 + 4 * i, 4).substr(0, f.header.events[i].label.size()));
    EXPECT_GE(f.header.events[i].time, 0.0);
    EXPECT_LE(f.header.events[i].time, 450 / 50.0);
    EXPECT_TRUE(f.header.events[i].from_header);
  }
  // The events list starts with the header events.
  ASSERT_GE(f.events.size(), 3u);
  EXPECT_EQ(f.events[0].label, f.header.events[0].label);
}

TEST(C3dEvents, EventGroupTimesAreMinutesAndSeconds) {
  KINREPAIR_REQUIRE_DATA();
  const C3dFile f = read(data_file("c3d/btk/others/FunctionalWalk.c3d"));
  const Parameter* used = f.find("EVENT", "USED");
  const Parameter* times = f.find("EVENT", "TIMES");
  ASSERT_TRUE(used && times);
  // Vicon writes TIMES flat ([22] for 11 events): minutes, seconds pairs in either case.
  const std::size_t n = used->as_uint();
  ASSERT_EQ(n, 11u);
  ASSERT_EQ(times->size(), 2 * n);
  ASSERT_EQ(f.events.size(), f.header.events.size() + n);
  const double start = (f.first_frame - 1) / f.point_rate;
  const double end = (f.first_frame - 1 + f.points.frames) / f.point_rate;
  for (std::size_t i = 0; i < n; ++i) {
    const Event& e = f.events[f.header.events.size() + i];
    EXPECT_DOUBLE_EQ(e.time, times->as_number(2 * i) * 60.0 + times->as_number(2 * i + 1));
    // Every event lies inside the trial and has a side.
    EXPECT_GE(e.time, start - 0.01) << e.label;
    EXPECT_LE(e.time, end + 0.01) << e.label;
    EXPECT_TRUE(e.context == "Left" || e.context == "Right" || e.context == "General") << e.context;
    EXPECT_FALSE(e.label.empty());
  }
}

}  // namespace
}  // namespace kinrepair::c3d
