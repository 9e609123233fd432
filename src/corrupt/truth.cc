// truth.json reading and writing; the default gap-pattern library of the shared data folder.
#include <algorithm>
#include <string>

#include <fmt/format.h>

#include "core/json_text.h"
#include "corrupt/truth_json.h"
#include "kinrepair/core/error.h"
#include "kinrepair/core/file_io.h"
#include "kinrepair/core/text.h"
#include "kinrepair/corrupt/corrupt.h"
#include "kinrepair/io/c3d.h"

namespace kinrepair {

GapPatternLibrary GapPatternLibrary::load_default(const std::filesystem::path& data_dir) {
  static const char* const kFiles[] = {
      "takes/cmu-01_01/01_01.c3d",
      "c3d/c3dorg-sample26/Walking_Hybrid_1_1.c3d",
      "c3d/c3dorg-sample26/Walking_Hybrid_1_2.c3d",
      "c3d/c3dorg-sample26/Walking_Hybrid_1_3.c3d",
      "c3d/c3dorg-sample26/Capture0002.c3d",
      "c3d/c3dorg-sample26/Capture0003.c3d",
      "c3d/c3dorg-sample26/Capture0004.c3d",
  };
  GapPatternLibrary library;
  for (const char* relative : kFiles) {
    const std::filesystem::path path = data_dir / relative;
    std::error_code ec;
    if (!std::filesystem::is_regular_file(path, ec)) continue;
    Diagnostics diag;  // warnings of these reference files are of no interest here
    library.add(c3d::to_marker_take(c3d::read(path, &diag), {}, &diag), relative);
  }
  return library;
}

Truth truth_of(const Corruption& corruption) {
  Truth t;
  t.profile = corruption.profile;
  t.seed = corruption.seed;
  t.frames = corruption.take.num_frames();
  t.first_frame = corruption.take.first_frame;
  t.rate = corruption.take.rate;
  t.labels = corruption.take.labels;
  t.intervals = corruption.intervals;
  return t;
}

nlohmann::json truth_to_json(const Truth& truth) {
  nlohmann::json intervals = nlohmann::json::array();
  long samples[kNumCorruptionKinds] = {};
  for (const CorruptedInterval& iv : truth.intervals) {
    nlohmann::json j = {{"marker", iv.marker}, {"label", truth.labels.at(iv.marker)},
                        {"first", iv.first},   {"last", iv.last},
                        {"kind", corruption_kind_name(iv.kind)}};
    if (iv.kind == CorruptionKind::kGap) j["bucket"] = gap_bucket_name(iv.bucket);
    if (iv.partner >= 0) j["partner"] = truth.labels.at(iv.partner), j["partner_marker"] = iv.partner;
    j["source"] = iv.source;
    intervals.push_back(std::move(j));
    samples[static_cast<int>(iv.kind)] += iv.length();
  }
  nlohmann::json counts = nlohmann::json::object();
  for (int k = 0; k < kNumCorruptionKinds; ++k)
    counts[std::string(corruption_kind_name(static_cast<CorruptionKind>(k)))] = samples[k];
  return {{"format", "kinrepair-truth"},
          {"version", 1},
          {"profile", truth.profile},
          {"seed", truth.seed},
          {"frames", truth.frames},
          {"first_frame", truth.first_frame},
          {"rate", truth.rate},
          {"labels", truth.labels},
          {"samples", counts},
          {"intervals", std::move(intervals)}};
}

namespace {

struct Reader {
  const std::string& path;
  [[noreturn]] void fail(const std::string& pointer, const std::string& what) const {
    throw FileError(path, {}, pointer + ": " + what);
  }
  const nlohmann::json& at(const nlohmann::json& j, const std::string& pointer, const char* key) const {
    if (!j.is_object() || !j.contains(key)) fail(pointer, fmt::format("expected a field \"{}\"", key));
    return j.at(key);
  }
  long long integer(const nlohmann::json& j, const std::string& pointer) const {
    if (!j.is_number_integer()) fail(pointer, "expected an integer");
    return j.get<long long>();
  }
  std::string string(const nlohmann::json& j, const std::string& pointer) const {
    if (!j.is_string()) fail(pointer, "expected a string");
    return j.get<std::string>();
  }
};

}  // namespace

Truth truth_from_json(const nlohmann::json& json, const std::string& path_for_messages) {
  const Reader r{path_for_messages};
  if (!json.is_object() || json.value("format", "") != "kinrepair-truth")
    r.fail("/format", "expected \"kinrepair-truth\" (not a truth file of kinrepair corrupt)");
  if (r.integer(r.at(json, "", "version"), "/version") != 1)
    r.fail("/version", fmt::format("version {} is not supported (only 1)", json.at("version").dump()));
  Truth t;
  t.profile = r.string(r.at(json, "", "profile"), "/profile");
  const nlohmann::json& seed = r.at(json, "", "seed");
  if (!seed.is_number_unsigned() && !seed.is_number_integer()) r.fail("/seed", "expected an integer");
  t.seed = seed.get<std::uint64_t>();
  t.frames = static_cast<int>(r.integer(r.at(json, "", "frames"), "/frames"));
  if (t.frames < 0) r.fail("/frames", "expected a count >= 0");
  t.first_frame = static_cast<int>(r.integer(r.at(json, "", "first_frame"), "/first_frame"));
  const nlohmann::json& rate = r.at(json, "", "rate");
  if (!rate.is_number()) r.fail("/rate", "expected a number");
  t.rate = rate.get<double>();
  const nlohmann::json& labels = r.at(json, "", "labels");
  if (!labels.is_array()) r.fail("/labels", "expected an array of strings");
  for (std::size_t i = 0; i < labels.size(); ++i) t.labels.push_back(r.string(labels[i], fmt::format("/labels/{}", i)));
  const int markers = static_cast<int>(t.labels.size());

  const nlohmann::json& intervals = r.at(json, "", "intervals");
  if (!intervals.is_array()) r.fail("/intervals", "expected an array");
  for (std::size_t i = 0; i < intervals.size(); ++i) {
    const std::string p = fmt::format("/intervals/{}", i);
    const nlohmann::json& j = intervals[i];
    CorruptedInterval iv;
    iv.marker = static_cast<int>(r.integer(r.at(j, p, "marker"), p + "/marker"));
    if (iv.marker < 0 || iv.marker >= markers) r.fail(p + "/marker", fmt::format("expected 0..{}", markers - 1));
    iv.first = static_cast<int>(r.integer(r.at(j, p, "first"), p + "/first"));
    iv.last = static_cast<int>(r.integer(r.at(j, p, "last"), p + "/last"));
    if (iv.first < 0 || iv.last < iv.first || iv.last >= t.frames)
      r.fail(p, fmt::format("frames [{}, {}] outside the take's 0..{}", iv.first, iv.last, t.frames - 1));
    try {
      iv.kind = parse_corruption_kind(r.string(r.at(j, p, "kind"), p + "/kind"));
      if (iv.kind == CorruptionKind::kGap) iv.bucket = parse_gap_bucket(r.string(r.at(j, p, "bucket"), p + "/bucket"));
    } catch (const FileError&) {
      throw;
    } catch (const Error& e) {
      r.fail(p, e.what());
    }
    if (j.contains("partner_marker")) {
      iv.partner = static_cast<int>(r.integer(j.at("partner_marker"), p + "/partner_marker"));
      if (iv.partner < 0 || iv.partner >= markers) r.fail(p + "/partner_marker", "expected a marker index");
    }
    if (j.contains("source")) iv.source = r.string(j.at("source"), p + "/source");
    t.intervals.push_back(std::move(iv));
  }
  // Intervals must not overlap (each corrupted sample has one truth).
  std::vector<std::size_t> order(t.intervals.size());
  for (std::size_t i = 0; i < order.size(); ++i) order[i] = i;
  std::sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) {
    const CorruptedInterval &x = t.intervals[a], &y = t.intervals[b];
    return x.marker != y.marker ? x.marker < y.marker : x.first < y.first;
  });
  for (std::size_t i = 1; i < order.size(); ++i) {
    const CorruptedInterval &x = t.intervals[order[i - 1]], &y = t.intervals[order[i]];
    if (x.marker == y.marker && y.first <= x.last)
      r.fail(fmt::format("/intervals/{}", order[i]), fmt::format("overlaps interval {}", order[i - 1]));
  }
  return t;
}

Truth read_truth(const std::filesystem::path& path) {
  const std::string text = read_file(path);
  return truth_from_json(parse_json_text(text, path.string()), path.string());
}

std::string truth_file_text(const Truth& truth) { return dump_json(truth_to_json(truth), 1) + "\n"; }

void write_truth(const std::filesystem::path& path, const Truth& truth, const std::vector<std::filesystem::path>& inputs) {
  write_file_atomically(path, truth_file_text(truth), inputs);
}

}  // namespace kinrepair
