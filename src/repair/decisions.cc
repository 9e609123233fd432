// The decisions file (repair/decisions.h).
#include "kinrepair/repair/decisions.h"

#include <map>
#include <tuple>

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include "core/json_text.h"
#include "kinrepair/core/error.h"
#include "kinrepair/core/file_io.h"

namespace kinrepair {
namespace {

using nlohmann::json;

constexpr const char* kFormat = "kinrepair-decisions";

[[noreturn]] void fail(const std::string& path, const std::string& pointer, const std::string& what) {
  throw FileError(path, {}, fmt::format("{}: {}", pointer.empty() ? "/" : pointer, what));
}

const char* type_name(const json& v) { return v.type_name(); }

int frame_index(const json& v, const std::string& path, const std::string& pointer, const char* what) {
  if (!v.is_number_integer()) fail(path, pointer, fmt::format("{} must be an integer, got {}", what, v.dump()));
  const auto i = v.get<std::int64_t>();
  if (i < 0 || i > 2'000'000'000) fail(path, pointer, fmt::format("{} must be from 0 to 2000000000, got {}", what, i));
  return static_cast<int>(i);
}

}  // namespace

DecisionsFile parse_decisions(std::string_view text, const std::string& path) {
  const json j = parse_json_text(text, path);
  if (!j.is_object()) fail(path, "", fmt::format("a decisions file is a JSON object, got {}", type_name(j)));
  for (const auto& [key, value] : j.items())
    if (key != "format" && key != "version" && key != "input" && key != "frames" && key != "markers" && key != "decisions")
      fail(path, "/" + key, "unknown key (expected format, version, input, frames, markers, decisions)");
  if (!j.contains("format") || j["format"] != kFormat)
    fail(path, "/format", fmt::format("must be \"{}\", got {}", kFormat, j.contains("format") ? j["format"].dump() : "nothing"));
  if (!j.contains("version") || !j["version"].is_number_integer() || j["version"].get<std::int64_t>() != 1)
    fail(path, "/version", fmt::format("must be 1, got {}", j.contains("version") ? j["version"].dump() : "nothing"));
  DecisionsFile file;
  if (j.contains("input")) {
    if (!j["input"].is_string()) fail(path, "/input", fmt::format("must be a string, got {}", type_name(j["input"])));
    file.input = j["input"].get<std::string>();
  }
  for (const char* key : {"frames", "markers"}) {
    if (!j.contains(key)) continue;
    const json& v = j[key];
    if (!v.is_number_integer() || v.get<std::int64_t>() < 0 || v.get<std::int64_t>() > 2'000'000'000)
      fail(path, std::string("/") + key, fmt::format("must be a whole number >= 0, got {}", v.dump()));
    (std::string(key) == "frames" ? file.frames : file.markers) = static_cast<int>(v.get<std::int64_t>());
  }
  if (!j.contains("decisions")) fail(path, "/decisions", "missing (an array of decisions)");
  const json& list = j["decisions"];
  if (!list.is_array()) fail(path, "/decisions", fmt::format("must be an array, got {}", type_name(list)));
  std::map<std::tuple<std::string, int, int>, std::size_t> seen;
  for (std::size_t i = 0; i < list.size(); ++i) {
    const std::string at = fmt::format("/decisions/{}", i);
    const json& d = list[i];
    if (!d.is_object()) fail(path, at, fmt::format("a decision is an object, got {}", type_name(d)));
    for (const auto& [key, value] : d.items())
      if (key != "marker" && key != "first" && key != "last" && key != "decision")
        fail(path, at + "/" + key, "unknown key (expected marker, first, last, decision)");
    IntervalDecision out;
    if (!d.contains("marker") || !d["marker"].is_string() || d["marker"].get<std::string>().empty())
      fail(path, at + "/marker", "must be the marker's label (a non-empty string)");
    out.marker = d["marker"].get<std::string>();
    if (!d.contains("first")) fail(path, at + "/first", "missing (the interval's first frame, 0-based)");
    if (!d.contains("last")) fail(path, at + "/last", "missing (the interval's last frame, 0-based, inclusive)");
    out.first = frame_index(d["first"], path, at + "/first", "first");
    out.last = frame_index(d["last"], path, at + "/last", "last");
    if (out.last < out.first) fail(path, at + "/last", fmt::format("last ({}) is before first ({})", out.last, out.first));
    const json* kind = d.contains("decision") ? &d["decision"] : nullptr;
    if (kind == nullptr || !kind->is_string() || (*kind != "accept" && *kind != "reject"))
      fail(path, at + "/decision", fmt::format("must be \"accept\" or \"reject\", got {}", kind ? kind->dump() : "nothing"));
    out.decision = *kind == "reject" ? IntervalDecision::Kind::kReject : IntervalDecision::Kind::kAccept;
    const auto key = std::make_tuple(out.marker, out.first, out.last);
    if (const auto it = seen.find(key); it != seen.end() && file.decisions[it->second].decision != out.decision)
      fail(path, at, fmt::format("decides \"{}\" frames {}-{} otherwise than /decisions/{}", out.marker, out.first,
                                 out.last, it->second));
    seen.emplace(key, i);
    file.decisions.push_back(std::move(out));
  }
  return file;
}

DecisionsFile read_decisions(const std::filesystem::path& path) { return parse_decisions(read_file(path), path.string()); }

std::string format_decisions(const DecisionsFile& file) {
  json j;
  j["format"] = kFormat;
  j["version"] = 1;
  j["input"] = file.input;
  if (file.frames) j["frames"] = *file.frames;
  if (file.markers) j["markers"] = *file.markers;
  json list = json::array();
  for (const IntervalDecision& d : file.decisions)
    list.push_back({{"marker", d.marker}, {"first", d.first}, {"last", d.last}, {"decision", decision_name(d.decision)}});
  j["decisions"] = std::move(list);
  return dump_json(j, 2) + "\n";
}

void check_decisions_fit(const DecisionsFile& file, const MarkerTake& take, const std::string& path) {
  auto mismatch = [&](const char* what, int theirs, int ours) {
    throw Error(fmt::format("{}: the decisions were made on a take of {} {} ({}), this take has {}: they belong to "
                            "another take",
                            path, theirs, what, file.input.empty() ? "unnamed" : file.input, ours));
  };
  if (file.frames && *file.frames != take.num_frames()) mismatch("frames", *file.frames, take.num_frames());
  if (file.markers && *file.markers != take.num_markers()) mismatch("markers", *file.markers, take.num_markers());
}

}  // namespace kinrepair
