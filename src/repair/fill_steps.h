// The steps of the fill stage (fill_stage.cc) and their parts that tests check on their own: the
// interval finder, the Hermite blend of one interval, the corrections of X̂ before it (pose-dependent
// offsets, own-body alignment) and the checks after it (donor check, limb check). Private to the
// library (src/repair); the public API is repair_take (kinrepair/repair/repair.h).
#pragma once

#include <cstdint>
#include <vector>

#include <Eigen/Core>

#include "kinrepair/core/frame_grid.h"
#include "kinrepair/core/marker_take.h"
#include "kinrepair/repair/reference.h"
#include "kinrepair/repair/repair.h"
#include "kinrepair/subject/subject.h"
#include "repair/rebuilt_markers.h"

namespace kinrepair {

// Hermite blend of border offsets over t in [0, span] (frames): p0, v0 at 0 and p1, v1 at span, the
// velocities per frame; cubic, or quintic with zero second derivatives at both ends.
Eigen::Vector3d hermite(BlendKind kind, double t, double span, const Eigen::Vector3d& p0, const Eigen::Vector3d& v0,
                        const Eigen::Vector3d& p1, const Eigen::Vector3d& v1);

// Intervals of marked frames per take column (layout markers only). `bad` is per frame and layout
// marker; `observed_valid` too (1 where the input had a sample). Padding and merging per options;
// reasons per frame in `reason` (IntervalReason values).
std::vector<RepairInterval> make_intervals(const FrameGrid<std::uint8_t>& bad, const FrameGrid<std::uint8_t>& reason,
                                           const FrameGrid<std::uint8_t>& observed_valid,
                                           const std::vector<int>& take_column, const IntervalFillOptions& options);

// Fills one interval of marker `column` of `out` (initially a copy of the input X) from `rebuilt`
// (X̂ of that marker, one per frame) with the blend; updates interval.first/last when the border search
// moves them. `input` is X (its validity decides which border frames exist). rate in frames/s.
// `joint_rotation` (optional, one per frame): the rotation, in lab axes, of the joint the marker rides
// on in the reference; the border offsets are then blended in that joint's frame
// (IntervalFillOptions::blend_in_joint_frame), else in lab axes.
void fill_interval(const MarkerTake& input, const std::vector<Eigen::Vector3d>& rebuilt, int column,
                   const std::vector<std::uint8_t>& bad_column, RepairInterval& interval,
                   const IntervalFillOptions& options, double rate, MarkerTake& out,
                   const std::vector<Eigen::Matrix3d>* joint_rotation = nullptr);

// One marker's pose-dependent offset (IntervalFillOptions::pose_offset_ridge): its offset X - X̂ in its
// main joint's frame as a linear function of the entries of some joints' local rotations.
struct PoseOffsetModel {
  std::vector<int> joints;  // whose local rotations are the features, in the order of the weights
  Eigen::MatrixXd weights;  // (1 + 9 joints) x 3: the intercept's row, then each joint's nine entries
  Eigen::Vector3d mean = Eigen::Vector3d::Zero();  // the mean offset over the training frames
  double cap = 0.0;         // the largest deviation from it seen there
  bool empty() const { return weights.size() == 0; }
  // The offset for one pose (the global transforms of the joints, indexed by joint; only those of
  // pose_read_joints are read), its deviation from the mean capped at `cap`.
  Eigen::Vector3d local_offset(const Skeleton& skeleton, const RigidTransform* pose) const;
};

// The joints whose transforms the pose features of `joints` read (each and its parent), with
// `main_joint` (whose rotation turns the offset into the lab): a pose needs only these decoded from a
// compact trajectory.
std::vector<int> pose_read_joints(const Skeleton& skeleton, const std::vector<int>& joints, int main_joint);

// The transforms of `joints` at frame f into pose[j] (the rest of `pose` left as it is).
void read_pose(const JointTrajectory& reference, int f, const std::vector<int>& joints, RigidTransform* pose);

// The fit of correct_rebuilt_by_pose (below), with the same arguments (`rebuilt` is only read): empty
// with fewer than 60 training frames or no joint to learn from.
PoseOffsetModel fit_pose_offset_model(const Skeleton& skeleton, const JointTrajectory& reference, int joint,
                                      const std::vector<Eigen::Matrix3d>& joint_rotation, const MarkerTake& input,
                                      int column, const std::vector<std::uint8_t>& bad_column,
                                      const std::vector<Eigen::Vector3d>& rebuilt, double ridge, int reach);

// X̂ of one marker corrected by its pose-dependent offset (IntervalFillOptions::pose_offset_ridge):
// `rebuilt` (lab, one per frame) += R_j(f) · W φ(f), where R_j = `joint_rotation` (lab axes, one per
// frame) is the rotation of the marker's main joint `joint`, φ(f) the entries of the local rotations
// in `reference` of that joint (unless it is the root) and of the non-root joints up to `reach` steps
// above and below it, and W the ridge regression (weight `ridge` per training frame, intercept free)
// of R_jᵀ (X - X̂) on φ over the frames where marker `column` of `input` is valid and not
// `bad_column` (at most 2000 of them, evenly thinned). A correction's deviation from the mean offset
// is capped at the largest deviation seen in training (no extrapolation beyond it). Returns false,
// leaving `rebuilt` as it was, with fewer than 60 such frames.
bool correct_rebuilt_by_pose(const Skeleton& skeleton, const JointTrajectory& reference, int joint,
                             const std::vector<Eigen::Matrix3d>& joint_rotation, const MarkerTake& input, int column,
                             const std::vector<std::uint8_t>& bad_column, double ridge, int reach,
                             std::vector<Eigen::Vector3d>& rebuilt);

// The donor check of one filled interval (IntervalFillOptions::donor_check_m): `unmarked` is the input
// without its marked samples, `candidates` the take columns that may serve as donors (the layout's),
// `out` holds the interval's fill. When the rigid-body fill from near-rigid neighbours replaces it,
// `out` and interval.fill ("rigid") change and it returns true. `joint_of_column` (optional, one per
// take column, -1 off the layout): each marker's main joint (MarkerLayout::main_joints); neighbours all
// on the marker's own joint are exempt from donor_check_max_deviation_m.
bool check_fill_against_donors(const MarkerTake& unmarked, const std::vector<int>& candidates,
                               RepairInterval& interval, const IntervalFillOptions& options, MarkerTake& out,
                               const std::vector<int>* joint_of_column = nullptr);


// Own-body alignment (IntervalFillOptions::body_fit_min_markers) of one marker's X̂ column over frames
// [first, last]: `companions` are the other layout markers on its main joint; `rebuilt` and `bad` are
// per frame and layout marker, `take_column` maps them to `take`'s columns. Frames where too few
// companions are seen and unmarked, or where their fit misses the bar, are left as they are.
void align_to_own_body(const MarkerTake& take, const std::vector<int>& take_column, const std::vector<int>& companions,
                       const RebuiltMarkers& rebuilt, const FrameGrid<std::uint8_t>& bad, int first,
                       int last, const IntervalFillOptions& o, std::vector<Eigen::Vector3d>& rebuilt_column,
                       std::vector<Eigen::Matrix3d>& rotation_column);

// How fast a marker was seen to move: the largest speed (m/s) between two consecutive valid samples,
// and over how many such pairs of frames.
struct ObservedSpeed {
  double fastest = 0.0;
  long pairs = 0;
};

// Per column of `take` (0 for a column never seen twice in a row, or a take without a rate).
std::vector<ObservedSpeed> observed_speeds(const MarkerTake& take);

// What the limb check reads, the same for every interval of a fill pass.
struct LimbCheckInputs {
  const Subject& subject;
  const JointTrajectory& reference;   // Ŷ
  const MarkerTake& unmarked;         // the take without its marked samples
  const std::vector<int>& take_column;  // per layout marker (-1: not in the take)
  const std::vector<int>& root_markers;  // the root's own layout markers
  int root_min_markers = 1;           // ReferenceTraits::guessed_root_below
  // Per take column, how fast its bone was seen to move (observed_speeds), for
  // IntervalFillOptions::speed_check_factor; null: no speed check.
  const std::vector<ObservedSpeed>* observed_speed = nullptr;
  // A later pass fills this interval again from a reference solved with this pass's fills: a fill the
  // speed check puts in is a stand-in that keeps that solve off the implausible path.
  bool refilled_later = false;
};

// The largest speed (m/s) of a fill of column `c` over frames [first, last] of `take`, from the sample
// before it to the one after it (those of `take` where valid).
double fill_speed(const MarkerTake& take, int c, int first, int last, const std::vector<Eigen::Vector3d>& fill);

// Limb check (IntervalFillOptions::limb_check_factor) of one missing interval of layout marker `k`
// (take column iv.marker) whose limb was out of view: the bridge the reference made is validated
// against the pattern, rigid, spline and PCA fills on spans beside the interval, and the best one
// replaces the kinematic fill in `out` (iv.fill says which) when it validates clearly better. Returns
// true when it replaced the fill.
// `bridge` (optional) receives the bridge's validation: its mean error on the spans and their length
// (error -1 when no span was validated), which the neighbours' check after the pass compares against.
struct BridgeValidation {
  double error_m = -1.0;
  int span = 0;
};
bool check_unobserved_limb(const LimbCheckInputs& in, int k, RepairInterval& iv, const IntervalFillOptions& options,
                           MarkerTake& out, BridgeValidation* bridge = nullptr);

// The filled neighbours' check (IntervalFillOptions::filled_neighbours_factor), after a fill pass: a
// missing interval still filled by the kinematic blend, whose bridge the limb check validated
// (`bridge`), gets the local fill from its neighbours as `out` now holds them (their own gaps filled),
// validated on spans as long as the bridge's, with the marker's own samples from `unmarked`. It
// replaces the blend when its error there is below filled_neighbours_factor times the bridge's.
// `filled` is a copy of `out` the check may change and gives back as it was (one per pass). Returns true
// when it replaced the fill.
// `bones` (optional): the local fill takes neighbours on the marker's own bone first, then those on
// the bones next to it (FillOptions::local_donor_rank).
struct NeighbourBones {
  const std::vector<int>& joint_of_column;  // each take column's main joint (-1: off the layout)
  const Skeleton& skeleton;
  // 0: on column a's bone, 1: on its parent's or a child's bone, 2: elsewhere.
  int rank(int a, int b) const {
    const int ja = joint_of_column[static_cast<std::size_t>(a)], jb = joint_of_column[static_cast<std::size_t>(b)];
    if (ja < 0 || jb < 0) return 2;
    if (ja == jb) return 0;
    return skeleton.joint(ja).parent == jb || skeleton.joint(jb).parent == ja ? 1 : 2;
  }
};
bool check_filled_neighbours(const MarkerTake& unmarked, const std::vector<int>& candidates, RepairInterval& iv,
                             const BridgeValidation& bridge, const IntervalFillOptions& options, MarkerTake& filled,
                             MarkerTake& out, const NeighbourBones* bones = nullptr);

// The distance constraint (IntervalFillOptions::distance_constraint_max_spread_m): each sample of `out`
// filled by a kinematic blend in `intervals` (not seen in `unmarked`) pulled towards the distances its
// marker keeps to its steadiest neighbours among `columns` in view in that frame. `joint_of_column`:
// each take column's main joint (the own-body alignment's companions). Markers run in parallel.
void constrain_fills_to_neighbour_distances(const MarkerTake& unmarked, const std::vector<int>& columns,
                                            const std::vector<int>& joint_of_column,
                                            const std::vector<RepairInterval>& intervals,
                                            const IntervalFillOptions& options, int num_threads, MarkerTake& out);

}  // namespace kinrepair
