// The takes of a batch (`kinrepair batch`, docs/batch.md): a folder of takes, or a manifest listing
// each take with its subject or template, and the shards a cluster run splits them into.
#pragma once

#include <cstdint>
#include <filesystem>
#include <string>
#include <string_view>
#include <vector>

namespace kinrepair {

// How a take's subject is chosen: as `kinrepair repair` would with no option, a subject file
// (--subject), a built-in template (--template) or the automatic subject (--auto-subject).
enum class BatchSubjectKind { kDefault, kFile, kTemplate, kAuto };

struct BatchTake {
  std::filesystem::path path;  // the take (.c3d, .trc), absolute or relative to the working folder
  BatchSubjectKind subject_kind = BatchSubjectKind::kDefault;
  std::string subject;  // the subject file (kFile) or the template's name (kTemplate)
  // The outputs' name: NAME.c3d, NAME.bvh, NAME.json, NAME.html under the output folder. The take's
  // file name without extension; for a folder, its path below the folder ("sub/take").
  std::string name;
  std::string source;  // where it was listed, for messages: "manifest.csv:12" or the folder
};

// A manifest's text. `csv`: a header row naming the columns `take` (required) and `subject`
// (optional), fields separated by commas and quoted with "..." where they hold commas or quotes.
// Otherwise one take per line, `TAKE [SUBJECT]` separated by white space. In both, blank lines and
// lines starting with '#' are skipped, and SUBJECT is a file ending in .json, `auto`, or the name
// of a built-in template (`cmu41` ...); relative paths are relative to `base_dir`. Throws Error
// naming `where` and the line for a line it cannot read, an unknown template, or two takes of the
// same name (whose outputs would overwrite each other).
std::vector<BatchTake> parse_manifest(std::string_view text, bool csv, const std::filesystem::path& base_dir,
                                      const std::string& where);

// The takes of a manifest file (CSV when its name ends in .csv) or, for a folder, every .c3d and
// .trc file under it (recursively, in path order) with the default subject. Throws Error when the
// path does not exist, cannot be read, or lists no take.
std::vector<BatchTake> read_batch_takes(const std::filesystem::path& folder_or_manifest);

// A CSV manifest of `takes` that parse_manifest reads back to the same takes (paths made absolute
// against `base_dir`, names kept in a `name` column): the shards of a cluster run.
std::string format_manifest(const std::vector<BatchTake>& takes, const std::filesystem::path& base_dir);

// Splits takes into at most `shards` groups of about equal total `frames` (frames[i] of takes[i]):
// the longest take first into the group with the fewest frames so far, so that a cluster's array
// tasks end at about the same time. Each group keeps the takes' order; empty groups are dropped.
std::vector<std::vector<std::size_t>> plan_shards(const std::vector<std::int64_t>& frames, int shards);

}  // namespace kinrepair
