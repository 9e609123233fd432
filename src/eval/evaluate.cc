// The evaluation harness: scoring of repaired takes against the clean take (see evaluate.h).
#include "kinrepair/eval/evaluate.h"
#include "eval/report_json.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>

#include <fmt/format.h>

#include "kinrepair/core/error.h"
#include "kinrepair/skeleton/forward_kinematics.h"

namespace kinrepair {

namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

SolveOptions scoring_solve_options(const EvalOptions& options) {
  SolveOptions s = options.solve;
  s.num_threads = options.num_threads;
  s.allow_missing_markers = true;
  return s;
}

// The scoring solves started from the clean poses: a frame may start far from its optimum (a repair
// that turned the whole body), so it may take a cold start's iterations; near ones stop at the
// tolerances after a few.
SolveOptions started_scoring_solve_options(const EvalOptions& options) {
  SolveOptions s = scoring_solve_options(options);
  s.max_iterations = std::max(s.max_iterations, s.cold_max_iterations);
  return s;
}

// acos((tr(A^T B) - 1) / 2) computed as 2 asin(|A - B|_F / (2 sqrt 2)), which is the same angle for
// rotations and exact near 0 (acos loses half the digits there).
double geodesic_angle(const Eigen::Matrix3d& a, const Eigen::Matrix3d& b) {
  const double s = (a - b).norm() / (2.0 * std::sqrt(2.0));
  return 2.0 * std::asin(std::min(1.0, s));
}

}  // namespace

double ScoreCell::dpos_cm() const { return samples > 0 ? 100.0 * dpos_sum_m / samples : kNaN; }
double ScoreCell::drot_deg() const { return rotation_pairs > 0 ? drot_sum_rad / rotation_pairs * 180.0 / M_PI : kNaN; }
double ScoreCell::unrepaired_share() const { return samples > 0 ? static_cast<double>(unrepaired) / samples : kNaN; }
double DamageScore::clean_moved_pct() const {
  return clean_samples > 0 ? 100.0 * static_cast<double>(clean_moved) / static_cast<double>(clean_samples) : kNaN;
}
double DamageScore::clean_moved_mean_mm() const {
  return clean_moved > 0 ? 1000.0 * clean_moved_sum_m / static_cast<double>(clean_moved) : kNaN;
}
double DamageScore::precision() const {
  const long changed = corrupted_changed + clean_changed;
  return changed > 0 ? static_cast<double>(corrupted_changed) / static_cast<double>(changed) : kNaN;
}
double MethodScore::recall(int kind) const {
  const long n = kinds[static_cast<std::size_t>(kind)].samples;
  return n > 0 ? static_cast<double>(damage.kind_changed[static_cast<std::size_t>(kind)]) / static_cast<double>(n) : kNaN;
}

CleanReference make_clean_reference(const MarkerTake& clean, const Subject* subject, const EvalOptions& options) {
  CleanReference ref;
  ref.clean = &clean;
  ref.subject = subject;
  if (subject == nullptr) return ref;
  // The scoring solves start each frame from the clean solve's pose: what the markers leave open (a
  // toe's or a hand's twist) then stays where the clean solve put it, and only what a repair's markers
  // pull away counts. Started cold, such a degree of freedom wanders along the warm-start chain and
  // adds tenths of a degree of noise between otherwise equal repairs. The clean solve itself goes
  // through the same step, so that the clean markers score exactly 0.
  // Both solves share one model of the subject (same frozen channels).
  const SolveModel model(*subject, options.solve);
  const SolveResult cold = solve_take(model, clean, scoring_solve_options(options));
  const SolveResult solve = solve_take(model, clean, started_scoring_solve_options(options), &cold.motion);
  ref.globals = forward_kinematics(subject->skeleton, solve.motion);
  // The scoring solves start where this one started (not from its result, which a further solve would
  // move by a little again): the clean markers then give this very solve.
  ref.motion = cold.motion;
  ref.seconds = cold.summary.seconds + solve.summary.seconds;
  for (int j = 0; j < subject->skeleton.num_joints(); ++j) {
    const Joint& joint = subject->skeleton.joint(j);
    if (std::any_of(joint.channels.begin(), joint.channels.end(), is_rotation)) ref.rotation_joints.push_back(j);
  }
  return ref;
}

MarkerTake complete_for_scoring(const MarkerTake& repaired, const std::vector<CorruptedInterval>& intervals,
                                long* unrepaired) {
  MarkerTake out = repaired;
  const int n = repaired.num_frames(), m = repaired.num_markers();
  long count = 0;
  // Per-frame centroid of the valid markers (for markers valid nowhere), computed on demand.
  std::vector<Eigen::Vector3d> centroid;
  auto frame_centroid = [&](int f) -> Eigen::Vector3d {
    if (centroid.empty()) {
      centroid.assign(n, Eigen::Vector3d::Zero());
      std::vector<int> valid_count(n, 0);
      for (int g = 0; g < n; ++g)
        for (int k = 0; k < m; ++k)
          if (repaired.valid(g, k)) centroid[g] += repaired.position(g, k), ++valid_count[g];
      // Frames without any valid marker take the nearest frame that has one (earlier on ties).
      std::vector<int> source(n, -1);
      for (int g = 0; g < n; ++g)
        if (valid_count[g] > 0) centroid[g] /= valid_count[g], source[g] = g;
      for (int g = 0; g < n; ++g) {
        if (source[g] == g) continue;
        int best = -1;
        for (int d = 1; d < n && best < 0; ++d) {
          if (g - d >= 0 && valid_count[g - d] > 0) best = g - d;
          else if (g + d < n && valid_count[g + d] > 0) best = g + d;
        }
        if (best >= 0) source[g] = best;
      }
      for (int g = 0; g < n; ++g)
        if (source[g] >= 0 && source[g] != g) centroid[g] = centroid[source[g]];
    }
    return centroid[f];
  };
  for (const CorruptedInterval& iv : intervals) {
    const int k = iv.marker;
    for (int f = iv.first; f <= iv.last; ++f) {
      if (repaired.valid(f, k)) continue;
      ++count;
      // Nearest valid sample of the marker in the method's output (the earlier one on ties).
      int best = -1;
      for (int d = 1; d < n && best < 0; ++d) {
        if (f - d >= 0 && repaired.valid(f - d, k)) best = f - d;
        else if (f + d < n && repaired.valid(f + d, k)) best = f + d;
      }
      out.set(f, k, best >= 0 ? repaired.position(best, k) : frame_centroid(f));
    }
  }
  if (unrepaired != nullptr) *unrepaired = count;
  return out;
}

void score_repair(const CleanReference& reference, const Corruption& corruption, const MarkerTake& repaired,
                  const EvalOptions& options, MethodScore& score) {
  const MarkerTake& clean = *reference.clean;
  const int n = clean.num_frames(), m = clean.num_markers();
  if (repaired.num_frames() != n || repaired.num_markers() != m)
    throw Error(fmt::format("{}: returned {} frames x {} markers for a take of {} x {}", score.method,
                            repaired.num_frames(), repaired.num_markers(), n, m));
  const MarkerTake scored = complete_for_scoring(repaired, corruption.intervals);

  // Positions, and which categories each frame holds (bits: 3 buckets, then 5 kinds).
  std::vector<std::uint16_t> frame_bits(n, 0);
  auto add_sample = [](ScoreCell& cell, double distance, bool unrepaired) {
    ++cell.samples;
    cell.dpos_sum_m += distance;
    cell.unrepaired += unrepaired ? 1 : 0;
  };
  // Damage and detection: what the method changed, against the corrupted input it was given.
  const MarkerTake& input = corruption.take;
  auto changed = [&](int f, int k) {
    if (input.valid(f, k) != repaired.valid(f, k)) return true;
    return input.valid(f, k) && (repaired.position(f, k) - input.position(f, k)).norm() > DamageScore::kChangedBar_m;
  };
  {
    const std::vector<int> corrupted = interval_index_map(corruption.intervals, n, m);
    DamageScore& d = score.damage;
    for (int f = 0; f < n; ++f)
      for (int k = 0; k < m; ++k) {
        if (corrupted[static_cast<std::size_t>(f) * m + k] != 0 || !input.valid(f, k)) continue;
        ++d.clean_samples;
        if (!changed(f, k)) continue;
        ++d.clean_changed;
        if (!repaired.valid(f, k)) continue;
        const double move = (repaired.position(f, k) - input.position(f, k)).norm();
        if (move > DamageScore::kMovedBar_m) ++d.clean_moved, d.clean_moved_sum_m += move;
      }
  }
  for (const CorruptedInterval& iv : corruption.intervals) {
    const int kind = static_cast<int>(iv.kind);
    const int bucket = iv.kind == CorruptionKind::kGap ? static_cast<int>(iv.bucket) - 1 : -1;
    for (int f = iv.first; f <= iv.last; ++f) {
      if (changed(f, iv.marker)) ++score.damage.corrupted_changed, ++score.damage.kind_changed[static_cast<std::size_t>(kind)];
      const double d = (scored.position(f, iv.marker) - clean.position(f, iv.marker)).norm();
      const bool left = !repaired.valid(f, iv.marker);
      add_sample(score.all, d, left);
      add_sample(score.kinds[kind], d, left);
      if (bucket >= 0) add_sample(score.buckets[bucket], d, left), frame_bits[f] |= 1u << bucket;
      frame_bits[f] |= 1u << (3 + kind);
    }
  }

  // Rotations: the solve of the scored markers against the clean solve, per frame summed over joints.
  if (reference.subject != nullptr) {
    const Subject& subject = *reference.subject;
    const SolveResult solve = solve_take(subject, scored, started_scoring_solve_options(options), &reference.motion);
    const int joints = subject.skeleton.num_joints();
    std::vector<RigidTransform> globals(joints);
    const long per_frame = static_cast<long>(reference.rotation_joints.size());
    for (int f = 0; f < n; ++f) {
      if (frame_bits[f] == 0) continue;
      forward_kinematics(subject.skeleton, solve.motion.frame(f), globals.data());
      double sum = 0.0;
      for (int j : reference.rotation_joints)
        sum += geodesic_angle(reference.globals[static_cast<std::size_t>(f) * joints + j].rotation, globals[j].rotation);
      auto add = [&](ScoreCell& cell) {
        cell.rotation_pairs += per_frame;
        cell.drot_sum_rad += sum;
      };
      add(score.all);
      for (int b = 0; b < 3; ++b)
        if (frame_bits[f] & (1u << b)) add(score.buckets[b]);
      for (int k = 0; k < kNumCorruptionKinds; ++k)
        if (frame_bits[f] & (1u << (3 + k))) add(score.kinds[k]);
    }
  }
  ++score.takes;
}

EvalReport evaluate(const MarkerTake& clean, const Subject* subject, const std::vector<Corruption>& corruptions,
                    const std::vector<RepairMethodPtr>& methods, const EvalOptions& options) {
  EvalReport report;
  const CleanReference reference = make_clean_reference(clean, subject, options);
  report.clean_solve_seconds = reference.seconds;
  report.rotations = subject != nullptr;
  RepairContext context;
  context.subject = subject;
  context.num_threads = options.num_threads;
  const std::int64_t runs = static_cast<std::int64_t>(methods.size() * corruptions.size());
  std::int64_t runs_done = 0;
  for (const RepairMethodPtr& method : methods) {
    MethodScore score;
    score.method = method->name();
    for (const Corruption& corruption : corruptions) {
      const auto start = std::chrono::steady_clock::now();
      MarkerTake repaired;
      try {
        repaired = method->repair(corruption.take, context);
      } catch (const Error& e) {
        throw Error(fmt::format("{}: {}", score.method, e.what()));
      }
      score.seconds += std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
      score_repair(reference, corruption, repaired, options, score);
      if (options.progress) options.progress(++runs_done, runs);
    }
    report.rows.push_back(std::move(score));
  }
  return report;
}

// --- Output --------------------------------------------------------------------------------------

namespace {

nlohmann::json number_or_null(double v) { return std::isfinite(v) ? nlohmann::json(v) : nlohmann::json(nullptr); }

nlohmann::json cell_json(const ScoreCell& c) {
  return {{"dpos_cm", number_or_null(c.dpos_cm())},
          {"drot_deg", number_or_null(c.drot_deg())},
          {"unrepaired", number_or_null(c.unrepaired_share())},
          {"samples", c.samples}};
}

std::string fixed(double v, int decimals) { return std::isfinite(v) ? fmt::format("{:.{}f}", v, decimals) : "–"; }

}  // namespace

nlohmann::json report_to_json(const EvalReport& report) {
  nlohmann::json rows = nlohmann::json::array();
  for (const MethodScore& s : report.rows) {
    nlohmann::json buckets = nlohmann::json::object(), kinds = nlohmann::json::object();
    for (std::size_t b = 0; b < kScoredBuckets.size(); ++b)
      buckets[std::string(gap_bucket_name(kScoredBuckets[b]))] = cell_json(s.buckets[b]);
    for (int k = 0; k < kNumCorruptionKinds; ++k) {
      nlohmann::json cell = cell_json(s.kinds[k]);
      cell["recall"] = number_or_null(s.recall(k));
      kinds[std::string(corruption_kind_name(static_cast<CorruptionKind>(k)))] = std::move(cell);
    }
    const DamageScore& d = s.damage;
    rows.push_back({{"method", s.method},
                    {"dpos_cm", number_or_null(s.all.dpos_cm())},
                    {"drot_deg", number_or_null(s.all.drot_deg())},
                    {"seconds", s.seconds},
                    {"unrepaired", number_or_null(s.all.unrepaired_share())},
                    {"samples", s.all.samples},
                    {"clean_samples", d.clean_samples},
                    {"clean_moved", d.clean_moved},
                    {"clean_moved_pct", number_or_null(d.clean_moved_pct())},
                    {"clean_moved_mean_mm", number_or_null(d.clean_moved_mean_mm())},
                    {"clean_changed_pct",
                     number_or_null(d.clean_samples > 0 ? 100.0 * static_cast<double>(d.clean_changed) / d.clean_samples : kNaN)},
                    {"precision", number_or_null(d.precision())},
                    {"takes", s.takes},
                    {"buckets", std::move(buckets)},
                    {"kinds", std::move(kinds)}});
  }
  return {{"rows", std::move(rows)}, {"rotations", report.rotations}};
}

std::string report_to_markdown(const EvalReport& report, bool with_seconds) {
  std::string out;
  const ScoreCell* any = report.rows.empty() ? nullptr : &report.rows.front().all;
  // Main table.
  out += "| method | Δpos (cm) | Δrot (°) | unrepaired | clean moved > 5 mm | their mean move (mm) |";
  out += with_seconds ? " seconds |\n|---|---:|---:|---:|---:|---:|---:|\n" : "\n|---|---:|---:|---:|---:|---:|\n";
  for (const MethodScore& s : report.rows) {
    auto percent = [](double v, int decimals) { return std::isfinite(v) ? fixed(v, decimals) + " %" : std::string("–"); };
    out += fmt::format("| {} | {} | {} | {} | {} | {}", s.method, fixed(s.all.dpos_cm(), 3), fixed(s.all.drot_deg(), 2),
                       percent(100.0 * s.all.unrepaired_share(), 1), percent(s.damage.clean_moved_pct(), 3),
                       fixed(s.damage.clean_moved_mean_mm(), 1));
    out += with_seconds ? fmt::format(" | {:.2f} |\n", s.seconds) : " |\n";
  }
  // Buckets and kinds: "Δpos / Δrot", with the sample counts in the header.
  auto header = [&](const std::string& first, const std::vector<std::pair<std::string, long>>& columns) {
    std::string h = "| " + first + " |", rule = "|---|";
    for (const auto& [name, samples] : columns) h += fmt::format(" {} ({} samples) |", name, samples), rule += "---:|";
    return h + "\n" + rule + "\n";
  };
  auto cell = [](const ScoreCell& c) {
    return c.samples > 0 ? fmt::format(" {} / {} |", fixed(c.dpos_cm(), 3), fixed(c.drot_deg(), 2)) : std::string(" – |");
  };
  if (any != nullptr) {
    std::vector<std::pair<std::string, long>> columns;
    for (std::size_t b = 0; b < kScoredBuckets.size(); ++b)
      columns.emplace_back(std::string(gap_bucket_name(kScoredBuckets[b])) + " gaps",
                           report.rows.front().buckets[b].samples);
    out += '\n';  // not "\n" + header(...): GCC 12 warns -Wrestrict there (a false positive)
    out += header("method: Δpos (cm) / Δrot (°)", columns);
    for (const MethodScore& s : report.rows) {
      out += "| " + s.method + " |";
      for (const ScoreCell& c : s.buckets) out += cell(c);
      out += "\n";
    }
    columns.clear();
    for (int k = 0; k < kNumCorruptionKinds; ++k)
      columns.emplace_back(std::string(corruption_kind_name(static_cast<CorruptionKind>(k))),
                           report.rows.front().kinds[k].samples);
    out += '\n';  // not "\n" + header(...): GCC 12 warns -Wrestrict there (a false positive)
    out += header("method: Δpos (cm) / Δrot (°)", columns);
    for (const MethodScore& s : report.rows) {
      out += "| " + s.method + " |";
      for (const ScoreCell& c : s.kinds) out += cell(c);
      out += "\n";
    }
    // Detection: which corrupted samples each method changed (recall per kind), and how many of the
    // samples it changed were corrupted (precision).
    out += "\n| method: samples changed | precision |";
    std::string rule = "|---|---:|";
    for (int k = 0; k < kNumCorruptionKinds; ++k)
      out += fmt::format(" {} recall |", corruption_kind_name(static_cast<CorruptionKind>(k))), rule += "---:|";
    out += "\n" + rule + "\n";
    auto pct = [](double v) { return std::isfinite(v) ? fmt::format(" {:.1f} % |", 100.0 * v) : std::string(" – |"); };
    for (const MethodScore& s : report.rows) {
      out += "| " + s.method + " |" + pct(s.damage.precision());
      for (int k = 0; k < kNumCorruptionKinds; ++k) out += pct(s.recall(k));
      out += "\n";
    }
  }
  return out;
}

}  // namespace kinrepair
