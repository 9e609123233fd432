// kinrepair batch (FOLDER | MANIFEST) --out-dir DIR [--jobs N] [--retry-failed] [--slurm ...] [-- REPAIR OPTIONS]
//
// Each take is repaired by `kinrepair repair` itself, run as a child process of this binary with the
// take's outputs named for it: the outputs are exactly those of a repair of that take alone, a take
// that crashes or runs out of memory fails alone, and nothing of the repair is written twice. The
// batch adds what a whole archive needs on top (docs/batch.md): a record per take of the hashes of
// what made it and what it wrote, so that a stopped run goes on where it stopped; failures recorded
// and the others carried on; the session summary; and the job scripts of a Slurm cluster run.
#include <fcntl.h>
#include <signal.h>
#include <sys/file.h>
#include <sys/prctl.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <cerrno>
#include <chrono>
#include <climits>
#include <cstring>
#include <filesystem>
#include <mutex>
#include <optional>
#include <thread>

#include <fmt/format.h>

#include "commands.h"
#include "kinrepair/batch/hash.h"
#include "kinrepair/neural/model.h"
#include "kinrepair/batch/manifest.h"
#include "kinrepair/batch/state.h"
#include "kinrepair/batch/summary.h"
#include "kinrepair/core/file_io.h"
#include "kinrepair/io/file_info.h"
#include "kinrepair/templates/builtin.h"

namespace kinrepair::cli {
namespace batch_cmd {  // named, not anonymous: the CLI is a unity build with the other commands

namespace fs = std::filesystem;

struct BatchArgs {
  std::string source, out_dir, subject, template_name;
  bool auto_subject = false;
  std::vector<std::string> repair_options;  // after `--`: passed to every take's repair
  int jobs = 0, threads = 0;
  bool retry_failed = false, no_summary = false, summary_only = false;
  bool gltf = false;  // --gltf: each take's final solve also as NAME.glb
  // --slurm
  bool slurm = false;
  int shards = 0, cpus_per_task = 2;
  std::vector<std::string> sbatch_options;
  std::string binary;
};

// Repair options the batch sets itself, per take, and must not be given after `--`.
const char* const kOwnOptions[] = {"-o",         "--output",         "--out-dir", "--bvh",          "--json",
                                   "--report",   "--solve",          "--solve-skeleton", "--decisions", "--subject",
                                   "--template", "--auto-subject",   "--threads", "-q",             "--quiet", "--gltf",
                                   "-v",         "--verbose",        "-h",        "--help"};

// The path of this very binary: the children and the cluster's jobs run it.
std::string self_executable() {
  char buf[PATH_MAX];
  const ssize_t n = readlink("/proc/self/exe", buf, sizeof buf - 1);
  if (n <= 0) throw Error(std::string("batch: cannot find its own executable (/proc/self/exe): ") + std::strerror(errno));
  return std::string(buf, static_cast<std::size_t>(n));
}

// The repair options are checked as `kinrepair repair` would check them, before any take is run: a
// misspelt option is said once, not once per take. The repair's callback is replaced, so nothing runs.
void check_repair_options(const std::vector<std::string>& options) {
  if (!options.empty() && (options[0].empty() || options[0][0] != '-'))
    throw Error(fmt::format("batch: one folder or manifest, not also \"{}\" (repair options go after --)", options[0]));
  for (const std::string& o : options)
    for (const char* own : kOwnOptions)
      if (o == own || (o.rfind(std::string(own) + "=", 0) == 0 && own[1] == '-'))
        throw Error(fmt::format("batch: {} is set per take by the batch (see kinrepair batch --help); drop it after --", own));
  CLI::App app;
  add_repair_command(app);
  CLI::App* repair = app.get_subcommand("repair");
  repair->callback([] {});
  std::vector<std::string> args = {"repair", "check.c3d", "-o", "check-out.c3d"};
  args.insert(args.end(), options.begin(), options.end());
  std::vector<std::string> reversed(args.rbegin(), args.rend());  // CLI11 takes them last first
  try {
    app.parse(reversed);
  } catch (const CLI::ParseError& e) {
    throw Error(fmt::format("batch: repair options after --: {}", e.what()));
  }
}

// The take's subject as repair options.
std::vector<std::string> subject_options(const BatchTake& t, const BatchArgs& a) {
  switch (t.subject_kind) {
    case BatchSubjectKind::kFile: return {"--subject", fs::absolute(t.subject).string()};
    case BatchSubjectKind::kTemplate: return {"--template", t.subject};
    case BatchSubjectKind::kAuto: return {"--auto-subject"};
    case BatchSubjectKind::kDefault: break;
  }
  if (!a.subject.empty()) return {"--subject", fs::absolute(a.subject).string()};
  if (!a.template_name.empty()) return {"--template", a.template_name};
  if (a.auto_subject) return {"--auto-subject"};
  return {};
}

// What the take's outputs depend on: the kinrepair version, the input's bytes, the subject (file
// bytes, template name or rule) and the repair options. Not the thread count: the repair's result
// is the same for any (docs/solve.md), and not the paths: a moved archive is not repaired again.
std::string take_key(const BatchTake& t, const BatchArgs& a) {
  ContentHash h;
  h.add("kinrepair-batch-key 1");
  h.add(KINREPAIR_VERSION);
  h.add_file(t.path);
  const std::vector<std::string> subject = subject_options(t, a);
  h.add(std::to_string(subject.size()));
  for (std::size_t i = 0; i < subject.size(); ++i) {
    if (i > 0 && subject[0] == "--subject")
      h.add_file(subject[i]);
    else
      h.add(subject[i]);
  }
  h.add(std::to_string(a.repair_options.size()));
  for (const std::string& o : a.repair_options) h.add(o);
  if (a.gltf) h.add("--gltf");  // (only then: the keys of runs without it are those of earlier versions)
  // The neural reference reads the shipped model file, which can be retrained without a new version:
  // its bytes count when the repair may use it (--reference neural or auto).
  for (std::size_t i = 0; i < a.repair_options.size(); ++i) {
    const std::string& o = a.repair_options[i];
    const std::string value = o.rfind("--reference=", 0) == 0 ? o.substr(12)
                              : o == "--reference" && i + 1 < a.repair_options.size() ? a.repair_options[i + 1]
                                                                                      : "";
    const bool neural = value == "neural" || value == "auto";
    if (!neural) continue;
    const fs::path model = default_model_path("cmu41");
    std::error_code ec;
    if (fs::is_regular_file(model, ec)) h.add_file(model.string());
    else h.add("no model file");
    break;
  }
  return h.hex();
}

// The outputs of a take, relative to the output folder.
struct TakeFiles {
  fs::path dir;      // the folder they are in (the child's working folder)
  std::string stem;  // their file name without extension
};

TakeFiles take_files(const fs::path& out_dir, const BatchTake& t) {
  const fs::path name(t.name);
  return {out_dir / name.parent_path(), name.filename().string()};
}

// The outputs a take can have; .glb only with --gltf (a record lists the ones written).
const char* const kExtensions[] = {".c3d", ".bvh", ".json", ".html", ".glb"};

struct ChildResult {
  bool ok = false;
  bool interrupted = false;  // ended by a signal that stops a run (a kill, Ctrl-C, scancel)
  std::string out, error;
};

std::string read_text_or_empty(const fs::path& p) {
  try {
    return read_file(p);
  } catch (const Error&) {
    return {};
  }
}

// Runs `kinrepair repair` on one take in `cwd`, its stdout and stderr into files of the state folder.
ChildResult run_repair(const std::string& exe, const std::vector<std::string>& args, const fs::path& cwd,
                       const fs::path& out_file, const fs::path& log_file) {
  // Everything the child needs is made before fork(): between fork and exec only async-signal-safe
  // calls (this process has other threads).
  std::vector<std::string> argv_s = {exe};
  argv_s.insert(argv_s.end(), args.begin(), args.end());
  std::vector<char*> argv;
  for (std::string& s : argv_s) argv.push_back(s.data());
  argv.push_back(nullptr);
  const std::string cwd_s = cwd.string(), out_s = out_file.string(), log_s = log_file.string();
  const pid_t parent = getpid();
  const pid_t pid = fork();
  if (pid < 0) return {false, false, "", std::string("cannot start the repair: ") + std::strerror(errno)};
  if (pid == 0) {
    // The repair dies with the batch: a killed batch leaves no repair running on to write behind
    // the rerun's back. (The signal follows the forking thread, which waits here until the child ends.)
    prctl(PR_SET_PDEATHSIG, SIGKILL);
    if (getppid() != parent) _exit(127);
    const int out = open(out_s.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
    const int log = open(log_s.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
    if (out < 0 || log < 0 || dup2(out, 1) < 0 || dup2(log, 2) < 0) _exit(126);
    const int devnull = open("/dev/null", O_RDONLY);
    if (devnull >= 0) dup2(devnull, 0);
    if (chdir(cwd_s.c_str()) != 0) {
      static const char msg[] = "kinrepair: error: cannot enter the output folder\n";
      (void)!write(2, msg, sizeof msg - 1);
      _exit(1);
    }
    execv(argv[0], argv.data());
    _exit(127);
  }
  int status = 0;
  while (waitpid(pid, &status, 0) < 0 && errno == EINTR) {
  }
  ChildResult r;
  r.out = read_text_or_empty(out_file);
  const std::string log = read_text_or_empty(log_file);
  std::error_code ec;
  fs::remove(out_file, ec);
  if (WIFEXITED(status) && WEXITSTATUS(status) == 0) {
    r.ok = true;
    return r;
  }
  // The repair's own error lines ("kinrepair: error: ..."), else how it ended.
  std::string errors;
  for (std::size_t pos = 0; pos < log.size();) {
    std::size_t end = log.find('\n', pos);
    if (end == std::string::npos) end = log.size();
    const std::string line = log.substr(pos, end - pos);
    const std::string prefix = "kinrepair: error: ";
    if (line.rfind(prefix, 0) == 0) {
      if (!errors.empty()) errors += "; ";
      errors += line.substr(prefix.size());
    }
    pos = end + 1;
  }
  if (WIFSIGNALED(status)) {
    const int sig = WTERMSIG(status);
    r.interrupted = sig == SIGKILL || sig == SIGTERM || sig == SIGINT || sig == SIGHUP;
    r.error = fmt::format("the repair was ended by signal {} ({})", sig, strsignal(sig));
  } else if (!errors.empty()) {
    r.error = errors;
  } else {
    r.error = fmt::format("the repair exited with code {} ({})", WIFEXITED(status) ? WEXITSTATUS(status) : -1,
                          log_file.string());
  }
  return r;
}

enum class Outcome { kDone, kSkipped, kFailed, kSkippedFailed, kInterrupted, kBusy };

// A take's lock, DIR/.kinrepair-batch/NAME.lock, held (flock) while a batch looks at the take and
// repairs it: two batches on one output folder (a second run started by mistake, a Slurm array
// resubmitted while its tasks still run) never repair the same take at once. The kernel drops the lock
// when the holder exits, however it ends; the file itself stays (empty).
class TakeLock {
 public:
  explicit TakeLock(const fs::path& path) {
    fd_ = ::open(path.c_str(), O_RDWR | O_CREAT | O_CLOEXEC, 0644);
    if (fd_ < 0) throw Error(fmt::format("{}: cannot open the take's lock: {}", path.string(), std::strerror(errno)));
    if (::flock(fd_, LOCK_EX | LOCK_NB) == 0) {
      held_ = true;
    } else if (errno != EWOULDBLOCK) {
      const int err = errno;
      ::close(fd_);
      fd_ = -1;
      throw Error(fmt::format("{}: cannot lock the take: {}", path.string(), std::strerror(err)));
    }
  }
  TakeLock(const TakeLock&) = delete;
  TakeLock& operator=(const TakeLock&) = delete;
  ~TakeLock() {
    if (fd_ >= 0) ::close(fd_);  // releases the lock
  }
  bool held() const { return held_; }

 private:
  int fd_ = -1;
  bool held_ = false;
};

Outcome run_take(const BatchArgs& a, const std::string& exe, const fs::path& out_dir, const BatchTake& t,
                 const std::string& key, int threads, std::mutex& print) {
  const fs::path state = batch_state_dir(out_dir);
  std::error_code ec;
  fs::create_directories((state / t.name).parent_path(), ec);
  if (ec) throw Error(fmt::format("{}: cannot create the folder: {}", state.string(), ec.message()));
  const TakeLock take_lock(state / (t.name + ".lock"));
  if (!take_lock.held()) {
    std::lock_guard guard(print);
    note(fmt::format("{}: being repaired by another batch on {}, skipped", t.path.string(), out_dir.string()));
    return Outcome::kBusy;
  }
  // Read once the lock is held: the other batch may have just finished the take.
  const std::optional<BatchRecord> record = read_batch_record(out_dir, t.name);
  if (record) {
    if (batch_outputs_complete(out_dir, *record, key)) {
      std::lock_guard lock(print);
      detail(fmt::format("{}: up to date, skipped", t.path.string()));
      return Outcome::kSkipped;
    }
    if (record->status == BatchStatus::kFailed && record->key == key && !a.retry_failed) {
      std::lock_guard lock(print);
      note(fmt::format("{}: failed in an earlier run, skipped (--retry-failed): {}", t.path.string(), record->error));
      return Outcome::kSkippedFailed;
    }
  }
  const TakeFiles files = take_files(out_dir, t);
  fs::create_directories(files.dir, ec);
  if (ec) throw Error(fmt::format("{}: cannot create the folder: {}", files.dir.string(), ec.message()));
  std::vector<std::string> args = {"repair", fs::absolute(t.path).lexically_normal().string()};
  for (const std::string& s : subject_options(t, a)) args.push_back(s);
  // Outputs named relative to the take's folder (the child's working folder): its report names them
  // so, the same wherever the output folder is (a local run and a cluster run give the same bytes).
  args.insert(args.end(), {"-o", files.stem + ".c3d", "--bvh", files.stem + ".bvh", "--json", files.stem + ".json",
                           "--report", files.stem + ".html", "--threads", std::to_string(threads)});
  if (a.gltf) args.insert(args.end(), {"--gltf", files.stem + ".glb"});
  args.insert(args.end(), a.repair_options.begin(), a.repair_options.end());
  const auto t0 = std::chrono::steady_clock::now();
  const ChildResult r = run_repair(exe, args, files.dir, state / (t.name + ".out"), state / (t.name + ".log"));
  const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  if (r.interrupted) {
    // Not recorded: a take stopped from outside is done again by the next run, as if never started.
    std::lock_guard lock(print);
    print_error(fmt::format("{}: {}; not recorded, the next run repairs it", t.path.string(), r.error));
    return Outcome::kInterrupted;
  }
  BatchRecord rec;
  rec.name = t.name;
  rec.input = t.path.string();
  rec.key = key;
  rec.seconds = seconds;
  if (r.ok) {
    rec.status = BatchStatus::kDone;
    const fs::path rel_dir = fs::path(t.name).parent_path();
    for (const char* ext : kExtensions) {
      const fs::path rel = rel_dir / (files.stem + ext);
      if (fs::is_regular_file(out_dir / rel, ec)) rec.outputs[rel.generic_string()] = hash_file(out_dir / rel);
    }
  } else {
    rec.status = BatchStatus::kFailed;
    rec.error = r.error;
  }
  // The record last, once the outputs are in place: a kill before it leaves the take to be done again.
  write_batch_record(out_dir, rec);
  std::lock_guard lock(print);
  if (r.ok) {
    std::string line = r.out;
    while (!line.empty() && line.back() == '\n') line.pop_back();
    output_line(line.empty() ? fmt::format("{}: repaired", t.path.string()) : line);
  } else {
    print_error(fmt::format("{}: {}", t.path.string(), r.error));
  }
  return r.ok ? Outcome::kDone : Outcome::kFailed;
}

// The summary of every take of the batch, from the records and the takes' own reports.
void write_summary(const fs::path& out_dir, const std::vector<BatchTake>& takes, const std::vector<std::string>& keys,
                   const std::vector<std::string>& unreadable, const std::string& title) {
  std::vector<BatchSummaryRow> rows;
  for (std::size_t i = 0; i < takes.size(); ++i) {
    const BatchTake& t = takes[i];
    BatchSummaryRow row;
    row.name = t.name;
    row.input = t.path.string();
    row.status = "pending";
    const std::optional<BatchRecord> rec = read_batch_record(out_dir, t.name);
    if (rec && !keys[i].empty() && rec->key == keys[i]) {
      if (rec->status == BatchStatus::kFailed) {
        row.status = "failed";
        row.error = rec->error;
      } else {
        const TakeFiles files = take_files(out_dir, t);
        const fs::path json = files.dir / (files.stem + ".json");
        std::error_code ec;
        if (fs::is_regular_file(json, ec)) {
          read_report_figures(read_file(json), json.string(), row);
          row.status = "done";
          row.seconds = rec->seconds;
          const fs::path html = fs::path(t.name).parent_path() / (files.stem + ".html");
          if (fs::is_regular_file(out_dir / html, ec)) row.report = html.generic_string();
        }
      }
    } else if (keys[i].empty()) {
      row.status = "failed";
      row.error = unreadable[i];
    }
    rows.push_back(std::move(row));
  }
  OutputSet outputs;
  outputs.add(out_dir / "summary.json", summary_json(rows));
  outputs.add(out_dir / "summary.csv", summary_csv(rows));
  outputs.add(out_dir / "index.html", summary_html(rows, title));
  outputs.commit();
}

// A word for a POSIX shell: single-quoted unless it needs none.
std::string shell_quote(const std::string& s) {
  if (!s.empty() && s.find_first_not_of("abcdefghijklmnopqrstuvwxyzABCDEFGHIJKLMNOPQRSTUVWXYZ0123456789_-./=:,+@%") ==
                        std::string::npos)
    return s;
  std::string out = "'";
  for (char c : s) out += c == '\'' ? std::string("'\\''") : std::string(1, c);
  return out + "'";
}

std::string shell_words(const std::vector<std::string>& words) {
  std::string out;
  for (const std::string& w : words) {
    if (!out.empty()) out += ' ';
    out += shell_quote(w);
  }
  return out;
}

// --slurm: the shards (sized by frames), the array job that repairs them, the dependent job that
// writes the summary, and submit.sh that submits both (docs/batch.md, "Slurm").
void write_slurm(const BatchArgs& a, const std::vector<BatchTake>& takes, const fs::path& out_dir) {
  const std::string exe = a.binary.empty() ? self_executable() : fs::absolute(a.binary).string();
  const fs::path dir = out_dir / "slurm";
  std::error_code ec;
  fs::create_directories(dir / "logs", ec);
  if (ec) throw Error(fmt::format("{}: cannot create the folder: {}", dir.string(), ec.message()));
  std::vector<std::int64_t> frames;
  for (const BatchTake& t : takes) {
    try {
      frames.push_back(describe_file(t.path).frames);
    } catch (const Error& e) {
      // Still listed: its array task records the failure, as a local run would.
      note(fmt::format("{}: cannot be read ({}); counted as one frame", t.path.string(), e.what()));
      frames.push_back(1);
    }
  }
  const int wanted = a.shards > 0 ? a.shards : static_cast<int>(std::min<std::size_t>(takes.size(), 16));
  const std::vector<std::vector<std::size_t>> shards = plan_shards(frames, wanted);
  const fs::path abs_out = fs::absolute(out_dir).lexically_normal();
  OutputSet outputs;
  std::vector<std::string> settings;  // the same for every job: the takes' keys must match
  if (!a.subject.empty()) settings.insert(settings.end(), {"--subject", fs::absolute(a.subject).string()});
  if (!a.template_name.empty()) settings.insert(settings.end(), {"--template", a.template_name});
  if (a.auto_subject) settings.push_back("--auto-subject");
  if (a.retry_failed) settings.push_back("--retry-failed");
  if (a.gltf) settings.push_back("--gltf");
  std::vector<std::string> tail;
  if (!a.repair_options.empty()) {
    tail.push_back("--");
    tail.insert(tail.end(), a.repair_options.begin(), a.repair_options.end());
  }
  std::string plan;
  for (std::size_t s = 0; s < shards.size(); ++s) {
    std::vector<BatchTake> part;
    std::int64_t n = 0;
    for (std::size_t i : shards[s]) {
      part.push_back(takes[i]);
      n += frames[i];
    }
    outputs.add(dir / fmt::format("shard-{:03d}.csv", s), format_manifest(part, fs::current_path()));
    plan += fmt::format("#   shard {:3d}: {} takes, {} frames\n", s, part.size(), n);
  }
  outputs.add(dir / "all.csv", format_manifest(takes, fs::current_path()));
  std::string extra;
  for (const std::string& o : a.sbatch_options) extra += "#SBATCH " + o + "\n";
  const std::string cpus = std::to_string(a.cpus_per_task);
  // One take per allotted core, one thread each: the task keeps to its share of the node.
  std::vector<std::string> array_cmd = {exe,    "batch", "SHARD",     "--out-dir", abs_out.string(), "--no-summary",
                                        "--jobs", cpus,   "--threads", "1"};
  array_cmd.insert(array_cmd.end(), settings.begin(), settings.end());
  array_cmd.insert(array_cmd.end(), tail.begin(), tail.end());
  std::string array_line = shell_words(array_cmd);
  array_line.replace(array_line.find("SHARD"), 5, "\"$shard\"");
  outputs.add(dir / "array.sbatch",
              fmt::format("#!/bin/sh\n"
                          "# kinrepair batch: one array task per shard of {} (written by kinrepair batch --slurm).\n"
                          "{}"
                          "#SBATCH --job-name=kinrepair-batch\n"
                          "#SBATCH --array=0-{}\n"
                          "#SBATCH --cpus-per-task={}\n"
                          "#SBATCH --output={}/logs/array-%A_%a.out\n"
                          "{}"
                          "shard=$(printf '%s/shard-%03d.csv' {} \"$SLURM_ARRAY_TASK_ID\")\n"
                          "exec {}\n",
                          a.source, plan, shards.size() - 1, cpus, fs::absolute(dir).string(),
                          extra, shell_quote(fs::absolute(dir).string()), array_line));
  std::vector<std::string> merge_cmd = {exe, "batch", fs::absolute(dir / "all.csv").string(), "--out-dir",
                                        abs_out.string(), "--summary-only"};
  merge_cmd.insert(merge_cmd.end(), settings.begin(), settings.end());
  merge_cmd.insert(merge_cmd.end(), tail.begin(), tail.end());
  outputs.add(dir / "merge.sbatch",
              fmt::format("#!/bin/sh\n"
                          "# kinrepair batch: the session summary of every shard, after the array job.\n"
                          "#SBATCH --job-name=kinrepair-batch-summary\n"
                          "#SBATCH --cpus-per-task=1\n"
                          "#SBATCH --output={}/logs/merge-%j.out\n"
                          "{}"
                          "exec {}\n",
                          fs::absolute(dir).string(), extra, shell_words(merge_cmd)));
  outputs.add(dir / "submit.sh",
              fmt::format("#!/bin/sh\n"
                          "# Submits the array job and the summary job that runs after it (whether or not every\n"
                          "# task succeeded: the summary says which takes failed or are pending). Prints both job ids.\n"
                          "# Run it again after a stop: the takes already done are skipped.\n"
                          "set -e\n"
                          "array=$(sbatch --parsable {})\n"
                          "array=${{array%%;*}}\n"
                          "merge=$(sbatch --parsable --dependency=afterany:\"$array\" {})\n"
                          "echo \"$array ${{merge%%;*}}\"\n",
                          shell_quote(fs::absolute(dir / "array.sbatch").string()),
                          shell_quote(fs::absolute(dir / "merge.sbatch").string())));
  outputs.commit();
  fs::permissions(dir / "submit.sh", fs::perms::owner_exec | fs::perms::group_exec | fs::perms::others_exec,
                  fs::perm_options::add, ec);
  output_line(fmt::format("wrote {} shards of {} takes ({} frames) to {}; submit with: sh {}", shards.size(), takes.size(),
                          [&] {
                            std::int64_t n = 0;
                            for (auto f : frames) n += f;
                            return n;
                          }(),
                          dir.string(), (dir / "submit.sh").string()));
}

void run_batch(BatchArgs& a) {
  if ((a.subject.empty() ? 0 : 1) + (a.template_name.empty() ? 0 : 1) + (a.auto_subject ? 1 : 0) > 1)
    throw Error("batch: give one of --subject, --template, --auto-subject");
  if (a.no_summary && a.summary_only) throw Error("batch: --no-summary and --summary-only exclude each other");
  if (!a.subject.empty() && !fs::is_regular_file(a.subject))
    throw FileError(a.subject, FileLocation(), "no such subject file");
  if (!a.template_name.empty()) {
    const std::vector<std::string> names = builtin_template_names();
    if (std::find(names.begin(), names.end(), a.template_name) == names.end())
      throw Error(fmt::format("batch: --template {}: not a built-in template ({})", a.template_name, fmt::join(names, ", ")));
  }
  check_repair_options(a.repair_options);
  std::vector<BatchTake> takes = read_batch_takes(a.source);
  const fs::path out_dir(a.out_dir);
  std::error_code ec;
  const fs::path out_abs = fs::weakly_canonical(fs::absolute(out_dir), ec);
  const fs::path inside = out_abs.lexically_relative(fs::weakly_canonical(fs::absolute(a.source), ec));
  if (fs::is_directory(a.source, ec) && !inside.empty() && inside != "." && *inside.begin() != "..") {
    // An output folder inside the folder of takes: its repaired takes are not takes of the batch.
    // (The folder itself as the output folder is refused below: the outputs would be the inputs.)
    std::erase_if(takes, [&](const BatchTake& t) {
      const fs::path p = fs::weakly_canonical(fs::absolute(t.path), ec);
      const auto rel = p.lexically_relative(out_abs);
      return !rel.empty() && *rel.begin() != "..";
    });
    if (takes.empty()) throw Error(fmt::format("{}: lists no take outside the output folder", a.source));
  }
  if (fs::exists(out_dir, ec) && !fs::is_directory(out_dir, ec))
    throw Error(fmt::format("{}: --out-dir names a file, not a folder", a.out_dir));
  fs::create_directories(batch_state_dir(out_dir), ec);
  if (ec) throw Error(fmt::format("{}: cannot create the output folder: {}", a.out_dir, ec.message()));
  if (access(batch_state_dir(out_dir).c_str(), W_OK) != 0)
    throw Error(fmt::format("{}: cannot write in the output folder: {}", a.out_dir, std::strerror(errno)));
  for (const BatchTake& t : takes) {
    const TakeFiles f = take_files(out_dir, t);
    for (const char* ext : kExtensions) {
      const fs::path o = f.dir / (f.stem + ext);
      if (fs::exists(o, ec) && fs::exists(t.path, ec) && fs::equivalent(o, t.path, ec))
        throw Error(fmt::format("{}: {} would overwrite the input {}", t.source, o.string(), t.path.string()));
    }
  }
  if (a.slurm) {
    write_slurm(a, takes, out_dir);
    return;
  }
  // The keys first (each input read once): a take that cannot be read is recorded failed, not fatal.
  std::vector<std::string> keys(takes.size()), unreadable(takes.size());
  for (std::size_t i = 0; i < takes.size(); ++i) {
    try {
      keys[i] = take_key(takes[i], a);
    } catch (const Error& e) {
      unreadable[i] = e.what();
      if (!a.summary_only) print_error(fmt::format("{}: {}", takes[i].source, e.what()));
    }
  }
  const std::string title = "kinrepair batch: " + a.source;
  if (a.summary_only) {
    write_summary(out_dir, takes, keys, unreadable, title);
    status(fmt::format("wrote {}", (out_dir / "summary.json").string()));
    return;
  }
  const std::string exe = self_executable();
  const int hw = static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
  const int jobs = std::max(1, std::min<int>(a.jobs > 0 ? a.jobs : hw, static_cast<int>(takes.size())));
  const int threads = a.threads > 0 ? a.threads : std::max(1, hw / jobs);
  std::atomic<std::size_t> next{0};
  std::atomic<int> done{0}, skipped{0}, failed{0}, interrupted{0}, busy{0};
  std::mutex print;
  std::optional<ProgressDisplay> bar;
  bar.emplace("batch", static_cast<std::int64_t>(takes.size()), "takes");
  auto work = [&] {
    for (std::size_t i; (i = next++) < takes.size();) {
      Outcome o = Outcome::kFailed;
      try {
        if (keys[i].empty()) {
          BatchRecord rec;
          rec.name = takes[i].name;
          rec.input = takes[i].path.string();
          rec.status = BatchStatus::kFailed;
          rec.error = unreadable[i];
          write_batch_record(out_dir, rec);
        } else {
          o = run_take(a, exe, out_dir, takes[i], keys[i], threads, print);
        }
      } catch (const std::exception& e) {
        std::lock_guard lock(print);
        print_error(fmt::format("{}: {}", takes[i].path.string(), e.what()));
      }
      switch (o) {
        case Outcome::kDone: ++done; break;
        case Outcome::kSkipped: ++skipped; break;
        case Outcome::kInterrupted: ++interrupted; break;
        case Outcome::kBusy: ++busy; break;
        default: ++failed;
      }
      bar->progress().advance();
    }
  };
  std::vector<std::thread> pool;
  for (int w = 0; w < jobs; ++w) pool.emplace_back(work);
  for (auto& t : pool) t.join();
  bar->finish();
  bar.reset();
  if (!a.no_summary) write_summary(out_dir, takes, keys, unreadable, title);
  status(fmt::format("batch: {} takes: {} repaired, {} up to date, {} failed{}{}{}", takes.size(), done.load(),
                     skipped.load(), failed.load(),
                     interrupted > 0 ? fmt::format(", {} interrupted", interrupted.load()) : "",
                     busy > 0 ? fmt::format(", {} left to another batch", busy.load()) : "",
                     a.no_summary ? "" : fmt::format("; summary in {}", (out_dir / "index.html").string())));
  if (interrupted > 0) throw Error(fmt::format("batch: {} takes were interrupted; run again to finish", interrupted.load()));
  if (busy > 0)
    throw Error(fmt::format("batch: {} takes were being repaired by another batch on {}; run again once it has finished "
                            "to have every take and a complete summary",
                            busy.load(), out_dir.string()));
  if (failed > 0) throw Error(fmt::format("batch: {} of {} takes failed (summary.csv says why)", failed.load(), takes.size()));
}

}  // namespace batch_cmd

void add_batch_command(CLI::App& app) {
  auto a = std::make_shared<batch_cmd::BatchArgs>();
  CLI::App* sub = app.add_subcommand(
      "batch", "Repair a whole archive: every take of a folder or a manifest, resumable, with a session summary, "
               "locally or on a Slurm cluster (docs/batch.md)");
  sub->add_option("source", a->source,
                  "A folder (every .c3d and .trc under it) or a manifest: a text file of `TAKE [SUBJECT]` lines, "
                  "or a CSV with the columns take[,subject][,name]; SUBJECT: a subject .json, a built-in "
                  "template or auto")
      ->required();
  sub->add_option("repair_options", a->repair_options,
                  "After --: options of `kinrepair repair` for every take (e.g. -- --refill-passes 0 --gaps-only)");
  sub->add_option("--out-dir", a->out_dir, "Folder for DIR/<take>.c3d, .bvh, .json, .html and the summary")->required();
  auto* subj = sub->add_option("--subject", a->subject, "Subject JSON of the takes the manifest gives none");
  auto* tmpl = sub->add_option("--template", a->template_name, "Built-in template of the takes the manifest gives none");
  auto* autos = sub->add_flag("--auto-subject", a->auto_subject, "The automatic subject for the takes the manifest gives none");
  subj->excludes(tmpl);
  autos->excludes(subj);
  autos->excludes(tmpl);
  sub->add_option("-j,--jobs", a->jobs, "Takes repaired at once (default: one per core)")->check(CLI::NonNegativeNumber);
  sub->add_option("--threads", a->threads, "Threads of each take's repair (default: cores / jobs)")
      ->check(CLI::NonNegativeNumber);
  sub->add_flag("--retry-failed", a->retry_failed, "Repair again the takes that failed in an earlier run");
  sub->add_flag("--gltf", a->gltf,
                "Also write DIR/<take>.glb: the final solve with the repaired markers as glTF (docs/skeleton.md)");
  sub->add_flag("--no-summary", a->no_summary, "Do not write summary.json, summary.csv and index.html (a shard)");
  sub->add_flag("--summary-only", a->summary_only, "Only write the summary of what earlier runs did");
  sub->add_flag("--slurm", a->slurm,
                "Repair nothing here: write DIR/slurm/ (shards by frames, array.sbatch, merge.sbatch, submit.sh)");
  sub->add_option("--shards", a->shards, "--slurm: array tasks (default: the takes, at most 16)")->check(CLI::PositiveNumber);
  sub->add_option("--cpus-per-task", a->cpus_per_task, "--slurm: cores of each array task (its --jobs)")
      ->check(CLI::PositiveNumber)
      ->capture_default_str();
  sub->add_option("--sbatch", a->sbatch_options,
                  "--slurm: an #SBATCH line for both jobs (e.g. --sbatch=--partition=debug; once per line)")
      ->allow_extra_args(false);  // one value each time: the takes after it are not taken for lines
  sub->add_option("--binary", a->binary, "--slurm: the kinrepair the jobs run (default: this one; same path on the nodes)");
  sub->footer(
      "Each take is repaired as `kinrepair repair TAKE -o NAME.c3d --bvh --json --report` would (run as a child\n"
      "process), with the subject its manifest line names. A record per take (DIR/.kinrepair-batch/) holds the\n"
      "hashes of its input, subject and settings and of its outputs: a run that was stopped goes on where it\n"
      "stopped, and a take whose outputs are complete and whose input and settings are unchanged is skipped.\n"
      "A take that fails is recorded with its error and the others go on (--retry-failed repairs it again).\n"
      "Examples:\n"
      "  kinrepair batch session/ --out-dir repaired/ --template cmu41\n"
      "  kinrepair batch takes.csv --out-dir repaired/ -- --refill-passes 0\n"
      "  kinrepair batch takes.csv --out-dir /shared/repaired --slurm --shards 8 && sh /shared/repaired/slurm/submit.sh");
  sub->callback([a] { batch_cmd::run_batch(*a); });
}

}  // namespace kinrepair::cli
