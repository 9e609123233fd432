// C3D writer: Intel float files.
#include <algorithm>
#include <cmath>
#include <cstring>
#include <limits>

#include <fmt/format.h>

#include "io/c3d_binary.h"
#include "kinrepair/core/file_io.h"
#include "kinrepair/io/c3d.h"

namespace kinrepair::c3d {

using detail::store_f32_le;
using detail::store_u16_le;

namespace {

constexpr std::size_t kBlock = 512;

// Reads a count the way the reader does (unsigned 16-bit or float).
long count_of(const Parameter* p) { return p && p->size() > 0 ? static_cast<long>(p->as_uint()) : -1; }

// Sets GROUP:NAME to an int16 (unsigned) value unless it already reads as that value.
void ensure_count(C3dFile& f, const char* group, const char* name, long value) {
  if (count_of(f.find(group, name)) == value) return;
  if (value > 65535)
    throw Error(fmt::format("C3D write: {}:{} = {} does not fit 16 bits", group, name, value));
  f.set_parameter(group, Parameter::ints(name, {static_cast<int>(value)}, true));
}

void ensure_float(C3dFile& f, const char* group, const char* name, float value) {
  const Parameter* p = f.find(group, name);
  if (p && p->type == ParameterType::kFloat && p->size() == 1 && p->as_float() == value) return;
  f.set_parameter(group, Parameter::floats(name, {value}, true));
}

// The two 16-bit words (low, high) of a 32-bit frame number.
void ensure_field(C3dFile& f, const char* name, long value) {
  const Parameter* p = f.find("TRIAL", name);
  if (p && p->size() >= 2 && static_cast<long>(p->as_uint(0) + 65536L * p->as_uint(1)) == value) return;
  const int lo = static_cast<int>(value & 0xFFFF);
  const int hi = static_cast<int>((value >> 16) & 0xFFFF);
  f.set_parameter("TRIAL", Parameter::ints(name, {lo, hi}));
}

// Makes the parameters describe the data that will be written.
void refresh_parameters(C3dFile& f) {
  const long frames = f.points.frames;
  ensure_count(f, "POINT", "USED", f.points.points);
  ensure_float(f, "POINT", "SCALE", -std::abs(f.point_scale));
  ensure_float(f, "POINT", "RATE", static_cast<float>(f.point_rate));
  f.set_parameter("POINT", Parameter::ints("DATA_START", {0}, true));  // patched once the size is known
  if (frames <= 65535) {
    ensure_count(f, "POINT", "FRAMES", frames);
    if (f.find("POINT", "LONG_FRAMES")) ensure_float(f, "POINT", "LONG_FRAMES", static_cast<float>(frames));
  } else {
    // Long takes: FRAMES as float, C-Motion's LONG_FRAMES and Vicon's TRIAL fields.
    ensure_float(f, "POINT", "FRAMES", static_cast<float>(frames));
    ensure_float(f, "POINT", "LONG_FRAMES", static_cast<float>(frames));
  }
  const Parameter* start = f.find("TRIAL", "ACTUAL_START_FIELD");
  if (frames > 65535 || start) {
    ensure_field(f, "ACTUAL_START_FIELD", f.first_frame);
    ensure_field(f, "ACTUAL_END_FIELD", f.first_frame + frames - 1);
  }
  ensure_count(f, "ANALOG", "USED", f.analog.channels);
  if (f.analog.channels > 0 && !f.find("ANALOG", "RATE")) {
    ensure_float(f, "ANALOG", "RATE", static_cast<float>(f.analog_rate));
  }
}

std::size_t record_size(const Group& g) {
  return 2 + g.name.size() + 2 + 1 + std::min<std::size_t>(g.description.size(), 255);
}
std::size_t record_size(const Parameter& p) {
  return 2 + p.name.size() + 2 + 2 + p.dimensions.size() + p.data.size() + 1 +
         std::min<std::size_t>(p.description.size(), 255);
}

void check_record(const std::string& name, std::size_t size) {
  if (name.empty() || name.size() > 127) {
    throw Error(fmt::format("C3D write: name '{}' must have 1 to 127 characters", name));
  }
  if (size - 2 - name.size() > 32767) {
    throw Error(fmt::format("C3D write: parameter {} is too large for a record ({} bytes)", name, size));
  }
}

class Out {
 public:
  explicit Out(std::string& s) : s_(s) {}
  void byte(int v) { s_.push_back(static_cast<char>(static_cast<unsigned char>(v))); }
  void u16(std::uint16_t v) {
    unsigned char b[2];
    store_u16_le(b, v);
    s_.append(reinterpret_cast<char*>(b), 2);
  }
  void text(const std::string& t, std::size_t max) { s_.append(t.data(), std::min(t.size(), max)); }

 private:
  std::string& s_;
};

void write_parameters(std::string& out, const C3dFile& f, std::size_t blocks) {
  Out o(out);
  o.byte(1);
  o.byte(0x50);
  o.byte(static_cast<int>(blocks));
  o.byte(static_cast<int>(Processor::kIntel));
  // Flatten to records so the last one can carry offset 0 (end of list).
  std::size_t total = 0;
  for (const auto& g : f.groups) total += (g.name.empty() ? 0 : 1) + g.parameters.size();
  std::size_t n = 0;
  for (const auto& g : f.groups) {
    // A group without a name (parameters whose group record was missing) has no record of its own.
    if (!g.name.empty()) {
      ++n;
      const std::size_t size = record_size(g);
      o.byte(g.locked ? -static_cast<int>(g.name.size()) : static_cast<int>(g.name.size()));
      o.byte(-g.id);
      o.text(g.name, 127);
      o.u16(n == total ? 0 : static_cast<std::uint16_t>(size - 2 - g.name.size()));
      o.byte(static_cast<int>(std::min<std::size_t>(g.description.size(), 255)));
      o.text(g.description, 255);
    }
    for (const auto& p : g.parameters) {
      ++n;
      const std::size_t psize = record_size(p);
      o.byte(p.locked ? -static_cast<int>(p.name.size()) : static_cast<int>(p.name.size()));
      o.byte(g.id);
      o.text(p.name, 127);
      o.u16(n == total ? 0 : static_cast<std::uint16_t>(psize - 2 - p.name.size()));
      o.byte(static_cast<int>(p.type));
      o.byte(static_cast<int>(p.dimensions.size()));
      for (int d : p.dimensions) o.byte(d);
      // Host order to little-endian.
      if (p.type == ParameterType::kInt16) {
        for (std::size_t i = 0; i + 1 < p.data.size(); i += 2)
          o.u16(static_cast<std::uint16_t>(detail::host_i16(&p.data[i])));
      } else if (p.type == ParameterType::kFloat) {
        for (std::size_t i = 0; i + 3 < p.data.size(); i += 4) {
          unsigned char b[4];
          store_f32_le(b, detail::host_f32(&p.data[i]));
          out.append(reinterpret_cast<char*>(b), 4);
        }
      } else {
        out.append(reinterpret_cast<const char*>(p.data.data()), p.data.size());
      }
      o.byte(static_cast<int>(std::min<std::size_t>(p.description.size(), 255)));
      o.text(p.description, 255);
    }
  }
}

void check_sizes(const C3dFile& f) {
  const auto& p = f.points;
  if (p.frames < 0 || p.points < 0 || p.points > 65535) throw Error("C3D write: bad point counts");
  const std::size_t n = static_cast<std::size_t>(p.frames) * p.points;
  if (p.xyz.size() != 3 * n || p.residual.size() != n || p.cameras.size() != n) {
    throw Error(
        fmt::format("C3D write: point arrays do not match {} frames x {} points", p.frames, p.points));
  }
  const auto& a = f.analog;
  if (a.channels < 0 || a.samples_per_frame < 0) throw Error("C3D write: bad analog counts");
  const std::size_t per_frame = static_cast<std::size_t>(a.channels) * a.samples_per_frame;
  if (per_frame > 65535) throw Error("C3D write: more than 65535 analog values per frame");
  if (a.raw.size() != per_frame * static_cast<std::size_t>(p.frames) ||
      (per_frame > 0 && a.frames != p.frames)) {
    throw Error(
        fmt::format("C3D write: analog array does not match {} frames x {} values", p.frames, per_frame));
  }
}

}  // namespace

std::string serialize(const C3dFile& input) {
  check_sizes(input);
  C3dFile f;  // a copy of the metadata only (the data arrays are read from `input`)
  f.groups = input.groups;
  f.points.frames = input.points.frames;
  f.points.points = input.points.points;
  f.analog.channels = input.analog.channels;
  f.analog.samples_per_frame = input.analog.samples_per_frame;
  f.first_frame = input.first_frame;
  f.point_rate = input.point_rate;
  f.analog_rate = input.analog_rate;
  f.point_scale = input.point_scale == 0.0f || !std::isfinite(input.point_scale) ? -1.0f : input.point_scale;
  refresh_parameters(f);

  // Parameter section size, then the data start it implies.
  std::size_t records = 4 + 2;  // section header + a trailing zero pair
  for (const auto& g : f.groups) {
    if (g.id < 1 || g.id > 128)
      throw Error(fmt::format("C3D write: group {} has id {} (1 to 128)", g.name, g.id));
    if (!g.name.empty()) {
      check_record(g.name, record_size(g));
      records += record_size(g);
    }
    for (const auto& p : g.parameters) {
      check_record(p.name, record_size(p));
      records += record_size(p);
    }
  }
  std::size_t blocks = (records + kBlock - 1) / kBlock;
  if (blocks > 255)
    throw Error(fmt::format("C3D write: parameter section needs {} blocks (at most 255)", blocks));
  // The input's data start (header word 9) is kept while its parameter section holds ours: the
  // section is padded to the input's size rather than moving the data.
  if (const int in_start = input.header.data_start;
      input.header.parameter_block == 2 && in_start > static_cast<int>(2 + blocks) && in_start - 2 <= 255)
    blocks = static_cast<std::size_t>(in_start - 2);
  const int data_start = static_cast<int>(2 + blocks);
  {
    Parameter& ds = *f.find("POINT", "DATA_START");
    const auto v = static_cast<std::int16_t>(data_start);
    std::memcpy(ds.data.data(), &v, 2);
  }

  const std::size_t frames = static_cast<std::size_t>(f.points.frames);
  const std::size_t points = static_cast<std::size_t>(f.points.points);
  const std::size_t analog_per_frame =
      static_cast<std::size_t>(f.analog.channels) * f.analog.samples_per_frame;
  const std::size_t data_bytes = frames * (4 * points + analog_per_frame) * 4;
  std::string out;
  detail::reserve_large(out, (data_start - 1) * kBlock + data_bytes + kBlock);

  // Header: keep the words we do not decode, refresh the others.
  std::array<std::uint16_t, 256> w = input.header.words;
  const long last = static_cast<long>(f.first_frame) + static_cast<long>(frames) - 1;
  w[1] = static_cast<std::uint16_t>(points);
  w[2] = static_cast<std::uint16_t>(analog_per_frame);
  w[3] = static_cast<std::uint16_t>(std::clamp<long>(f.first_frame, 0, 65535));
  w[4] = static_cast<std::uint16_t>(std::clamp<long>(last, 0, 65535));  // last < first when empty
  w[8] = static_cast<std::uint16_t>(data_start);
  // Word 10 (analog samples per frame) describes nothing without analog values: keep the input's
  // (CMU files say 1 there; readers ignore it with word 3 = 0).
  if (analog_per_frame > 0) w[9] = static_cast<std::uint16_t>(f.analog.samples_per_frame);
  w[147] = 0;  // no label/range section
  w[148] = 0;
  out.resize(kBlock, '\0');
  auto* hb = reinterpret_cast<unsigned char*>(out.data());
  for (std::size_t i = 0; i < 256; ++i) store_u16_le(hb + 2 * i, w[i]);
  hb[0] = 2;
  hb[1] = 0x50;
  store_f32_le(hb + 12, -std::abs(f.point_scale));
  store_f32_le(hb + 20, static_cast<float>(f.point_rate));
  // Header events: times (floats), display flags and labels (bytes) rewritten from the decoded list.
  const auto& events = input.header.events;
  const std::size_t ne = std::min<std::size_t>(events.size(), 18);
  if (input.header.events_key || ne > 0) {
    store_u16_le(hb + 298, 12345);
    store_u16_le(hb + 300, static_cast<std::uint16_t>(ne));
    for (std::size_t i = 0; i < 18; ++i) {
      store_f32_le(hb + 304 + 4 * i, i < ne ? static_cast<float>(events[i].time) : 0.0f);
      hb[376 + i] = i < ne ? (events[i].displayed ? 0 : 1) : 0;
      for (std::size_t k = 0; k < 4; ++k) {
        hb[396 + 4 * i + k] =
            i < ne && k < events[i].label.size() ? static_cast<unsigned char>(events[i].label[k]) : ' ';
      }
    }
  }

  // Parameter section, padded to whole blocks.
  write_parameters(out, f, blocks);
  out.resize((static_cast<std::size_t>(data_start) - 1) * kBlock, '\0');

  // Data: points as float with word 4, then the analog raw values.
  const std::size_t header_end = out.size();
  out.resize(header_end + data_bytes);
  auto* dst = reinterpret_cast<unsigned char*>(out.data()) + header_end;
  const float abs_scale = std::abs(f.point_scale);
  const auto& pts = input.points;
  const bool keep_word4 = pts.word4.size() == pts.residual.size();
  const float* raw = input.analog.raw.data();
  for (std::size_t fr = 0; fr < frames; ++fr) {
    for (std::size_t p = 0; p < points; ++p, dst += 16) {
      const std::size_t i = fr * points + p;
      store_f32_le(dst, pts.xyz[3 * i]);
      store_f32_le(dst + 4, pts.xyz[3 * i + 1]);
      store_f32_le(dst + 8, pts.xyz[3 * i + 2]);
      float word4 = -1.0f;
      if (pts.residual[i] >= 0.0f) {
        const float r = std::clamp(std::round(pts.residual[i] / abs_scale), 0.0f, 255.0f);
        word4 = static_cast<float>(pts.cameras[i]) * 256.0f + r;
      }
      if (keep_word4 && pts.word4[i] != word4) {
        // The stored word where it still says what the sample says: untouched points keep their bytes.
        float res = 0.0f;
        std::uint8_t cam = 0;
        detail::decode_word4(detail::float_word4(pts.word4[i]), abs_scale, &res, &cam);
        if (res == pts.residual[i] && cam == pts.cameras[i]) word4 = pts.word4[i];
      }
      store_f32_le(dst + 12, word4);
    }
    for (std::size_t a = 0; a < analog_per_frame; ++a, dst += 4) store_f32_le(dst, *raw++);
  }
  out.resize((out.size() + kBlock - 1) / kBlock * kBlock, '\0');
  return out;
}

void write(const std::filesystem::path& path, const C3dFile& file,
           const std::vector<std::filesystem::path>& inputs) {
  const std::string bytes = serialize(file);
  write_file_atomically(path, bytes, inputs);
}

}  // namespace kinrepair::c3d
