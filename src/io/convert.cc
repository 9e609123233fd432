#include "kinrepair/io/convert.h"

#include <fmt/format.h>

#include <algorithm>
#include <cctype>
#include <cmath>

#include "kinrepair/io/asf_amc.h"
#include "kinrepair/io/bvh.h"
#include "kinrepair/io/c3d.h"
#include "kinrepair/io/file_info.h"
#include "kinrepair/io/gltf.h"
#include "kinrepair/skeleton/forward_kinematics.h"
#include "kinrepair/io/trc.h"

namespace kinrepair {
namespace {

bool is_marker_format(FileFormat f) { return f == FileFormat::kC3d || f == FileFormat::kTrc; }

// What a TRC cannot hold of a C3D file, in words a user recognises.
std::vector<std::string> c3d_content_lost_in_trc(const c3d::C3dFile& file) {
  std::vector<std::string> lost;
  if (file.analog_channels() > 0) lost.push_back(fmt::format("{} analog channels", file.analog_channels()));
  if (!file.events.empty()) lost.push_back(fmt::format("{} events", file.events.size()));
  lost.push_back("residuals and camera masks");
  lost.push_back(fmt::format("{} parameter groups (subject, force plates, processing, ...)", file.groups.size()));
  return lost;
}

MarkerTake read_markers(const std::filesystem::path& path, FileFormat format, ConvertReport& report,
                        c3d::C3dFile* c3d_out) {
  if (format == FileFormat::kC3d) {
    c3d::C3dFile file = c3d::read(path, &report.diagnostics);
    MarkerTake take = c3d::to_marker_take(file, {}, &report.diagnostics);
    if (c3d_out) *c3d_out = std::move(file);
    return take;
  }
  return trc::read(path, &report.diagnostics).take;
}

bool is_glb(const std::filesystem::path& path) {
  std::string ext = path.extension().string();
  std::transform(ext.begin(), ext.end(), ext.begin(), [](unsigned char c) { return std::tolower(c); });
  return ext == ".glb";
}

// A skeleton file (BVH, AMC + ASF, ASF) to .glb; ASF lengths carry their unit, a BVH's is given or guessed.
ConvertReport convert_to_glb(const std::filesystem::path& input, const std::filesystem::path& output,
                             const ConvertOptions& options, FileFormat from) {
  ConvertReport report;
  report.from = std::string(format_name(from));
  report.to = "glTF binary";
  const std::vector<std::filesystem::path> inputs = {input, options.skeleton};
  GltfWriteOptions gltf;
  gltf.up_axis = 1;
  gltf.name = input.stem().string();
  if (from == FileFormat::kAmc || from == FileFormat::kAsf) {
    const std::filesystem::path asf_path = from == FileFormat::kAsf ? input : options.skeleton;
    if (asf_path.empty())
      throw Error(fmt::format("{}: an AMC file needs its skeleton: add --skeleton file.asf", input.string()));
    const AsfSkeleton asf = read_asf(asf_path, &report.diagnostics);
    gltf.placement.scale = asf.skeleton.metres_per_unit() > 0.0 ? asf.skeleton.metres_per_unit() : 1.0;
    const Motion motion = from == FileFormat::kAmc ? read_amc(input, asf, {}, &report.diagnostics).motion
                                                   : Motion(1, asf.skeleton.num_channels(), 1.0 / 120.0);
    write_glb(output, asf.skeleton, motion, gltf, nullptr, inputs);
    report.not_kept.push_back("joint limits and ASF documentation");
    return report;
  }
  if (from != FileFormat::kBvh)
    throw Error(fmt::format("cannot convert {} to glTF: markers need a solve first (`kinrepair solve --gltf`)",
                            report.from));
  const BvhFile bvh = read_bvh(input, {}, &report.diagnostics);
  if (options.bvh_metres_per_unit > 0.0) {
    gltf.placement.scale = options.bvh_metres_per_unit;
  } else {
    const BvhUnitGuess guess = bvh_unit_guess(bvh.skeleton);
    gltf.placement.scale = guess.metres_per_unit;
    report.notes.push_back(fmt::format("a BVH does not say its unit: taken as {} (the skeleton is {:.4g} units "
                                       "across, {:.2f} m); give --bvh-unit to change",
                                       guess.name, guess.extent_units, guess.extent_units * guess.metres_per_unit));
  }
  write_glb(output, bvh.skeleton, bvh.motion, gltf, nullptr, inputs);
  report.not_kept.push_back("the BVH's channel order (glTF keeps rotations as quaternions)");
  return report;
}

}  // namespace

BvhUnitGuess bvh_unit_guess(const Skeleton& skeleton) {
  const std::vector<double> rest(static_cast<std::size_t>(skeleton.num_channels()), 0.0);
  std::vector<RigidTransform> globals(static_cast<std::size_t>(skeleton.num_joints()));
  forward_kinematics(skeleton, rest.data(), globals.data());
  Eigen::Vector3d lo = Eigen::Vector3d::Constant(std::numeric_limits<double>::infinity()), hi = -lo;
  for (int j = 0; j < skeleton.num_joints(); ++j) {
    std::vector<Eigen::Vector3d> points = {globals[j].translation};
    if (skeleton.joint(j).end_site) points.push_back(globals[j].apply(*skeleton.joint(j).end_site));
    for (const auto& p : points) lo = lo.cwiseMin(p), hi = hi.cwiseMax(p);
  }
  BvhUnitGuess best;
  best.extent_units = (hi - lo).maxCoeff();
  if (!(best.extent_units > 0.0) || !std::isfinite(best.extent_units)) {
    best.metres_per_unit = 1.0, best.name = "metres";
    return best;
  }
  const std::pair<double, const char*> units[] = {
      {1.0, "metres"}, {0.01, "centimetres"}, {0.001, "millimetres"}, {0.0254, "inches"},
      {0.0254 / 0.45, "CMU ASF units (0.0564 m)"}};
  double best_error = std::numeric_limits<double>::infinity();
  for (const auto& [metres, name] : units) {
    const double error = std::abs(std::log(best.extent_units * metres / 1.7));
    if (error < best_error) best_error = error, best.metres_per_unit = metres, best.name = name;
  }
  return best;
}

ConvertReport convert_file(const std::filesystem::path& input, const std::filesystem::path& output,
                           const ConvertOptions& options) {
  const FileFormat from = detect_format(input);
  if (is_glb(output)) {
    if (from == FileFormat::kUnknown) throw Error(fmt::format("{}: unknown input format", input.string()));
    return convert_to_glb(input, output, options, from);
  }
  const FileFormat to = detect_format(output);
  ConvertReport report;
  report.from = std::string(format_name(from));
  report.to = std::string(format_name(to));
  if (from == FileFormat::kUnknown) throw Error(fmt::format("{}: unknown input format", input.string()));
  if (to == FileFormat::kUnknown) {
    throw Error(fmt::format("{}: unknown output format (use .c3d, .trc, .bvh or .glb)", output.string()));
  }
  const std::vector<std::filesystem::path> inputs = {input, options.skeleton};

  // Marker files: C3D and TRC in any direction.
  if (is_marker_format(from) && is_marker_format(to)) {
    if (from == FileFormat::kC3d && to == FileFormat::kC3d) {
      const c3d::C3dFile file = c3d::read(input, &report.diagnostics);
      if (file.storage == c3d::Storage::kInteger) report.not_kept.push_back("integer storage (written as float)");
      if (file.processor != c3d::Processor::kIntel) report.not_kept.push_back("DEC/SGI byte order (written as Intel)");
      c3d::write(output, file, inputs);
      return report;
    }
    c3d::C3dFile source;
    const MarkerTake take = read_markers(input, from, report, from == FileFormat::kC3d ? &source : nullptr);
    if (to == FileFormat::kTrc) {
      if (from == FileFormat::kC3d) report.not_kept = c3d_content_lost_in_trc(source);
      trc::write(output, trc::from_marker_take(take), inputs);
    } else {
      c3d::write(output, c3d::from_marker_take(take), inputs);
    }
    return report;
  }
  if (is_marker_format(from) != is_marker_format(to)) {
    throw Error(fmt::format("cannot convert {} to {}: markers and a skeleton motion are different things "
                            "(a skeleton is solved from markers with `kinrepair solve`)",
                            report.from, report.to));
  }
  // Skeleton files: everything goes to BVH.
  if (to != FileFormat::kBvh) {
    throw Error(fmt::format("cannot write {}: skeleton motions are written as BVH", report.to));
  }
  if (from == FileFormat::kAmc) {
    if (options.skeleton.empty()) {
      throw Error(fmt::format("{}: an AMC file needs its skeleton: add --skeleton file.asf", input.string()));
    }
    convert_amc_to_bvh(options.skeleton, input, output, {}, &report.diagnostics);
    report.not_kept.push_back("joint limits and ASF documentation");
    return report;
  }
  if (from == FileFormat::kAsf) {
    const AsfSkeleton asf = read_asf(input, &report.diagnostics);
    const Motion rest(1, asf.skeleton.num_channels(), 1.0 / 120.0);
    write_bvh(output, asf.skeleton, rest, {}, inputs);
    report.not_kept.push_back("joint limits");
    return report;
  }
  const BvhFile bvh = read_bvh(input, {}, &report.diagnostics);
  write_bvh(output, bvh.skeleton, bvh.motion, {}, inputs);
  return report;
}

}  // namespace kinrepair
