// Internals of SolveModel and SolveWorkspace shared by the solver sources (not installed).
#pragma once

#include <mutex>
#include <vector>

#include "kinrepair/skeleton/euler.h"
#include "kinrepair/solve/solver.h"

namespace kinrepair {

// Everything that depends on one pose: FK with the world axis of every channel, attachment points,
// skinned markers (all skeleton space) and the cost. Two of them are swapped by LM (current / trial).
struct PoseState {
  std::vector<double> q;
  std::vector<RigidTransform> globals;
  std::vector<Eigen::Vector3d> axis;    // per channel: rotation axis or translation direction, world
  std::vector<Eigen::Vector3d> points;  // per flattened attachment: G_joint * offset
  std::vector<Eigen::Vector3d> x;       // per marker: blended position
  double cost = 0.0;
};

// One stage of the hierarchical cold start (solve_take): the channels it holds and the markers it fits.
struct ColdStartStage {
  std::vector<int> frozen;            // channel indices held in this stage (incl. the model's own)
  std::vector<std::uint8_t> markers;  // per layout marker: 1 when fitted in this stage
  SolveModel model;                   // built for `frozen`
};

// The constant analysis of a subject (SolveModel). Never changed after construction except the cold
// start's stages, built once on first use under a once_flag.
struct SolveModel::Impl {
  const Subject* subject = nullptr;
  int nj = 0, nc = 0, nv = 0, nm = 0;
  std::vector<int> frozen;          // as given in the options (compared by solve_frame)
  std::vector<int> var_of_channel;  // -1 for frozen channels
  std::vector<int> channel_of_var;
  std::vector<double> lo, hi;       // per channel
  std::vector<std::uint8_t> is_translation;  // per channel

  // Cholesky structure: per variable, the variables it couples with that come before it (sorted).
  // For a tree these are its ancestors; otherwise (a marker blended across branches) all earlier ones.
  std::vector<int> anc_start, anc;
  bool tree_pattern = true;

  // Flattened attachments: per marker [att_start[m], att_start[m+1]).
  std::vector<int> att_start, att_marker_index;  // att_marker_index: index within the marker
  std::vector<int> att_joint;
  // Per marker, the joints on the root paths of its attachments ("groups", ascending joint index):
  // group g has joint group_joint[g], the attachments below it [gatt_start[g], gatt_start[g+1]) of gatt
  // and the marker's chain channels [gch_start[g], gch_start[g+1]) of chain_channel.
  std::vector<int> group_start;  // per marker
  std::vector<int> group_joint, gatt_start, gatt, gch_start;
  std::vector<int> chain_channel;
  std::vector<int> marker_depth;
  // Chain groups: markers [cgroup_start[i], cgroup_start[i+1]) of cgroup_markers share the variable list
  // [cgroup_var_start[i], cgroup_var_start[i+1]) of cgroup_vars (ascending).
  std::vector<int> cgroup_start, cgroup_markers, cgroup_var_start, cgroup_vars;

  // The cold start's root (solve_take): three unfrozen Euler rotations (order, channels) and three
  // unfrozen translations covering x, y, z; root_ok false otherwise (no candidates, no stages).
  bool root_ok = false;
  EulerOrder root_order{};
  int root_rot[3] = {-1, -1, -1}, root_tr[3] = {-1, -1, -1};

  Impl(const Subject& s, const std::vector<int>& frozen_channels);

  // The hierarchical cold start's stages (empty unless root_ok), built on first use (thread-safe).
  const std::vector<ColdStartStage>& cold_start_stages() const;

 private:
  mutable std::once_flag stages_once_;
  mutable std::vector<ColdStartStage> stages_;
};

struct SolveWorkspace::Impl {
  SolveModel handle;  // keeps the analysis alive
  const SolveModel::Impl& model;  // = *handle.impl_
  const Subject* subject = nullptr;  // = model.subject

  PoseState cur, trial;
  std::vector<double> prior;
  std::vector<Eigen::Vector3d> obs;  // observed, skeleton space
  std::vector<std::uint8_t> valid;
  std::vector<double> omega;         // per marker weight of the current linearisation
  std::vector<double> H, A, g, rhs, delta, dfix, hd;
  std::vector<std::uint8_t> fixed;
  std::vector<double> jsoa;  // one marker's Jacobian: x, y, z rows of nc each
  std::vector<double> hloc;  // dense block of one chain group
  std::vector<Eigen::Vector3d> lab;  // markers_lab() output

  explicit Impl(const SolveModel& model);
  void evaluate(PoseState& st) const;
  // Data + smoothness cost of st (evaluate first); also sets omega when `weights` is true.
  double cost(const PoseState& st, const SolveOptions& options, bool use_prior);
  // J^T W J (lower triangle, row-major) and J^T W e at cur, for the omega of cost(cur).
  void build_normal_equations(const SolveOptions& options, bool use_prior);
  // Factorises A in place (U U^T along the tree); false on a non-positive pivot.
  bool factor();
  // Solves U U^T delta = rhs after factor() (rhs is overwritten).
  void back_substitute();
  // y = H x over the coupling pattern (H symmetric, lower triangle stored); without the diagonal when
  // off_diagonal_only.
  void sym_multiply(const std::vector<double>& x, std::vector<double>& y, bool off_diagonal_only) const;
};

// One frame: the shared core of solve_frame and the cold start of solve_take.
FrameSolve solve_frame_impl(SolveWorkspace::Impl& w, std::span<const Eigen::Vector3d> observed_lab,
                            std::span<const std::uint8_t> valid, std::span<const double> initial,
                            std::span<double> solution, const SolveOptions& options, int max_iterations,
                            bool use_prior);

}  // namespace kinrepair
