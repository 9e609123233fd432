// Portable random draws for the corruption: std::mt19937_64 is specified bit for bit by the standard,
// its distributions are not (libstdc++ and libc++ differ), so the few we need are written here.
#pragma once

#include <cmath>
#include <cstdint>
#include <random>

#include <Eigen/Core>

namespace kinrepair::corrupt_detail {

class Random {
 public:
  explicit Random(std::uint64_t seed) : engine_(seed) {}

  // Uniform in [0, 1) with 53 random bits.
  double uniform() { return static_cast<double>(engine_() >> 11) * 0x1.0p-53; }
  double uniform(double lo, double hi) { return lo + (hi - lo) * uniform(); }
  // Uniform integer in [lo, hi] (hi >= lo); the modulo bias is below 2^-40 for our ranges.
  int integer(int lo, int hi) {
    const std::uint64_t span = static_cast<std::uint64_t>(static_cast<std::int64_t>(hi) - lo + 1);
    return lo + static_cast<int>(engine_() % span);
  }
  bool chance(double p) { return uniform() < p; }
  // Standard normal by Box-Muller (both values of a pair are not kept: simpler, still deterministic).
  double normal() {
    const double u1 = 1.0 - uniform();  // (0, 1]
    const double u2 = uniform();
    return std::sqrt(-2.0 * std::log(u1)) * std::cos(2.0 * M_PI * u2);
  }
  Eigen::Vector3d uniform_box(double beta) { return {uniform(-beta, beta), uniform(-beta, beta), uniform(-beta, beta)}; }
  Eigen::Vector3d normal3(double sigma) { return {sigma * normal(), sigma * normal(), sigma * normal()}; }

 private:
  std::mt19937_64 engine_;
};

}  // namespace kinrepair::corrupt_detail
