#include "kinrepair/io/file_info.h"

#include <algorithm>
#include <cctype>
#include <fstream>

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include "core/json_text.h"
#include "kinrepair/core/error.h"
#include "kinrepair/io/asf_amc.h"
#include "kinrepair/io/bvh.h"
#include "kinrepair/io/c3d.h"
#include "kinrepair/io/point_roles.h"
#include "kinrepair/io/trc.h"

namespace kinrepair {

static std::vector<MarkerInfo> describe_markers(const MarkerTake& take);

namespace {

std::string lower_extension(const std::filesystem::path& path) {
  std::string ext = path.extension().string();
  std::transform(ext.begin(), ext.end(), ext.begin(), [](unsigned char c) { return std::tolower(c); });
  return ext;
}

std::vector<std::string> warning_lines(const Diagnostics& diag) {
  std::vector<std::string> lines;
  for (const auto& w : diag.warnings) {
    const std::string where = w.where.to_string();
    lines.push_back(where.empty() ? w.message : where + ": " + w.message);
  }
  return lines;
}

void fill_from_take(FileInfo& info, const MarkerTake& take) {
  info.frames = take.num_frames();
  info.first_frame = take.first_frame;
  info.rate = take.rate;
  info.units = take.source_units;
  info.gap_rule = take.gap_rule;
  info.markers = describe_markers(take);
}

void set_roles(FileInfo& info, const std::vector<PointRole>& roles) {
  for (std::size_t k = 0; k < info.markers.size() && k < roles.size(); ++k)
    info.markers[k].role = std::string(point_role_name(roles[k]));
}

// Points per role, every role present (0 when none).
std::vector<std::pair<std::string, int>> role_counts(const FileInfo& info) {
  std::vector<std::pair<std::string, int>> counts;
  for (int r = 0; r < kNumPointRoles; ++r) counts.emplace_back(point_role_name(static_cast<PointRole>(r)), 0);
  for (const auto& m : info.markers)
    for (auto& [name, n] : counts) n += name == m.role;
  return counts;
}

FileInfo describe_c3d(const std::filesystem::path& path) {
  Diagnostics diag;
  const c3d::C3dFile file = c3d::read(path, &diag);
  const MarkerTake take = c3d::to_marker_take(file, {}, &diag);
  FileInfo info;
  info.format = FileFormat::kC3d;
  const char* processor = file.processor == c3d::Processor::kIntel ? "Intel"
                          : file.processor == c3d::Processor::kDec ? "DEC"
                                                                   : "SGI/MIPS";
  info.format_detail = fmt::format("{}, {} storage", processor,
                                   file.storage == c3d::Storage::kFloat ? "float" : "integer");
  fill_from_take(info, take);
  set_roles(info, classify_points(file));
  info.units = file.point_units;
  info.analog_channels = file.analog_channels();
  info.analog_rate = file.analog_rate;
  for (const auto& e : file.events) info.events.push_back({e.label, e.context, e.time});
  info.warnings = warning_lines(diag);
  return info;
}

FileInfo describe_trc(const std::filesystem::path& path) {
  Diagnostics diag;
  const trc::TrcFile file = trc::read(path, &diag);
  FileInfo info;
  info.format = FileFormat::kTrc;
  info.format_detail = "PathFileType " + file.path_file_type;
  fill_from_take(info, file.take);
  set_roles(info, classify_points(file.take));
  info.units = file.units;
  info.warnings = warning_lines(diag);
  return info;
}

void fill_from_skeleton(FileInfo& info, const Skeleton& skeleton) {
  for (const auto& joint : skeleton.joints()) info.joints.push_back(joint.name);
  info.channels = skeleton.num_channels();
}

FileInfo describe_bvh(const std::filesystem::path& path) {
  Diagnostics diag;
  const BvhFile file = read_bvh(path, {}, &diag);
  FileInfo info;
  info.format = FileFormat::kBvh;
  fill_from_skeleton(info, file.skeleton);
  info.frames = file.motion.num_frames;
  info.rate = file.motion.rate();
  info.units = "not stated by BVH";
  info.warnings = warning_lines(diag);
  return info;
}

FileInfo describe_asf_amc(const std::filesystem::path& path, const std::filesystem::path& skeleton_path,
                          bool is_amc) {
  Diagnostics diag;
  if (is_amc && skeleton_path.empty()) {
    throw Error(fmt::format("{}: an AMC file needs its skeleton: add --skeleton file.asf", path.string()));
  }
  const AsfSkeleton asf = read_asf(is_amc ? skeleton_path : path, &diag);
  FileInfo info;
  info.format = is_amc ? FileFormat::kAmc : FileFormat::kAsf;
  fill_from_skeleton(info, asf.skeleton);
  info.units = fmt::format("length {:g} (inches = value / {:g}), angles in {}", asf.length_unit, asf.length_unit,
                           asf.degrees ? "degrees" : "radians");
  if (is_amc) {
    const AmcReadOptions options;
    const AmcFile amc = read_amc(path, asf, options, &diag);
    info.frames = amc.motion.num_frames;
    info.first_frame = amc.first_frame;
    info.rate = amc.motion.rate();
    info.format_detail = fmt::format("skeleton {}; rate not stated by AMC, {:g} Hz assumed",
                                     skeleton_path.filename().string(), info.rate);
  }
  info.warnings = warning_lines(diag);
  return info;
}

}  // namespace

std::string_view format_name(FileFormat format) {
  switch (format) {
    case FileFormat::kC3d: return "C3D";
    case FileFormat::kTrc: return "TRC";
    case FileFormat::kBvh: return "BVH";
    case FileFormat::kAsf: return "ASF";
    case FileFormat::kAmc: return "AMC";
    case FileFormat::kUnknown: break;
  }
  return "unknown";
}

FileFormat detect_format(const std::filesystem::path& path) {
  const std::string ext = lower_extension(path);
  if (ext == ".c3d") return FileFormat::kC3d;
  if (ext == ".trc") return FileFormat::kTrc;
  if (ext == ".bvh") return FileFormat::kBvh;
  if (ext == ".asf") return FileFormat::kAsf;
  if (ext == ".amc") return FileFormat::kAmc;
  // A C3D under another name: the header's second byte is always 0x50.
  std::ifstream in(path, std::ios::binary);
  char head[2] = {0, 0};
  if (in.read(head, 2) && static_cast<unsigned char>(head[1]) == 0x50) return FileFormat::kC3d;
  return FileFormat::kUnknown;
}

// Per-marker missing samples and gaps of a take.
static std::vector<MarkerInfo> describe_markers(const MarkerTake& take) {
  std::vector<MarkerInfo> markers;
  markers.reserve(take.num_markers());
  for (int m = 0; m < take.num_markers(); ++m) {
    MarkerInfo mi;
    mi.label = take.labels[m];
    const auto gaps = find_gaps(take, m);
    mi.gaps = static_cast<int>(gaps.size());
    for (const auto& g : gaps) {
      mi.missing_frames += g.length();
      mi.longest_gap = std::max(mi.longest_gap, g.length());
    }
    markers.push_back(std::move(mi));
  }
  return markers;
}

FileInfo describe_file(const std::filesystem::path& path, const DescribeOptions& options) {
  FileInfo info;
  switch (detect_format(path)) {
    case FileFormat::kC3d: info = describe_c3d(path); break;
    case FileFormat::kTrc: info = describe_trc(path); break;
    case FileFormat::kBvh: info = describe_bvh(path); break;
    case FileFormat::kAsf: info = describe_asf_amc(path, {}, false); break;
    case FileFormat::kAmc: info = describe_asf_amc(path, options.skeleton, true); break;
    default:
      throw Error(fmt::format("{}: unknown file format (expected .c3d, .trc, .bvh, .asf or .amc)", path.string()));
  }
  info.path = path.string();
  return info;
}

static nlohmann::json info_json(const FileInfo& info) {
  nlohmann::json j;
  j["path"] = info.path;
  j["format"] = std::string(format_name(info.format));
  j["format_detail"] = info.format_detail;
  j["frames"] = info.frames;
  j["first_frame"] = info.first_frame;
  j["rate"] = info.rate;
  j["units"] = info.units;
  j["analog_channels"] = info.analog_channels;
  j["analog_rate"] = info.analog_rate;
  j["events"] = nlohmann::json::array();
  for (const auto& e : info.events) j["events"].push_back({{"label", e.label}, {"context", e.context}, {"time", e.time}});
  const bool skeleton = info.format == FileFormat::kBvh || info.format == FileFormat::kAsf ||
                        info.format == FileFormat::kAmc;
  if (!skeleton) {
    j["gap_rule"] = info.gap_rule;
    j["markers"] = nlohmann::json::array();
    for (const auto& m : info.markers) {
      j["markers"].push_back({{"label", m.label},
                              {"role", m.role},
                              {"missing_frames", m.missing_frames},
                              {"gaps", m.gaps},
                              {"longest_gap", m.longest_gap}});
    }
    j["roles"] = nlohmann::json::object();
    for (const auto& [name, n] : role_counts(info)) j["roles"][name] = n;
  } else {
    j["joints"] = info.joints;
    j["channels"] = info.channels;
  }
  j["warnings"] = info.warnings;
  return j;
}

std::string to_json_text(const FileInfo& info, int indent) { return dump_json(info_json(info), indent); }

std::string to_text(const FileInfo& info) {
  std::string out;
  auto row = [&](std::string_view key, const std::string& value) { out += fmt::format("{:<10}{}\n", key, value); };
  row("file", info.path);
  row("format", info.format_detail.empty() ? std::string(format_name(info.format))
                                           : fmt::format("{} ({})", format_name(info.format), info.format_detail));
  const double seconds = info.rate > 0 ? info.frames / info.rate : 0.0;
  row("frames", fmt::format("{} (first {}), {:g} Hz, {:.2f} s", info.frames, info.first_frame, info.rate, seconds));
  if (!info.units.empty()) row("units", info.units);
  const bool skeleton = !info.joints.empty() || info.format == FileFormat::kBvh ||
                        info.format == FileFormat::kAsf || info.format == FileFormat::kAmc;
  if (!skeleton) {
    long missing = 0;
    for (const auto& m : info.markers) missing += m.missing_frames;
    const double total = static_cast<double>(info.frames) * info.markers.size();
    row("markers", fmt::format("{}, {:.1f} % of samples missing ({})", info.markers.size(),
                               total > 0 ? 100.0 * missing / total : 0.0, info.gap_rule));
    std::string roles;
    for (const auto& [name, n] : role_counts(info))
      if (n > 0) roles += fmt::format("{}{} {}", roles.empty() ? "" : ", ", n, name);
    if (!roles.empty()) row("roles", roles);
    row("analog", info.analog_channels ? fmt::format("{} channels at {:g} Hz", info.analog_channels, info.analog_rate)
                                       : std::string("none"));
  } else {
    row("joints", fmt::format("{} ({} channels per frame)", info.joints.size(), info.channels));
  }
  if (info.format == FileFormat::kC3d || !info.events.empty()) {
    std::string events = fmt::format("{}", info.events.size());
    for (std::size_t i = 0; i < std::min<std::size_t>(info.events.size(), 6); ++i) {
      const auto& e = info.events[i];
      events += fmt::format("{} {}{}{} {:.3f} s", i ? "," : ":", e.context, e.context.empty() ? "" : " ", e.label, e.time);
    }
    if (info.events.size() > 6) events += ", ...";
    row("events", events);
  }
  for (const auto& w : info.warnings) row("warning", w);
  if (!skeleton && !info.markers.empty()) {
    std::size_t width = 6;
    for (const auto& m : info.markers) width = std::max(width, m.label.size() + 2);
    out += fmt::format("\n{:<{}}{:<14}{:>9}{:>7}{:>9}\n", "marker", width, "role", "missing", "gaps", "longest");
    for (const auto& m : info.markers) {
      out += fmt::format("{:<{}}{:<14}{:>9}{:>7}{:>9}\n", m.label, width, m.role, m.missing_frames, m.gaps,
                         m.longest_gap);
    }
  } else if (skeleton) {
    out += "\njoints: ";
    for (std::size_t i = 0; i < info.joints.size(); ++i) out += (i ? ", " : "") + info.joints[i];
    out += "\n";
  }
  return out;
}

}  // namespace kinrepair
