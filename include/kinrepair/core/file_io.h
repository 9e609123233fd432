// Whole-file reads and safe writes shared by every format.
#pragma once

#include <filesystem>
#include <string>
#include <string_view>
#include <vector>

namespace kinrepair {

// Reads a whole file into memory. Throws FileError naming the path when it cannot be opened or
// read. Mocap files are read whole: it is the fastest way (one read call) and every parser
// then checks its offsets against the real size, so a lying header cannot cause big allocations.
std::string read_file(const std::filesystem::path& path);

struct WriteOptions {
  // Refuse to write over an existing file of the same identity as any of these inputs.
  bool allow_overwrite_input = false;
};

// The outputs of one run, written as a set (docs/repair.md, "Outputs"): add() writes each in full to
// a temporary file in its final folder, and commit() moves them all into place once every one is
// complete. When anything fails before commit(), or the set dies uncommitted, no output appears and
// existing files of those names are left as they were.
//
// Temporary files do not outlive a kill: on Linux they are made with O_TMPFILE (no name until
// commit links them in with linkat). Where the filesystem lacks O_TMPFILE, and for the instant of
// commit() that replaces an existing file, they are named ".<name>.kinrepair-tmp-<pid>-<hex>"; the
// next add() for the same output removes such files whose process is gone (and the
// ".<name>.tmpXXXXXXXX" files of earlier versions).
class OutputSet {
 public:
  // `inputs`: files no output may replace (unless options.allow_overwrite_input).
  explicit OutputSet(std::vector<std::filesystem::path> inputs = {}, WriteOptions options = {});
  ~OutputSet();
  OutputSet(const OutputSet&) = delete;
  OutputSet& operator=(const OutputSet&) = delete;

  // Stages `bytes` for `path`. Throws FileError naming `path` when it is empty, a folder, in a folder
  // that does not exist, one of the inputs, already in the set, or when the temporary file cannot be
  // written (the system's reason, e.g. "No space left on device").
  void add(const std::filesystem::path& path, std::string_view bytes);
  // What add() would say of these paths themselves (empty, a folder, in a folder that does not exist,
  // an input, given twice among them or with what is staged), without staging anything: for a caller
  // to say so before long work rather than after it. add() checks again.
  void check(const std::vector<std::filesystem::path>& paths) const;
  // Moves every staged file into place, in the order added. Throws FileError when one cannot be; the
  // outputs already moved are then removed again.
  void commit();
  std::size_t size() const { return staged_.size(); }

 private:
  struct Staged {
    std::filesystem::path path;
    int fd = -1;                     // O_TMPFILE: the unnamed file; -1 when named
    std::filesystem::path temporary;  // the named temporary file (fallback), else empty
  };
  void discard();
  void check_path(const std::filesystem::path& path) const;  // add()'s checks of the path itself
  std::vector<Staged> staged_;
  std::vector<std::filesystem::path> inputs_;
  WriteOptions options_;
  bool committed_ = false;
};

// Writes `bytes` to `path` as a set of one (OutputSet): never a half file, never over an input, and
// an existing file of that name stays as it was when the write fails.
// Throws FileError when `path` is one of `inputs` (same file on disk) unless allowed.
void write_file_atomically(const std::filesystem::path& path, std::string_view bytes,
                           const std::vector<std::filesystem::path>& inputs = {},
                           const WriteOptions& options = {});

}  // namespace kinrepair
