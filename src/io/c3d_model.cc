// C3D data model: parameter accessors and lookups.
#include <algorithm>
#include <cmath>
#include <cstring>
#include <limits>

#include <fmt/format.h>

#include "io/c3d_binary.h"
#include "kinrepair/io/c3d.h"

namespace kinrepair::c3d {

using detail::host_f32;
using detail::host_i16;
using detail::iequals;

std::size_t Parameter::element_count() const {
  std::size_t n = 1;
  for (int d : dimensions) n *= static_cast<std::size_t>(std::max(d, 0));
  return n;
}

namespace {

void check_index(const Parameter& p, std::size_t i) {
  const std::size_t n = p.element_count();
  if (i >= n || (i + 1) * static_cast<std::size_t>(p.element_size()) > p.data.size()) {
    throw Error(fmt::format("C3D parameter {}: element {} out of range ({} elements)", p.name, i, n));
  }
}

// Float to int truncated toward zero, clamped (NaN -> 0).
int clamp_to_int(double v) {
  if (!(v == v)) return 0;
  if (v >= static_cast<double>(std::numeric_limits<int>::max())) return std::numeric_limits<int>::max();
  if (v <= static_cast<double>(std::numeric_limits<int>::min())) return std::numeric_limits<int>::min();
  return static_cast<int>(v);
}

std::string trim_right(std::string s) {
  while (!s.empty() && (s.back() == ' ' || s.back() == '\0')) s.pop_back();
  return s;
}

}  // namespace

int Parameter::as_int(std::size_t i) const {
  check_index(*this, i);
  switch (type) {
    case ParameterType::kChar:
    case ParameterType::kByte:
      return static_cast<std::int8_t>(data[i]);
    case ParameterType::kInt16:
      return host_i16(&data[2 * i]);
    case ParameterType::kFloat:
      return clamp_to_int(host_f32(&data[4 * i]));
  }
  return 0;
}

std::uint32_t Parameter::as_uint(std::size_t i) const {
  check_index(*this, i);
  switch (type) {
    case ParameterType::kChar:
    case ParameterType::kByte:
      return data[i];
    case ParameterType::kInt16:
      return static_cast<std::uint16_t>(host_i16(&data[2 * i]));
    case ParameterType::kFloat: {
      const float f = host_f32(&data[4 * i]);
      if (!(f > 0.0f)) return 0;
      if (f >= 4294967295.0f) return std::numeric_limits<std::uint32_t>::max();
      return static_cast<std::uint32_t>(f);
    }
  }
  return 0;
}

double Parameter::as_number(std::size_t i) const {
  check_index(*this, i);
  switch (type) {
    case ParameterType::kChar:
    case ParameterType::kByte:
      return static_cast<std::int8_t>(data[i]);
    case ParameterType::kInt16:
      return host_i16(&data[2 * i]);
    case ParameterType::kFloat:
      return host_f32(&data[4 * i]);
  }
  return 0.0;
}

std::size_t Parameter::string_count() const {
  if (type != ParameterType::kChar) return 0;
  if (dimensions.empty()) return 1;
  if (dimensions[0] <= 0) return 0;
  return element_count() / static_cast<std::size_t>(dimensions[0]);
}

std::string Parameter::as_string(std::size_t i) const {
  if (type != ParameterType::kChar)
    throw Error(fmt::format("C3D parameter {} is not a character array", name));
  if (i >= string_count()) {
    throw Error(
        fmt::format("C3D parameter {}: string {} out of range ({} strings)", name, i, string_count()));
  }
  const std::size_t width = dimensions.empty() ? 1 : static_cast<std::size_t>(dimensions[0]);
  const std::size_t begin = i * width;
  if (begin + width > data.size())
    throw Error(fmt::format("C3D parameter {}: data shorter than dimensions", name));
  return trim_right(std::string(reinterpret_cast<const char*>(data.data()) + begin, width));
}

std::vector<std::string> Parameter::strings() const {
  std::vector<std::string> out;
  const std::size_t n = string_count();
  out.reserve(n);
  for (std::size_t i = 0; i < n; ++i) out.push_back(as_string(i));
  return out;
}

Parameter Parameter::ints(std::string name, const std::vector<int>& values, bool scalar) {
  Parameter p;
  p.name = std::move(name);
  p.type = ParameterType::kInt16;
  if (!(scalar && values.size() == 1)) p.dimensions = {static_cast<int>(values.size())};
  p.data.resize(values.size() * 2);
  for (std::size_t i = 0; i < values.size(); ++i) {
    const auto v = static_cast<std::int16_t>(static_cast<std::uint16_t>(values[i]));
    std::memcpy(&p.data[2 * i], &v, 2);
  }
  return p;
}

Parameter Parameter::floats(std::string name, const std::vector<float>& values, bool scalar) {
  Parameter p;
  p.name = std::move(name);
  p.type = ParameterType::kFloat;
  if (!(scalar && values.size() == 1)) p.dimensions = {static_cast<int>(values.size())};
  p.data.resize(values.size() * 4);
  if (!values.empty()) std::memcpy(p.data.data(), values.data(), values.size() * 4);
  return p;
}

Parameter Parameter::chars(std::string name, const std::vector<std::string>& values) {
  Parameter p;
  p.name = std::move(name);
  p.type = ParameterType::kChar;
  std::size_t width = 0;
  for (const auto& v : values) width = std::max(width, v.size());
  width = std::min<std::size_t>(width, 255);
  p.dimensions = {static_cast<int>(width), static_cast<int>(values.size())};
  p.data.assign(width * values.size(), ' ');
  for (std::size_t i = 0; i < values.size(); ++i) {
    std::memcpy(&p.data[i * width], values[i].data(), std::min(width, values[i].size()));
  }
  return p;
}

Parameter Parameter::chars(std::string name, const std::string& value) {
  Parameter p;
  p.name = std::move(name);
  p.type = ParameterType::kChar;
  const std::size_t width = std::min<std::size_t>(value.size(), 255);
  p.dimensions = {static_cast<int>(width)};
  p.data.assign(value.begin(), value.begin() + static_cast<std::ptrdiff_t>(width));
  return p;
}

Parameter* Group::find(std::string_view parameter_name) {
  for (auto& p : parameters)
    if (iequals(p.name, parameter_name)) return &p;
  return nullptr;
}

const Parameter* Group::find(std::string_view parameter_name) const {
  return const_cast<Group*>(this)->find(parameter_name);
}

void PointData::resize(int num_frames, int num_points) {
  frames = num_frames;
  points = num_points;
  std::vector<float>().swap(word4);  // the reader fills it; other sizes would not match the samples
  const std::size_t n = static_cast<std::size_t>(num_frames) * static_cast<std::size_t>(num_points);
  if (xyz.capacity() < 3 * n) {
    std::vector<float>().swap(xyz);
    std::vector<float>().swap(residual);
    std::vector<std::uint8_t>().swap(cameras);
    detail::reserve_large(xyz, 3 * n);
    detail::reserve_large(residual, n);
    detail::reserve_large(cameras, n);
  }
  xyz.assign(3 * n, 0.0f);
  residual.assign(n, -1.0f);
  cameras.assign(n, 0);
}

Group* C3dFile::find_group(std::string_view name) {
  for (auto& g : groups)
    if (iequals(g.name, name)) return &g;
  return nullptr;
}

const Group* C3dFile::find_group(std::string_view name) const {
  return const_cast<C3dFile*>(this)->find_group(name);
}

Parameter* C3dFile::find(std::string_view group, std::string_view name) {
  Group* g = find_group(group);
  return g ? g->find(name) : nullptr;
}

const Parameter* C3dFile::find(std::string_view group, std::string_view name) const {
  return const_cast<C3dFile*>(this)->find(group, name);
}

Parameter& C3dFile::set_parameter(std::string_view group, Parameter parameter) {
  Group* g = find_group(group);
  if (!g) {
    int id = 1;
    for (const auto& other : groups) id = std::max(id, other.id + 1);
    if (id > 127) throw Error("C3D: no free group id left (at most 127 groups)");
    groups.push_back(Group{std::string(group), "", false, id, {}});
    g = &groups.back();
  }
  parameter.group_id = g->id;
  if (Parameter* existing = g->find(parameter.name)) {
    parameter.locked = existing->locked;
    if (parameter.description.empty()) parameter.description = existing->description;
    *existing = std::move(parameter);
    return *existing;
  }
  g->parameters.push_back(std::move(parameter));
  return g->parameters.back();
}

namespace {

// NAME, NAME2, NAME3, ... of a group read as one list of strings.
std::vector<std::string> joined_strings(const C3dFile& file, std::string_view group, std::string_view name) {
  std::vector<std::string> out;
  const Group* g = file.find_group(group);
  if (!g) return out;
  for (int k = 1; k < 1000; ++k) {
    const std::string pname = k == 1 ? std::string(name) : fmt::format("{}{}", name, k);
    const Parameter* p = g->find(pname);
    if (!p) break;
    if (p->type != ParameterType::kChar) continue;
    for (auto& s : p->strings()) out.push_back(std::move(s));
  }
  return out;
}

std::vector<std::string> fitted(std::vector<std::string> v, int n) {
  v.resize(static_cast<std::size_t>(std::max(n, 0)));
  return v;
}

}  // namespace

std::vector<std::string> C3dFile::point_labels() const {
  return fitted(joined_strings(*this, "POINT", "LABELS"), points.points);
}

std::vector<std::string> C3dFile::point_descriptions() const {
  return fitted(joined_strings(*this, "POINT", "DESCRIPTIONS"), points.points);
}

std::vector<std::string> C3dFile::analog_labels() const {
  return fitted(joined_strings(*this, "ANALOG", "LABELS"), analog.channels);
}

}  // namespace kinrepair::c3d
