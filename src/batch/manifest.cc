// The takes of a batch: manifests, folders, shards (batch/manifest.h).
#include "kinrepair/batch/manifest.h"

#include <algorithm>
#include <map>
#include <numeric>

#include <fmt/format.h>

#include "kinrepair/core/error.h"
#include "kinrepair/core/file_io.h"
#include "kinrepair/templates/builtin.h"

namespace kinrepair {
namespace {

namespace fs = std::filesystem;

// The fields of one CSV line (RFC 4180 quoting, without line breaks inside a field). Throws a
// message for an unterminated quote or text after a closing quote.
std::vector<std::string> csv_fields(std::string_view line) {
  std::vector<std::string> fields;
  std::string field;
  std::size_t i = 0;
  for (;;) {
    field.clear();
    if (i < line.size() && line[i] == '"') {
      ++i;
      for (;;) {
        if (i >= line.size()) throw Error("a quoted field has no closing quote");
        if (line[i] == '"') {
          if (i + 1 < line.size() && line[i + 1] == '"') {
            field += '"';
            i += 2;
            continue;
          }
          ++i;
          break;
        }
        field += line[i++];
      }
      if (i < line.size() && line[i] != ',') throw Error("text after a quoted field's closing quote");
    } else {
      while (i < line.size() && line[i] != ',') field += line[i++];
    }
    fields.push_back(field);
    if (i >= line.size()) break;
    ++i;  // the comma
  }
  return fields;
}

std::string trim(std::string_view s) {
  const auto b = s.find_first_not_of(" \t\r");
  if (b == std::string_view::npos) return {};
  const auto e = s.find_last_not_of(" \t\r");
  return std::string(s.substr(b, e - b + 1));
}

std::vector<std::string> words(std::string_view line) {
  std::vector<std::string> out;
  std::size_t i = 0;
  while (i < line.size()) {
    while (i < line.size() && (line[i] == ' ' || line[i] == '\t' || line[i] == '\r')) ++i;
    std::size_t j = i;
    while (j < line.size() && line[j] != ' ' && line[j] != '\t' && line[j] != '\r') ++j;
    if (j > i) out.emplace_back(line.substr(i, j - i));
    i = j;
  }
  return out;
}

fs::path resolve(const fs::path& base, const std::string& p) {
  const fs::path path(p);
  return path.is_absolute() || base.empty() ? path : (base / path).lexically_normal();
}

void set_subject(BatchTake& t, const std::string& subject, const fs::path& base) {
  if (subject.empty()) return;
  if (subject == "auto") {
    t.subject_kind = BatchSubjectKind::kAuto;
  } else if (subject.size() > 5 && subject.compare(subject.size() - 5, 5, ".json") == 0) {
    t.subject_kind = BatchSubjectKind::kFile;
    t.subject = resolve(base, subject).string();
  } else {
    const std::vector<std::string> names = builtin_template_names();
    if (std::find(names.begin(), names.end(), subject) == names.end())
      throw Error(fmt::format("\"{}\" is neither a subject file (.json), auto, nor a built-in template ({})", subject,
                              fmt::join(names, ", ")));
    t.subject_kind = BatchSubjectKind::kTemplate;
    t.subject = subject;
  }
}

// Two takes of one name would write the same outputs: said with both places.
void check_names(const std::vector<BatchTake>& takes) {
  std::map<std::string, const BatchTake*> seen;
  for (const BatchTake& t : takes) {
    auto [it, added] = seen.emplace(t.name, &t);
    if (!added)
      throw Error(fmt::format("{}: take {} has the output name \"{}\" of {} ({}); give one a `name` in a CSV manifest",
                              t.source, t.path.string(), t.name, it->second->path.string(), it->second->source));
  }
}

std::string csv_quote(const std::string& s) {
  if (s.find_first_of(",\"\n\r") == std::string::npos && (s.empty() || (s.front() != ' ' && s.back() != ' '))) return s;
  std::string out = "\"";
  for (char c : s) out += c == '"' ? std::string("\"\"") : std::string(1, c);
  return out + "\"";
}

}  // namespace

std::vector<BatchTake> parse_manifest(std::string_view text, bool csv, const fs::path& base_dir,
                                      const std::string& where) {
  std::vector<BatchTake> takes;
  int take_col = -1, subject_col = -1, name_col = -1;
  std::size_t header_cols = 0;
  bool header = !csv;  // a CSV's first line is its header
  std::size_t pos = 0;
  for (int number = 1; pos <= text.size(); ++number) {
    std::size_t end = text.find('\n', pos);
    if (end == std::string_view::npos) end = text.size();
    const std::string_view raw = text.substr(pos, end - pos);
    pos = end + 1;
    const std::string line = trim(raw);
    if (line.empty() || line[0] == '#') {
      if (end == text.size()) break;
      continue;
    }
    const std::string place = fmt::format("{}:{}", where, number);
    try {
      if (!header) {
        const std::vector<std::string> cols = csv_fields(line);
        for (std::size_t c = 0; c < cols.size(); ++c) {
          const std::string col = trim(cols[c]);
          int* slot = col == "take" ? &take_col : col == "subject" ? &subject_col : col == "name" ? &name_col : nullptr;
          if (slot == nullptr) throw Error(fmt::format("unknown column \"{}\" (take, subject, name)", col));
          if (*slot >= 0) throw Error(fmt::format("column \"{}\" given twice", col));
          *slot = static_cast<int>(c);
        }
        if (take_col < 0) throw Error("the header row has no \"take\" column");
        header_cols = cols.size();
        header = true;
      } else {
        std::vector<std::string> fields;
        if (csv) {
          fields = csv_fields(line);
          if (fields.size() != header_cols)
            throw Error(fmt::format("{} fields, the header has {}", fields.size(), header_cols));
        } else {
          fields = words(line);
          if (fields.size() > 2)
            throw Error("more than TAKE and SUBJECT on the line (paths with spaces: use a CSV manifest)");
        }
        BatchTake t;
        const std::string take = trim(csv ? fields[static_cast<std::size_t>(take_col)] : fields[0]);
        if (take.empty()) throw Error("no take");
        t.path = resolve(base_dir, take);
        set_subject(t, trim(csv ? (subject_col >= 0 ? fields[static_cast<std::size_t>(subject_col)] : "")
                                : (fields.size() > 1 ? fields[1] : "")),
                    base_dir);
        t.name = csv && name_col >= 0 ? trim(fields[static_cast<std::size_t>(name_col)]) : "";
        if (t.name.empty()) t.name = t.path.stem().string();
        if (t.name.empty() || fs::path(t.name).is_absolute() || t.name.find("..") != std::string::npos)
          throw Error(fmt::format("\"{}\" cannot name outputs inside the output folder", t.name));
        t.source = place;
        takes.push_back(std::move(t));
      }
    } catch (const FileError&) {
      throw;
    } catch (const Error& e) {
      throw FileError(where, FileLocation::line(number), e.what());
    }
    if (end == text.size()) break;
  }
  if (csv && !header) throw FileError(where, FileLocation(), "no header row (take[,subject][,name])");
  check_names(takes);
  return takes;
}

std::vector<BatchTake> read_batch_takes(const fs::path& folder_or_manifest) {
  std::error_code ec;
  const fs::path& p = folder_or_manifest;
  if (!fs::exists(p, ec)) throw FileError(p.string(), FileLocation(), "no such file or folder");
  std::vector<BatchTake> takes;
  if (fs::is_directory(p, ec)) {
    std::vector<fs::path> files;
    for (fs::recursive_directory_iterator it(p, ec), end; !ec && it != end; it.increment(ec)) {
      if (!it->is_regular_file(ec)) continue;
      std::string ext = it->path().extension().string();
      std::transform(ext.begin(), ext.end(), ext.begin(), [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
      if (ext == ".c3d" || ext == ".trc") files.push_back(it->path());
    }
    if (ec) throw FileError(p.string(), FileLocation(), "cannot list the folder: " + ec.message());
    std::sort(files.begin(), files.end());
    for (const fs::path& f : files) {
      BatchTake t;
      t.path = f;
      t.name = (f.lexically_relative(p).parent_path() / f.stem()).generic_string();
      t.source = p.string();
      takes.push_back(std::move(t));
    }
    check_names(takes);
  } else {
    std::string ext = p.extension().string();
    std::transform(ext.begin(), ext.end(), ext.begin(), [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
    if (ext == ".c3d" || ext == ".trc")
      throw FileError(p.string(), FileLocation(), "is a take, not a manifest or a folder (kinrepair repair repairs one take)");
    takes = parse_manifest(read_file(p), ext == ".csv", p.parent_path(), p.string());
  }
  if (takes.empty()) throw FileError(p.string(), FileLocation(), "lists no take (.c3d or .trc)");
  return takes;
}

std::string format_manifest(const std::vector<BatchTake>& takes, const fs::path& base_dir) {
  std::string out = "take,subject,name\n";
  for (const BatchTake& t : takes) {
    std::string subject;
    switch (t.subject_kind) {
      case BatchSubjectKind::kDefault: break;
      case BatchSubjectKind::kAuto: subject = "auto"; break;
      case BatchSubjectKind::kTemplate: subject = t.subject; break;
      case BatchSubjectKind::kFile: subject = fs::absolute(resolve(base_dir, t.subject)).lexically_normal().string(); break;
    }
    out += csv_quote(fs::absolute(resolve(base_dir, t.path.string())).lexically_normal().string()) + "," +
           csv_quote(subject) + "," + csv_quote(t.name) + "\n";
  }
  return out;
}

std::vector<std::vector<std::size_t>> plan_shards(const std::vector<std::int64_t>& frames, int shards) {
  const std::size_t n = std::max(1, shards);
  std::vector<std::size_t> order(frames.size());
  std::iota(order.begin(), order.end(), std::size_t{0});
  // Longest first; equal lengths in listed order, so the plan is the same on every run.
  std::stable_sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) { return frames[a] > frames[b]; });
  std::vector<std::vector<std::size_t>> groups(n);
  std::vector<std::int64_t> load(n, 0);
  for (std::size_t i : order) {
    const std::size_t g = static_cast<std::size_t>(std::min_element(load.begin(), load.end()) - load.begin());
    groups[g].push_back(i);
    load[g] += std::max<std::int64_t>(frames[i], 1);
  }
  std::vector<std::vector<std::size_t>> out;
  for (auto& g : groups) {
    if (g.empty()) continue;
    std::sort(g.begin(), g.end());
    out.push_back(std::move(g));
  }
  return out;
}

}  // namespace kinrepair
