#include "report/encoding.h"

#include <cmath>
#include <random>

#include <gtest/gtest.h>

#include "kinrepair/core/error.h"

namespace kinrepair::report {
namespace {

TEST(ReportEncoding, RunLengthsStartWithZeros) {
  EXPECT_EQ(run_lengths({0, 0, 1, 1, 1, 0}), (std::vector<int>{2, 3, 1}));
  EXPECT_EQ(run_lengths({1, 1}), (std::vector<int>{0, 2}));
  EXPECT_EQ(run_lengths({}), (std::vector<int>{}));
  EXPECT_EQ(run_lengths({0}), (std::vector<int>{1}));
  std::mt19937 rng(3);
  std::vector<std::uint8_t> mask(1000);
  for (auto& m : mask) m = rng() % 7 < 5;
  EXPECT_EQ(expand_runs(run_lengths(mask)), mask);
  EXPECT_THROW(expand_runs({1, -2}), Error);
}

TEST(ReportEncoding, TracksRoundTripToTheQuantum) {
  std::mt19937 rng(7);
  std::normal_distribution<double> noise(0.0, 0.0005);
  // A smooth walk with noise, a jump and some large values, with a stride of 3 (x of xyz).
  std::vector<double> xyz;
  for (int i = 0; i < 3000; ++i) {
    const double x = i == 1500 ? -80.0 : 1.2 * std::sin(i / 50.0) + noise(rng) + (i > 2000 ? 25.0 : 0.0);
    xyz.insert(xyz.end(), {x, 0.0, 0.0});
  }
  std::string bytes = "prefix";
  append_track(bytes, xyz.data(), 3000, 3, kPositionQuantum);
  std::size_t offset = 6;
  const std::vector<double> back = read_track(bytes, offset, 3000, kPositionQuantum);
  EXPECT_EQ(offset, bytes.size());
  for (int i = 0; i < 3000; ++i) EXPECT_NEAR(back[i], xyz[3 * i], 0.5 * kPositionQuantum + 1e-12) << i;
  // Smooth data at 0.1 mm is close to one byte per value.
  EXPECT_LT(bytes.size() - 6, 3000u * 16 / 10);
  offset = 6;
  EXPECT_THROW(read_track(bytes.substr(0, 100), offset, 3000, kPositionQuantum), Error);
  const double bad = std::nan("");
  std::string out;
  EXPECT_THROW(append_track(out, &bad, 1, 1, kPositionQuantum), Error);
}

TEST(ReportEncoding, Base64RoundTripsEveryLength) {
  std::string bytes;
  for (int n = 0; n < 300; ++n) {
    EXPECT_EQ(base64_decode(base64_encode(bytes)), bytes) << n;
    bytes.push_back(static_cast<char>(n * 37));
  }
  EXPECT_EQ(base64_encode("Man"), "TWFu");
  EXPECT_EQ(base64_encode("Ma"), "TWE=");
  EXPECT_EQ(base64_encode("M"), "TQ==");
  EXPECT_THROW(base64_decode("TW=u"), Error);
  EXPECT_THROW(base64_decode("TWF"), Error);
  EXPECT_THROW(base64_decode("TW!u"), Error);
}

}  // namespace
}  // namespace kinrepair::report
