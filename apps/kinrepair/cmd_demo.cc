// kinrepair demo: the main job end to end on a take made by kinrepair itself.
#include <chrono>
#include <cstdio>
#include <filesystem>

#include <fmt/format.h>

#include "commands.h"
#include "core/json_text.h"
#include "kinrepair/core/text.h"
#include "kinrepair/calibrate/auto_subject.h"
#include "kinrepair/calibrate/template.h"
#include "kinrepair/core/file_io.h"
#include "kinrepair/corrupt/corrupt.h"
#include "kinrepair/eval/evaluate.h"
#include "kinrepair/eval/methods.h"
#include "kinrepair/fill/fill.h"
#include "kinrepair/io/bvh.h"
#include "kinrepair/io/gltf.h"
#include "kinrepair/io/c3d.h"
#include "kinrepair/repair/repair.h"
#include "kinrepair/repair/report.h"
#include "kinrepair/report/html_report.h"
#include "kinrepair/subject/skinning.h"
#include "kinrepair/synth/template_motion.h"

namespace kinrepair::cli {

void add_demo_command(CLI::App& app) {
  struct Args {
    std::string out_dir = "demo", profile = "default", template_name = "cmu41";
    synth::TemplateMotionOptions motion;
    int threads = 0;
    bool auto_subject = false;
  };
  auto a = std::make_shared<Args>();
  CLI::App* sub = app.add_subcommand("demo", "Make a take, break it, repair it, and show how well it did");
  sub->add_option("--out-dir", a->out_dir, "Folder for the demo's files")->capture_default_str();
  sub->add_option("--frames", a->motion.frames, "Frames of the made take")->capture_default_str();
  sub->add_option("--seed", a->motion.seed, "Seed of the motion and of the corruption")->capture_default_str();
  sub->add_option("--profile", a->profile, "Corruption profile (default, gaps, swaps, holden, none)")->capture_default_str();
  sub->add_option("--threads", a->threads, "Worker threads (0: all)")->check(CLI::NonNegativeNumber);
  sub->add_option("--template", a->template_name,
                  "Marker set of the made take: a built-in template (cmu41, pig-full, pig-lower, cluster-lower)")
      ->capture_default_str();
  sub->add_flag("--auto-subject", a->auto_subject,
                "Repair with the automatic subject built from the broken take (docs/auto-subject.md) instead of "
                "the template the take was made from");
  sub->footer(
      "Walks the built-in cmu41 subject procedurally (our own code, no licensed data), skins its 41 markers\n"
      "(0.5 mm sensor noise), corrupts them as real sessions break (occlusion gaps of every length, label\n"
      "swaps, spikes, shifts, noise bursts; the truth is kept), repairs the broken take with `kinrepair\n"
      "repair`'s method, writes clean.c3d, broken.c3d, truth.json, repaired.c3d, repaired.bvh, repaired.glb,\n"
      "report.json and report.html, and scores the repair against the truth beside a linear fill and the\n"
      "broken take.\n"
      "With --auto-subject the repair knows nothing of the marker set: it builds its subject from the broken\n"
      "take, as `kinrepair repair` does for a marker set no template fits.\n"
      "Example:\n  kinrepair demo --out-dir demo && xdg-open demo/report.html\n"
      "  kinrepair demo --template cluster-lower --auto-subject --out-dir demo-clusters");
  sub->callback([a] {
    namespace fs = std::filesystem;
    const fs::path dir(a->out_dir);
    fs::create_directories(dir);
    const Subject subject = load_template(a->template_name);

    // 1. The clean take: procedural motion, skinned markers, a little sensor noise (fixed seed).
    const Motion motion = synth::make_template_motion(subject, a->motion);
    MarkerTake clean = synth::make_template_take(subject, motion, 0.0005, a->motion.seed);  // sigma 0.5 mm
    clean.rate = a->motion.rate;
    c3d::write(dir / "clean.c3d", c3d::from_marker_take(clean));
    std::printf("made %s: the %s subject walking, %d markers, %d frames at %g Hz\n", (dir / "clean.c3d").c_str(),
                a->template_name.c_str(), clean.num_markers(), clean.num_frames(), clean.rate);

    // 2. Break it.
    const Corruption broken = corrupt_take(clean, CorruptionProfile::named(a->profile), a->motion.seed);
    c3d::write(dir / "broken.c3d", c3d::from_marker_take(broken.take));
    write_truth(dir / "truth.json", truth_of(broken));
    int per_kind[kNumCorruptionKinds] = {};
    long samples = 0;
    for (const auto& iv : broken.intervals) {
      ++per_kind[static_cast<int>(iv.kind)];
      samples += iv.last - iv.first + 1;
    }
    std::string kinds;
    for (int k = 0; k < kNumCorruptionKinds; ++k)
      kinds += fmt::format("{}{} {}", k ? ", " : "", per_kind[k], corruption_kind_name(static_cast<CorruptionKind>(k)));
    std::printf("broke it (profile %s, seed %llu): %s intervals, %ld samples: %s, %s\n", a->profile.c_str(),
                static_cast<unsigned long long>(a->motion.seed), kinds.c_str(), samples, (dir / "broken.c3d").c_str(),
                (dir / "truth.json").c_str());

    // 3. Repair it: with the template the take was made from, or with a subject found in the broken take.
    Subject repair_subject = subject;
    std::string subject_how = fmt::format("built-in template {} (the take was made from it)", a->template_name);
    if (a->auto_subject) {
      const AutoSubject found = build_auto_subject(broken.take);
      repair_subject = found.subject;
      subject_how = fmt::format("automatic subject from the broken take: {} segments, {} markers",
                                found.report.segments.size(), found.subject.layout.num_markers());
      std::printf("%s\n", subject_how.c_str());
    }
    RepairOptions options;
    options.run.num_threads = a->threads;
    RepairResult r;
    {
      ProgressDisplay progress("repair", 0, "frames");
      options.run.progress = progress.callback();
      r = repair_take(repair_subject, broken.take, options);
    }
    options.run.progress = nullptr;
    detail(fmt::format("demo: repair stages: ordinary solve {:.2f} s, reference {:.2f} s, detection "
                       "{:.2f} s, fill {:.2f} s, refill solve {:.2f} s, final solve {:.2f} s",
                       r.seconds.ordinary_solve, r.seconds.reference, r.seconds.detect,
                       r.seconds.fill, r.seconds.refill_solve, r.seconds.final_solve));
    c3d::write(dir / "repaired.c3d", c3d::from_marker_take(r.repaired));
    write_bvh(dir / "repaired.bvh", repair_subject.skeleton, r.final->motion);
    write_glb(dir / "repaired.glb", repair_subject.skeleton, r.final->motion,
              gltf_options_in_lab(repair_subject, "repaired"), &r.repaired);
    RepairReportContext context;
    context.input_path = (dir / "broken.c3d").string();
    context.output_path = (dir / "repaired.c3d").string();
    context.subject = subject_how;
    const std::string report_text = repair_report_json(r, broken.take, options, context);
    write_file_atomically(dir / "report.json", report_text + "\n");
    ReportInput ri;
    ri.original = broken.take;
    ri.repaired = r.repaired;
    ri.repair_report_json = report_text;
    ri.skeleton = skeleton_track(repair_subject, r.final->motion);
    ri.title = "kinrepair demo";
    ri.original_name = (dir / "broken.c3d").string();
    ri.repaired_name = (dir / "repaired.c3d").string();
    ri.settings_json = repair_settings_json(options, r);
    write_html_report(dir / "report.html", ri);
    std::printf("repaired it: %zu intervals, %s samples filled, %.2f s (%.0f frames/s): %s, %s, %s\n",
                r.intervals.size(), std::to_string(summarize_repair(r, broken.take).filled_samples).c_str(), r.seconds.total,
                clean.num_frames() / std::max(1e-9, r.seconds.total), (dir / "repaired.c3d").c_str(),
                (dir / "repaired.bvh").c_str(), (dir / "report.html").c_str());

    // 4. Score against the truth (same scoring as kinrepair eval, docs/accuracy.md).
    EvalOptions eo;
    eo.num_threads = a->threads;
    const auto score_start = std::chrono::steady_clock::now();
    const CleanReference ref = make_clean_reference(clean, &subject, eo);
    RepairContext ctx;
    ctx.subject = &subject;
    ctx.num_threads = a->threads;
    MethodScore repair_score;
    auto score = [&](const std::string& name, const MarkerTake& repaired) {
      MethodScore sc;
      sc.method = name;
      score_repair(ref, broken, repaired, eo, sc);
      std::printf("  %-18s dpos %6.2f cm  drot %6.2f deg\n", name.c_str(), sc.all.dpos_cm(), sc.all.drot_deg());
      return sc;
    };
    std::printf("accuracy over the %ld corrupted samples (mean distance to the truth; joint rotations of the solve):\n",
                samples);
    score("broken take", broken.take);
    score("linear fill", make_fill_repair_method(FillMethod::kLinear)->repair(broken.take, ctx));
    repair_score = score("kinrepair repair", r.repaired);
    // Damage: what the repair did to the samples that were not broken.
    const DamageScore& damage = repair_score.damage;
    std::printf("the repair moved %ld of the %ld samples that were not broken by more than 5 mm (%.2f %%%s)\n",
                damage.clean_moved, damage.clean_samples, damage.clean_moved_pct(),
                damage.clean_moved > 0 ? fmt::format(", by {:.1f} mm on average", damage.clean_moved_mean_mm()).c_str() : "");
    detail(fmt::format("demo: scoring {:.2f} s (clean solve {:.2f} s)",
                       std::chrono::duration<double>(std::chrono::steady_clock::now() - score_start).count(),
                       ref.seconds));
    std::printf("open %s to see what it changed\n", (dir / "report.html").c_str());
  });
}

}  // namespace kinrepair::cli
