// reference_accuracy: joint position and rotation errors of the three kinematic references on held-out
// motions with ground truth (docs/accuracy.md, "Kinematic references on held-out takes").
//
// Clips: the HDM05 clips of the neural model's validation split (neural_data_split: actors mm and tr,
// never trained on), sorted by path, --clips of them spread evenly (spread_files), each cut to its first
// --frames frames (120 Hz). Per clip the exact subject (its own ASF skeleton with the cmu41 layout mapped
// by joint name, subject_on_skeleton) and the clean take (its markers skinned from the AMC motion, plus
// --noise-mm Gaussian noise, seed from the clip's name). --limits: the HDM05 AMC breaks its ASF limits, so
// either the subject's limits are widened to the recorded truth (widen, default) or the truth is clamped
// into them (clamp); see eval/reference_accuracy.h TruthLimits. Per profile (clean, holden, default; corrupt_take
// with the clip's name seed, parametric events only) three references with the exact subject:
//   ordinary  solve_take with default SolveOptions (layout markers absent allowed), as the repair's Y;
//   robust    RobustSolveReference with its defaults, given the ordinary solve (as kinrepair repair does);
//   neural    NeuralReference::with_default_model("cmu41"), given the ordinary solve (the whole chain).
// Scored against the FK of the AMC (score_joints) over every frame and every joint with rotation
// channels; pooled over clips (sum / count). Stdout (and --markdown FILE) is deterministic; timings go to
// stderr.
#include <chrono>
#include <cmath>
#include <cstdio>
#include <exception>
#include <map>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>
#include <fmt/format.h>

#include "kinrepair/calibrate/template.h"
#include "kinrepair/core/error.h"
#include "kinrepair/core/file_io.h"
#include "kinrepair/corrupt/corrupt.h"
#include "kinrepair/eval/reference_accuracy.h"
#include "kinrepair/neural/neural_reference.h"
#include "kinrepair/neural/training_data.h"
#include "kinrepair/repair/reference.h"
#include "kinrepair/solve/solver.h"

using namespace kinrepair;

namespace {

constexpr int kProfiles = 3;
constexpr int kMethods = 3;
const char* const kProfileNames[kProfiles] = {"clean", "holden", "default"};
const char* const kMethodNames[kMethods] = {"ordinary solve (`solve_take` defaults)",
                                            "robust solve (`RobustSolveReference` defaults)",
                                            "neural (`NeuralReference`, models/cmu41.krnn)"};

std::string cell(const JointErrorSums& s) {
  if (s.count == 0) return "–";
  return fmt::format("{:.2f} cm / {:.1f}°", 100.0 * s.mean_position_m(), s.mean_rotation_rad() * 180.0 / M_PI);
}

double since(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"Joint errors of the ordinary solve, the robust solve and the neural reference on held-out HDM05 "
               "takes (the neural validation split), clean and corrupted"};
  std::string data_dir = KINREPAIR_DATA_DIR;
  int clips = 24;
  int frames = 600;
  double noise_mm = 2.0;
  int threads = 2;
  std::string markdown;
  bool per_joint = false;
  TruthLimits limits = TruthLimits::kWiden;
  const std::map<std::string, TruthLimits> limit_names{{"widen", TruthLimits::kWiden}, {"clamp", TruthLimits::kClamp}};
  app.add_option("--data", data_dir, "shared data folder (motions/ is read)")->capture_default_str();
  app.add_option("--clips", clips, "held-out HDM05 clips, spread evenly over the sorted list")->capture_default_str();
  app.add_option("--frames", frames, "frames per clip from its start (120 Hz; 0 = all)")->capture_default_str();
  app.add_option("--noise-mm", noise_mm, "Gaussian capture noise per coordinate on the clean take, mm")
      ->capture_default_str();
  app.add_option("--threads", threads, "threads of the solves and the network (0 = all cores)")->capture_default_str();
  app.add_option("--markdown", markdown, "also write the tables to this file");
  app.add_flag("--per-joint", per_joint, "also a table per joint");
  app.add_option("--limits", limits,
                 "widen: truth = the AMC as recorded, the subject's limits widened to hold it; clamp: truth = the AMC "
                 "clamped into the ASF limits")
      ->transform(CLI::CheckedTransformer(limit_names, CLI::ignore_case))
      ->capture_default_str();
  CLI11_PARSE(app, argc, argv);

  try {
    const auto t_start = std::chrono::steady_clock::now();
    const Subject tmpl = load_template("cmu41");
    const NeuralDataSplit split = neural_data_split(data_dir);
    const std::vector<NeuralMotionFile> pool = hdm05_files(split.validation);
    const std::vector<NeuralMotionFile> chosen = spread_files(pool, clips);
    if (chosen.empty()) throw Error("no held-out HDM05 clips found under " + data_dir);
    const NeuralReference neural = NeuralReference::with_default_model("cmu41");
    const RobustSolveReference robust;

    JointErrors acc[kMethods][kProfiles];
    long long corrupted[kProfiles] = {0, 0, 0}, samples[kProfiles] = {0, 0, 0};
    double seconds[kMethods] = {0, 0, 0};
    std::vector<std::string> failures;
    std::string clip_list;
    long long total_frames = 0;
    LimitChanges changes;
    std::vector<int> joints;
    std::vector<std::string> scored_names;
    std::string joint_names;
    // Per joint (--per-joint): [method][profile][index into joints].
    std::vector<JointErrorSums> joint_acc[kMethods][kProfiles];
    auto add_per_joint = [&](int m, int p, const Subject& subject, const JointTrajectory& truth,
                             const JointTrajectory& estimate) {
      joint_acc[m][p].resize(joints.size());
      for (std::size_t i = 0; i < joints.size(); ++i)
        joint_acc[m][p][i].add(score_joints(subject, truth, estimate, {joints[i]}).all);
    };

    for (std::size_t c = 0; c < chosen.size(); ++c) {
      const HeldOutClip clip = load_held_out_clip(chosen[c], tmpl, frames, noise_mm / 1000.0, limits);
      const int n = clip.clean.num_frames();
      total_frames += n;
      changes.values += clip.limit_changes.values;
      changes.wrapped += clip.limit_changes.wrapped;
      changes.outside += clip.limit_changes.outside;
      clip_list += fmt::format("{}{} ({})", c ? ", " : "", clip.name, n);
      if (joints.empty()) {
        joints = rotation_joints(clip.subject.skeleton);
        for (int j : joints) {
          joint_names += (joint_names.empty() ? "" : " ") + clip.subject.skeleton.joint(j).name;
          scored_names.push_back(clip.subject.skeleton.joint(j).name);
        }
      } else {
        bool same = rotation_joints(clip.subject.skeleton) == joints;
        for (std::size_t i = 0; same && i < joints.size(); ++i)
          same = clip.subject.skeleton.joint(joints[i]).name == scored_names[i];
        if (!same) throw Error(clip.name + ": other scored joints than the first clip's");
      }
      for (int p = 0; p < kProfiles; ++p) {
        MarkerTake take;
        if (p == 0) {
          take = clip.clean;
        } else {
          Corruption broken = corrupt_take(clip.clean, CorruptionProfile::named(kProfileNames[p]), clip.seed);
          for (const CorruptedInterval& iv : broken.intervals) corrupted[p] += iv.length();
          take = std::move(broken.take);
        }
        samples[p] += static_cast<long long>(n) * take.num_markers();
        const MarkerMatch match = match_markers(clip.subject.layout, take, MatchOptions{true});

        auto t0 = std::chrono::steady_clock::now();
        SolveOptions plain;
        plain.num_threads = threads;
        plain.allow_missing_markers = true;
        const SolveResult solved = solve_take(clip.subject, take, plain);
        const JointTrajectory ordinary = joint_trajectory(clip.subject.skeleton, solved.motion);
        if (p == 0) std::fprintf(stderr, "  %s clean ordinary solve: %s\n", clip.name.c_str(), solved.summary.to_string().c_str());
        seconds[0] += since(t0);
        acc[0][p].add(score_joints(clip.subject, clip.truth, ordinary, joints));
        if (per_joint) add_per_joint(0, p, clip.subject, clip.truth, ordinary);

        t0 = std::chrono::steady_clock::now();
        const JointTrajectory rob = robust.solve(clip.subject, take, match, &solved.motion, {threads, {}}).globals;
        seconds[1] += since(t0);
        acc[1][p].add(score_joints(clip.subject, clip.truth, rob, joints));
        if (per_joint) add_per_joint(1, p, clip.subject, clip.truth, rob);

        t0 = std::chrono::steady_clock::now();
        try {
          const JointTrajectory net = neural.solve(clip.subject, take, match, &solved.motion, {threads, {}}).globals;
          acc[2][p].add(score_joints(clip.subject, clip.truth, net, joints));
          if (per_joint) add_per_joint(2, p, clip.subject, clip.truth, net);
        } catch (const Error& e) {
          failures.push_back(fmt::format("{} ({}): {}", clip.name, kProfileNames[p], e.what()));
        }
        seconds[2] += since(t0);
      }
      std::fprintf(stderr, "%zu/%zu %s: %d frames, %.1f s so far\n", c + 1, chosen.size(), clip.name.c_str(), n,
                   since(t_start));
    }

    std::string out;
    out += fmt::format(
        "{} held-out HDM05 clips (of {} in the validation split, actors mm and tr), {} frames in all at 120 Hz "
        "(first {} of each), clean takes with {:g} mm noise; each cell: mean joint position error / mean geodesic "
        "rotation error over every frame and the {} joints with rotation channels, pooled over the clips.\n\n",
        chosen.size(), pool.size(), total_frames, frames, noise_mm, joints.size());
    out += "| reference | clean | holden | default |\n|---|---|---|---|\n";
    for (int m = 0; m < kMethods; ++m) {
      out += fmt::format("| {} |", kMethodNames[m]);
      for (int p = 0; p < kProfiles; ++p) out += " " + cell(acc[m][p].all) + " |";
      out += "\n";
    }
    out += "| corrupted samples |";
    for (int p = 0; p < kProfiles; ++p)
      out += fmt::format(" {:.1f} % |", samples[p] ? 100.0 * static_cast<double>(corrupted[p]) / samples[p] : 0.0);
    out += "\n\nPer body part (torso: root, lowerback … head; legs: femur … toes; arms: clavicle … fingers, thumb):\n\n";
    out += "| reference | part | joints | clean | holden | default |\n|---|---|---|---|---|---|\n";
    const char* const short_names[kMethods] = {"ordinary", "robust", "neural"};
    for (int m = 0; m < kMethods; ++m)
      for (int b = 0; b < kNumBodyParts; ++b) {
        const auto part = static_cast<BodyPart>(b);
        // Joints of the part per frame (from the ordinary solve's counts: it never fails).
        const long long per_frame = acc[0][0].frames > 0 ? acc[0][0].parts[b].count / acc[0][0].frames : 0;
        out += fmt::format("| {} | {} | {} |", short_names[m], body_part_name(part), per_frame);
        for (int p = 0; p < kProfiles; ++p) out += " " + cell(acc[m][p].parts[b]) + " |";
        out += "\n";
      }
    if (per_joint) {
      out += "\nPer joint:\n\n| joint |";
      for (int m = 0; m < kMethods; ++m)
        for (int p = 0; p < kProfiles; ++p) out += fmt::format(" {} {} |", short_names[m], kProfileNames[p]);
      out += "\n|---|";
      for (int i = 0; i < kMethods * kProfiles; ++i) out += "---|";
      out += "\n";
      for (std::size_t i = 0; i < joints.size(); ++i) {
        out += fmt::format("| {} |", scored_names[i]);
        for (int m = 0; m < kMethods; ++m)
          for (int p = 0; p < kProfiles; ++p)
            out += " " + (joint_acc[m][p].empty() ? std::string("–") : cell(joint_acc[m][p][i])) + " |";
        out += "\n";
      }
    }
    const double outside = 100.0 * static_cast<double>(changes.outside) / static_cast<double>(changes.values);
    const double wrapped = 100.0 * static_cast<double>(changes.wrapped) / static_cast<double>(changes.values);
    if (limits == TruthLimits::kWiden)
      out += fmt::format(
          "\nTruth: the AMC motion as recorded; {:.2f} % of its channel values lie outside the ASF limits (after "
          "{:.2f} % were wrapped by 2π into them), so each clip's subject has its limits widened to the clip's "
          "range (--limits widen).\n",
          outside, wrapped);
    else
      out += fmt::format(
          "\nTruth: the AMC motion clamped into the ASF limits ({:.2f} % of its channel values clamped, {:.2f} % "
          "wrapped by 2π; --limits clamp); the subjects keep the ASF limits.\n",
          outside, wrapped);
    out += fmt::format("\nJoints scored: {}.\n\nClips (frames): {}.\n", joint_names, clip_list);
    if (!failures.empty()) {
      out += "\nNeural reference failures (left out of its cells):\n";
      for (const std::string& f : failures) out += "- " + f + "\n";
    }
    std::fputs(out.c_str(), stdout);
    if (!markdown.empty()) write_file_atomically(markdown, out);
    std::fprintf(stderr, "seconds: ordinary %.1f, robust %.1f, neural %.1f; total %.1f (%d threads)\n", seconds[0],
                 seconds[1], seconds[2], since(t_start), threads);
    return 0;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "reference_accuracy: %s\n", e.what());
    return 1;
  }
}
