// TRC writer: Motion Analysis layout (tabs, one label per three columns, blank cells for gaps).
#include <fmt/format.h>

#include <charconv>
#include <cmath>
#include <iterator>
#include <string>
#include <string_view>

#include "kinrepair/core/error.h"
#include "kinrepair/core/file_io.h"
#include "kinrepair/io/trc.h"

namespace kinrepair::trc {
namespace {

// Text for one header or label cell: tabs and line breaks would break the layout.
std::string cell_text(std::string_view s) {
  std::string out(s);
  for (char& c : out) {
    if (c == '\t' || c == '\n' || c == '\r') c = ' ';
  }
  const std::size_t b = out.find_first_not_of(' ');
  if (b == std::string::npos) return {};
  return out.substr(b, out.find_last_not_of(' ') - b + 1);
}

// "100.00" the way Motion Analysis writes rates, unless that would change the value.
std::string rate_text(double rate) {
  std::string fixed = fmt::format("{:.2f}", rate);
  double back = 0.0;
  const auto r = std::from_chars(fixed.data(), fixed.data() + fixed.size(), back);
  if (r.ec == std::errc() && back == rate) return fixed;
  return fmt::format("{}", rate);
}

// Appends "\t" and `v` with 12 significant digits (std::to_chars: fast and locale-free).
void append_coordinate(std::string& out, double v) {
  char buffer[32];
  buffer[0] = '\t';
  const auto r = std::to_chars(buffer + 1, buffer + sizeof buffer, v, std::chars_format::general, 12);
  out.append(buffer, r.ptr);
}

// serialize() with the file name field given separately (write() fills in an empty one).
std::string serialize_named(const TrcFile& file, std::string_view file_name) {
  const MarkerTake& take = file.take;
  const int frames = take.num_frames();
  const int markers = take.num_markers();
  const double metres_per = metres_per_unit(file.units);
  if (metres_per == 0.0) throw Error(fmt::format("TRC: cannot write in unknown units '{}'", file.units));
  if (!std::isfinite(take.rate) || take.rate <= 0)
    throw Error(fmt::format("TRC: cannot write a take with rate {}", take.rate));
  if (static_cast<int>(take.labels.size()) != markers) {
    throw Error(fmt::format("TRC: the take has {} markers but {} labels", markers, take.labels.size()));
  }
  const std::string units = cell_text(file.units);
  const char* eol = file.crlf ? "\r\n" : "\n";

  std::string out;
  out.reserve(512 + static_cast<std::size_t>(markers) * 24 +
              static_cast<std::size_t>(frames) * (24 + static_cast<std::size_t>(markers) * 36));
  auto sink = std::back_inserter(out);

  // Lines 1-3: PathFileType and the key/value header.
  const std::string version = cell_text(file.path_file_type);
  const std::string format = cell_text(file.coordinate_format);
  fmt::format_to(sink, "PathFileType\t{}\t{}\t{}{}", version.empty() ? "4" : version,
                 format.empty() ? "(X/Y/Z)" : format, cell_text(file_name), eol);
  out +=
      "DataRate\tCameraRate\tNumFrames\tNumMarkers\tUnits\tOrigDataRate\tOrigDataStartFrame\tOrigNumFrames";
  std::string extra_values;
  for (const auto& [key, value] : file.extra_header) {
    const std::string k = cell_text(key), v = cell_text(value);
    if (k.empty() || v.empty()) continue;  // an empty cell would shift every later value
    fmt::format_to(sink, "\t{}", k);
    extra_values += '\t';
    extra_values += v;
  }
  out += eol;
  fmt::format_to(sink, "{}\t{}\t{}\t{}\t{}\t{}\t{}\t{}{}{}", rate_text(take.rate),
                 rate_text(file.camera_rate.value_or(take.rate)), frames, markers, units,
                 rate_text(file.orig_data_rate.value_or(take.rate)),
                 file.orig_data_start_frame.value_or(take.first_frame), file.orig_num_frames.value_or(frames),
                 extra_values, eol);

  // Lines 4-6: labels (label, blank, blank), coordinate names, a blank line.
  out += "Frame#\tTime";
  for (int m = 0; m < markers; ++m) {
    std::string label = cell_text(take.labels[m]);
    if (label.empty()) label = fmt::format("Marker{}", m + 1);
    fmt::format_to(sink, "\t{}\t\t", label);
  }
  out += eol;
  out += '\t';
  for (int m = 1; m <= markers; ++m) fmt::format_to(sink, "\tX{}\tY{}\tZ{}", m, m, m);
  out += eol;
  out += eol;

  // Data rows. 12 significant digits keep more than any capture system measures and hide the
  // last-bit noise of the metre round trip.
  const bool have_columns = file.frame_numbers.size() == static_cast<std::size_t>(frames) &&
                            file.times.size() == static_cast<std::size_t>(frames);
  for (int f = 0; f < frames; ++f) {
    if (have_columns) {
      fmt::format_to(sink, "{}\t{}", file.frame_numbers[f], file.times[f]);
    } else {
      const long long frame = static_cast<long long>(take.first_frame) + f;
      fmt::format_to(sink, "{}\t{:.6f}", frame, static_cast<double>(frame - 1) / take.rate);
    }
    for (int m = 0; m < markers; ++m) {
      const Eigen::Vector3d p = take.position(f, m) / metres_per;
      if (take.valid(f, m) && p.allFinite()) {
        append_coordinate(out, p.x());
        append_coordinate(out, p.y());
        append_coordinate(out, p.z());
      } else {
        out += "\t\t\t";
      }
    }
    out += eol;
  }
  return out;
}

}  // namespace

std::string serialize(const TrcFile& file) { return serialize_named(file, file.file_name); }

void write(const std::filesystem::path& path, const TrcFile& file,
           const std::vector<std::filesystem::path>& inputs) {
  const std::string name = file.file_name.empty() ? path.filename().string() : file.file_name;
  write_file_atomically(path, serialize_named(file, name), inputs);
}

TrcFile from_marker_take(const MarkerTake& take) {
  TrcFile file;
  file.take = take;
  const std::string& u = take.source_units;
  file.units = (u == "mm" || u == "cm" || u == "m") ? u : "mm";
  file.take.source_units = file.units;
  file.data_rate = take.rate;
  file.camera_rate = take.rate;
  file.orig_data_rate = take.rate;
  file.orig_data_start_frame = take.first_frame;
  file.orig_num_frames = take.num_frames();
  file.num_frames = take.num_frames();
  file.num_markers = take.num_markers();
  file.frame_numbers.resize(static_cast<std::size_t>(take.num_frames()));
  file.times.resize(static_cast<std::size_t>(take.num_frames()));
  for (int f = 0; f < take.num_frames(); ++f) {
    file.frame_numbers[f] = take.first_frame + f;
    file.times[f] = take.rate > 0 ? static_cast<double>(take.first_frame + f - 1) / take.rate : 0.0;
  }
  return file;
}

}  // namespace kinrepair::trc
