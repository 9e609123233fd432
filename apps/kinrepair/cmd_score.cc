// kinrepair score --clean CLEAN --truth T.json [--broken B.c3d] --repaired [NAME=]R.c3d ... [--json OUT]
//
// Scores repaired files made by any tool exactly as eval scores its methods (evaluate.h: the same
// clean solve, score_repair, tables and JSON). Each --truth is one corrupted copy of the clean take (a
// seed); each row (a NAME) gives one repaired file per --truth, in the order of the --truth options,
// and is pooled over them as eval pools its seeds.
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <map>

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include "commands.h"
#include "core/json_text.h"
#include "eval/report_json.h"
#include "kinrepair/calibrate/inputs.h"
#include "kinrepair/core/file_io.h"
#include "kinrepair/corrupt/corrupt.h"
#include "kinrepair/eval/evaluate.h"
#include "kinrepair/subject/subject.h"

namespace kinrepair::cli {
namespace {

// Up to five names of a list, then how many more.
std::string some(const std::vector<std::string>& names) {
  std::string out;
  for (std::size_t i = 0; i < names.size() && i < 5; ++i) out += (i ? ", " : "") + names[i];
  if (names.size() > 5) out += fmt::format(" and {} more", names.size() - 5);
  return out;
}

// For each of `wanted`'s labels the column of `labels` that carries it: the same label, else the same
// once the subject prefix is stripped from both ("LFHD" = "male:LFHD"), when only one column is. Throws
// naming `path` and the labels missing on either side.
std::vector<int> columns_by_label(const std::vector<std::string>& labels, const std::vector<std::string>& wanted,
                                  const std::string& path, const std::string& wanted_path) {
  std::vector<int> columns(wanted.size(), -1);
  std::vector<bool> used(labels.size(), false);
  for (int rank = 3; rank >= 2; --rank)
    for (std::size_t w = 0; w < wanted.size(); ++w) {
      if (columns[w] >= 0) continue;
      int found = -1, count = 0;
      for (std::size_t c = 0; c < labels.size(); ++c)
        if (!used[c] && (rank == 3 ? labels[c] == wanted[w]
                                   : strip_subject_prefix(labels[c]) == strip_subject_prefix(wanted[w])))
          found = found < 0 ? static_cast<int>(c) : found, ++count;
      if (count == 1 || (rank == 3 && count > 0)) columns[w] = found, used[static_cast<std::size_t>(found)] = true;
    }
  std::vector<std::string> missing, extra;
  for (std::size_t w = 0; w < wanted.size(); ++w)
    if (columns[w] < 0) missing.push_back(wanted[w]);
  for (std::size_t c = 0; c < labels.size(); ++c)
    if (!used[c]) extra.push_back(labels[c]);
  if (!missing.empty() || !extra.empty()) {
    std::string what = fmt::format("{} markers where {} has {}", labels.size(), wanted_path, wanted.size());
    if (!missing.empty()) what += "; missing " + some(missing);
    if (!extra.empty()) what += "; not in " + wanted_path + ": " + some(extra);
    throw Error(path + ": " + what);
  }
  return columns;
}

// A take of the same recording as the clean one (frames, rate, markers by label), with its columns put in
// the clean take's order. Throws naming `path` and what differs.
MarkerTake matched_to_clean(const MarkerTake& take, const MarkerTake& clean, const std::string& path,
                            const std::string& clean_path) {
  if (take.num_frames() != clean.num_frames())
    throw Error(fmt::format("{}: {} frames where the clean take {} has {}", path, take.num_frames(), clean_path,
                            clean.num_frames()));
  if (std::abs(take.rate - clean.rate) > 1e-6 * clean.rate)
    throw Error(fmt::format("{}: {} Hz where the clean take {} is at {} Hz", path, take.rate, clean_path, clean.rate));
  const std::vector<int> columns = columns_by_label(take.labels, clean.labels, path, clean_path);
  bool in_order = true;
  for (std::size_t c = 0; c < columns.size(); ++c) in_order = in_order && columns[c] == static_cast<int>(c);
  if (in_order) return take;
  detail(path + ": markers in another order than in the clean take: matched by label");
  MarkerTake out = select_columns(take, columns);
  out.labels = clean.labels;
  return out;
}

MarkerTake read_matched(const std::string& path, const MarkerTake& clean, const std::string& clean_path) {
  Diagnostics diag;
  const MarkerTake take = read_marker_take(path, TakePoints::kMarkers, &diag);
  print_warnings(path, diag);
  return matched_to_clean(take, clean, path, clean_path);
}

bool same_intervals(const std::vector<CorruptedInterval>& a, const std::vector<CorruptedInterval>& b) {
  if (a.size() != b.size()) return false;
  for (std::size_t i = 0; i < a.size(); ++i)
    if (a[i].marker != b[i].marker || a[i].first != b[i].first || a[i].last != b[i].last || a[i].kind != b[i].kind ||
        a[i].bucket != b[i].bucket || a[i].partner != b[i].partner)
      return false;
  return true;
}

// The corrupted take of one truth file: the broken file when given (held to the truth: missing on its
// gaps, the clean take's samples outside its intervals), else the corruption made again from the clean
// take with the truth's profile and seed, which must give the truth's intervals exactly.
Corruption corruption_of(const std::string& truth_path, const std::string& broken_path, const MarkerTake& clean,
                         const std::string& clean_path) {
  const Truth truth = read_truth(truth_path);
  if (truth.frames != clean.num_frames())
    throw Error(fmt::format("{}: a truth of {} frames where the clean take {} has {}", truth_path, truth.frames,
                            clean_path, clean.num_frames()));
  // The truth's columns in the clean take's markers. A truth may name points the clean take's markers
  // leave out (unlabelled ones, in files of older versions of corrupt): no interval is on them.
  auto column = [&](int truth_column) {
    const std::string& label = truth.labels[static_cast<std::size_t>(truth_column)];
    const auto it = std::find(clean.labels.begin(), clean.labels.end(), label);
    if (it == clean.labels.end())
      throw Error(fmt::format("{}: marker {} of its intervals is not a marker of the clean take {}", truth_path, label,
                              clean_path));
    return static_cast<int>(it - clean.labels.begin());
  };
  Corruption c;
  c.profile = truth.profile;
  c.seed = truth.seed;
  for (CorruptedInterval iv : truth.intervals) {
    iv.marker = column(iv.marker);
    if (iv.partner >= 0) iv.partner = column(iv.partner);
    c.intervals.push_back(std::move(iv));
  }
  std::sort(c.intervals.begin(), c.intervals.end(), [](const CorruptedInterval& x, const CorruptedInterval& y) {
    return x.marker != y.marker ? x.marker < y.marker : x.first < y.first;
  });
  const int n = clean.num_frames(), m = clean.num_markers();
  if (broken_path.empty()) {
    auto give_broken = [&](const std::string& why) {
      return Error(fmt::format("{}: {}: give the broken take it describes with --broken", truth_path, why));
    };
    for (const CorruptedInterval& iv : c.intervals)
      if (iv.source.rfind("transplant:", 0) == 0) throw give_broken("its gaps were transplanted from real takes");
    CorruptionProfile profile;
    try {
      profile = CorruptionProfile::named(truth.profile);
    } catch (const Error&) {
      throw give_broken("profile \"" + truth.profile + "\" is not a named one");
    }
    Corruption again = corrupt_take(clean, profile, truth.seed);
    if (!same_intervals(again.intervals, c.intervals))
      throw give_broken(fmt::format("corrupting {} with profile {} and seed {} no longer gives its intervals "
                                    "(made by another version of kinrepair corrupt?)",
                                    clean_path, truth.profile, truth.seed));
    c.take = std::move(again.take);
    return c;
  }
  c.take = read_matched(broken_path, clean, clean_path);
  // A broken file of another seed or take would give figures that mean nothing.
  const std::vector<int> corrupted = interval_index_map(c.intervals, n, m);
  constexpr double kSame_m = 1e-5;  // a C3D's float rounding of the clean take, and more
  for (int f = 0; f < n; ++f)
    for (int k = 0; k < m; ++k) {
      const int iv = corrupted[static_cast<std::size_t>(f) * m + k];
      const bool valid = c.take.valid(f, k);
      std::string problem;
      if (iv != 0) {
        if (c.intervals[static_cast<std::size_t>(iv - 1)].kind == CorruptionKind::kGap && valid)
          problem = "is valid where " + truth_path + " has a gap";
      } else if (valid != clean.valid(f, k)) {
        problem = valid ? "is valid where the clean take has a gap" : "is missing outside the truth's intervals";
      } else if (valid && (c.take.position(f, k) - clean.position(f, k)).norm() > kSame_m) {
        problem = "differs from the clean take outside the truth's intervals";
      }
      if (!problem.empty())
        throw Error(fmt::format("{}: marker {} at frame {} {} (not the broken take of {}?)", broken_path,
                                clean.labels[static_cast<std::size_t>(k)], clean.first_frame + f, problem, truth_path));
    }
  return c;
}

// "NAME=FILE" names its row; a bare FILE (or one that exists as given) is a row of `default_name`.
std::pair<std::string, std::string> split_repaired(const std::string& spec, const std::string& default_name) {
  const std::size_t eq = spec.find('=');
  std::error_code ec;
  if (eq == std::string::npos || eq == 0 || spec.substr(0, eq).find('/') != std::string::npos ||
      std::filesystem::exists(spec, ec))
    return {default_name, spec};
  return {spec.substr(0, eq), spec.substr(eq + 1)};
}

}  // namespace

void add_score_command(CLI::App& app) {
  struct Args {
    std::string clean, subject, template_name, method = "repaired", json, markdown;
    std::vector<std::string> truths, brokens, repaired;
    int threads = 0;
    bool auto_subject = false;
  };
  auto args = std::make_shared<Args>();
  CLI::App* sub = app.add_subcommand("score", "Score repaired files of any tool against the truth, as eval scores");
  sub->add_option("--clean", args->clean, "Clean labelled take the broken ones were made from (.c3d, .trc)")->required();
  sub->add_option("--truth", args->truths, "truth.json of kinrepair corrupt; several: pooled into each row, as eval's seeds")
      ->required();
  sub->add_option("--broken", args->brokens,
                  "The broken take of each --truth, in their order (default: made again from --clean and the truth)");
  sub->add_option("--repaired", args->repaired,
                  "[NAME=]FILE: a repaired take; one per --truth for each NAME, in the --truth order")
      ->required();
  sub->add_option("--method", args->method, "Row name of the --repaired files given without NAME=")->capture_default_str();
  add_clean_take_subject_options(*sub, args->subject, args->template_name, args->auto_subject);
  sub->add_option("--json", args->json, "Scores JSON to write (eval's format)");
  sub->add_option("--markdown", args->markdown, "Markdown tables to write (eval's)");
  sub->add_option("--threads", args->threads, "Worker threads (0: all; the scores do not depend on it)")
      ->check(CLI::NonNegativeNumber);
  sub->footer(
      "Scores takes repaired by any tool against the clean take exactly as kinrepair eval scores its methods:\n"
      "dpos (cm), drot (degrees), per gap bucket and corruption kind, the unrepaired samples, and what the\n"
      "repair did to the samples that were not broken (docs/accuracy.md). Markers are matched by label;\n"
      "a file of other frames, rate or markers than the clean take is an error. Each NAME is one row: give\n"
      "one file per --truth, in the --truth order, and the row pools them (as eval pools seeds). The\n"
      "damage figures compare each file with its broken take (--broken, one per --truth); without\n"
      "--broken it is made again from the clean take with the truth's profile and seed, and must give the\n"
      "truth's intervals. The subject is chosen as eval chooses it.\n"
      "Example:\n"
      "  kinrepair score --clean 135_02.c3d --subject 135.json \\\n"
      "    --truth s1.truth.json --broken s1.broken.c3d --truth s2.truth.json --broken s2.broken.c3d \\\n"
      "    --repaired ours=s1.repaired.c3d --repaired ours=s2.repaired.c3d \\\n"
      "    --repaired mcrecovery=s1.mcrecovery.c3d --repaired mcrecovery=s2.mcrecovery.c3d --json scores.json");
  sub->callback([args] {
    const auto start = std::chrono::steady_clock::now();
    if (!args->brokens.empty() && args->brokens.size() != args->truths.size())
      throw Error(fmt::format("score: {} --broken for {} --truth (give one per --truth, in their order, or none)",
                              args->brokens.size(), args->truths.size()));
    // The rows, in the order their names first appear, each with its files in the --truth order.
    std::vector<std::pair<std::string, std::vector<std::string>>> rows;
    for (const std::string& spec : args->repaired) {
      // Not a structured binding: clang before C++20 cannot capture one in the lambda below.
      const std::pair<std::string, std::string> named = split_repaired(spec, args->method);
      const std::string& name = named.first;
      auto it = std::find_if(rows.begin(), rows.end(), [&](const auto& r) { return r.first == name; });
      if (it == rows.end()) it = rows.insert(rows.end(), {name, {}});
      it->second.push_back(named.second);
    }
    for (const auto& [name, files] : rows)
      if (files.size() != args->truths.size())
        throw Error(fmt::format("score: row \"{}\" has {} --repaired file{} for {} --truth (give one per --truth, in "
                                "their order)",
                                name, files.size(), files.size() == 1 ? "" : "s", args->truths.size()));

    Diagnostics diag;
    const MarkerTake clean = read_marker_take(args->clean, TakePoints::kMarkers, &diag);
    print_warnings(args->clean, diag);
    std::vector<Corruption> corruptions;
    long samples = 0;
    for (std::size_t t = 0; t < args->truths.size(); ++t) {
      corruptions.push_back(
          corruption_of(args->truths[t], args->brokens.empty() ? "" : args->brokens[t], clean, args->clean));
      for (const CorruptedInterval& iv : corruptions.back().intervals) samples += iv.length();
    }
    std::string subject_how;
    const Subject subject = subject_for_command(args->subject, args->template_name, args->auto_subject, clean,
                                                args->clean, args->threads, &subject_how);
    EvalOptions options;
    options.num_threads = args->threads;
    EvalReport report;
    report.rotations = true;
    {
      ProgressDisplay progress("score", static_cast<std::int64_t>(rows.size() * corruptions.size()), "files");
      const CleanReference reference = make_clean_reference(clean, &subject, options);
      report.clean_solve_seconds = reference.seconds;
      for (const auto& [name, files] : rows) {
        MethodScore score;
        score.method = name;
        for (std::size_t t = 0; t < files.size(); ++t) {
          const MarkerTake repaired = read_matched(files[t], clean, args->clean);
          score_repair(reference, corruptions[t], repaired, options, score);
          progress.progress().advance();
        }
        report.rows.push_back(std::move(score));
      }
    }
    const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();

    std::string profiles, seeds;
    for (const Corruption& c : corruptions) {
      if (profiles.find(c.profile) == std::string::npos) profiles += (profiles.empty() ? "" : ",") + c.profile;
      seeds += (seeds.empty() ? "" : ",") + std::to_string(c.seed);
    }
    std::printf("%s: %d frames x %d markers, profile %s, seeds %s: %ld corrupted samples\n\n", args->clean.c_str(),
                clean.num_frames(), clean.num_markers(), profiles.c_str(), seeds.c_str(), samples);
    // No seconds: the repairs were not run here.
    std::printf("%s", report_to_markdown(report, false).c_str());

    std::vector<std::filesystem::path> inputs = {args->clean};
    for (const auto& list : {args->truths, args->brokens})
      for (const std::string& p : list) inputs.emplace_back(p);
    for (const auto& row : rows)
      for (const std::string& p : row.second) inputs.emplace_back(p);
    if (!args->subject.empty()) inputs.emplace_back(args->subject);
    if (!args->markdown.empty()) write_file_atomically(args->markdown, report_to_markdown(report, false), inputs);
    if (!args->json.empty()) {
      nlohmann::json out = report_to_json(report);
      for (std::size_t r = 0; r < rows.size(); ++r) {
        out["rows"][r]["seconds"] = nullptr;  // unknown: the repair was not run here
        out["rows"][r]["files"] = rows[r].second;
      }
      out["take"] = args->clean;
      out["subject"] = subject_how;
      out["profile"] = profiles;
      nlohmann::json seed_list = nlohmann::json::array();
      for (const Corruption& c : corruptions) seed_list.push_back(c.seed);
      out["seeds"] = seed_list;
      out["truths"] = args->truths;
      out["broken"] = args->brokens;
      out["frames"] = clean.num_frames();
      out["markers"] = clean.num_markers();
      out["rate"] = clean.rate;
      out["corrupted_samples"] = samples;
      out["clean_solve_seconds"] = report.clean_solve_seconds;
      out["seconds"] = seconds;
      out["version"] = KINREPAIR_VERSION;
      write_file_atomically(args->json, dump_json(out, 1) + "\n", inputs);
    }
  });
}

}  // namespace kinrepair::cli
