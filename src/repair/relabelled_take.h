// X with label swaps given back (private to the library): what the stages after relabelling read.
#pragma once

#include <cstddef>
#include <cstdint>
#include <string>
#include <unordered_map>
#include <vector>

#include <Eigen/Core>

#include "kinrepair/core/marker_take.h"

namespace kinrepair {

// The input take with some samples given other positions (a swapped sample given back to its label)
// or made missing (a label that gave its sample away and got none back), held as those changes over
// the input rather than as a second copy of the take (25 bytes a sample; a long take's largest part).
// Reads give what MarkerTake::set and set_valid on a copy of the input would hold.
class RelabelledTake {
 public:
  RelabelledTake() = default;
  explicit RelabelledTake(const MarkerTake& input) : input_(&input) {}

  int num_frames() const { return input_->num_frames(); }
  int num_markers() const { return input_->num_markers(); }
  double rate() const { return input_->rate; }
  const std::vector<std::string>& labels() const { return input_->labels; }

  bool valid(int f, int c) const { return valid_.empty() ? input_->valid(f, c) : valid_[index(f, c)] != 0; }
  const Eigen::Vector3d& position(int f, int c) const {
    if (!moved_.empty()) {
      const std::size_t i = index(f, c);
      if (moved_[i]) return positions_.find(i)->second;
    }
    return input_->position(f, c);
  }
  // X's validity, frame-major (the input's while nothing changed).
  const std::vector<std::uint8_t>& valid_mask() const { return valid_.empty() ? input_->valid_mask() : valid_; }

  // Sample (f, c) of X is `p`, valid.
  void set(int f, int c, const Eigen::Vector3d& p);
  void set_valid(int f, int c, bool v);
  // Whether X differs from the input anywhere (a set or set_valid).
  bool changed() const { return !valid_.empty(); }
  // X as the input again.
  void clear();

  // X as a take of its own.
  MarkerTake to_take() const;
  // The samples whose positions differ from the input's: flat index (f * markers + c) and X's position.
  const std::unordered_map<std::size_t, Eigen::Vector3d>& moved_positions() const { return positions_; }

 private:
  std::size_t index(int f, int c) const { return static_cast<std::size_t>(f) * input_->num_markers() + c; }
  void start_changes();

  const MarkerTake* input_ = nullptr;
  std::vector<std::uint8_t> valid_;  // X's validity once anything changed (empty: the input's)
  std::vector<std::uint8_t> moved_;  // 1 where positions_ holds X's position (empty: none does)
  std::unordered_map<std::size_t, Eigen::Vector3d> positions_;
};

}  // namespace kinrepair
