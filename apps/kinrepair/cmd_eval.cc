// kinrepair eval --clean CLEAN --subject S.json --methods all|a,b --seeds 1-5 [--profile P] [--json OUT]
#include <chrono>
#include <cstdio>
#include <filesystem>

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include "commands.h"
#include "core/json_text.h"
#include "eval/report_json.h"
#include "kinrepair/core/text.h"
#include "kinrepair/calibrate/inputs.h"
#include "kinrepair/calibrate/template.h"
#include "kinrepair/core/file_io.h"
#include "kinrepair/corrupt/corrupt.h"
#include "kinrepair/eval/evaluate.h"
#include "kinrepair/eval/methods.h"
#include "kinrepair/subject/subject.h"

namespace kinrepair::cli {
namespace {

// "1-5", "7", "1,3,8-9": the seeds in the order given, duplicates dropped.
std::vector<std::uint64_t> parse_seeds(const std::string& text) {
  auto bad = [&](const std::string& why) {
    return Error(fmt::format("--seeds \"{}\": {} (expected e.g. 1-5, 7 or 1,3,8-9)", text, why));
  };
  auto number = [&](const std::string& s) -> std::uint64_t {
    if (s.empty() || s.find_first_not_of("0123456789") != std::string::npos) throw bad("\"" + s + "\" is not a seed");
    if (s.size() > 19) throw bad("\"" + s + "\" is too large");
    return std::stoull(s);
  };
  std::vector<std::uint64_t> seeds;
  std::size_t begin = 0;
  while (begin <= text.size()) {
    const std::size_t comma = std::min(text.find(',', begin), text.size());
    const std::string part = text.substr(begin, comma - begin);
    begin = comma + 1;
    const std::size_t dash = part.find('-');
    const std::uint64_t lo = number(part.substr(0, dash));
    const std::uint64_t hi = dash == std::string::npos ? lo : number(part.substr(dash + 1));
    if (hi < lo) throw bad(fmt::format("the range {}-{} is empty", lo, hi));
    if (hi - lo >= 1000) throw bad("more than 1000 seeds");
    for (std::uint64_t s = lo; s <= hi; ++s)
      if (std::find(seeds.begin(), seeds.end(), s) == seeds.end()) seeds.push_back(s);
  }
  if (seeds.empty()) throw bad("no seed");
  return seeds;
}

}  // namespace

void add_eval_command(CLI::App& app) {
  struct Args {
    std::string clean, subject, template_name, methods = "all", seeds = "1-5", profile = "default", patterns, json,
        markdown;
    int threads = 0;
    bool auto_subject = false;
  };
  auto args = std::make_shared<Args>();
  CLI::App* sub = app.add_subcommand("eval", "Evaluate repair methods on corrupted copies of a clean take");
  sub->add_option("--clean", args->clean, "Clean labelled take (.c3d, .trc)")->required();
  add_clean_take_subject_options(*sub, args->subject, args->template_name, args->auto_subject);
  sub->add_option("--methods", args->methods, "all, or a comma-separated list of methods")->capture_default_str();
  sub->add_option("--seeds", args->seeds, "Seeds of the corrupted takes: 1-5, 7, 1,3,8-9")->capture_default_str();
  sub->add_option("--profile", args->profile, "Corruption profile: default, gaps, swaps, holden, none (the clean take as it is)")
      ->capture_default_str();
  sub->add_option("--patterns", args->patterns, "Data folder whose takes with real gaps give transplanted gaps");
  sub->add_option("--json", args->json, "Scores JSON to write");
  sub->add_option("--markdown", args->markdown, "Markdown tables to write, without timings (reproducible)");
  sub->add_option("--threads", args->threads, "Worker threads (0: all; the scores do not depend on it)")
      ->check(CLI::NonNegativeNumber);
  sub->footer(
      "Corrupts the clean take once per seed (as kinrepair corrupt), runs every method on the same corrupted\n"
      "takes and scores them against the clean take: dpos (cm, over the corrupted marker-frames), drot\n"
      "(degrees, joint rotations of the solve of the repaired markers vs the solve of the clean markers),\n"
      "per gap bucket and corruption kind, and the seconds of each method. See docs/accuracy.md.\n"
      "Without --subject or --template the clean take's subject is chosen as repair chooses it: the\n"
      "best-fitting built-in template calibrated to it, else the automatic subject (docs/auto-subject.md).\n"
      "Methods: " + [] {
        std::string names;
        for (const std::string& n : method_names()) names += (names.empty() ? "" : ", ") + n;
        return names;
      }() + "\nExample:\n  kinrepair eval --clean 135_02.c3d --subject 135.json --methods all --seeds 1-5 --json scores.json");
  sub->callback([args] {
    const auto start = std::chrono::steady_clock::now();
    const std::vector<std::uint64_t> seeds = parse_seeds(args->seeds);
    const CorruptionProfile profile = CorruptionProfile::named(args->profile);
    const std::vector<RepairMethodPtr> methods = make_methods(args->methods);
    Diagnostics diag;
    const MarkerTake clean = read_marker_take(args->clean, TakePoints::kMarkers, &diag);
    print_warnings(args->clean, diag);
    // No subject or template: the clean take's own, as repair would choose it (a calibrated template or
    // the automatic subject), built once from the clean take.
    std::string subject_how;
    const Subject subject = subject_for_command(args->subject, args->template_name, args->auto_subject, clean,
                                                args->clean, args->threads, &subject_how);
    GapPatternLibrary library;
    if (!args->patterns.empty()) {
      if (!std::filesystem::is_directory(args->patterns))
        throw Error("eval: --patterns " + args->patterns + " is not a folder");
      library = GapPatternLibrary::load_default(args->patterns);
    }

    std::vector<Corruption> corruptions;
    long samples = 0;
    for (std::uint64_t seed : seeds) {
      corruptions.push_back(corrupt_take(clean, profile, seed, library.empty() ? nullptr : &library));
      long take_samples = 0;
      for (const CorruptedInterval& iv : corruptions.back().intervals) take_samples += iv.length();
      samples += take_samples;
      detail(fmt::format("eval: seed {}: {} corrupted intervals, {} samples", seed,
                         corruptions.back().intervals.size(), take_samples));
    }
    EvalOptions options;
    options.num_threads = args->threads;
    EvalReport report;
    {
      // Runs of a method on a seed's corrupted take, in the library's order (every seed of a method).
      ProgressDisplay progress("eval", static_cast<std::int64_t>(seeds.size() * methods.size()), "runs");
      const ProgressCallback show = progress.callback();
      const auto eval_start = std::chrono::steady_clock::now();
      options.progress = [&](std::int64_t done, std::int64_t total) {
        show(done, total);
        const std::size_t run = static_cast<std::size_t>(done - 1);
        detail(fmt::format("eval: run {}/{}: {} on seed {} done, {:.2f} s in", done, total,
                           methods[run / seeds.size()]->name(), seeds[run % seeds.size()],
                           std::chrono::duration<double>(std::chrono::steady_clock::now() - eval_start).count()));
      };
      report = evaluate(clean, &subject, corruptions, methods, options);
    }
    const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();

    std::printf("%s: %d frames x %d markers, profile %s, seeds %s: %ld corrupted samples\n\n", args->clean.c_str(),
                clean.num_frames(), clean.num_markers(), profile.name.c_str(), args->seeds.c_str(), samples);
    std::printf("%s\n", report_to_markdown(report, true).c_str());
    std::printf("total %.1f s (clean solve %.2f s)\n", seconds, report.clean_solve_seconds);

    std::vector<std::filesystem::path> inputs = {args->clean};
    if (!args->subject.empty()) inputs.emplace_back(args->subject);
    if (!args->markdown.empty()) write_file_atomically(args->markdown, report_to_markdown(report, false), inputs);
    if (!args->json.empty()) {
      nlohmann::json out = report_to_json(report);
      out["take"] = args->clean;
      out["subject"] = subject_how;
      out["profile"] = profile.name;
      out["seeds"] = seeds;
      out["frames"] = clean.num_frames();
      out["markers"] = clean.num_markers();
      out["rate"] = clean.rate;
      out["corrupted_samples"] = samples;
      out["patterns"] = !library.empty();
      out["clean_solve_seconds"] = report.clean_solve_seconds;
      out["seconds"] = seconds;
      out["version"] = KINREPAIR_VERSION;
      write_file_atomically(args->json, dump_json(out, 1) + "\n", inputs);
    }
  });
}

}  // namespace kinrepair::cli
