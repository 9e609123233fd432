#include "repair/relabelled_take.h"

namespace kinrepair {

void RelabelledTake::start_changes() {
  if (!valid_.empty()) return;
  valid_ = input_->valid_mask();
  moved_.assign(valid_.size(), 0);
}

void RelabelledTake::set(int f, int c, const Eigen::Vector3d& p) {
  start_changes();
  const std::size_t i = index(f, c);
  positions_[i] = p;
  moved_[i] = 1;
  valid_[i] = 1;
}

void RelabelledTake::set_valid(int f, int c, bool v) {
  start_changes();
  valid_[index(f, c)] = v ? 1 : 0;
}

void RelabelledTake::clear() {
  std::vector<std::uint8_t>().swap(valid_);
  std::vector<std::uint8_t>().swap(moved_);
  positions_ = {};
}

MarkerTake RelabelledTake::to_take() const {
  MarkerTake out = *input_;
  if (!changed()) return out;
  out.valid_mask() = valid_;
  for (const auto& [i, p] : positions_) out.positions()[i] = p;
  return out;
}

}  // namespace kinrepair
