// kinrepair repair TAKE... (--subject S.json | --template NAME | auto) (-o OUT.c3d | --out-dir DIR)
//   [--bvh OUT.bvh] [--gltf OUT.glb] [--json REPORT.json] [--solve Y.bvh|Y.amc --solve-skeleton Y.asf] [options]
#include <cmath>
#include <algorithm>
#include <atomic>
#include <chrono>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <mutex>
#include <optional>
#include <thread>

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include "commands.h"
#include "kinrepair/calibrate/from_markers.h"
#include "kinrepair/calibrate/inputs.h"
#include "kinrepair/calibrate/subject_for_take.h"
#include "kinrepair/calibrate/template.h"
#include "kinrepair/core/file_io.h"
#include "core/json_text.h"
#include "kinrepair/core/text.h"
#include "kinrepair/io/bvh.h"
#include "kinrepair/io/gltf.h"
#include "kinrepair/io/c3d.h"
#include "kinrepair/io/file_info.h"
#include "kinrepair/io/point_roles.h"
#include "kinrepair/io/trc.h"
#include "kinrepair/neural/model_fit.h"
#include "kinrepair/neural/neural_reference.h"
#include "kinrepair/repair/decisions.h"
#include "kinrepair/repair/invented.h"
#include "kinrepair/repair/max_gap.h"
#include "kinrepair/repair/refusals.h"
#include "kinrepair/repair/repair.h"
#include "kinrepair/repair/report.h"
#include "kinrepair/repair/subject_fit.h"
#include "kinrepair/report/html_report.h"
#include "kinrepair/templates/builtin.h"

namespace kinrepair::cli {
namespace {

namespace fs = std::filesystem;

// Sample blocks (points and analog, as held in memory) above this are not held through the repair but
// read again from the input for writing: on a long take, or one with force plates or EMG, they are as
// large as the take again or many times that; below it, reading the file twice would cost more time
// than the memory is worth.
constexpr std::size_t kHeldSampleBytes = 64u << 20;

std::size_t sample_bytes(const c3d::C3dFile& file) {
  const c3d::PointData& p = file.points;
  return p.xyz.size() * sizeof(float) + p.residual.size() * sizeof(float) + p.cameras.size() + p.word4.size() * sizeof(float) +
         file.analog.raw.size() * sizeof(float) + file.analog.values.size() * sizeof(double);
}

// A 64-bit FNV-1a-style digest, a word at a time, of a C3D file's sample blocks (points and analog as
// stored): the file read again for writing must be the file that was repaired.
std::uint64_t sample_digest(const c3d::C3dFile& file) {
  std::uint64_t h = 14695981039346656037ull;
  auto add = [&h](const void* data, std::size_t bytes) {
    const auto* b = static_cast<const unsigned char*>(data);
    std::size_t i = 0;
    for (; i + 8 <= bytes; i += 8) {
      std::uint64_t w;
      std::memcpy(&w, b + i, 8);
      h = (h ^ w) * 1099511628211ull;
    }
    for (; i < bytes; ++i) h = (h ^ b[i]) * 1099511628211ull;
  };
  auto add_vector = [&add](const auto& v) {
    const std::size_t size = v.size();
    add(&size, sizeof size);
    add(v.data(), v.size() * sizeof(v[0]));
  };
  add_vector(file.points.xyz);
  add_vector(file.points.residual);
  add_vector(file.points.cameras);
  add_vector(file.points.word4);
  add_vector(file.analog.raw);
  return h;
}

struct RepairArgs {
  std::vector<std::string> takes;
  std::string subject, template_name, output, out_dir, bvh, json, report, solve, solve_skeleton, blend = "cubic";
  std::string gltf;              // --gltf: the final solve and the repaired markers as glTF binary (one take)
  bool gltf_no_markers = false;  // --gltf-no-markers
  bool gltf_each = false;        // --gltf-each: DIR/<take>.glb beside the other outputs of --out-dir
  // The robust solve by default: the shipped neural model (a first one, trained 48 min on 2 CPU threads)
  // is behind it on every row of the evaluation suite (docs/neural.md); auto becomes the default when
  // a model beats it.
  std::string reference = "robust-solve";
  std::shared_ptr<const NeuralModel> model;  // the shipped cmu41 model, loaded once when a take may use it
  std::once_flag model_once;
  std::string model_error;
  int threads = 0;
  bool allow_truncated = false;
  bool auto_subject = false;  // --auto-subject
  std::string max_gap;        // --max-gap: "N" frames or "Ns" seconds
  bool force_subject = false;  // --force-subject: repair with a subject that does not fit the take
  double max_invented = -1.0;  // --max-invented: refuse above this fraction of a track (< 0: no limit)
  std::string decisions_path;  // --decisions: a person's accept / reject per interval (one take)
  std::optional<DecisionsFile> decisions;
  RepairOptions options;
};

bool same_file(const fs::path& a, const fs::path& b) {
  std::error_code ec;
  if (fs::exists(a, ec) && fs::exists(b, ec)) return fs::equivalent(a, b, ec);
  return fs::absolute(a).lexically_normal() == fs::absolute(b).lexically_normal();
}

// The reference a take is repaired with (--reference): null for the robust solve. auto: the neural
// solver when the shipped model fits the subject; neural: that, or an error saying why not.
std::unique_ptr<NeuralReference> reference_for(RepairArgs& a, const Subject& subject, std::string& why) {
  if (a.reference == "robust-solve") return nullptr;
  std::call_once(a.model_once, [&a] {
    try {
      a.model = std::make_shared<const NeuralModel>(load_default_model("cmu41"));
    } catch (const Error& e) {
      a.model_error = e.what();
    }
  });
  if (!a.model) {
    why = a.model_error;
  } else {
    why = model_misfit(*a.model, subject);
    if (why.empty()) return std::make_unique<NeuralReference>(a.model);
  }
  if (a.reference == "neural") throw Error("--reference neural: " + why);
  return nullptr;
}

// The subject for a take: the given file, a calibration with the named or best-fitting built-in
// template, or the automatic subject built from the take (calibrate/subject_for_take.h).
Subject subject_for(const RepairArgs& a, const MarkerTake& take, const std::string& path, std::string& how) {
  SubjectChoiceOptions so;
  so.subject_path = a.subject;
  so.template_name = a.template_name;
  so.force_auto = a.auto_subject;
  so.num_threads = a.threads;
  SubjectChoice choice = choose_subject(take, so, path);
  how = choice.how;
  return std::move(choice.subject);
}

struct TakeOutcome {
  std::string line;
  std::string detail;  // --verbose: stage timings
  bool ok = false;
};

TakeOutcome repair_one(RepairArgs& a, const std::string& path, const fs::path& out_c3d, const fs::path& out_bvh,
                       const fs::path& out_json, const fs::path& out_html, const fs::path& out_glb, int threads,
                       bool frames_bar) {
  using Clock = std::chrono::steady_clock;
  auto since = [](Clock::time_point t) { return std::chrono::duration<double>(Clock::now() - t).count(); };
  auto t0 = Clock::now();
  const fs::path in(path);
  std::vector<fs::path> inputs = {in};
  if (!a.subject.empty()) inputs.emplace_back(a.subject);
  if (!a.solve.empty()) inputs.emplace_back(a.solve);
  if (!a.decisions_path.empty()) inputs.emplace_back(a.decisions_path);
  {
    // A wrong output path is said now, not after the repair (the outputs are checked again when written).
    std::vector<fs::path> planned;
    for (const fs::path& p : {out_c3d, out_bvh, out_json, out_html, out_glb})
      if (!p.empty()) planned.push_back(p);
    OutputSet(inputs).check(planned);
  }
  Diagnostics diag;
  const bool is_c3d = detect_format(in) == FileFormat::kC3d;
  c3d::C3dFile file;
  MarkerTake all;  // every point of a TRC input, for writing it out whole
  MarkerTake take;  // the markers only: every other point is written back as read
  std::uint64_t input_digest = 0;
  bool reread = false;  // the sample blocks were let go: read again for writing
  if (is_c3d) {
    file = c3d::read(in, &diag);
    c3d::TakeOptions markers_only;
    markers_only.markers_only = true;
    take = c3d::to_marker_take(file, markers_only, &diag);
    // The repair reads only the take: large point and analog blocks are read again from the input when
    // the repaired file is written (kHeldSampleBytes), instead of being held through the repair.
    // Tests set KINREPAIR_TEST_REREAD_SAMPLES to take this path on a small take.
    if (sample_bytes(file) > kHeldSampleBytes || std::getenv("KINREPAIR_TEST_REREAD_SAMPLES") != nullptr) {
      input_digest = sample_digest(file);
      file = c3d::C3dFile();
      reread = true;
    }
  } else {
    all = read_marker_take(in, &diag);
    take = marker_columns(all);
  }
  print_warnings(path, diag);
  if (!a.allow_truncated) refuse_truncated_take(diag.warnings, path);
  if (take.num_frames() == 0) throw Error(path + ": the take has no frames");
  const double read_seconds = since(t0);
  t0 = Clock::now();
  std::string how;
  const Subject subject = subject_for(a, take, path, how);
  const double subject_seconds = since(t0);
  RepairOptions options = a.options;
  options.run.num_threads = threads;
  if (a.decisions) {
    check_decisions_fit(*a.decisions, take, a.decisions_path);
    options.decisions = a.decisions->decisions;
  }
  options.final_solve = !out_bvh.empty() || !out_json.empty() || !out_html.empty() || !out_glb.empty();

  std::optional<Motion> user;
  if (!a.solve.empty()) {
    Diagnostics sd;
    SkeletonMotion sm = read_skeleton_motion(a.solve, a.solve_skeleton, subject.skeleton.metres_per_unit(), &sd);
    print_warnings(a.solve, sd);
    if (sm.skeleton.num_channels() != subject.skeleton.num_channels())
      throw Error(fmt::format("{}: its skeleton has {} channels, the subject's {}", a.solve, sm.skeleton.num_channels(),
                              subject.skeleton.num_channels()));
    user = std::move(sm.motion);
  }
  std::string no_neural;
  const std::unique_ptr<NeuralReference> neural = reference_for(a, subject, no_neural);
  RepairResult r;
  {
    std::optional<ProgressDisplay> progress;  // one take: frames solved; many: the caller's takes bar
    if (frames_bar) {
      progress.emplace("repair", 0, "frames");
      options.run.progress = progress->callback();
    }
    // Lent: the fill works in the take's own storage (one copy of a long take less), and gives it back.
    r = repair_take_lent(subject, take, options, neural.get(), user ? &*user : nullptr);
  }
  options.run.progress = nullptr;
  t0 = Clock::now();

  // A subject file of another body rewrites the take from that body: stop unless told to go on.
  // (Subjects calibrated here were fitted to this take.)
  const SubjectFit fit = check_subject_fit(subject, r.input_solve);
  if (!a.subject.empty() && !a.force_subject) refuse_misfit_subject(fit, path, a.subject);

  RepairReportContext context;
  context.input_path = path;
  context.output_path = out_c3d.string();
  context.subject = how;
  context.subject_fit = fit;
  context.decisions_path = a.decisions_path;
  const RepairSummary summary = summarize_repair(r, take);
  const InventedSummary& invented = summary.invented;
  refuse_invented(invented, take, a.max_invented, path);

  // Every output is staged in full first and moved into place together (OutputSet): a failure on
  // any of them leaves none.
  OutputSet outputs(inputs);
  // The C3D keeps everything of the input but the repaired points.
  if (is_c3d) {
    if (reread) {
      file = c3d::read(in);
      if (sample_digest(file) != input_digest)
        throw Error(fmt::format("{}: the file changed while it was being repaired; nothing written", path));
    }
    c3d::replace_points(file, r.repaired, {}, &r.changed);
    outputs.add(out_c3d, c3d::serialize(file));
  } else {
    put_columns(all, r.repaired);
    outputs.add(out_c3d, c3d::serialize(c3d::from_marker_take(all)));
  }
  if (!out_bvh.empty() && r.final) outputs.add(out_bvh, format_bvh(subject.skeleton, r.final->motion));
  if (!out_glb.empty() && r.final)
    outputs.add(out_glb, format_glb(subject.skeleton, r.final->motion, gltf_options_in_lab(subject, in.stem().string()),
                                    a.gltf_no_markers ? nullptr : &r.repaired));
  const std::string report_text = out_json.empty() && out_html.empty() ? "" : repair_report_json(r, take, options, context);
  if (!out_json.empty()) outputs.add(out_json, report_text + "\n");
  if (!out_html.empty()) {
    ReportInput ri;
    ri.original = take;
    ri.repaired = r.repaired;
    ri.repair_report_json = report_text;
    if (r.final) ri.skeleton = skeleton_track(subject, r.final->motion);
    ri.title = "kinrepair repair: " + in.filename().string();
    ri.original_name = path;
    ri.repaired_name = out_c3d.string();
    ri.settings_json = repair_settings_json(options, r);
    outputs.add(out_html, format_html_report(ri));
  }
  outputs.commit();

  const double write_seconds = since(t0);
  TakeOutcome o;
  const RepairTimings& ts = r.seconds;
  o.detail = fmt::format("  {}: read {:.2f} s, subject {:.2f} s, ordinary solve {:.2f} s, reference {:.2f} s, "
                         "detection {:.2f} s, fill {:.2f} s, refill solve {:.2f} s, final solve {:.2f} s, "
                         "writing {:.2f} s",
                         path, read_seconds, subject_seconds, ts.ordinary_solve, ts.reference, ts.detect,
                         ts.fill, ts.refill_solve, ts.final_solve, write_seconds);
  o.ok = true;
  o.line = fmt::format("{}: {} frames, {} intervals ({} missing, {} far from reference, {} joint disagreement), "
                       "{} samples filled ({} invented), {} missing left; solve RMS {:.1f} mm -> {}; {:.2f} s "
                       "({:.0f} frames/s) -> {}",
                       path, take.num_frames(), r.intervals.size(), summary.by_reason(IntervalReason::kMissing),
                       summary.by_reason(IntervalReason::kFarFromReference),
                       summary.by_reason(IntervalReason::kJointDisagreement), summary.filled_samples,
                       invented.samples, summary.missing_samples_left, 1e3 * r.input_solve.marker_rms,
                       r.final ? fmt::format("{:.1f} mm", 1e3 * r.final->summary.marker_rms) : std::string("(not solved)"),
                       r.seconds.total, take.num_frames() / std::max(1e-9, r.seconds.total), out_c3d.string());
  if (!invented.markers.empty()) {
    // Worst first: the markers whose tracks are most made up.
    std::vector<InventedMarker> worst = invented.markers;
    std::stable_sort(worst.begin(), worst.end(), [](const auto& x, const auto& y) { return x.frames > y.frames; });
    std::vector<std::string> parts;
    for (std::size_t k = 0; k < worst.size() && k < 5; ++k)
      parts.push_back(fmt::format("{} {:.1f} %", take.labels[worst[k].column], 100.0 * worst[k].fraction));
    o.line += fmt::format("\n  invented (no observation near them): {} samples of {} markers: {}{}", invented.samples,
                          worst.size(), fmt::join(parts, ", "), worst.size() > 5 ? ", ..." : "");
  }
  if (!fit.fits) o.line += "\n  warning: " + fit.describe() + " (--force-subject)";
  // Never seen, so neither repaired nor invented: said, since "0 missing left" counts the take's markers.
  if (!r.missing_layout_markers.empty())
    o.line += fmt::format("\n  subject markers not in the take (never seen), left out rather than made up: {}",
                          fmt::join(r.missing_layout_markers, ", "));
  if (how.rfind("calibrated", 0) == 0 || how.rfind("automatic", 0) == 0) o.line += "\n  " + how;
  o.detail += "\n  reference: " + r.reference_name;
  if (!neural && a.reference == "auto") o.detail += " (the neural solver was not used: " + no_neural + ")";
  if (r.untouched_markers > 0) o.line += fmt::format("\n  {} take markers are not in the subject's layout and were left as they are", r.untouched_markers);
  if (!r.left_gaps.empty()) {
    o.line += fmt::format("\n  {} gaps longer than --max-gap left missing ({} samples; \"gaps_left\" in the JSON)",
                          r.left_gaps.size(), summary.left_gap_samples);
  }
  if (!r.left_intervals.empty() || r.accepted_below_confidence > 0 || options.min_confidence > 0 ||
      !options.decisions.empty()) {
    // The review: what --min-confidence and --decisions left as it was in the input.
    std::vector<std::string> parts;
    if (options.min_confidence > 0 || summary.left_low_confidence > 0)
      parts.push_back(fmt::format("{} below --min-confidence {}", summary.left_low_confidence, options.min_confidence));
    if (!options.decisions.empty())
      parts.push_back(fmt::format("{} rejected by --decisions", summary.left_rejected));
    o.line += fmt::format("\n  {} intervals left as they were ({}; \"left_intervals\" in the JSON)",
                          r.left_intervals.size(), fmt::join(parts, ", "));
    if (r.accepted_below_confidence > 0)
      o.line += fmt::format(", {} below it kept as accepted", r.accepted_below_confidence);
    if (!options.decisions.empty())
      o.line += fmt::format("\n  decisions: {} ({} of them)", a.decisions_path, options.decisions.size());
  }
  if (a.options.gaps_only) o.line += "\n  gaps only: no observed sample was changed";
  if (r.kept_markers > 0)
    o.line += fmt::format("\n  {} markers left as they were (--markers / --exclude)", r.kept_markers);
  return o;
}

}  // namespace

void add_repair_command(CLI::App& app) {
  auto a = std::make_shared<RepairArgs>();
  CLI::App* sub = app.add_subcommand("repair", "Repair marker takes: detect wrong marker paths against a robust "
                                               "skeleton solve and fill them (Perepichka et al. 2019)");
  sub->add_option("takes", a->takes, "Marker takes (.c3d, .trc); several with --out-dir")->required();
  auto* subj = sub->add_option("--subject", a->subject, "Subject JSON (kinrepair calibrate)");
  auto* tmpl = sub->add_option("--template", a->template_name,
                               "Calibrate from each take with this built-in template (default: the one that covers "
                               "most of the take's markers, docs/calibration.md; with none that fits, the automatic "
                               "subject built from the take, docs/auto-subject.md)");
  auto* autos = sub->add_flag("--auto-subject", a->auto_subject,
                              "Build the subject from each take's markers even when a template fits "
                              "(docs/auto-subject.md)");
  subj->excludes(tmpl);
  autos->excludes(subj);
  autos->excludes(tmpl);
  auto* out = sub->add_option("-o,--output", a->output, "Repaired C3D to write (one take)");
  auto* dir = sub->add_option("--out-dir", a->out_dir,
                              "Folder for DIR/<take>.c3d, .bvh, .json and .html (many takes; .glb with --gltf-each)");
  out->excludes(dir);
  sub->add_option("--bvh", a->bvh, "BVH of the final solve of the repaired markers (one take)");
  sub->add_option("--json", a->json, "Report JSON: every interval and summary figures (one take)");
  sub->add_option("--gltf", a->gltf,
                  "glTF binary (.glb) of the final solve in the lab with the repaired markers (one take; "
                  "docs/skeleton.md)");
  sub->add_flag("--gltf-each", a->gltf_each,
                "With --out-dir: also DIR/<take>.glb, the final solve with the repaired markers, for every take");
  sub->add_flag("--gltf-no-markers", a->gltf_no_markers, "Leave the markers out of the .glb");
  sub->add_option("--report", a->report, "Self-contained HTML report: 3D player, timeline, plots (one take)");
  sub->add_option("--solve", a->solve, "Your own solve of the take (.bvh, or .amc with --solve-skeleton) as Y");
  sub->add_option("--solve-skeleton", a->solve_skeleton, "ASF skeleton of --solve");
  sub->add_option("--blend", a->blend, "Fill blend: cubic (Algorithm 2) or quintic")
      ->check(CLI::IsMember({"cubic", "quintic"}));
  sub->add_option("--joint-position-threshold", a->options.detect.joint_position_threshold_m,
                  "Metres of joint disagreement that mark its markers")
      ->capture_default_str();
  sub->add_option("--joint-rotation-threshold", a->options.detect.joint_rotation_threshold_deg,
                  "Degrees of joint disagreement that mark its markers")
      ->capture_default_str();
  sub->add_option("--marker-threshold", a->options.detect.marker_distance_threshold_m,
                  "Metres from the rebuilt marker beyond which an observed marker is marked")
      ->capture_default_str();
  sub->add_option("--padding", a->options.fill.padding_frames, "Frames added to each interval on both sides")
      ->capture_default_str();
  sub->add_option("--refill-passes", a->options.refill_passes,
                  "Times the reference is solved again from the filled markers and the intervals of 30 frames or "
                  "more filled again from it (0: off, about 10 % faster)")
      ->check(CLI::NonNegativeNumber)
      ->capture_default_str();
  sub->add_option("--reference", a->reference,
                  "Kinematic reference: robust-solve, neural (the shipped cmu41 model; an error when it does not "
                  "fit the subject), auto (neural when it fits, else robust-solve)")
      ->check(CLI::IsMember({"auto", "neural", "robust-solve"}))
      ->capture_default_str();
  sub->add_flag("--gaps-only", a->options.gaps_only,
                "Fill missing samples only: never change an observed one (no swaps, spikes or shifts repaired)");
  sub->add_flag("--no-evidence-rule", [a](std::int64_t) { a->options.evidence.enabled = false; },
                "Replace every observed sample detection marks, as the paper does, not only those the take "
                "itself shows wrong (docs/repair.md, \"Evidence and confidence\")");
  sub->add_flag("--no-distance-constraint", [a](std::int64_t) { a->options.fill.distance_constraint_max_spread_m = 0; },
                "Leave the kinematic fills where the blend put them: no pull towards the distances to the "
                "marker's steady neighbours (docs/repair.md, step 8)");
  sub->add_option("--markers", a->options.only_markers,
                  "Change only these markers (comma-separated labels); the others are written back as they were")
      ->delimiter(',');
  sub->add_option("--exclude", a->options.exclude_markers,
                  "Never change these markers (comma-separated labels); they still inform the solves")
      ->delimiter(',');
  sub->add_option("--max-gap", a->max_gap,
                  "Leave gaps longer than this missing, for a person: frames (120) or seconds (0.5s)");
  sub->add_flag("--allow-truncated", a->allow_truncated, "Repair the complete frames of a truncated C3D");
  sub->add_flag("--force-subject", a->force_subject,
                "Repair with the --subject file even when the take's solve shows it does not fit (a quarter of "
                "the markers further off than 1.5x its calibration's RMS, or 12 mm without one; docs/repair.md)");
  sub->add_option("--max-invented", a->max_invented,
                  "Refuse the repair (nothing written) when more than this fraction (0-1) of any marker's track "
                  "would be invented: filled with no observation of it within 1 s, or in frames with under 3 "
                  "markers seen (0: no invented sample at all; default: no limit, reported only)")
      ->check(CLI::Range(0.0, 1.0));
  sub->add_option("--min-confidence", a->options.min_confidence,
                  "Leave intervals whose confidence is below this (0-1) as they were in the input, listed under "
                  "\"left_intervals\" in the JSON (default 0: none)")
      ->check(CLI::Range(0.0, 1.0));
  sub->add_option("--decisions", a->decisions_path,
                  "A person's accept / reject per interval (the HTML report's \"Save decisions\"; one take): "
                  "rejected intervals are left as they were, accepted ones kept whatever their confidence");
  sub->add_option("--threads", a->threads, "Worker threads (0: all)")->check(CLI::NonNegativeNumber);
  sub->footer(
      "Solves the skeleton twice (plain least squares, and robustly: outlier markers removed by the subject's\n"
      "marker distances, Cauchy loss, temporal smoothing), marks markers that are missing, far from the robust\n"
      "solve's rebuilt markers, or ride on joints where the two solves disagree (10 cm / 30 deg), and fills\n"
      "those intervals from the rebuilt markers with a Hermite blend that meets the real path at both ends.\n"
      "With --reference neural the robust solve is replaced by the shipped neural solver (docs/neural.md).\n"
      "Only marker data changes in the output C3D; repaired samples are marked as filled (residual 0).\n"
      "Examples:\n"
      "  kinrepair repair take.c3d --subject subject.json -o repaired.c3d --bvh repaired.bvh --json report.json\n"
      "                         --report report.html\n"
      "  kinrepair repair session/*.c3d --template cmu41 --out-dir repaired/\n"
      "  kinrepair repair Walking_Hybrid_1_1.c3d --auto-subject -o repaired.c3d");
  sub->callback([a] {
    a->options.fill.blend = a->blend == "quintic" ? BlendKind::kQuintic : BlendKind::kCubic;
    parse_max_gap(a->max_gap, a->options);
    if (a->output.empty() && a->out_dir.empty()) throw Error("repair: give -o OUT.c3d or --out-dir DIR");
    if (a->takes.size() > 1 && a->out_dir.empty()) throw Error("repair: several takes need --out-dir");
    if (!a->out_dir.empty() && (!a->bvh.empty() || !a->json.empty() || !a->report.empty()))
      throw Error("repair: with --out-dir the .bvh, .json and .html go into the folder; drop --bvh/--json/--report");
    if (!a->out_dir.empty() && !a->gltf.empty())
      throw Error("repair: --gltf belongs to one take (without --out-dir); with --out-dir, --gltf-each writes DIR/<take>.glb");
    if (a->gltf_each && a->out_dir.empty()) throw Error("repair: --gltf-each goes with --out-dir (one take: --gltf OUT.glb)");
    if (!a->solve.empty() && a->takes.size() > 1) throw Error("repair: --solve belongs to one take");
    if (!a->decisions_path.empty()) {
      // Decisions name one take's intervals: one take per run, and the file read (and its errors said)
      // before any repair.
      if (a->takes.size() > 1) throw Error("repair: --decisions belongs to one take (repair the take it was made on alone)");
      a->decisions = read_decisions(a->decisions_path);
    }
    struct Job {
      std::string take;
      fs::path c3d, bvh, json, html, glb;
    };
    std::vector<Job> jobs;
    for (const auto& t : a->takes) {
      Job j{t, a->output, a->bvh, a->json, a->report, a->gltf};
      if (!a->out_dir.empty()) {
        std::error_code ec;
        if (fs::exists(a->out_dir, ec) && !fs::is_directory(a->out_dir, ec))
          throw Error(fmt::format("{}: --out-dir names a file, not a folder", a->out_dir));
        fs::create_directories(a->out_dir, ec);
        if (ec) throw Error(fmt::format("{}: cannot create the folder: {}", a->out_dir, ec.message()));
        const fs::path stem = fs::path(t).stem();
        j.c3d = fs::path(a->out_dir) / (stem.string() + ".c3d");
        j.bvh = fs::path(a->out_dir) / (stem.string() + ".bvh");
        j.json = fs::path(a->out_dir) / (stem.string() + ".json");
        j.html = fs::path(a->out_dir) / (stem.string() + ".html");
        if (a->gltf_each) j.glb = fs::path(a->out_dir) / (stem.string() + ".glb");
      }
      for (const fs::path& o : {j.c3d, j.bvh, j.json, j.html, j.glb})
        if (!o.empty() && same_file(o, t)) throw Error(fmt::format("repair: {} would overwrite the input {}", o.string(), t));
      jobs.push_back(std::move(j));
    }
    const int hw = a->threads > 0 ? a->threads : static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
    // Many takes: one take per worker (each solve single-threaded); one take: all threads on it.
    const int workers = std::min<int>(hw, static_cast<int>(jobs.size()));
    const int per_take = jobs.size() == 1 ? hw : 1;
    std::atomic<std::size_t> next{0};
    std::atomic<int> failures{0};
    std::mutex print;
    // Many takes: a bar of takes done, the summary line of each printed above it.
    std::optional<ProgressDisplay> takes_bar;
    auto work = [&] {
      for (std::size_t i; (i = next++) < jobs.size();) {
        const Job& j = jobs[i];
        try {
          const TakeOutcome o = repair_one(*a, j.take, j.c3d, j.bvh, j.json, j.html, j.glb, per_take, jobs.size() == 1);
          std::lock_guard lock(print);
          output_line(o.line);
          detail(o.detail);
        } catch (const std::exception& e) {
          ++failures;
          if (jobs.size() == 1) throw;
          std::lock_guard lock(print);
          print_error(e.what());
        }
        if (takes_bar) takes_bar->progress().advance();
      }
    };
    if (jobs.size() == 1) {
      work();
    } else {
      takes_bar.emplace("repair", static_cast<std::int64_t>(jobs.size()), "takes");
      std::vector<std::thread> pool;
      for (int w = 0; w < workers; ++w) pool.emplace_back(work);
      for (auto& t : pool) t.join();
      takes_bar->finish();
      if (failures > 0) throw Error(fmt::format("repair: {} of {} takes failed (see above)", failures.load(), jobs.size()));
    }
  });
}

}  // namespace kinrepair::cli
