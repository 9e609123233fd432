#include "kinrepair/io/convert.h"

#include <fmt/format.h>

#include "kinrepair/io/asf_amc.h"
#include "kinrepair/io/bvh.h"
#include "kinrepair/io/c3d.h"
#include "kinrepair/io/file_info.h"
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

}  // namespace

ConvertReport convert_file(const std::filesystem::path& input, const std::filesystem::path& output,
                           const ConvertOptions& options) {
  (void)options;
  const FileFormat from = detect_format(input);
  const FileFormat to = detect_format(output);
  ConvertReport report;
  report.from = std::string(format_name(from));
  report.to = std::string(format_name(to));
  if (from == FileFormat::kUnknown) throw Error(fmt::format("{}: unknown input format", input.string()));
  if (to == FileFormat::kUnknown) {
    throw Error(fmt::format("{}: unknown output format (use .c3d, .trc or .bvh)", output.string()));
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
