// A batch's per-take records (batch/state.h).
#include "kinrepair/batch/state.h"

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include "core/json_text.h"
#include "kinrepair/batch/hash.h"
#include "kinrepair/core/error.h"
#include "kinrepair/core/file_io.h"

namespace kinrepair {
namespace {

namespace fs = std::filesystem;

fs::path record_path(const fs::path& out_dir, const std::string& name) {
  return batch_state_dir(out_dir) / (name + ".record.json");
}

}  // namespace

fs::path batch_state_dir(const fs::path& out_dir) { return out_dir / ".kinrepair-batch"; }

std::string batch_status_name(BatchStatus status) { return status == BatchStatus::kDone ? "done" : "failed"; }

std::optional<BatchRecord> read_batch_record(const fs::path& out_dir, const std::string& name) {
  const fs::path path = record_path(out_dir, name);
  std::error_code ec;
  if (!fs::exists(path, ec)) return std::nullopt;
  try {
    const nlohmann::json j = parse_json_text(read_file(path), path.string());
    if (j.at("format") != "kinrepair-batch-record" || j.at("version") != 1) return std::nullopt;
    BatchRecord r;
    r.name = j.at("name").get<std::string>();
    r.input = j.at("input").get<std::string>();
    r.key = j.at("key").get<std::string>();
    const std::string status = j.at("status").get<std::string>();
    if (status != "done" && status != "failed") return std::nullopt;
    r.status = status == "done" ? BatchStatus::kDone : BatchStatus::kFailed;
    r.error = j.value("error", std::string());
    r.seconds = j.value("seconds", 0.0);
    for (const auto& [file, hash] : j.at("outputs").items()) r.outputs[file] = hash.get<std::string>();
    if (r.name != name) return std::nullopt;
    return r;
  } catch (const std::exception&) {
    return std::nullopt;  // not a record of ours (or damaged by hand): the take is done again
  }
}

void write_batch_record(const fs::path& out_dir, const BatchRecord& r) {
  const fs::path path = record_path(out_dir, r.name);
  std::error_code ec;
  fs::create_directories(path.parent_path(), ec);
  if (ec) throw FileError(path.parent_path().string(), FileLocation(), "cannot create the folder: " + ec.message());
  nlohmann::json j;
  j["format"] = "kinrepair-batch-record";
  j["version"] = 1;
  j["name"] = r.name;
  j["input"] = r.input;
  j["key"] = r.key;
  j["status"] = batch_status_name(r.status);
  if (!r.error.empty()) j["error"] = r.error;
  j["outputs"] = nlohmann::json::object();
  for (const auto& [file, hash] : r.outputs) j["outputs"][file] = hash;
  j["seconds"] = r.seconds;
  write_file_atomically(path, dump_json(j, 2) + "\n");
}

bool batch_outputs_complete(const fs::path& out_dir, const BatchRecord& r, const std::string& key, std::string* why) {
  auto no = [why](std::string reason) {
    if (why) *why = std::move(reason);
    return false;
  };
  if (r.status != BatchStatus::kDone) return no("it failed");
  if (r.key != key) return no("its input, subject or settings changed");
  if (r.outputs.empty()) return no("its record lists no output");
  for (const auto& [file, hash] : r.outputs) {
    const fs::path p = out_dir / file;
    std::error_code ec;
    if (!fs::is_regular_file(p, ec)) return no(p.string() + " is missing");
    try {
      if (hash_file(p) != hash) return no(p.string() + " changed since it was written");
    } catch (const Error&) {
      return no(p.string() + " cannot be read");
    }
  }
  return true;
}

}  // namespace kinrepair
