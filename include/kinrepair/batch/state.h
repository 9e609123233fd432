// What a batch has done (docs/batch.md, "Resuming"): one record per take, in the output folder's
// `.kinrepair-batch/NAME.record.json`, written atomically (a temporary file renamed into place)
// after the take's outputs are in place. One file per take rather than one shared file, so that the
// array tasks of a cluster run, each on its own takes, never write the same file.
#pragma once

#include <filesystem>
#include <map>
#include <optional>
#include <string>

namespace kinrepair {

enum class BatchStatus { kDone, kFailed };

struct BatchRecord {
  std::string name;   // the take's output name (BatchTake::name)
  std::string input;  // the take's path as listed
  // The hash of everything the outputs depend on: the input's bytes, the subject file's bytes or the
  // template's name, the repair settings and the kinrepair version (batch_take_key in cmd_batch).
  std::string key;
  BatchStatus status = BatchStatus::kFailed;
  std::string error;                          // kFailed: why (the repair's own message)
  std::map<std::string, std::string> outputs;  // kDone: output file name -> hash_file of it
  double seconds = 0;                         // wall time of the take's repair
};

// The folder of the records: DIR/.kinrepair-batch.
std::filesystem::path batch_state_dir(const std::filesystem::path& out_dir);

// The record of take `name`, or none when there is none or it cannot be read (a record is only ever
// replaced whole, so an unreadable one is from something else, and the take is simply done again).
std::optional<BatchRecord> read_batch_record(const std::filesystem::path& out_dir, const std::string& name);
// Writes the record (atomically; creating the state folder and its subfolders). Throws FileError.
void write_batch_record(const std::filesystem::path& out_dir, const BatchRecord& record);

// Whether `record` says take `name` is done with `key` and each of its outputs (in `out_dir`, named
// relative to it) is there with the hash it had when written. `why` (optional): what differs.
bool batch_outputs_complete(const std::filesystem::path& out_dir, const BatchRecord& record, const std::string& key,
                            std::string* why = nullptr);

std::string batch_status_name(BatchStatus status);

}  // namespace kinrepair
