// kinrepair fill TAKE --method M -o OUT [--max-gap FRAMES | --max-gap-seconds S] [--donors A,B,C] [--fill-edges]
//                [--json REPORT]
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <map>

#include <nlohmann/json.hpp>

#include "commands.h"
#include "core/json_text.h"
#include "kinrepair/core/text.h"
#include "kinrepair/core/file_io.h"
#include "kinrepair/fill/fill.h"
#include "kinrepair/io/c3d.h"
#include "kinrepair/io/file_info.h"
#include "kinrepair/io/point_roles.h"
#include "kinrepair/io/trc.h"

namespace kinrepair::cli {
namespace {

std::vector<int> donor_indices(const MarkerTake& take, const std::string& list, const std::string& path) {
  std::vector<int> out;
  std::size_t start = 0;
  while (start <= list.size()) {
    const std::size_t comma = std::min(list.find(',', start), list.size());
    const std::string label = list.substr(start, comma - start);
    start = comma + 1;
    if (label.empty()) continue;
    const int m = take.find_marker(label);
    if (m < 0) throw Error("fill: donor \"" + label + "\" is not a marker of " + path);
    out.push_back(m);
  }
  if (out.empty()) throw Error("fill: --donors names no marker");
  return out;
}

// "3 gaps (120 samples) left: 2 longer than max_gap_frames (60), 1 no donor valid over the gap".
std::string summary(const FillReport& report, FillMethod method) {
  int filled = 0;
  std::map<std::string, int> reasons;
  for (const FilledGap& g : report.gaps) {
    if (g.filled)
      ++filled;
    else
      ++reasons[g.why_not];
  }
  std::string s = "filled " + std::to_string(filled) + " of " + std::to_string(report.gaps.size()) + " gaps (" +
                  std::to_string(report.filled_samples) + " samples) with " + std::string(fill_method_name(method));
  if (filled < static_cast<int>(report.gaps.size())) {
    s += "; " + std::to_string(report.gaps.size() - filled) + " gaps (" + std::to_string(report.unfilled_samples) +
         " samples) left:";
    bool first = true;
    for (const auto& [why, count] : reasons) {
      s += (first ? " " : ", ") + std::to_string(count) + " " + why;
      first = false;
    }
  }
  return s;
}

}  // namespace

void add_fill_command(CLI::App& app) {
  struct Args {
    std::string take, method, output, donors, json;
    int max_gap = 0;
    double max_gap_seconds = 0;
    bool fill_edges = false;
  };
  auto args = std::make_shared<Args>();
  CLI::App* sub = app.add_subcommand("fill", "Fill marker gaps with a marker-level method (linear, spline, ...)");
  sub->add_option("take", args->take, "Labelled marker take (.c3d, .trc)")->required();
  sub->add_option("--method", args->method, "linear, spline, quintic, pattern, rigid, pca, polynomial or local")->required();
  sub->add_option("-o,--output", args->output, "Filled take to write (.c3d or .trc; never the input)")->required();
  auto* gap = sub->add_option("--max-gap", args->max_gap, "Leave gaps longer than this many frames (0: any)")
                  ->check(CLI::NonNegativeNumber);
  auto* gap_s = sub->add_option("--max-gap-seconds", args->max_gap_seconds, "The same in seconds (rounded to frames)")
                    ->check(CLI::NonNegativeNumber);
  gap->excludes(gap_s);
  sub->add_option("--donors", args->donors, "pattern/rigid/local: donor labels to choose from, comma-separated");
  sub->add_flag("--fill-edges", args->fill_edges, "Also fill gaps at the first/last frame (see docs/fill.md)");
  sub->add_option("--json", args->json, "Report JSON to write (every gap: marker, frames, filled, why not)");
  sub->footer(
      "Fills every gap of every marker from samples that were valid in the input (filled samples never\n"
      "feed other fills). A C3D output is the input file with only its marker samples changed: filled\n"
      "samples get residual 0 (interpolated), every group, parameter, analog sample and event is kept.\n"
      "Methods and their rules: docs/fill.md.\n"
      "Example:\n  kinrepair fill take.c3d --method rigid --donors LFHD,RFHD,LBHD -o filled.c3d --max-gap-seconds 0.5");
  sub->callback([args] {
    namespace fs = std::filesystem;
    const FillMethod method = parse_fill_method(args->method);
    const FileFormat in_format = detect_format(args->take);
    const std::string out_ext = [&] {
      std::string e = fs::path(args->output).extension().string();
      for (char& c : e) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
      return e;
    }();
    if (out_ext != ".c3d" && out_ext != ".trc") throw Error("fill: the output must be .c3d or .trc: " + args->output);
    if (fs::exists(args->output) && fs::equivalent(args->take, args->output))
      throw Error("fill: " + args->output + " is the input; write the filled take to another file");

    Diagnostics diag;
    c3d::C3dFile c3d_file;
    trc::TrcFile trc_file;
    MarkerTake take;
    // The markers only: model outputs, unlabelled and never-valid points are written back as read.
    c3d::TakeOptions markers_only;
    markers_only.markers_only = true;
    if (in_format == FileFormat::kC3d) {
      c3d_file = c3d::read(args->take, &diag);
      take = c3d::to_marker_take(c3d_file, markers_only, &diag);
    } else if (in_format == FileFormat::kTrc) {
      trc_file = trc::read(args->take, &diag);
      take = marker_columns(trc_file.take);
    } else {
      throw Error("fill: " + args->take + " is not a C3D or TRC file");
    }
    print_warnings(args->take, diag);

    FillOptions options;
    options.max_gap_frames = args->max_gap;
    if (args->max_gap_seconds > 0) {
      if (!(take.rate > 0)) throw Error("fill: " + args->take + " has no frame rate; give --max-gap in frames");
      options.max_gap_frames = std::max(1, static_cast<int>(std::lround(args->max_gap_seconds * take.rate)));
    }
    options.fill_edges = args->fill_edges;
    if (!args->donors.empty()) options.donors = donor_indices(take, args->donors, args->take);

    const auto start = std::chrono::steady_clock::now();
    const FillReport report = fill_gaps(take, method, options);
    const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();

    const std::vector<fs::path> inputs = {args->take};
    // Every point of the input goes out, the filled markers put back where they came from.
    MarkerTake all = in_format == FileFormat::kC3d ? c3d::to_marker_take(c3d_file) : trc_file.take;
    put_columns(all, take);
    // The filled take and its JSON as a set (committed below).
    OutputSet outputs(inputs);
    if (out_ext == ".c3d") {
      if (in_format == FileFormat::kC3d) {
        c3d::replace_points(c3d_file, take);
        outputs.add(args->output, c3d::serialize(c3d_file));
      } else {
        outputs.add(args->output, c3d::serialize(c3d::from_marker_take(all)));
      }
    } else {
      // As trc::write: a file without a recorded name gets the output's.
      auto trc_bytes = [&](trc::TrcFile f) {
        if (f.file_name.empty()) f.file_name = fs::path(args->output).filename().string();
        return trc::serialize(f);
      };
      if (in_format == FileFormat::kTrc) {
        trc_file.take = std::move(all);
        outputs.add(args->output, trc_bytes(std::move(trc_file)));
      } else {
        outputs.add(args->output, trc_bytes(trc::from_marker_take(all)));
      }
    }
    std::printf("%s\n", summary(report, method).c_str());

    if (!args->json.empty()) {
      nlohmann::json gaps = nlohmann::json::array();
      for (const FilledGap& g : report.gaps)
        gaps.push_back({{"marker", take.labels[g.marker]},
                        {"marker_index", g.marker},
                        {"first", g.first},
                        {"last", g.last},
                        {"first_frame", g.first + take.first_frame},
                        {"frames", g.length()},
                        {"filled", g.filled},
                        {"why_not", g.why_not}});
      const nlohmann::json out = {{"method", fill_method_name(method)},
                                  {"input", args->take},
                                  {"output", args->output},
                                  {"max_gap_frames", options.max_gap_frames},
                                  {"fill_edges", options.fill_edges},
                                  {"filled_samples", report.filled_samples},
                                  {"unfilled_samples", report.unfilled_samples},
                                  {"seconds", seconds},
                                  {"gaps", std::move(gaps)}};
      outputs.add(args->json, dump_json(out, 1) + "\n");
    }
    outputs.commit();
    status("wrote " + args->output);
  });
}

}  // namespace kinrepair::cli
