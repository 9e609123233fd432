// C3D reader: header, parameter section, point/analog data, events.
//
// One pass over the in-memory bytes. Every count read from the file is checked against the
// bytes that are actually there before anything is allocated.
#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <limits>
#include <map>

#include <fmt/format.h>

#include "io/c3d_binary.h"
#include "kinrepair/core/file_io.h"
#include "kinrepair/io/c3d.h"

namespace kinrepair::c3d {

using detail::Decoder;
using detail::iequals;

namespace {

constexpr std::size_t kBlock = 512;

class Reader {
 public:
  Reader(std::string_view bytes, const std::string& name, Diagnostics* diag)
      : b_(reinterpret_cast<const unsigned char*>(bytes.data())),
        size_(bytes.size()),
        name_(name),
        diag_(diag) {}

  C3dFile run();

 private:
  [[noreturn]] void fail(std::size_t at, const std::string& message) const {
    throw FileError(name_, FileLocation::byte(static_cast<std::int64_t>(at)), message);
  }
  void warn(std::size_t at, std::string message, WarningKind kind = WarningKind::kOther) const {
    if (diag_) diag_->warn(FileLocation::byte(static_cast<std::int64_t>(at)), std::move(message), kind);
  }
  void warn(std::string message) const {
    if (diag_) diag_->warn(FileLocation{}, std::move(message));
  }

  void read_header(C3dFile& file);
  void read_parameters(C3dFile& file, std::size_t start);
  std::size_t natural_end(int id, std::size_t body, std::size_t limit) const;
  bool looks_like_record(std::size_t at, std::size_t limit) const;
  void settle_layout(C3dFile& file);
  void read_data(C3dFile& file);
  void read_events(C3dFile& file);
  void warn_duplicate_labels(const C3dFile& file) const;

  // Numeric list GROUP:NAME + NAME2 + ... (unsigned 16-bit reading when `unsigned_ints`).
  std::vector<double> numbers(const C3dFile& file, std::string_view group, std::string_view name,
                              bool unsigned_ints) const;

  const unsigned char* b_;
  std::size_t size_;
  const std::string& name_;
  Diagnostics* diag_;
  Decoder dec_;
  std::size_t param_start_ = 0;   // byte offset of the parameter section
  std::size_t param_end_ = 0;     // end of the last record read
  std::size_t data_offset_ = 0;   // byte offset of the data section
  std::size_t analog_words_ = 0;  // analog words per frame in the file (decoded or skipped)
  bool analog_unsigned_ = false;
};

C3dFile Reader::run() {
  if (size_ == 0) fail(0, "file is empty: expected a C3D header of 512 bytes");
  if (size_ < kBlock)
    fail(0, fmt::format("file is {} bytes: expected at least a 512-byte C3D header", size_));
  if (b_[1] != 0x50) {
    fail(1, fmt::format("not a C3D file: expected 0x50 at byte 1 of the header, found 0x{:02x}", b_[1]));
  }
  const int param_block = b_[0];
  if (param_block < 2) fail(0, fmt::format("parameter section block {} (expected 2 or more)", param_block));
  param_start_ = (static_cast<std::size_t>(param_block) - 1) * kBlock;
  if (param_start_ + 4 > size_) {
    fail(0, fmt::format("parameter section at block {} (byte {}) is past the end of the file ({} bytes)",
                        param_block, param_start_, size_));
  }
  const int proc = b_[param_start_ + 3];
  if (proc < 84 || proc > 86) {
    fail(param_start_ + 3,
         fmt::format("unknown processor type {} (expected 84 Intel, 85 DEC or 86 SGI/MIPS)", proc));
  }
  C3dFile file;
  file.processor = static_cast<Processor>(proc);
  dec_.processor = file.processor;
  file.header.parameter_block = param_block;
  read_header(file);
  read_parameters(file, param_start_);
  settle_layout(file);
  read_data(file);
  read_events(file);
  warn_duplicate_labels(file);
  return file;
}

void Reader::warn_duplicate_labels(const C3dFile& file) const {
  const auto labels = file.point_labels();
  std::map<std::string, int> first;
  std::string dups;
  int count = 0;
  for (int i = 0; i < static_cast<int>(labels.size()); ++i) {
    if (labels[i].empty()) continue;
    auto [it, inserted] = first.emplace(labels[i], i);
    if (!inserted && count++ < 10)
      dups += fmt::format(" {} (points {} and {})", labels[i], it->second + 1, i + 1);
  }
  if (count > 0) warn(fmt::format("{} duplicate point labels, kept as they are:{}", count, dups));
}

void Reader::read_header(C3dFile& file) {
  Header& h = file.header;
  for (std::size_t i = 0; i < 256; ++i) h.words[i] = dec_.u16(b_ + 2 * i);
  // Word n (1-based) is at byte 2 * (n - 1).
  auto word = [&](int n) { return static_cast<int>(dec_.u16(b_ + 2 * (n - 1))); };
  auto real = [&](int n) { return dec_.f32(b_ + 2 * (n - 1)); };
  h.point_count = word(2);
  h.analog_per_frame = word(3);
  h.first_frame = word(4);
  h.last_frame = word(5);
  h.max_gap = word(6);
  h.scale = real(7);
  h.data_start = word(9);
  h.analog_samples_per_frame = word(10);
  h.frame_rate = real(11);
  // Events: key 12345 in word 150, count in 151, times from word 153, flags from byte 376,
  // 4-character labels from byte 396.
  h.events_key = word(150) == 12345;
  if (h.events_key) {
    int count = word(151);
    if (count > 18) {
      warn(300, fmt::format("header says {} events, at most 18 fit: reading 18", count));
      count = 18;
    }
    for (int i = 0; i < count; ++i) {
      Event e;
      e.from_header = true;
      e.time = real(153 + 2 * i);
      e.displayed = b_[376 + i] == 0;
      std::string label(reinterpret_cast<const char*>(b_ + 396 + 4 * i), 4);
      while (!label.empty() && (label.back() == ' ' || label.back() == '\0')) label.pop_back();
      e.label = std::move(label);
      h.events.push_back(std::move(e));
    }
  }
}

// Where a record ends by its own contents (description included), or 0 when unknown.
std::size_t Reader::natural_end(int id, std::size_t body, std::size_t limit) const {
  if (id < 0) return body < limit ? body + 1 + b_[body] : 0;
  if (body + 2 > limit) return 0;
  const int type = static_cast<std::int8_t>(b_[body]);
  const int ndims = b_[body + 1];
  if ((type != -1 && type != 1 && type != 2 && type != 4) || ndims > 7 || body + 2 + ndims > limit) return 0;
  std::size_t bytes = static_cast<std::size_t>(std::abs(type));
  for (int d = 0; d < ndims; ++d) bytes *= b_[body + 2 + d];
  const std::size_t desc = body + 2 + ndims + bytes;
  return desc < limit ? desc + 1 + b_[desc] : 0;
}

// Whether a plausible record (or the end-of-list zero) starts at `at`.
bool Reader::looks_like_record(std::size_t at, std::size_t limit) const {
  if (at + 2 > limit) return false;
  if (b_[at] == 0) return true;
  const std::size_t len =
      static_cast<std::size_t>(std::abs(static_cast<int>(static_cast<std::int8_t>(b_[at]))));
  if (b_[at + 1] == 0 || at + 2 + len + 2 > limit) return false;
  for (std::size_t i = 0; i < len; ++i) {
    const unsigned char c = b_[at + 2 + i];
    if (c <= 0x20 || c > 0x7E) return false;
  }
  return true;
}

bool printable_name(const std::string& s) {
  for (unsigned char c : s)
    if (c < 0x20 || c > 0x7E) return false;
  return !s.empty();
}

void Reader::read_parameters(C3dFile& file, std::size_t start) {
  const int blocks = b_[start + 2];
  if (blocks == 0) {
    warn(start + 2, "no parameter section (0 blocks): using the header only");
    param_end_ = start + 4;
    return;
  }
  const std::size_t declared_end = start + static_cast<std::size_t>(blocks) * kBlock;
  // Records may run past the declared section (some writers miscount) but never into the data.
  std::size_t limit = size_;
  const std::size_t header_data =
      file.header.data_start > 0 ? (static_cast<std::size_t>(file.header.data_start) - 1) * kBlock : 0;
  if (header_data > start && header_data < limit) limit = header_data;
  if (declared_end > size_)
    warn(start + 2, fmt::format("parameter section of {} blocks runs past the end of the file", blocks));

  std::map<int, std::size_t> group_index;  // id -> first group with that id
  std::vector<Parameter> orphans;          // parameters seen before (or without) their group
  bool past_warned = false;
  std::size_t pos = start + 4;
  for (int guard = 0; pos + 2 <= limit && guard < 1 << 20; ++guard) {
    const int raw_len = static_cast<std::int8_t>(b_[pos]);
    const int id = static_cast<std::int8_t>(b_[pos + 1]);
    if (raw_len == 0) break;  // end of the list
    const std::size_t name_len = static_cast<std::size_t>(std::abs(raw_len));
    const std::size_t off_pos = pos + 2 + name_len;
    if (off_pos + 2 > limit) {
      warn(pos, "parameter section ends inside a record: ignoring the rest");
      break;
    }
    if (id == 0) {
      warn(pos, "parameter record with id 0: ignoring the rest of the parameter section");
      break;
    }
    std::string name(reinterpret_cast<const char*>(b_ + pos + 2), name_len);
    const int offset = dec_.i16(b_ + off_pos);
    const std::size_t body = off_pos + 2;
    // Where the record ends: the next record, or (last record) the limit.
    const bool last = offset == 0;
    std::size_t next = off_pos + static_cast<std::size_t>(std::max(offset, 0));
    const std::size_t min_body = id < 0 ? body : body + 2;
    if (!last && (offset < 0 || next < min_body || next > limit)) {
      // A pointer backwards, into its own record or past the section. Some writers got the byte
      // order of an offset wrong; else the record's own contents tell where it ends.
      const int swapped =
          static_cast<std::int16_t>(dec_.processor == Processor::kSgi ? detail::load_u16_le(b_ + off_pos)
                                                                      : detail::load_u16_be(b_ + off_pos));
      const std::size_t by_swap = swapped > 0 ? off_pos + static_cast<std::size_t>(swapped) : 0;
      const std::size_t by_content = natural_end(id, body, limit);
      std::size_t recovered = 0;
      const char* how = "";
      if (by_swap >= min_body && by_swap <= limit && looks_like_record(by_swap, limit)) {
        recovered = by_swap;
        how = "the byte-swapped offset";
      } else if (by_content >= min_body && by_content <= limit && looks_like_record(by_content, limit)) {
        recovered = by_content;
        how = "the record's contents";
      }
      if (recovered == 0) {
        if (offset > 0 && next > limit && limit == header_data) {
          warn(pos, fmt::format("record {} runs into the data section (byte {}): ignoring it and the rest of "
                                "the parameter section",
                                name, limit));
        } else {
          warn(off_pos, fmt::format("record {} has an impossible offset {} to the next record: "
                                    "ignoring it and the rest of the parameter section",
                                    name, offset));
        }
        break;
      }
      warn(off_pos, fmt::format("record {} has an impossible offset {} to the next record: continuing at "
                                "byte {} given by {}",
                                name, offset, recovered, how));
      next = recovered;
    }
    const std::size_t rec_end = last ? limit : next;
    if (!printable_name(name)) {
      warn(pos, "parameter record with a non-printable name: skipped");
      if (last) break;
      pos = next;
      continue;
    }
    if (!past_warned && rec_end > declared_end && !last) {
      warn(pos, fmt::format("parameter records run past the {} blocks the section header declares", blocks));
      past_warned = true;
    }
    // Description: a length byte then text, both inside the record.
    auto read_description = [&](std::size_t at, const std::string& what) -> std::string {
      if (at >= rec_end) {
        if (!last) warn(at, fmt::format("{}: no description length byte", what));
        return {};
      }
      std::size_t len = b_[at];
      if (at + 1 + len > rec_end) {
        warn(at, fmt::format("{}: description of {} bytes runs past the record: cut", what, len));
        len = rec_end - at - 1;
      }
      return std::string(reinterpret_cast<const char*>(b_ + at + 1), len);
    };

    if (id < 0) {
      Group g;
      g.name = std::move(name);
      g.locked = raw_len < 0;
      g.id = -id;
      g.description = read_description(body, g.name);
      if (group_index.count(g.id)) {
        warn(pos, fmt::format("group {} reuses id {} of group {}: kept, its parameters go to the first",
                              g.name, g.id, file.groups[group_index[g.id]].name));
      } else {
        group_index[g.id] = file.groups.size();
      }
      file.groups.push_back(std::move(g));
    } else {
      Parameter p;
      p.name = std::move(name);
      p.locked = raw_len < 0;
      p.group_id = id;
      bool ok = true;
      if (body + 2 > rec_end) {
        warn(body, fmt::format("parameter {}: record too short for type and dimensions: skipped", p.name));
        ok = false;
      }
      std::size_t data_at = 0;
      std::size_t data_bytes = 0;
      if (ok) {
        const int type = static_cast<std::int8_t>(b_[body]);
        const int ndims = b_[body + 1];
        if (type != -1 && type != 1 && type != 2 && type != 4) {
          warn(body,
               fmt::format("parameter {}: unknown type {} (expected -1, 1, 2 or 4): skipped", p.name, type));
          ok = false;
        } else if (ndims > 7) {
          warn(body + 1, fmt::format("parameter {}: {} dimensions (at most 7): skipped", p.name, ndims));
          ok = false;
        } else if (body + 2 + static_cast<std::size_t>(ndims) > rec_end) {
          warn(body + 1, fmt::format("parameter {}: dimensions run past the record: skipped", p.name));
          ok = false;
        } else {
          p.type = static_cast<ParameterType>(type);
          data_bytes = static_cast<std::size_t>(p.element_size());
          for (int d = 0; d < ndims; ++d) {
            p.dimensions.push_back(b_[body + 2 + d]);
            data_bytes *= b_[body + 2 + d];  // at most 4 * 255^7: no overflow in 64 bits
          }
          data_at = body + 2 + static_cast<std::size_t>(ndims);
          if (data_at + data_bytes > rec_end) {
            warn(data_at, fmt::format("parameter {}: {} bytes of data run past the record (next record at "
                                      "byte {}): skipped",
                                      p.name, data_bytes, rec_end));
            ok = false;
          }
        }
      }
      if (ok) {
        p.data.resize(data_bytes);
        // Convert to host order element by element.
        const unsigned char* src = b_ + data_at;
        if (p.type == ParameterType::kInt16) {
          for (std::size_t i = 0; i < data_bytes / 2; ++i) {
            const std::int16_t v = dec_.i16(src + 2 * i);
            std::memcpy(&p.data[2 * i], &v, 2);
          }
        } else if (p.type == ParameterType::kFloat) {
          for (std::size_t i = 0; i < data_bytes / 4; ++i) {
            const float v = dec_.f32(src + 4 * i);
            std::memcpy(&p.data[4 * i], &v, 4);
          }
        } else if (data_bytes > 0) {
          std::memcpy(p.data.data(), src, data_bytes);
        }
        p.description = read_description(data_at + data_bytes, p.name);
        auto it = group_index.find(p.group_id);
        if (it != group_index.end()) {
          file.groups[it->second].parameters.push_back(std::move(p));
        } else {
          orphans.push_back(std::move(p));
        }
      }
    }
    param_end_ = std::max(param_end_, last ? body : next);
    if (last) break;
    pos = next;
  }
  // Parameters listed before their group record join it; those without any group get one.
  for (auto& p : orphans) {
    auto it = group_index.find(p.group_id);
    if (it == group_index.end()) {
      warn(
          fmt::format("parameter {} belongs to group id {} which has no group record: "
                      "kept in an unnamed group",
                      p.name, p.group_id));
      group_index[p.group_id] = file.groups.size();
      file.groups.push_back(Group{"", "", false, p.group_id, {}});
      it = group_index.find(p.group_id);
    }
    file.groups[it->second].parameters.push_back(std::move(p));
  }
  if (param_end_ == 0) param_end_ = start + 4;
}

std::vector<double> Reader::numbers(const C3dFile& file, std::string_view group, std::string_view name,
                                    bool unsigned_ints) const {
  std::vector<double> out;
  const Group* g = file.find_group(group);
  if (!g) return out;
  for (int k = 1; k < 1000; ++k) {
    const std::string pname = k == 1 ? std::string(name) : fmt::format("{}{}", name, k);
    const Parameter* p = g->find(pname);
    if (!p) break;
    if (p->type == ParameterType::kChar) continue;
    for (std::size_t i = 0; i < p->size(); ++i) {
      out.push_back(unsigned_ints && p->type == ParameterType::kInt16 ? p->as_uint(i) : p->as_number(i));
    }
  }
  return out;
}

// Decides storage, counts, rates, data start and frames from header and parameters.
void Reader::settle_layout(C3dFile& file) {
  const Header& h = file.header;
  auto param = [&](std::string_view g, std::string_view n) -> const Parameter* {
    const Parameter* p = file.find(g, n);
    return p && p->size() > 0 ? p : nullptr;
  };
  const bool have_params = !file.groups.empty();
  auto missing = [&](const char* what, const std::string& used) {
    if (have_params) warn(fmt::format("{} missing: using the header ({})", what, used));
  };

  // Scale and storage: the header word, which describes the data block. POINT:SCALE only when
  // the header's is unusable (MACsample.c3d has a wrong POINT:SCALE: with it the subject's
  // shoulders are 0.57 m high and 0.16 m apart, with the header's 1.46 m and 0.40 m).
  auto usable = [](float v) { return v != 0.0f && std::isfinite(v); };
  float scale = h.scale;
  if (const Parameter* p = param("POINT", "SCALE")) {
    const float ps = p->as_float();
    if (!usable(h.scale) && usable(ps)) {
      warn(14, fmt::format("header scale {} is unusable: using POINT:SCALE {}", h.scale, ps));
      scale = ps;
    } else if (ps != h.scale) {
      warn(fmt::format("POINT:SCALE {} differs from the header scale {}: using the header", ps, h.scale));
    }
  } else {
    missing("POINT:SCALE", fmt::format("{}", h.scale));
  }
  if (!usable(scale)) {
    warn(14, fmt::format("point scale {} is unusable: assuming float storage with scale -1", scale));
    scale = -1.0f;
  }
  file.point_scale = scale;
  file.storage = scale < 0.0f ? Storage::kFloat : Storage::kInteger;

  // Number of points.
  int points = h.point_count;
  if (const Parameter* p = param("POINT", "USED")) {
    const int used = static_cast<int>(p->as_uint());
    if (used != h.point_count) {
      warn(2, fmt::format("POINT:USED {} differs from the header's {} points: using POINT:USED", used,
                          h.point_count));
    }
    points = used;
  } else {
    missing("POINT:USED", fmt::format("{} points", h.point_count));
  }

  const std::string format = [&] {
    const Parameter* p = file.find("ANALOG", "FORMAT");
    return p && p->type == ParameterType::kChar && p->string_count() > 0 ? p->as_string(0) : std::string();
  }();
  analog_unsigned_ = iequals(format, "UNSIGNED");

  // Rates.
  double rate = h.frame_rate;
  if (const Parameter* p = param("POINT", "RATE")) {
    const double pr = p->as_float();
    if (pr > 0.0 && std::isfinite(pr)) {
      if (std::abs(pr - h.frame_rate) > 1e-3 * pr) {
        warn(20, fmt::format("POINT:RATE {} differs from the header rate {}: using POINT:RATE", pr,
                             h.frame_rate));
      }
      rate = pr;
    }
  } else {
    missing("POINT:RATE", fmt::format("{} Hz", h.frame_rate));
  }
  if (!std::isfinite(rate) || rate < 0.0) rate = 0.0;
  file.point_rate = rate;

  // Data start: the header word, checked against POINT:DATA_START.
  int data_start = h.data_start;
  const int min_block = file.header.parameter_block + 1;
  const Parameter* ds_param = param("POINT", "DATA_START");
  const int ds = ds_param ? static_cast<int>(ds_param->as_uint()) : 0;
  if (!ds_param) missing("POINT:DATA_START", fmt::format("block {}", h.data_start));
  if (data_start < min_block && ds >= min_block) {
    warn(16,
         fmt::format("header data start block {} is impossible: using POINT:DATA_START {}", data_start, ds));
    data_start = ds;
  } else if (ds_param && ds != data_start) {
    warn(16, fmt::format("POINT:DATA_START {} differs from the header's block {}: using the header", ds,
                         data_start));
  }
  if (data_start < min_block) {
    fail(16, fmt::format("data section block {} is impossible (the parameters start at block {})", data_start,
                         file.header.parameter_block));
  }
  data_offset_ = (static_cast<std::size_t>(data_start) - 1) * kBlock;
  if (data_offset_ < param_end_) {
    warn(16, fmt::format("data section (byte {}) overlaps the parameter records (up to byte {})",
                         data_offset_, param_end_));
  }

  // Frames: header count unless it saturates; parameters for long takes.
  const long header_frames = h.last_frame >= h.first_frame ? h.last_frame - h.first_frame + 1 : 0;
  long frames = header_frames;
  long first = h.first_frame;
  const Parameter* long_frames = param("POINT", "LONG_FRAMES");
  const Parameter* frames_param = param("POINT", "FRAMES");
  const Parameter* start_field = param("TRIAL", "ACTUAL_START_FIELD");
  const Parameter* end_field = param("TRIAL", "ACTUAL_END_FIELD");
  long param_frames = -1;
  std::string source;
  if (long_frames) {
    param_frames = static_cast<long>(long_frames->as_uint());
    source = "POINT:LONG_FRAMES";
  } else if (start_field && end_field && start_field->size() >= 2 && end_field->size() >= 2) {
    // Two 16-bit words, low then high: a 32-bit frame number.
    const long s = start_field->as_uint(0) + 65536L * start_field->as_uint(1);
    const long e = end_field->as_uint(0) + 65536L * end_field->as_uint(1);
    if (e >= s) {
      param_frames = e - s + 1;
      source = "TRIAL:ACTUAL_START_FIELD/ACTUAL_END_FIELD";
      if (s != first) {
        if (h.last_frame < 65535) {
          warn(6, fmt::format("TRIAL:ACTUAL_START_FIELD {} differs from the header's first frame {}: "
                              "using the header",
                              s, first));
        } else {
          first = s;
        }
      }
    }
  }
  if (param_frames < 0 && frames_param) {
    param_frames = static_cast<long>(frames_param->as_uint());
    source = "POINT:FRAMES";
  }
  if (param_frames >= 0 && param_frames != header_frames) {
    if (h.last_frame == 65535 || header_frames == 0) {
      frames = param_frames;
    } else {
      warn(8, fmt::format("{} says {} frames, the header {} (frames {}-{}): using {}", source, param_frames,
                          header_frames, h.first_frame, h.last_frame,
                          param_frames > header_frames ? "the header" : source));
      frames = std::min(param_frames, header_frames);
    }
  }
  file.first_frame = static_cast<int>(std::min<long>(first, std::numeric_limits<int>::max()));

  const std::size_t word = file.storage == Storage::kFloat ? 4 : 2;
  const std::size_t available = data_offset_ < size_ ? size_ - data_offset_ : 0;

  // Analog layout: header word 3 is the per-frame total, ANALOG:USED the channels, word 10 the
  // samples per frame. When they disagree, the candidate that best fills the data section wins.
  struct Layout {
    int channels, spf;
    std::size_t words;  // analog words per frame in the file (channels x spf, or skipped)
    const char* source;
  };
  auto decoded = [](int c, int n, const char* src) {
    return Layout{c, n, static_cast<std::size_t>(c) * static_cast<std::size_t>(n), src};
  };
  std::vector<Layout> layouts;
  const int per_frame = h.analog_per_frame;
  const int hs = h.analog_samples_per_frame;
  const Parameter* analog_used = param("ANALOG", "USED");
  const Parameter* analog_rate = param("ANALOG", "RATE");
  if (analog_used) {
    const int used = static_cast<int>(analog_used->as_uint());
    if (used == 0) {
      layouts.push_back({0, 0, 0, "ANALOG:USED 0"});
      if (per_frame > 0) layouts.push_back({0, 0, static_cast<std::size_t>(per_frame), "header word 3"});
    } else {
      if (per_frame % used == 0 && per_frame > 0) {
        layouts.push_back(decoded(used, per_frame / used, "header word 3 / ANALOG:USED"));
      }
      if (hs > 0) layouts.push_back(decoded(used, hs, "ANALOG:USED x header word 10"));
      if (analog_rate && rate > 0.0) {
        const double ratio = analog_rate->as_number() / rate;
        const long r = std::lround(ratio);
        if (r > 0 && r < 65536 && std::abs(ratio - static_cast<double>(r)) < 1e-3 * ratio) {
          layouts.push_back(decoded(used, static_cast<int>(r), "ANALOG:USED x ANALOG:RATE / POINT:RATE"));
        }
      }
    }
  } else if (per_frame > 0 && hs > 0 && per_frame % hs == 0) {
    layouts.push_back(decoded(per_frame / hs, hs, "header words 3 and 10"));
    if (have_params)
      warn(fmt::format("ANALOG:USED missing: using {} channels from the header", per_frame / hs));
  }
  if (layouts.empty() && per_frame > 0) {
    layouts.push_back({0, 0, static_cast<std::size_t>(per_frame), "header word 3 (channel split unknown)"});
  }
  auto frame_bytes_of = [&](const Layout& l) {
    return (4 * static_cast<std::size_t>(points) + l.words) * word;
  };
  Layout layout{0, 0, 0, "none"};
  if (!layouts.empty()) {
    layout = layouts.front();
    // Least unused bytes among the layouts that fit; the first one when none fits.
    std::size_t best_slack = std::numeric_limits<std::size_t>::max();
    for (const auto& l : layouts) {
      const std::size_t need = static_cast<std::size_t>(frames) * frame_bytes_of(l);
      if (need <= available && available - need < best_slack) {
        best_slack = available - need;
        layout = l;
      }
    }
    for (const auto& l : layouts) {
      if (l.words != layout.words) {
        warn(4, fmt::format("analog layout: {} gives {} channels x {} samples per frame ({} values), {} "
                            "gives {} x {} ({}): using the latter, which fits the data section",
                            l.source, l.channels, l.spf, l.words, layout.source, layout.channels, layout.spf,
                            layout.words));
        break;
      }
    }
  }
  const int channels = layout.channels;
  const int spf = layout.spf;
  // Without a usable channel split the header total is still skipped in every frame.
  const std::size_t analog_words = layout.words;
  if (channels == 0 && layout.words > 0) {
    warn(4, fmt::format("header says {} analog values per frame but {}: analog data not read", per_frame,
                        analog_used ? "ANALOG:USED is 0" : "their channel split is unknown"));
  }
  file.analog_rate = rate * spf;
  if (channels > 0 && analog_rate) {
    const double ar = analog_rate->as_number();
    if (std::abs(ar - file.analog_rate) > 1e-3 * std::max(ar, 1.0)) {
      warn(fmt::format("ANALOG:RATE {} disagrees with point rate x samples per frame = {} Hz: using {} Hz",
                       ar, file.analog_rate, file.analog_rate));
    }
  } else if (channels > 0 && have_params) {
    warn(fmt::format("ANALOG:RATE missing: using point rate x samples per frame = {} Hz", file.analog_rate));
  }

  // Check the counts against the bytes present: read the whole frames there are.
  const std::size_t frame_bytes = (4 * static_cast<std::size_t>(points)) * word + analog_words * word;
  if (frame_bytes > 0) {
    const std::size_t fit = available / frame_bytes;
    if (static_cast<std::size_t>(frames) > fit) {
      if (fit == 0) {
        fail(data_offset_, fmt::format("data section holds {} bytes but one frame of {} points and {} analog "
                                       "values needs {} bytes ({} frames declared)",
                                       available, points, analog_words, frame_bytes, frames));
      }
      warn(data_offset_ + fit * frame_bytes,
           fmt::format("data section truncated: {} frames declared, {} complete frames present: reading {}",
                       frames, fit, fit),
           WarningKind::kTruncated);
      frames = static_cast<long>(fit);
    }
  }
  if (frames > std::numeric_limits<int>::max() / 2) frames = 0;  // only possible without any data words
  file.points.frames = static_cast<int>(frames);
  file.points.points = points;
  file.analog.frames = static_cast<int>(frames);
  file.analog.channels = channels;
  file.analog.samples_per_frame = spf;
  analog_words_ = analog_words;

  if (const Parameter* p = file.find("POINT", "UNITS");
      p && p->type == ParameterType::kChar && p->string_count()) {
    file.point_units = p->as_string(0);
  } else if (points > 0) {
    if (have_params) warn("POINT:UNITS missing: assuming mm");
    file.point_units = "mm";
  }
}

using detail::decode_word4;
using detail::float_word4;

// The data section, specialised per processor and storage so the inner loop is branch-free.
template <Processor P, Storage S>
struct FrameDecoder {
  static std::uint16_t u16(const unsigned char* p) {
    if constexpr (P == Processor::kSgi)
      return detail::load_u16_be(p);
    else
      return detail::load_u16_le(p);
  }
  static float f32(const unsigned char* p) {
    if constexpr (P == Processor::kIntel) {
      return std::bit_cast<float>(detail::load_u32_le(p));
    } else if constexpr (P == Processor::kSgi) {
      return std::bit_cast<float>(detail::load_u32_be(p));
    } else {
      return detail::vax_bits_to_float((static_cast<std::uint32_t>(detail::load_u16_le(p)) << 16) |
                                       detail::load_u16_le(p + 2));
    }
  }
  static constexpr std::size_t kWord = S == Storage::kFloat ? 4 : 2;

  static void run(const unsigned char* src, std::size_t frames, PointData& pts, AnalogData& an,
                  std::size_t analog_words, float scale, bool analog_unsigned) {
    const std::size_t points = static_cast<std::size_t>(pts.points);
    const float abs_scale = std::abs(scale);
    float* xyz = pts.xyz.data();
    float* res = pts.residual.data();
    std::uint8_t* cam = pts.cameras.data();
    float* w4 = pts.word4.data();
    const std::size_t channels_words = static_cast<std::size_t>(an.channels) * an.samples_per_frame;
    float* raw = an.raw.data();
    for (std::size_t f = 0; f < frames; ++f) {
      // Points: X, Y, Z, word 4.
      for (std::size_t p = 0; p < points; ++p, src += 4 * kWord, xyz += 3, ++res, ++cam, ++w4) {
        if constexpr (S == Storage::kFloat) {
          xyz[0] = f32(src);
          xyz[1] = f32(src + 4);
          xyz[2] = f32(src + 8);
          *w4 = f32(src + 12);
          decode_word4(float_word4(*w4), abs_scale, res, cam);
        } else {
          xyz[0] = static_cast<float>(static_cast<std::int16_t>(u16(src))) * scale;
          xyz[1] = static_cast<float>(static_cast<std::int16_t>(u16(src + 2))) * scale;
          xyz[2] = static_cast<float>(static_cast<std::int16_t>(u16(src + 4))) * scale;
          const auto w = static_cast<std::int16_t>(u16(src + 6));
          *w4 = static_cast<float>(w);
          decode_word4(w, abs_scale, res, cam);
        }
      }
      // Analog block (skipped when its channel layout is unknown).
      if (channels_words > 0) {
        for (std::size_t i = 0; i < channels_words; ++i, src += kWord) {
          if constexpr (S == Storage::kFloat) {
            *raw++ = f32(src);
          } else if (analog_unsigned) {
            *raw++ = static_cast<float>(u16(src));
          } else {
            *raw++ = static_cast<float>(static_cast<std::int16_t>(u16(src)));
          }
        }
      } else {
        src += analog_words * kWord;
      }
    }
  }
};

template <Processor P>
void decode_frames(Storage s, const unsigned char* src, std::size_t frames, PointData& pts, AnalogData& an,
                   std::size_t analog_words, float scale, bool analog_unsigned) {
  if (s == Storage::kFloat) {
    FrameDecoder<P, Storage::kFloat>::run(src, frames, pts, an, analog_words, scale, analog_unsigned);
  } else {
    FrameDecoder<P, Storage::kInteger>::run(src, frames, pts, an, analog_words, scale, analog_unsigned);
  }
}

void Reader::read_data(C3dFile& file) {
  PointData& pts = file.points;
  AnalogData& an = file.analog;
  const std::size_t frames = static_cast<std::size_t>(pts.frames);
  // Sizes were checked against the file in settle_layout (frames x frame bytes <= available).
  pts.resize(pts.frames, pts.points);
  detail::reserve_large(pts.word4, pts.residual.size());
  pts.word4.assign(pts.residual.size(), -1.0f);
  const std::size_t analog_values = frames * static_cast<std::size_t>(an.channels) * an.samples_per_frame;
  detail::reserve_large(an.raw, analog_values);
  an.raw.assign(analog_values, 0.0f);
  const unsigned char* src = b_ + std::min(data_offset_, size_);
  if (frames > 0 && (pts.points > 0 || analog_words_ > 0)) {
    switch (file.processor) {
      case Processor::kIntel:
        decode_frames<Processor::kIntel>(file.storage, src, frames, pts, an, analog_words_, file.point_scale,
                                         analog_unsigned_);
        break;
      case Processor::kDec:
        decode_frames<Processor::kDec>(file.storage, src, frames, pts, an, analog_words_, file.point_scale,
                                       analog_unsigned_);
        break;
      case Processor::kSgi:
        decode_frames<Processor::kSgi>(file.storage, src, frames, pts, an, analog_words_, file.point_scale,
                                       analog_unsigned_);
        break;
    }
  }
  // Analog scaling: (raw - OFFSET[c]) x SCALE[c] x GEN_SCALE.
  const std::size_t channels = static_cast<std::size_t>(an.channels);
  if (channels == 0) return;
  std::vector<double> offset = numbers(file, "ANALOG", "OFFSET", analog_unsigned_);
  std::vector<double> scale = numbers(file, "ANALOG", "SCALE", false);
  const std::vector<double> gen = numbers(file, "ANALOG", "GEN_SCALE", false);
  if (offset.size() < channels) {
    warn(fmt::format("ANALOG:OFFSET has {} values for {} channels: the others get offset 0", offset.size(),
                     channels));
  }
  if (scale.size() < channels) {
    warn(fmt::format("ANALOG:SCALE has {} values for {} channels: the others get scale 1", scale.size(),
                     channels));
  }
  offset.resize(channels, 0.0);
  scale.resize(channels, 1.0);
  if (gen.empty()) warn("ANALOG:GEN_SCALE missing: using 1");
  an.gen_scale = gen.empty() ? 1.0 : gen[0];
  an.offset = std::move(offset);
  an.scale = std::move(scale);
  detail::reserve_large(an.values, an.raw.size());
  an.values.resize(an.raw.size());
  std::vector<double> factor(channels);
  for (std::size_t c = 0; c < channels; ++c) factor[c] = an.scale[c] * an.gen_scale;
  for (std::size_t i = 0; i < an.raw.size();) {
    for (std::size_t c = 0; c < channels; ++c, ++i) an.values[i] = (an.raw[i] - an.offset[c]) * factor[c];
  }
}

void Reader::read_events(C3dFile& file) {
  file.events = file.header.events;
  const Group* g = file.find_group("EVENT");
  if (!g) return;
  const Parameter* used = g->find("USED");
  const Parameter* times = g->find("TIMES");
  if (!used || used->size() == 0 || !times) return;
  std::size_t n = used->as_uint();
  if (times->size() / 2 < n) {
    warn(fmt::format("EVENT:USED is {} but EVENT:TIMES holds {} times: reading {}", n, times->size() / 2,
                     times->size() / 2));
    n = times->size() / 2;
  }
  auto strings = [&](const char* name) {
    const Parameter* p = g->find(name);
    return p ? p->strings() : std::vector<std::string>{};
  };
  const auto labels = strings("LABELS");
  const auto contexts = strings("CONTEXTS");
  const auto descriptions = strings("DESCRIPTIONS");
  const auto subjects = strings("SUBJECTS");
  // TIMES is dimensioned [2, n]: minutes, seconds of each event.
  for (std::size_t i = 0; i < n; ++i) {
    Event e;
    e.time = times->as_number(2 * i) * 60.0 + times->as_number(2 * i + 1);
    if (i < labels.size()) e.label = labels[i];
    if (i < contexts.size()) e.context = contexts[i];
    if (i < descriptions.size()) e.description = descriptions[i];
    if (i < subjects.size()) e.subject = subjects[i];
    file.events.push_back(std::move(e));
  }
}

}  // namespace

C3dFile parse(std::string_view bytes, const std::string& name_for_messages, Diagnostics* diag) {
  return Reader(bytes, name_for_messages, diag).run();
}

C3dFile read(const std::filesystem::path& path, Diagnostics* diag) {
  // One read into a buffer sized from the file (huge pages for big files): for a 150 MB take this
  // is ~10x faster than growing a string. Other files go through the shared read_file().
  std::error_code ec;
  const auto size = std::filesystem::file_size(path, ec);
  if (ec || size < (std::uintmax_t{16} << 20)) {
    const std::string bytes = read_file(path);
    return parse(bytes, path.string(), diag);
  }
  std::FILE* f = std::fopen(path.c_str(), "rb");
  if (!f) throw FileError(path.string(), {}, fmt::format("cannot open: {}", std::strerror(errno)));
  std::vector<char> buffer;
  detail::reserve_large(buffer, static_cast<std::size_t>(size));
  buffer.resize(static_cast<std::size_t>(size));
  const std::size_t got = std::fread(buffer.data(), 1, buffer.size(), f);
  const bool failed = std::ferror(f) != 0 || got != buffer.size() || std::fgetc(f) != EOF;
  std::fclose(f);
  if (failed) {
    // Changed while reading, or a read error: fall back to the plain reader, which reports it.
    const std::string bytes = read_file(path);
    return parse(bytes, path.string(), diag);
  }
  return parse(std::string_view(buffer.data(), buffer.size()), path.string(), diag);
}

}  // namespace kinrepair::c3d
