// kinrepair report TAKE [--repaired R] [--json REPORT] [--bvh SOLVED.bvh (--subject S | --template T)] -o OUT.html
#include <cstdio>

#include <nlohmann/json.hpp>

#include <fmt/format.h>

#include "commands.h"
#include "core/json_text.h"
#include "kinrepair/calibrate/inputs.h"
#include "kinrepair/calibrate/template.h"
#include "kinrepair/core/file_io.h"
#include "kinrepair/io/bvh.h"
#include "kinrepair/report/html_report.h"

namespace kinrepair::cli {
namespace {

nlohmann::json read_json(const std::string& path) {
  const std::string text = read_file(path);
  try {
    return nlohmann::json::parse(text);
  } catch (const nlohmann::json::parse_error& e) {
    throw FileError(path, FileLocation::byte(static_cast<std::int64_t>(e.byte)), "not valid JSON");
  } catch (const nlohmann::json::exception& e) {  // out_of_range: a number too large for a double
    throw FileError(path, {}, std::string("not valid JSON: ") + e.what());
  }
}

}  // namespace

void add_report_command(CLI::App& app) {
  struct Args {
    std::string take, repaired, json, bvh, subject, template_name, output, title;
  };
  auto args = std::make_shared<Args>();
  CLI::App* sub = app.add_subcommand("report", "Write a self-contained HTML report of a take and its repair");
  sub->add_option("take", args->take, "The original take (.c3d, .trc)")->required();
  sub->add_option("--repaired", args->repaired, "The repaired take (same markers and frames)");
  sub->add_option("--json", args->json, "The repair's report JSON (intervals, summary, settings)");
  sub->add_option("--bvh", args->bvh, "A solve of the take (BVH as `kinrepair solve` writes it) to draw as a skeleton");
  auto* subj = sub->add_option("--subject", args->subject, "Subject JSON of the solve (its lab transform places the BVH)");
  auto* tmpl = sub->add_option("--template", args->template_name, "Built-in template of the solve instead, e.g. cmu41");
  subj->excludes(tmpl);
  sub->add_option("--title", args->title, "Page title (default: the take's file name)");
  sub->add_option("-o,--output", args->output, "HTML file to write (never an input)")->required();
  sub->footer(
      "The page holds a 3D player (original vs repaired markers, filled samples coloured by reason, the\n"
      "solved skeleton), a timeline of every marker, trajectory plots and a summary; it needs no network.\n"
      "Without --json the intervals are the samples that differ between the take and --repaired (or, with\n"
      "no repaired take, the gaps). See docs/report.md.\n"
      "Example:\n  kinrepair report take.c3d --repaired repaired.c3d --json repair.json -o report.html\n"
      "  kinrepair report take.c3d --bvh take.bvh --template cmu41 -o report.html");
  sub->callback([args] {
    if (!args->bvh.empty() && args->subject.empty() && args->template_name.empty())
      throw Error("report: --bvh needs the --subject (or --template) it was solved with, to place it in the lab");
    if (args->bvh.empty() && (!args->subject.empty() || !args->template_name.empty()))
      throw Error("report: --subject and --template only place a --bvh solve; give --bvh too");

    ReportInput input;
    std::vector<std::filesystem::path> inputs = {args->take};
    Diagnostics diag;
    input.original = read_marker_take(args->take, &diag);
    print_warnings(args->take, diag);
    input.original_name = std::filesystem::path(args->take).filename().string();
    input.title = !args->title.empty() ? args->title : "kinrepair report: " + input.original_name;
    if (!args->repaired.empty()) {
      Diagnostics rdiag;
      MarkerTake repaired = read_marker_take(args->repaired, &rdiag);
      print_warnings(args->repaired, rdiag);
      if (repaired.num_frames() != input.original.num_frames() || repaired.labels != input.original.labels)
        throw Error(args->repaired + ": not the same take as " + args->take + " (" +
                    std::to_string(repaired.num_frames()) + " frames x " + std::to_string(repaired.num_markers()) +
                    " markers against " + std::to_string(input.original.num_frames()) + " x " +
                    std::to_string(input.original.num_markers()) + ", or other labels)");
      input.repaired = std::move(repaired);
      input.repaired_name = std::filesystem::path(args->repaired).filename().string();
      inputs.emplace_back(args->repaired);
    }
    if (!args->json.empty()) {
      input.repair_report_json = dump_json(read_json(args->json));
      inputs.emplace_back(args->json);
    }
    if (!args->bvh.empty()) {
      Diagnostics bdiag;
      const BvhFile bvh = read_bvh(args->bvh, {}, &bdiag);
      print_warnings(args->bvh, bdiag);
      const Subject subject = !args->subject.empty() ? read_subject(args->subject) : load_template(args->template_name);
      input.skeleton = skeleton_track(bvh.skeleton, bvh.motion, subject.lab);
      input.settings_json = dump_json(nlohmann::json{{"skeleton", std::filesystem::path(args->bvh).filename().string()}});
      inputs.emplace_back(args->bvh);
    }
    write_html_report(args->output, input, inputs);
    status(fmt::format("wrote {} ({:.1f} MB)", args->output,
                       static_cast<double>(std::filesystem::file_size(args->output)) / 1e6));
  });
}

}  // namespace kinrepair::cli
