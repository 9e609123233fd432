// C3D <-> MarkerTake: metres, validity and labels.
#include <algorithm>
#include <cctype>
#include <cmath>

#include <fmt/format.h>

#include "io/c3d_binary.h"
#include "kinrepair/io/c3d.h"
#include "kinrepair/io/point_roles.h"

namespace kinrepair::c3d {

namespace {

bool all_zero(const float* p) { return p[0] == 0.0f && p[1] == 0.0f && p[2] == 0.0f; }
bool finite3(const float* p) { return std::isfinite(p[0]) && std::isfinite(p[1]) && std::isfinite(p[2]); }

bool zero_is_missing(const C3dFile& file, const TakeOptions& options, std::size_t* zeros) {
  *zeros = count_zero_samples(file);
  switch (options.zero_gaps) {
    case ZeroGaps::kAuto:
      return *zeros > 0;
    case ZeroGaps::kMissing:
      return true;
    case ZeroGaps::kValid:
      return false;
  }
  return false;
}

// Sample validity by the take rule: residual >= 0, finite, and not zero-coded (when enabled).
bool sample_valid(const PointData& p, std::size_t i, bool zero_missing) {
  if (p.residual[i] < 0.0f) return false;
  const float* x = &p.xyz[3 * i];
  if (!finite3(x)) return false;
  return !(zero_missing && all_zero(x));
}

std::string lower(std::string s) {
  for (auto& c : s) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return s;
}

// Labels with "P<n>" for unnamed points.
std::vector<std::string> take_labels(const C3dFile& file) {
  auto labels = file.point_labels();
  for (std::size_t i = 0; i < labels.size(); ++i)
    if (labels[i].empty()) labels[i] = fmt::format("P{}", i + 1);
  return labels;
}

double units_to_metres(const C3dFile& file, Diagnostics* diag, std::string* unit) {
  *unit = lower(file.point_units);
  const double mpu = metres_per_unit(*unit);
  if (mpu > 0.0) return mpu;
  if (diag) diag->warn({}, fmt::format("POINT:UNITS '{}' unknown: assuming mm", file.point_units));
  *unit = "mm";
  return 1e-3;
}

}  // namespace

std::size_t count_zero_samples(const C3dFile& file) {
  const auto& p = file.points;
  std::size_t n = 0;
  const std::size_t samples = p.residual.size();
  for (std::size_t i = 0; i < samples; ++i) n += p.residual[i] >= 0.0f && all_zero(&p.xyz[3 * i]);
  return n;
}

MarkerTake to_marker_take(const C3dFile& file, const TakeOptions& options, Diagnostics* diag) {
  const auto& p = file.points;
  MarkerTake take;
  detail::reserve_large(take.positions(), p.residual.size());
  detail::reserve_large(take.valid_mask(), p.residual.size());
  take.resize(p.frames, p.points);
  take.labels = take_labels(file);
  std::string unit;
  const double mpu = units_to_metres(file, diag, &unit);
  std::size_t zeros = 0;
  const bool zero_missing = zero_is_missing(file, options, &zeros);
  // One pass: positions in metres, validity by the rule.
  auto& pos = take.positions();
  auto& valid = take.valid_mask();
  const std::size_t n = p.residual.size();
  for (std::size_t i = 0; i < n; ++i) {
    const float* x = &p.xyz[3 * i];
    const bool ok = sample_valid(p, i, zero_missing);
    valid[i] = ok ? 1 : 0;
    pos[i] = ok ? Eigen::Vector3d(x[0] * mpu, x[1] * mpu, x[2] * mpu) : Eigen::Vector3d::Zero();
  }
  take.rate = file.point_rate;
  take.first_frame = file.first_frame;
  take.source_units = unit;
  if (zero_missing) {
    take.gap_rule = fmt::format("residual < 0 or X=Y=Z=0 (zero-coded gaps, {} samples in the file)", zeros);
  } else if (zeros > 0) {
    take.gap_rule = fmt::format("residual < 0 (X=Y=Z=0 kept as valid: {} samples)", zeros);
  } else {
    take.gap_rule = "residual < 0";
  }
  if (options.markers_only) return select_columns(take, marker_points(classify_points(file, options)));
  return take;
}

void replace_points(C3dFile& file, const MarkerTake& take, const TakeOptions& options,
                    const std::vector<std::uint8_t>* filled) {
  auto& p = file.points;
  const int columns = take.num_markers();
  const bool subset = !take.source_points.empty();
  if (take.num_frames() != p.frames || (!subset && columns != p.points)) {
    throw Error(fmt::format("C3D replace_points: take has {} frames x {} markers, the file {} x {}",
                            take.num_frames(), columns, p.frames, p.points));
  }
  if (subset && take.source_points.size() != static_cast<std::size_t>(columns)) {
    throw Error(fmt::format("C3D replace_points: the take has {} source points for {} markers",
                            take.source_points.size(), columns));
  }
  const auto labels = take_labels(file);
  std::vector<char> taken(static_cast<std::size_t>(p.points), 0);
  for (int m = 0; m < columns; ++m) {
    const int point = take.source_point(m);
    if (point < 0 || point >= p.points || taken[static_cast<std::size_t>(point)]++) {
      throw Error(fmt::format("C3D replace_points: marker {} comes from point {}, which the file's {} points do "
                              "not hold once", m, point, p.points));
    }
    if (static_cast<std::size_t>(m) < take.labels.size() && take.labels[m] != labels[point]) {
      throw Error(fmt::format("C3D replace_points: marker {} is '{}' in the take but point {} is '{}' in the file", m,
                              take.labels[m], point, labels[point]));
    }
  }
  std::string unit;
  const double mpu = units_to_metres(file, nullptr, &unit);
  std::size_t zeros = 0;
  const bool zero_missing = zero_is_missing(file, options, &zeros);
  const auto& pos = take.positions();
  const auto& valid = take.valid_mask();
  const std::size_t n = valid.size();
  if (filled != nullptr && filled->size() != n) {
    throw Error(fmt::format("C3D replace_points: the filled mask has {} entries, the take {} samples", filled->size(), n));
  }
  // Only the take's points are written: every other point stays as read, to the bit.
  for (int f = 0; f < p.frames; ++f) {
    for (int m = 0; m < columns; ++m) {
      const std::size_t t = static_cast<std::size_t>(f) * columns + m;
      const std::size_t i = p.index(f, take.source_point(m));
      float* x = &p.xyz[3 * i];
      const bool was = sample_valid(p, i, zero_missing);
      const bool fill = filled != nullptr && (*filled)[t];
      // A sample the take leaves as the file has it keeps its bytes: missing in both (coordinates,
      // residual word and camera mask as read, e.g. CMU's -32748 gaps), or valid in both at the
      // position the file gives (what to_marker_take read).
      if (!valid[t] && !was) continue;
      if (valid[t] && was && !fill && pos[t][0] == x[0] * mpu && pos[t][1] == x[1] * mpu && pos[t][2] == x[2] * mpu)
        continue;
      if (valid[t]) {
        for (int k = 0; k < 3; ++k) x[k] = static_cast<float>(pos[t][k] / mpu);
        if (!was || fill) {
          // Filled by us: residual 0 = "interpolated" in the C3D convention, no cameras.
          p.residual[i] = 0.0f;
          p.cameras[i] = 0;
        }
      } else {
        x[0] = x[1] = x[2] = 0.0f;
        p.residual[i] = -1.0f;
        p.cameras[i] = 0;
      }
    }
  }
  file.storage = Storage::kFloat;
}

C3dFile from_marker_take(const MarkerTake& take) {
  C3dFile f;
  f.processor = Processor::kIntel;
  f.storage = Storage::kFloat;
  std::string unit = lower(take.source_units);
  double mpu = metres_per_unit(unit);
  if (mpu <= 0.0 || (unit != "mm" && unit != "cm" && unit != "m")) {
    unit = "mm";
    mpu = 1e-3;
  }
  const int frames = take.num_frames();
  const int markers = take.num_markers();
  if (markers > 65535) throw Error("C3D from_marker_take: more than 65535 markers");
  f.first_frame = take.first_frame;
  f.point_rate = take.rate;
  f.point_scale = static_cast<float>(-0.1e-3 / mpu);  // |scale| = 0.1 mm: the residual resolution
  f.point_units = unit;
  f.analog.frames = frames;

  // Header fields (serialize() recomputes them; kept consistent for callers).
  f.header.point_count = markers;
  f.header.first_frame = std::min(take.first_frame, 65535);
  f.header.last_frame =
      static_cast<int>(std::clamp<long>(static_cast<long>(take.first_frame) + frames - 1, 0, 65535));
  f.header.scale = f.point_scale;
  f.header.frame_rate = static_cast<float>(take.rate);

  // Labels padded with generated names; LABELS holds 255, then LABELS2, LABELS3, ...
  std::vector<std::string> labels(static_cast<std::size_t>(markers));
  for (int m = 0; m < markers; ++m) {
    labels[m] = static_cast<std::size_t>(m) < take.labels.size() && !take.labels[m].empty()
                    ? take.labels[m]
                    : fmt::format("P{}", m + 1);
  }
  f.set_parameter("POINT", Parameter::ints("USED", {markers}, true));
  f.set_parameter("POINT", Parameter::floats("SCALE", {f.point_scale}, true));
  f.set_parameter("POINT", Parameter::floats("RATE", {static_cast<float>(take.rate)}, true));
  f.set_parameter("POINT", Parameter::ints("DATA_START", {2}, true));
  if (frames <= 65535) {
    f.set_parameter("POINT", Parameter::ints("FRAMES", {frames}, true));
  } else {
    f.set_parameter("POINT", Parameter::floats("FRAMES", {static_cast<float>(frames)}, true));
    f.set_parameter("POINT", Parameter::floats("LONG_FRAMES", {static_cast<float>(frames)}, true));
  }
  for (int k = 0; k * 255 < std::max(markers, 1); ++k) {
    const auto begin = labels.begin() + std::min(markers, k * 255);
    const auto end = labels.begin() + std::min(markers, (k + 1) * 255);
    std::vector<std::string> part(begin, end);
    std::vector<std::string> empty(part.size(), " ");
    const std::string suffix = k == 0 ? "" : fmt::format("{}", k + 1);
    f.set_parameter("POINT", Parameter::chars("LABELS" + suffix, part));
    f.set_parameter("POINT", Parameter::chars("DESCRIPTIONS" + suffix, empty));
  }
  f.set_parameter("POINT", Parameter::chars("UNITS", unit));
  f.set_parameter("ANALOG", Parameter::ints("USED", {0}, true));
  if (frames > 65535) {
    const long last = static_cast<long>(take.first_frame) + frames - 1;
    f.set_parameter("TRIAL", Parameter::ints("ACTUAL_START_FIELD",
                                             {take.first_frame & 0xFFFF, (take.first_frame >> 16) & 0xFFFF}));
    f.set_parameter("TRIAL", Parameter::ints("ACTUAL_END_FIELD", {static_cast<int>(last & 0xFFFF),
                                                                  static_cast<int>((last >> 16) & 0xFFFF)}));
  }

  // Points in file units; valid samples residual 0, missing -1.
  f.points.resize(frames, markers);
  const auto& pos = take.positions();
  const auto& valid = take.valid_mask();
  for (std::size_t i = 0; i < valid.size(); ++i) {
    if (!valid[i]) continue;
    for (int k = 0; k < 3; ++k) f.points.xyz[3 * i + k] = static_cast<float>(pos[i][k] / mpu);
    f.points.residual[i] = 0.0f;
  }
  return f;
}

}  // namespace kinrepair::c3d
