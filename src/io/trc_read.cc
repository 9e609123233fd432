// TRC reader: one pass to find the rows and the widest one, one pass to parse the cells.
#include <fmt/format.h>

#include <algorithm>
#include <cctype>
#include <charconv>
#include <climits>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <optional>
#include <string>
#include <string_view>
#include <system_error>
#include <vector>

#include "kinrepair/core/file_io.h"
#include "kinrepair/io/trc.h"

namespace kinrepair::trc {
namespace {

// Largest |coordinate| accepted, in the file's units: far beyond any capture volume, and small
// enough that converting to metres and back can never overflow.
constexpr double kMaxAbsCoordinate = 1e15;
// A take may hold at most this many samples more than the text has bytes (see plan_take()).
constexpr std::uint64_t kSampleAllowance = std::uint64_t{1} << 18;

// Padding inside a cell: spaces, and a stray CR of a mixed line-end file.
bool is_pad(char c) { return c == ' ' || c == '\r' || c == '\f' || c == '\v'; }

std::string_view trim(std::string_view s) {
  std::size_t b = 0, e = s.size();
  while (b < e && is_pad(s[b])) ++b;
  while (e > b && is_pad(s[e - 1])) --e;
  return s.substr(b, e - b);
}

// A whole cell as a double: an optional '+', then what std::from_chars accepts ("nan", "inf"
// included). False when the cell is not exactly one number or is out of double's range.
bool parse_double(std::string_view s, double& value) {
  const char* b = s.data();
  const char* e = b + s.size();
  if (b != e && *b == '+') {
    ++b;
    if (b != e && *b == '-') return false;
  }
  if (b == e) return false;
  const auto r = std::from_chars(b, e, value);
  return r.ec == std::errc() && r.ptr == e;
}

// A whole cell as an integer: "12", and also "12.0" (some writers print counts as reals).
bool parse_integer(std::string_view s, long long& value) {
  const char* b = s.data();
  const char* e = b + s.size();
  if (b != e && *b == '+') ++b;
  if (b == e || *b == '+') return false;
  const auto r = std::from_chars(b, e, value);
  if (r.ec == std::errc() && r.ptr == e) return true;
  double d = 0.0;
  if (!parse_double(s, d) || !std::isfinite(d) || d != std::floor(d) || std::fabs(d) > 9e15) return false;
  value = static_cast<long long>(d);
  return true;
}

// A text field (label, file name, header key) as the writer will reproduce it: a stray CR inside
// becomes a space, padding is trimmed.
std::string clean_text(std::string_view s) {
  std::string out(s);
  std::replace(out.begin(), out.end(), '\r', ' ');
  return std::string(trim(out));
}

bool iequals(std::string_view a, std::string_view b) {
  return a.size() == b.size() && std::equal(a.begin(), a.end(), b.begin(), [](char x, char y) {
           return std::tolower(static_cast<unsigned char>(x)) == std::tolower(static_cast<unsigned char>(y));
         });
}

// A cell quoted for a message, cut short when long.
std::string quote(std::string_view cell) {
  if (cell.size() > 24) return fmt::format("'{}...'", cell.substr(0, 24));
  return fmt::format("'{}'", cell);
}

// Splits one line into cells: on tabs when the line has a tab (cells trimmed, blanks kept), else
// on runs of spaces (no blank cells possible there).
class CellCursor {
 public:
  explicit CellCursor(std::string_view line)
      : line_(line), tabbed_(std::memchr(line.data(), '\t', line.size()) != nullptr) {}

  bool tabbed() const { return tabbed_; }

  // The next cell, or false after the last one.
  bool next(std::string_view& cell) {
    if (tabbed_) {
      if (pos_ > line_.size()) return false;
      const std::size_t tab = line_.find('\t', pos_);
      const std::size_t end = tab == std::string_view::npos ? line_.size() : tab;
      cell = trim(line_.substr(pos_, end - pos_));
      pos_ = end + 1;
      return true;
    }
    while (pos_ < line_.size() && is_pad(line_[pos_])) ++pos_;
    if (pos_ >= line_.size()) return false;
    std::size_t end = pos_;
    while (end < line_.size() && !is_pad(line_[end])) ++end;
    cell = line_.substr(pos_, end - pos_);
    pos_ = end;
    return true;
  }

 private:
  std::string_view line_;
  bool tabbed_;
  std::size_t pos_ = 0;
};

// The non-blank cells of a line.
std::vector<std::string_view> tokens(std::string_view line) {
  std::vector<std::string_view> out;
  CellCursor cursor(line);
  std::string_view cell;
  while (cursor.next(cell)) {
    if (!cell.empty()) out.push_back(cell);
  }
  return out;
}

// Lines of the text without their ends. LF or CRLF; a text with no LF at all splits on CR.
class LineReader {
 public:
  explicit LineReader(std::string_view text) : text_(text) {
    sep_ =
        text.find('\n') == std::string_view::npos && text.find('\r') != std::string_view::npos ? '\r' : '\n';
    crlf_ = sep_ == '\n' && text.find("\r\n") != std::string_view::npos;
  }

  // The next line, or false at the end of the text (a final line end opens no new line).
  bool next(std::string_view& line) {
    if (pos_ >= text_.size()) return false;
    const std::size_t end = text_.find(sep_, pos_);
    terminated_ = end != std::string_view::npos;
    const std::size_t stop = terminated_ ? end : text_.size();
    line = text_.substr(pos_, stop - pos_);
    if (sep_ == '\n' && !line.empty() && line.back() == '\r') line.remove_suffix(1);
    pos_ = terminated_ ? end + 1 : text_.size();
    ++number_;
    return true;
  }

  std::int64_t number() const { return number_; }  // of the line last returned, 1-based
  bool terminated() const { return terminated_; }  // whether that line had a line end
  bool crlf() const { return crlf_; }

 private:
  std::string_view text_;
  std::size_t pos_ = 0;
  std::int64_t number_ = 0;
  char sep_ = '\n';
  bool terminated_ = true;
  bool crlf_ = false;
};

// A data row found by the first pass.
struct Row {
  std::string_view text;
  std::int64_t line = 0;
  std::int64_t coordinate_cells = 0;  // cells after Time, up to the last non-blank one
};

// Cells after Frame# and Time up to the last non-blank cell (0 when there are none).
std::int64_t count_coordinate_cells(std::string_view line) {
  if (std::memchr(line.data(), '\t', line.size()) != nullptr) {
    std::size_t end = line.size();
    while (end > 0 && (is_pad(line[end - 1]) || line[end - 1] == '\t')) --end;
    const auto tabs = std::count(line.begin(), line.begin() + static_cast<std::ptrdiff_t>(end), '\t');
    return std::max<std::int64_t>(0, tabs - 1);
  }
  std::int64_t cells = 0;
  CellCursor cursor(line);
  std::string_view cell;
  while (cursor.next(cell)) ++cells;
  return std::max<std::int64_t>(0, cells - 2);
}

bool is_blank_line(std::string_view line) {
  return std::all_of(line.begin(), line.end(), [](char c) { return c == '\t' || is_pad(c); });
}

// Reads the cells of one data row into `positions`/`valid` (one entry per marker, already
// cleared). Returns an error message, or an empty string when the row is good.
std::string parse_row(const Row& row, const std::vector<std::string>& labels, double metres_per_unit,
                      int& frame, double& time, Eigen::Vector3d* positions, std::uint8_t* valid) {
  CellCursor cursor(row.text);
  std::string_view cell;
  long long number = 0;
  // Frame# and Time.
  if (!cursor.next(cell) || !parse_integer(cell, number))
    return fmt::format("expected a frame number in the Frame# column, found {}", quote(cell));
  if (number < INT_MIN || number > INT_MAX) return fmt::format("frame number {} is out of range", number);
  frame = static_cast<int>(number);
  if (!cursor.next(cell) || cell.empty()) return "expected a time in the Time column, found nothing";
  if (!parse_double(cell, time) || !std::isfinite(time))
    return fmt::format("expected a time in the Time column, found {}", quote(cell));
  // Coordinates, three cells per marker; cells past the end of the row are blank.
  const int markers = static_cast<int>(labels.size());
  bool more = true;
  for (int m = 0; m < markers && more; ++m) {
    double xyz[3];
    int present = 0;
    for (int k = 0; k < 3; ++k) {
      std::string_view c;
      if (more) more = cursor.next(c);
      if (!more || c.empty()) continue;
      if (!parse_double(c, xyz[k])) {
        return fmt::format("column {} ({} of marker '{}'): expected a number, found {}", 3 + 3 * m + k,
                           "XYZ"[k], labels[m], quote(c));
      }
      if (std::isnan(xyz[k])) continue;
      if (!(std::fabs(xyz[k]) <= kMaxAbsCoordinate)) {
        return fmt::format("column {} ({} of marker '{}'): coordinate {} is out of range (|v| <= 1e15)",
                           3 + 3 * m + k, "XYZ"[k], labels[m], quote(c));
      }
      ++present;
    }
    if (present == 3) {
      positions[m] = Eigen::Vector3d(xyz[0], xyz[1], xyz[2]) * metres_per_unit;
      valid[m] = 1;
    } else if (present != 0) {
      return fmt::format("marker '{}' (columns {}-{}) has only {} of X, Y, Z; expected all three or none",
                         labels[m], 3 + 3 * m, 5 + 3 * m, present);
    }
  }
  // Anything left must be blank (the widest row defines the markers, so only padding remains).
  while (cursor.next(cell)) {
    if (!cell.empty()) return fmt::format("unexpected cell {} after the last marker", quote(cell));
  }
  return {};
}

// Header values by key; remembers which keys were seen.
struct HeaderValues {
  std::optional<std::string_view> data_rate, camera_rate, num_frames, num_markers, units, orig_data_rate,
      orig_data_start_frame, orig_num_frames;
};

// The header keys this reader knows, and where their values go.
struct KnownKey {
  std::string_view name;
  std::optional<std::string_view> HeaderValues::*field;
};
constexpr KnownKey kKnownKeys[] = {
    {"DataRate", &HeaderValues::data_rate},
    {"CameraRate", &HeaderValues::camera_rate},
    {"NumFrames", &HeaderValues::num_frames},
    {"NumMarkers", &HeaderValues::num_markers},
    {"Units", &HeaderValues::units},
    {"OrigDataRate", &HeaderValues::orig_data_rate},
    {"OrigDataStartFrame", &HeaderValues::orig_data_start_frame},
    {"OrigNumFrames", &HeaderValues::orig_num_frames},
};

}  // namespace

TrcFile parse(std::string_view text, const std::string& name, Diagnostics* diagnostics) {
  auto warn = [&](FileLocation where, std::string message, WarningKind kind = WarningKind::kOther) {
    if (diagnostics) diagnostics->warn(where, std::move(message), kind);
  };
  if (text.size() > static_cast<std::size_t>(INT_MAX))
    throw FileError(name, {}, "file is larger than 2 GiB; not a plausible TRC file");
  // A UTF-8 byte order mark is not part of the first key.
  if (text.substr(0, 3) == "\xEF\xBB\xBF") text.remove_prefix(3);
  if (is_blank_line(text)) throw FileError(name, FileLocation::line(1), "empty file: expected a TRC header");

  TrcFile file;
  LineReader lines(text);
  std::string_view line;
  auto need_line = [&](const char* what) {
    if (!lines.next(line)) {
      throw FileError(name, FileLocation::line(lines.number() + 1),
                      fmt::format("the file ends inside the header: expected {}", what));
    }
  };
  file.crlf = lines.crlf();

  // Line 1: PathFileType <version> <format> <file name>.
  need_line("the PathFileType line");
  {
    std::string_view rest = trim(line);
    constexpr std::string_view kKey = "PathFileType";
    if (rest.size() < kKey.size() || !iequals(rest.substr(0, kKey.size()), kKey)) {
      throw FileError(
          name, FileLocation::line(1),
          fmt::format("expected 'PathFileType' at the start (not a TRC file?), found {}", quote(rest)));
    }
    rest.remove_prefix(kKey.size());
    auto take_word = [&rest]() {
      std::size_t b = 0;
      while (b < rest.size() && (rest[b] == '\t' || is_pad(rest[b]))) ++b;
      std::size_t e = b;
      while (e < rest.size() && rest[e] != '\t' && !is_pad(rest[e])) ++e;
      const std::string_view word = rest.substr(b, e - b);
      rest.remove_prefix(e);
      return word;
    };
    file.path_file_type = clean_text(take_word());
    file.coordinate_format = clean_text(take_word());
    std::size_t b = 0, e = rest.size();
    while (b < e && (rest[b] == '\t' || is_pad(rest[b]))) ++b;
    while (e > b && (rest[e - 1] == '\t' || is_pad(rest[e - 1]))) --e;
    file.file_name = clean_text(rest.substr(b, e - b));
  }

  // Lines 2-3: keys and values, matched in order of the non-blank cells (some writers put blank
  // cells between the values).
  need_line("the header keys (DataRate CameraRate NumFrames ...) on line 2");
  const std::vector<std::string_view> keys = tokens(line);
  need_line("the header values on line 3");
  const std::vector<std::string_view> values = tokens(line);
  if (keys.size() != values.size()) {
    warn(FileLocation::line(3),
         fmt::format("the header has {} keys on line 2 but {} values on line 3", keys.size(), values.size()));
  }
  HeaderValues h;
  for (std::size_t i = 0; i < std::min(keys.size(), values.size()); ++i) {
    const std::string_view k = keys[i];
    const std::string_view v = values[i];
    const auto known = std::find_if(std::begin(kKnownKeys), std::end(kKnownKeys),
                                    [k](const KnownKey& key) { return iequals(k, key.name); });
    if (known != std::end(kKnownKeys)) {
      h.*(known->field) = v;
    } else {
      file.extra_header.emplace_back(clean_text(k), clean_text(v));
    }
  }
  // DataRate is required: without it the take has no time base.
  if (!h.data_rate) throw FileError(name, FileLocation::line(2), "no DataRate in the header");
  if (!parse_double(*h.data_rate, file.data_rate) || !std::isfinite(file.data_rate) || file.data_rate <= 0) {
    throw FileError(name, FileLocation::line(3),
                    fmt::format("DataRate: expected a positive number of frames per second, found {}",
                                quote(*h.data_rate)));
  }
  // The unit decides the scale of everything: an unknown one is an error, not a guess.
  double metres_per = 1e-3;
  if (!h.units) {
    warn(FileLocation::line(2), "no Units in the header; assuming mm");
  } else {
    metres_per = metres_per_unit(*h.units);
    if (metres_per == 0.0) {
      throw FileError(name, FileLocation::line(3),
                      fmt::format("unknown Units {} (expected mm, cm, dm, m, in or ft)", quote(*h.units)));
    }
    file.units = std::string(*h.units);
  }
  // Optional numbers: unreadable ones are reported and dropped.
  auto optional_real = [&](const std::optional<std::string_view>& v,
                           const char* key) -> std::optional<double> {
    double d = 0.0;
    if (!v) return std::nullopt;
    if (parse_double(*v, d) && std::isfinite(d) && d > 0) return d;
    warn(FileLocation::line(3),
         fmt::format("{}: expected a positive number, found {}; ignored", key, quote(*v)));
    return std::nullopt;
  };
  auto optional_integer = [&](const std::optional<std::string_view>& v,
                              const char* key) -> std::optional<long long> {
    long long n = 0;
    if (!v) return std::nullopt;
    if (parse_integer(*v, n)) return n;
    warn(FileLocation::line(3), fmt::format("{}: expected an integer, found {}; ignored", key, quote(*v)));
    return std::nullopt;
  };
  file.camera_rate = optional_real(h.camera_rate, "CameraRate");
  file.orig_data_rate = optional_real(h.orig_data_rate, "OrigDataRate");
  file.num_frames = optional_integer(h.num_frames, "NumFrames");
  file.num_markers = optional_integer(h.num_markers, "NumMarkers");
  file.orig_data_start_frame = optional_integer(h.orig_data_start_frame, "OrigDataStartFrame");
  file.orig_num_frames = optional_integer(h.orig_num_frames, "OrigNumFrames");

  // Line 4: labels. One per three columns in the usual layout (label, blank, blank); when the
  // labels are not on that grid (space-separated files) they are taken one per marker in order.
  need_line("the label line (Frame# Time <labels>) on line 4");
  std::vector<std::string> labels;
  {
    CellCursor cursor(line);
    std::string_view cell;
    std::vector<std::pair<std::size_t, std::string_view>> found;
    std::string_view first;
    for (std::size_t index = 0; cursor.next(cell); ++index) {
      if (index == 0) first = cell;
      if (index >= 2 && !cell.empty()) found.emplace_back(index, cell);
    }
    if (!iequals(first, "Frame#")) {
      warn(FileLocation::line(4),
           fmt::format("expected 'Frame#' to start the label line, found {}", quote(first)));
    }
    const bool on_grid =
        std::all_of(found.begin(), found.end(), [](const auto& f) { return (f.first - 2) % 3 == 0; });
    if (on_grid) {
      if (!found.empty()) labels.resize((found.back().first - 2) / 3 + 1);
      for (const auto& [index, text] : found) labels[(index - 2) / 3] = clean_text(text);
    } else {
      if (cursor.tabbed()) {
        warn(FileLocation::line(4),
             "labels are not one per three columns; taking them in order, one per marker");
      }
      for (const auto& f : found) labels.push_back(clean_text(f.second));
    }
  }

  // Line 5 names the coordinates (X1 Y1 Z1 ...); it is skipped, unless it already holds data.
  std::vector<Row> rows;
  bool last_terminated = true;
  auto add_row = [&](std::string_view text_line) {
    if (is_blank_line(text_line)) return;
    rows.push_back({text_line, lines.number(), count_coordinate_cells(text_line)});
    last_terminated = lines.terminated();
  };
  if (lines.next(line)) {
    CellCursor cursor(line);
    std::string_view cell;
    long long frame = 0;
    if (cursor.next(cell) && parse_integer(cell, frame)) {
      warn(FileLocation::line(5), "no X1 Y1 Z1 line after the labels; line 5 is read as data");
      add_row(line);
    }
  }
  // First pass: the data rows and their widths.
  while (lines.next(line)) add_row(line);

  // A last row cut short (no line end, and narrower than the row before) is dropped.
  auto drop_last = [&](const std::string& why) {
    warn(FileLocation::line(rows.back().line), fmt::format("last row looks truncated ({}); dropped", why),
         WarningKind::kTruncated);
    rows.pop_back();
    last_terminated = true;
  };
  if (!last_terminated && rows.size() >= 2 &&
      rows.back().coordinate_cells < rows[rows.size() - 2].coordinate_cells) {
    drop_last("it has fewer cells than the row before and no line end");
  }

  // Markers: the labels, plus any columns of data beyond them.
  std::int64_t data_markers = 0;
  for (const Row& r : rows) data_markers = std::max(data_markers, (r.coordinate_cells + 2) / 3);
  const std::int64_t label_count = static_cast<std::int64_t>(labels.size());
  std::int64_t markers = std::max(label_count, data_markers);
  // Never allocate more than the text can justify: a dense take has ~30 bytes per sample.
  auto check_size = [&]() {
    const std::uint64_t samples =
        static_cast<std::uint64_t>(rows.size()) * static_cast<std::uint64_t>(markers);
    if (samples > text.size() + kSampleAllowance) {
      throw FileError(name, FileLocation::line(4),
                      fmt::format("{} rows x {} markers is far more data than a file of {} bytes can hold; "
                                  "rows or the label line are implausibly long",
                                  rows.size(), markers, text.size()));
    }
  };
  check_size();
  if (data_markers > label_count) {
    warn(FileLocation::line(4), fmt::format("the data has {} markers but only {} labels; the rest are "
                                            "named Marker<k>",
                                            data_markers, label_count));
  }
  labels.resize(static_cast<std::size_t>(markers));
  for (std::size_t m = 0; m < labels.size(); ++m) {
    if (labels[m].empty()) labels[m] = fmt::format("Marker{}", m + 1);
  }

  // A last row without line end that does not parse is taken for a cut-off write, not an error.
  if (!last_terminated && !rows.empty()) {
    std::vector<Eigen::Vector3d> positions(labels.size());
    std::vector<std::uint8_t> valid(labels.size(), 0);
    int frame = 0;
    double time = 0.0;
    const std::string error =
        parse_row(rows.back(), labels, metres_per, frame, time, positions.data(), valid.data());
    if (!error.empty()) drop_last(error);
  }

  // Second pass: the cells.
  const int frames = static_cast<int>(rows.size());
  MarkerTake& take = file.take;
  take.resize(frames, static_cast<int>(markers));
  take.labels = std::move(labels);
  take.rate = file.data_rate;
  take.source_units = std::string(file.units);
  std::transform(take.source_units.begin(), take.source_units.end(), take.source_units.begin(),
                 [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  take.gap_rule = "blank or NaN cell";
  file.frame_numbers.resize(rows.size());
  file.times.resize(rows.size());
  Eigen::Vector3d* positions = take.positions().data();
  std::uint8_t* valid = take.valid_mask().data();
  std::int64_t frame_breaks = 0;
  std::int64_t first_break_line = 0;
  for (int f = 0; f < frames; ++f) {
    const std::size_t offset = static_cast<std::size_t>(f) * static_cast<std::size_t>(markers);
    const std::string error = parse_row(rows[f], take.labels, metres_per, file.frame_numbers[f],
                                        file.times[f], positions + offset, valid + offset);
    if (!error.empty()) throw FileError(name, FileLocation::line(rows[f].line), error);
    // Frames should count up by one; the take assumes they do.
    if (f > 0 && static_cast<long long>(file.frame_numbers[f]) != file.frame_numbers[f - 1] + 1LL) {
      if (frame_breaks++ == 0) first_break_line = rows[f].line;
    }
  }
  if (frame_breaks > 0) {
    warn(FileLocation::line(first_break_line),
         fmt::format("frame numbers do not count up by one ({} places); the take treats rows as consecutive",
                     frame_breaks));
  }
  take.first_frame =
      frames > 0
          ? file.frame_numbers[0]
          : static_cast<int>(std::clamp<long long>(file.orig_data_start_frame.value_or(1), INT_MIN, INT_MAX));

  // Header counts that disagree with the data: the data wins.
  if (file.num_frames && *file.num_frames != frames) {
    warn(FileLocation::line(3), fmt::format("NumFrames says {} but the file has {} data rows; using the rows",
                                            *file.num_frames, frames));
  }
  if (file.num_markers && *file.num_markers != markers) {
    warn(FileLocation::line(3),
         fmt::format("NumMarkers says {} but the labels and data give {} markers; using {}",
                     *file.num_markers, markers, markers));
  }
  return file;
}

TrcFile read(const std::filesystem::path& path, Diagnostics* diagnostics) {
  const std::string text = read_file(path);
  return parse(text, path.string(), diagnostics);
}

}  // namespace kinrepair::trc
