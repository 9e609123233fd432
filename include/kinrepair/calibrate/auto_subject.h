// A subject built from a labelled take alone: no template, no existing solve, any marker set.
//
// The method needs only a kinematic model of the markers, so kinrepair builds one from the take
// (docs/auto-subject.md). On a sample of frames:
//   1. Rigid groups. For every pair of markers seen together, the spread of their distance over the
//      frames (the 10th to 90th percentile range, so that swaps and spikes of a broken take do not
//      count). Average-linkage clustering with that spread as the distance, stopped at rigid_spread
//      (and no pair of a group beyond max_pair_spread_factor times it).
//   2. Segment poses. A group of 3 or more markers that are not collinear is a segment; its mean shape
//      comes from a generalised Procrustes fit over the frames, its pose per frame from a rigid
//      (Kabsch) fit of that shape to the seen markers; poses that fit badly (a swap) are dropped.
//   3. Joints and the tree (Prim's minimum spanning tree, grown from the root). The root is the
//      best-covered segment nearest the markers' centroid (the pelvis of a body, the only segment of a
//      prop). At each step every unattached group is tried against every posed segment: its markers,
//      seen in the segment's frame, should move on spheres about one fixed point, the joint centre
//      (a functional joint centre: the sphere fit of Ehrig et al. 2006's survey, with the child
//      markers of every frame; a hinge gives the point on its axis nearest the two segments). The
//      pair that fits best is attached, and the group, with its joint centre as a third point when it
//      has only two markers, is posed in turn and may become a parent.
//   4. Degrees of freedom. Each joint rotates about its parent with three Euler channels whose axes
//      are the principal axes of the observed relative rotations (the largest first, the smallest in
//      the middle, so the Euler angles stay far from gimbal lock), centred on the mean relative
//      rotation (channels 0 = the take's mean pose); a joint whose rotation stays on one axis becomes
//      a hinge (one channel); a lone marker that moves on a sphere about a point of its parent gets a
//      two-channel swing joint. Channel limits: the observed range widened by limit_margin.
//   5. What fits nowhere: a group of 3+ markers that no segment explains becomes a free body (six
//      channels under the root: a prop); a lone marker or pair that fits nowhere rides rigidly on the
//      segment where it moves least, or is left out (the report says which and why).
// The skeleton is in metres in the lab's own axes (lab transform identity, scale 1); the root has
// three translations and three rotations, the lab's vertical axis first.
#pragma once

#include <array>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "kinrepair/core/marker_take.h"
#include "kinrepair/subject/subject.h"

namespace kinrepair {

struct AutoSubjectOptions {
  // Frames used for the statistics: at most sample_frames, evenly spaced over the take.
  int sample_frames = 1500;
  // Markers seen in fewer than this fraction of the sampled frames (or in fewer than min_pair_frames
  // of them) are left out.
  double min_visible_fraction = 0.05;
  // Pairs of markers seen together in fewer frames get no distance spread (they never group).
  int min_pair_frames = 30;
  // Largest 10-90 percentile range of a distance between markers of one rigid group, metres.
  double rigid_spread = 0.012;
  // Groups merge by average linkage (mean spread of their cross pairs <= rigid_spread) and only while no
  // cross pair spreads more than this many times rigid_spread.
  double max_pair_spread_factor = 1.6;
  // A group of 3+ loses, one at a time, the marker that fits its rigid shape worst while that marker's
  // RMS over the frames is above this, metres (it then attaches on its own).
  double max_marker_rms = 0.004;
  // A lone marker rigid with one marker of a group of 4+ takes it (a marker on a joint axis, which keeps
  // its distances to both bones, then poses the bone that has no other: see auto_subject.cc).
  bool share_axis_markers = true;
  // Label swaps the markers' paths show (find_path_swaps: two labels trade places and back within 2 s)
  // are undone in the take before any statistics.
  bool undo_path_swaps = true;
  // A segment is posed only from points whose RMS distance from their best-fit line is at least this,
  // metres (nearer, the rotation about the line is unknown).
  double min_shape_width = 0.005;
  // A segment pose whose RMS marker fit is above this is dropped for that frame, metres.
  double pose_max_rms = 0.015;
  // A joint whose centre fit (RMS of the distance to the centre about its mean) is above this is not
  // made, metres.
  double max_joint_rms = 0.02;
  // A joint centre farther than this from the nearest marker of either segment is not made, nor a joint
  // between groups whose nearest markers are farther apart than this (median over frames), metres.
  double max_joint_reach = 0.5;
  // Attachment cost: the centre fit's RMS plus this times the distance from the centre to the child's
  // nearest marker (metres per metre): of two joints that fit alike, the nearer one is the real one.
  double reach_penalty = 0.03;
  // A child's joint centre this close to its parent's own joint centre is not made (the child then
  // turns with the parent's parent), metres.
  double min_bone_length = 0.08;
  // A joint's principal rotation axis (after the first) about which it turns less than this (RMS about
  // the mean pose, radians) gets no channel: one channel left is a hinge, two a two-axis joint.
  double min_axis_spread = 0.05;
  // A lone marker or pair whose position in a segment's frame spreads less than this (RMS, metres) is
  // attached to it rigidly instead of by a joint.
  double rigid_attach_rms = 0.006;
  // Channel limits: the 1st..99th percentile of the observed channel values, widened by this on each
  // side (radians); negative: no limits.
  double limit_margin = 0.35;
  std::string name = "auto";  // Subject::name

  // Throws kinrepair::Error naming the first bad setting.
  void validate() const;
};

// What was found, for the user to judge (calibrate --auto prints to_text()).
struct AutoSegment {
  std::string joint;                // its joint's name in the skeleton
  std::vector<std::string> markers; // markers riding on it (labels as in the take)
  std::string parent;               // parent joint ("" for the root)
  std::string kind;                 // "root", "ball", "2-axis", "hinge", "swing", "free"
  double joint_rms = 0.0;           // centre fit of its joint, metres (0 for root and free bodies)
  double pose_coverage = 0.0;       // fraction of the sampled frames in which it could be posed
  // RMS of its rotation about the mean pose along the principal axes, largest first (radians; 0 for
  // the root, free bodies and swing joints).
  std::array<double, 3> rotation_spread = {0.0, 0.0, 0.0};
};

struct AutoSubjectReport {
  std::vector<AutoSegment> segments;   // joint order
  std::vector<std::string> rigid;      // "LFIN on seg_LWRA_LWRB (3.1 mm)": markers attached rigidly
  std::vector<std::string> left_out;   // "C7x: seen in 2% of the frames": markers not in the subject
  int sampled_frames = 0;
  double marker_rms = 0.0;  // rigid-model RMS of the markers over the sampled frames' segment fits, m
  double seconds = 0.0;

  // A table of segments and joints, then what was attached rigidly and what was left out.
  std::string to_text() const;
};

struct AutoSubject {
  Subject subject;
  AutoSubjectReport report;
};

// Builds a subject from the take (see the file comment). Throws kinrepair::Error when the options
// are invalid, or when the take has no usable structure: no group of 3 markers that are not
// collinear and keep their distances (the message says how many markers were usable and the
// tightest groups found).
AutoSubject build_auto_subject(const MarkerTake& take, const AutoSubjectOptions& options = {});

}  // namespace kinrepair
