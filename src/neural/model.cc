// The neural model: file format, validation and the Eigen forward pass (neural/model.h).
#include "kinrepair/neural/model.h"

#include <algorithm>
#include <bit>
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <cstring>
#include <thread>

#include <fmt/format.h>
#include <nlohmann/json.hpp>
#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>
#include <tbb/task_arena.h>

#include "core/json_text.h"
#include "kinrepair/core/error.h"
#include "kinrepair/core/file_io.h"

#ifndef KINREPAIR_MODEL_DIR
#define KINREPAIR_MODEL_DIR "models"
#endif

namespace kinrepair {
namespace {

constexpr char kMagic[8] = {'K', 'R', 'N', 'N', 'M', 'O', 'D', 'L'};
constexpr std::uint32_t kVersion = 1;
constexpr int kBlockFrames = 256;

static_assert(std::endian::native == std::endian::little, "the model format is little-endian; add byte swaps");

std::uint64_t fnv1a(const char* data, std::size_t n) {
  std::uint64_t h = 1469598103934665603ull;
  for (std::size_t i = 0; i < n; ++i) {
    h ^= static_cast<unsigned char>(data[i]);
    h *= 1099511628211ull;
  }
  return h;
}

template <typename T>
void put(std::string& out, T value) {
  char b[sizeof(T)];
  std::memcpy(b, &value, sizeof(T));
  out.append(b, sizeof(T));
}

nlohmann::json floats_json(const float* v, std::size_t n) {
  nlohmann::json a = nlohmann::json::array();
  for (std::size_t i = 0; i < n; ++i) a.push_back(static_cast<double>(v[i]));
  return a;
}

Eigen::VectorXf json_vector(const nlohmann::json& a) {
  Eigen::VectorXf v(static_cast<Eigen::Index>(a.size()));
  for (std::size_t i = 0; i < a.size(); ++i) v(static_cast<Eigen::Index>(i)) = static_cast<float>(a[i].get<double>());
  return v;
}

int resolve_threads(int n) {
  return n > 0 ? n : static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
}

}  // namespace

std::size_t NeuralModel::num_weights() const {
  std::size_t n = 0;
  for (const NeuralLayer& l : layers) n += static_cast<std::size_t>(l.weight.size() + l.bias.size());
  return n;
}

void NeuralModel::allocate_layers() {
  layers.clear();
  auto add = [&](int rows, int cols) {
    NeuralLayer l;
    l.weight = Eigen::MatrixXf::Zero(rows, cols);
    l.bias = Eigen::VectorXf::Zero(rows);
    layers.push_back(std::move(l));
  };
  add(width, num_inputs());
  for (int b = 0; b < blocks; ++b) {
    add(width, width);
    add(width, width);
  }
  add(num_outputs(), width);
}

void NeuralModel::validate() const {
  const int m = num_markers(), j = num_joints();
  if (m < 3) throw Error(fmt::format("neural model: {} markers (at least 3 needed)", m));
  if (j < 1) throw Error("neural model: no joints");
  if (attachments.size() != markers.size()) throw Error("neural model: one attachment list per marker needed");
  for (int k = 0; k < m; ++k) {
    double sum = 0.0;
    if (attachments[k].empty()) throw Error(fmt::format("neural model: marker {} has no attachment", markers[k]));
    for (const NeuralAttachment& a : attachments[k]) {
      if (std::find(joints.begin(), joints.end(), a.joint) == joints.end())
        throw Error(fmt::format("neural model: marker {} attached to unknown joint '{}'", markers[k], a.joint));
      if (!(a.weight > 0.0 && std::isfinite(a.weight)))
        throw Error(fmt::format("neural model: marker {} has a bad weight", markers[k]));
      sum += a.weight;
    }
    if (std::abs(sum - 1.0) > 1e-4) throw Error(fmt::format("neural model: weights of {} do not sum to 1", markers[k]));
  }
  if (parents.size() != joints.size()) throw Error("neural model: one parent per joint needed");
  for (int i = 0; i < j; ++i)
    if (parents[i] >= i || (i > 0 && parents[i] < 0) || (i == 0 && parents[i] != -1))
      throw Error(fmt::format("neural model: joint {} has a bad parent", joints[i]));
  if (torso_markers.size() < 3 || torso_layout.size() != torso_markers.size())
    throw Error("neural model: at least 3 torso markers with one layout point each needed");
  for (std::size_t k = 0; k < torso_markers.size(); ++k) {
    if (std::find(markers.begin(), markers.end(), torso_markers[k]) == markers.end())
      throw Error(fmt::format("neural model: torso marker '{}' is not a model marker", torso_markers[k]));
    if (!torso_layout[k].allFinite()) throw Error("neural model: torso layout not finite");
  }
  if (width < 1 || blocks < 0) throw Error("neural model: bad network size");
  auto check_stats = [](const Eigen::VectorXf& mean, const Eigen::VectorXf& sd, int n, const char* what) {
    if (mean.size() != n || sd.size() != n)
      throw Error(fmt::format("neural model: {} normalisation has {} / {} values, {} expected", what, mean.size(),
                              sd.size(), n));
    if (!mean.allFinite() || !sd.allFinite() || !(sd.minCoeff() > 0.0f))
      throw Error(fmt::format("neural model: {} normalisation not finite or std <= 0", what));
  };
  check_stats(input_mean, input_std, num_inputs(), "input");
  check_stats(output_mean, output_std, num_outputs(), "output");
  if (layers.size() != static_cast<std::size_t>(2 + 2 * blocks))
    throw Error(fmt::format("neural model: {} layers, {} expected", layers.size(), 2 + 2 * blocks));
  for (std::size_t i = 0; i < layers.size(); ++i) {
    const int rows = i + 1 == layers.size() ? num_outputs() : width;
    const int cols = i == 0 ? num_inputs() : width;
    const NeuralLayer& l = layers[i];
    if (l.weight.rows() != rows || l.weight.cols() != cols || l.bias.size() != rows)
      throw Error(fmt::format("neural model: layer {} is {}x{}, {}x{} expected", i, l.weight.rows(), l.weight.cols(),
                              rows, cols));
    if (!l.weight.allFinite() || !l.bias.allFinite())
      throw Error(fmt::format("neural model: layer {} has non-finite weights", i));
  }
  if (check_inputs.size() != check_outputs.size()) throw Error("neural model: check inputs and outputs differ in count");
  for (std::size_t i = 0; i < check_inputs.size(); ++i)
    if (check_inputs[i].size() != static_cast<std::size_t>(num_inputs()) ||
        check_outputs[i].size() != static_cast<std::size_t>(num_outputs()))
      throw Error("neural model: a check vector has the wrong size");
}

void NeuralModel::forward(const float* inputs, int frames, float* outputs, int num_threads) const {
  if (frames <= 0) return;
  const int in = num_inputs(), out = num_outputs();
  const int nblocks = (frames + kBlockFrames - 1) / kBlockFrames;
  auto run = [&](int b) {
    const int first = b * kBlockFrames;
    const int n = std::min(kBlockFrames, frames - first);
    Eigen::Map<const Eigen::MatrixXf> x_raw(inputs + static_cast<std::size_t>(first) * in, in, n);
    Eigen::MatrixXf x = (x_raw.colwise() - input_mean).array().colwise() / input_std.array();
    Eigen::MatrixXf h = layers[0].weight * x;
    h.colwise() += layers[0].bias;
    h = h.cwiseMax(0.0f);
    Eigen::MatrixXf t(width, n);
    for (int k = 0; k < blocks; ++k) {
      const NeuralLayer& l1 = layers[static_cast<std::size_t>(1 + 2 * k)];
      const NeuralLayer& l2 = layers[static_cast<std::size_t>(2 + 2 * k)];
      t.noalias() = l1.weight * h;
      t.colwise() += l1.bias;
      t = t.cwiseMax(0.0f);
      h.noalias() += l2.weight * t;
      h.colwise() += l2.bias;
      h = h.cwiseMax(0.0f);
    }
    const NeuralLayer& lo = layers.back();
    Eigen::Map<Eigen::MatrixXf> y(outputs + static_cast<std::size_t>(first) * out, out, n);
    y.noalias() = lo.weight * h;
    y.colwise() += lo.bias;
    y = (y.array().colwise() * output_std.array()).colwise() + output_mean.array();
  };
  const int threads = std::min(resolve_threads(num_threads), nblocks);
  if (threads <= 1) {
    for (int b = 0; b < nblocks; ++b) run(b);
    return;
  }
  tbb::task_arena arena(threads);
  arena.execute([&] {
    tbb::parallel_for(tbb::blocked_range<int>(0, nblocks, 1), [&](const tbb::blocked_range<int>& r) {
      for (int b = r.begin(); b < r.end(); ++b) run(b);
    });
  });
}

std::string serialize_neural_model(const NeuralModel& model) {
  model.validate();
  nlohmann::json h;
  h["format"] = "kinrepair-neural";
  h["version"] = 1;
  h["marker_set"] = model.marker_set;
  h["markers"] = model.markers;
  nlohmann::json att = nlohmann::json::array();
  for (const auto& list : model.attachments) {
    nlohmann::json a = nlohmann::json::array();
    for (const NeuralAttachment& x : list) a.push_back({{"joint", x.joint}, {"weight", x.weight}});
    att.push_back(a);
  }
  h["attachments"] = att;
  h["joints"] = model.joints;
  h["parents"] = model.parents;
  h["torso_markers"] = model.torso_markers;
  nlohmann::json layout = nlohmann::json::array();
  for (const Eigen::Vector3d& p : model.torso_layout) layout.push_back({p.x(), p.y(), p.z()});
  h["torso_layout"] = layout;
  h["network"] = {{"inputs", model.num_inputs()}, {"outputs", model.num_outputs()}, {"width", model.width},
                  {"blocks", model.blocks}};
  h["normalisation"] = {
      {"input_mean", floats_json(model.input_mean.data(), static_cast<std::size_t>(model.input_mean.size()))},
      {"input_std", floats_json(model.input_std.data(), static_cast<std::size_t>(model.input_std.size()))},
      {"output_mean", floats_json(model.output_mean.data(), static_cast<std::size_t>(model.output_mean.size()))},
      {"output_std", floats_json(model.output_std.data(), static_cast<std::size_t>(model.output_std.size()))}};
  nlohmann::json ci = nlohmann::json::array(), co = nlohmann::json::array();
  for (const auto& v : model.check_inputs) ci.push_back(floats_json(v.data(), v.size()));
  for (const auto& v : model.check_outputs) co.push_back(floats_json(v.data(), v.size()));
  h["check"] = {{"inputs", ci}, {"outputs", co}};
  try {
    h["training"] = nlohmann::json::parse(model.training_json);
  } catch (const nlohmann::json::exception& e) {
    throw Error(fmt::format("neural model: training_json is not JSON: {}", e.what()));
  }
  if (!h["training"].is_object()) throw Error("neural model: training_json is not a JSON object");
  const std::string header = h.dump();

  std::string out;
  out.reserve(header.size() + model.num_weights() * 4 + 64);
  out.append(kMagic, 8);
  put<std::uint32_t>(out, kVersion);
  put<std::uint32_t>(out, 0);
  put<std::uint64_t>(out, header.size());
  out += header;
  put<std::uint64_t>(out, model.num_weights());
  for (const NeuralLayer& l : model.layers) {
    // Row-major weights, then the bias.
    for (Eigen::Index r = 0; r < l.weight.rows(); ++r)
      for (Eigen::Index c = 0; c < l.weight.cols(); ++c) put<float>(out, l.weight(r, c));
    for (Eigen::Index r = 0; r < l.bias.size(); ++r) put<float>(out, l.bias(r));
  }
  put<std::uint64_t>(out, fnv1a(out.data(), out.size()));
  return out;
}

NeuralModel parse_neural_model(std::string_view bytes, const std::string& path) {
  auto fail = [&](std::size_t at, const std::string& what) -> FileError {
    return FileError(path, FileLocation::byte(static_cast<std::int64_t>(at)), what);
  };
  std::size_t pos = 0;
  auto need = [&](std::size_t n, const char* what) {
    if (bytes.size() - pos < n)
      throw fail(pos, fmt::format("file ends inside the {} ({} bytes needed, {} left)", what, n, bytes.size() - pos));
  };
  auto get_u32 = [&] {
    std::uint32_t v;
    std::memcpy(&v, bytes.data() + pos, 4);
    pos += 4;
    return v;
  };
  auto get_u64 = [&] {
    std::uint64_t v;
    std::memcpy(&v, bytes.data() + pos, 8);
    pos += 8;
    return v;
  };
  need(8, "magic");
  if (std::memcmp(bytes.data(), kMagic, 8) != 0) throw fail(0, "not a kinrepair neural model (magic KRNNMODL expected)");
  pos = 8;
  need(16, "file header");
  const std::uint32_t version = get_u32();
  if (version != kVersion) throw fail(8, fmt::format("model format version {} (only {} is known)", version, kVersion));
  get_u32();
  const std::uint64_t header_len = get_u64();
  if (header_len > bytes.size() - pos)
    throw fail(16, fmt::format("JSON header of {} bytes does not fit the file ({} bytes left)", header_len,
                               bytes.size() - pos));
  const std::size_t header_pos = pos;
  const std::string_view header_text = bytes.substr(pos, static_cast<std::size_t>(header_len));
  pos += static_cast<std::size_t>(header_len);
  need(8, "weight count");
  const std::uint64_t count = get_u64();
  const std::size_t weights_pos = pos;
  if (count > (bytes.size() - pos) / 4) throw fail(pos - 8, fmt::format("file ends inside the {} weights", count));
  pos += static_cast<std::size_t>(count) * 4;
  need(8, "hash");
  const std::uint64_t stored_hash = get_u64();
  if (pos != bytes.size()) throw fail(pos, fmt::format("{} bytes after the end of the model", bytes.size() - pos));
  if (fnv1a(bytes.data(), pos - 8) != stored_hash)
    throw fail(pos - 8, "hash mismatch: the file is damaged (FNV-1a of the bytes before it differs)");

  NeuralModel model;
  nlohmann::json h;
  try {
    h = nlohmann::json::parse(header_text);
  } catch (const nlohmann::json::parse_error& e) {
    throw fail(header_pos + (e.byte > 0 ? e.byte - 1 : 0), fmt::format("JSON header: {}", e.what()));
  } catch (const nlohmann::json::exception& e) {  // out_of_range: a number too large for a double
    throw fail(header_pos, fmt::format("JSON header: {}", e.what()));
  }
  try {
    if (h.at("format").get<std::string>() != "kinrepair-neural" || h.at("version").get<int>() != 1)
      throw fail(header_pos, "JSON header: format \"kinrepair-neural\" version 1 expected");
    model.marker_set = h.at("marker_set").get<std::string>();
    model.markers = h.at("markers").get<std::vector<std::string>>();
    for (const auto& list : h.at("attachments")) {
      std::vector<NeuralAttachment> a;
      for (const auto& x : list) a.push_back({x.at("joint").get<std::string>(), x.at("weight").get<double>()});
      model.attachments.push_back(std::move(a));
    }
    model.joints = h.at("joints").get<std::vector<std::string>>();
    model.parents = h.at("parents").get<std::vector<int>>();
    model.torso_markers = h.at("torso_markers").get<std::vector<std::string>>();
    for (const auto& p : h.at("torso_layout")) {
      if (p.size() != 3) throw fail(header_pos, "JSON header: torso_layout points need 3 coordinates");
      model.torso_layout.emplace_back(p[0].get<double>(), p[1].get<double>(), p[2].get<double>());
    }
    const auto& net = h.at("network");
    model.width = net.at("width").get<int>();
    model.blocks = net.at("blocks").get<int>();
    if (net.at("inputs").get<int>() != model.num_inputs() || net.at("outputs").get<int>() != model.num_outputs())
      throw fail(header_pos, "JSON header: network inputs/outputs do not match the markers and joints");
    if (model.width < 1 || model.width > 65536 || model.blocks < 0 || model.blocks > 1000)
      throw fail(header_pos, "JSON header: network width or blocks out of range");
    const auto& norm = h.at("normalisation");
    model.input_mean = json_vector(norm.at("input_mean"));
    model.input_std = json_vector(norm.at("input_std"));
    model.output_mean = json_vector(norm.at("output_mean"));
    model.output_std = json_vector(norm.at("output_std"));
    if (h.contains("check")) {
      for (const auto& v : h["check"].at("inputs")) model.check_inputs.push_back(v.get<std::vector<float>>());
      for (const auto& v : h["check"].at("outputs")) model.check_outputs.push_back(v.get<std::vector<float>>());
    }
    if (h.contains("training")) model.training_json = dump_json(h["training"]);
  } catch (const nlohmann::json::exception& e) {
    throw fail(header_pos, fmt::format("JSON header: {}", e.what()));
  }

  // Weights: the count must match the sizes the header gives.
  const std::uint64_t expected = static_cast<std::uint64_t>(model.width) * (model.num_inputs() + 1) +
                                 static_cast<std::uint64_t>(model.blocks) * 2 * model.width * (model.width + 1) +
                                 static_cast<std::uint64_t>(model.num_outputs()) * (model.width + 1);
  if (count != expected)
    throw fail(weights_pos - 8, fmt::format("{} weights, {} expected for {} inputs, width {}, {} blocks, {} outputs",
                                            count, expected, model.num_inputs(), model.width, model.blocks,
                                            model.num_outputs()));
  model.allocate_layers();
  const char* p = bytes.data() + weights_pos;
  auto next = [&] {
    float v;
    std::memcpy(&v, p, 4);
    p += 4;
    return v;
  };
  for (NeuralLayer& l : model.layers) {
    for (Eigen::Index r = 0; r < l.weight.rows(); ++r)
      for (Eigen::Index c = 0; c < l.weight.cols(); ++c) l.weight(r, c) = next();
    for (Eigen::Index r = 0; r < l.bias.size(); ++r) l.bias(r) = next();
  }
  try {
    model.validate();
  } catch (const FileError&) {
    throw;
  } catch (const Error& e) {
    throw fail(header_pos, e.what());
  }
  return model;
}

NeuralModel read_neural_model(const std::filesystem::path& path) {
  const std::string bytes = read_file(path);
  return parse_neural_model(bytes, path.string());
}

void write_neural_model(const std::filesystem::path& path, const NeuralModel& model) {
  write_file_atomically(path, serialize_neural_model(model));
}

std::filesystem::path default_model_path(std::string_view marker_set) {
  const char* env = std::getenv("KINREPAIR_MODEL_DIR");
  const std::filesystem::path dir = env != nullptr && *env != '\0' ? std::filesystem::path(env)
                                                                   : std::filesystem::path(KINREPAIR_MODEL_DIR);
  return dir / (std::string(marker_set) + ".krnn");
}

NeuralModel load_default_model(std::string_view marker_set) {
  const std::filesystem::path path = default_model_path(marker_set);
  std::error_code ec;
  if (!std::filesystem::exists(path, ec))
    throw Error(fmt::format("no neural model for marker set '{}': {} does not exist (set KINREPAIR_MODEL_DIR)",
                            marker_set, path.string()));
  return read_neural_model(path);
}

}  // namespace kinrepair
