// FrameGrid: one value per frame and marker (or joint), frame-major, the layout every per-sample mask
// and per-sample position of the library uses (MarkerTake's own arrays, the repair's marks, a
// reference's rejected samples). It replaces hand-written `f * markers + k` indexing: a grid knows its
// shape, and at(f, k) checks it in debug builds.
#pragma once

#include <algorithm>
#include <cassert>
#include <cstddef>
#include <stdexcept>
#include <utility>
#include <vector>

namespace kinrepair {

template <typename T>
class FrameGrid {
 public:
  FrameGrid() = default;
  // frames x columns values, each `value`.
  FrameGrid(int frames, int columns, const T& value = T{})
      : frames_(frames), columns_(columns), values_(static_cast<std::size_t>(frames) * columns, value) {}

  // frames x columns values taken from `values` (frame-major; its size must be frames x columns).
  FrameGrid(int frames, int columns, std::vector<T> values)
      : frames_(frames), columns_(columns), values_(std::move(values)) {
    if (values_.size() != static_cast<std::size_t>(frames) * columns)
      throw std::invalid_argument("FrameGrid: the values do not fill frames x columns");
  }

  int num_frames() const { return frames_; }
  int num_columns() const { return columns_; }
  bool empty() const { return values_.empty(); }

  T& operator()(int frame, int column) { return values_[index(frame, column)]; }
  const T& operator()(int frame, int column) const { return values_[index(frame, column)]; }
  // The values of one frame (num_columns() of them).
  T* row(int frame) { return values_.data() + index(frame, 0); }
  const T* row(int frame) const { return values_.data() + index(frame, 0); }

  void fill(const T& value) { std::fill(values_.begin(), values_.end(), value); }
  void assign(int frames, int columns, const T& value = T{}) {
    frames_ = frames, columns_ = columns;
    values_.assign(static_cast<std::size_t>(frames) * columns, value);
  }
  // Frees the storage (a stage done with a grid gives its memory back).
  void release() {
    frames_ = columns_ = 0;
    std::vector<T>().swap(values_);
  }
  // The frame-major values, for functions that take them as a vector.
  std::vector<T>& values() { return values_; }
  const std::vector<T>& values() const { return values_; }

 private:
  std::size_t index(int frame, int column) const {
    assert(frame >= 0 && frame < frames_ && column >= 0 && column < columns_);
    return static_cast<std::size_t>(frame) * columns_ + column;
  }

  int frames_ = 0, columns_ = 0;
  std::vector<T> values_;
};

}  // namespace kinrepair
