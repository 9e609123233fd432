// Subject: one person's skeleton, marker layout and the mapping of skeleton space to the lab.
//
// Skeleton space is the space of forward kinematics (skeleton units, the skeleton's own axes);
// the lab is the space of the marker take (metres, the capture volume's axes). A point p maps as
//   lab = scale * rotation * p + translation,
// scale in metres per skeleton unit, rotation a proper rotation (e.g. CMU ASF skeletons are
// Y-up and their C3D labs Z-up: rotation = [[1,0,0],[0,0,-1],[0,1,0]]), translation in metres.
//
// File format (JSON, see docs/solve.md for a full example):
//   { "format": "kinrepair-subject", "version": 1, "name": "...",
//     "skeleton": { "metres_per_unit": 0.0564,
//                   "joints": [ { "name": "root", "parent": null, "offset": [x, y, z],
//                                 "pre_rotation": [[r00, r01, r02], [..], [..]],   (optional, row-major)
//                                 "post_rotation": ...,                            (optional)
//                                 "channels": ["tx", "ty", "tz", "rz", "ry", "rx"],
//                                 "limits": [[lo, hi], [null, null], ...],        (optional; null = none)
//                                 "end_site": [x, y, z] },                          (optional)
//                               { "name": "lfemur", "parent": "lhipjoint", ... } ] },
//     "markers": [ { "label": "LFHD",
//                    "attachments": [ { "joint": "head", "weight": 1.0, "offset": [x, y, z] } ] } ],
//     "lab": { "scale": 0.0564, "rotation": [[...], [...], [...]], "translation": [x, y, z] },
//     "calibration": { "marker_rms_m": 0.0061 } }                                   (optional)
// Joints are listed parents first (their array order is the joint index); parents and attachment
// joints are named. Angles (limits) in radians; lengths in skeleton units except lab.translation.
#pragma once

#include <filesystem>
#include <optional>
#include <string>
#include <string_view>

#include <Eigen/Core>

#include "kinrepair/skeleton/skeleton.h"
#include "kinrepair/subject/marker_layout.h"

namespace kinrepair {

struct LabTransform {
  double scale = 1.0;  // metres per skeleton unit, > 0
  Eigen::Matrix3d rotation = Eigen::Matrix3d::Identity();
  Eigen::Vector3d translation = Eigen::Vector3d::Zero();  // metres

  Eigen::Vector3d to_lab(const Eigen::Vector3d& p) const { return scale * (rotation * p) + translation; }
  Eigen::Vector3d to_skeleton(const Eigen::Vector3d& x) const {
    return rotation.transpose() * (x - translation) / scale;
  }
};

// The rotation of a Y-up skeleton space (ASF/BVH) into a Z-up lab, (x, y, z) -> (x, -z, y): a
// starting guess only. A take's real lab rotation also turns about the vertical (CMU 135_02: a
// further 90 degrees), so calibration estimates it from the data (calibrate/from_motion.h).
Eigen::Matrix3d y_up_to_z_up();

struct Subject {
  std::string name;
  Skeleton skeleton;
  MarkerLayout layout;
  LabTransform lab;
  // The marker RMS (metres) of the calibration that made this subject, on the take it was made from;
  // 0 when not recorded (hand-made or older files). The repair compares its own solve with it to tell
  // a subject that does not fit the take (docs/repair.md).
  double calibration_rms_m = 0.0;

  // Throws kinrepair::Error when the layout does not fit the skeleton (MarkerLayout::validate),
  // the scale is not finite and > 0, or the rotation is not a proper rotation (|R^T R - I| and
  // |det R - 1| within 1e-6), or the translation is not finite, or a value is outside the ranges
  // of subject_limits (find_subject_range_problem).
  void validate() const;
};

// The ranges every subject value must lie in, checked on load and before writing (docs/solve.md,
// "Validation"). Lengths are checked in metres in the lab (skeleton units x lab.scale): no body has a
// bone or a marker offset of metres, and a value beyond them is damage (a 1e308 in a file, a scale off
// by 1e6), which would otherwise rewrite the whole take.
namespace subject_limits {
inline constexpr double kMinLabScale = 1e-6;          // lab.scale, metres per skeleton unit
inline constexpr double kMaxLabScale = 1e3;
inline constexpr double kMaxMetresPerUnit = 1e3;      // skeleton.metres_per_unit (0 = unknown)
inline constexpr double kMaxBoneM = 3.0;              // |offset| of a joint other than the root, |end_site|
inline constexpr double kMaxMarkerOffsetM = 3.0;      // |offset| of a marker attachment
inline constexpr double kMaxLabDistanceM = 1000.0;    // |lab.translation|, |root offset|, translation limits
inline constexpr double kMaxAngleLimitRad = 12.566370614359172;  // |limit| of a rotation channel (4 pi)
inline constexpr double kMaxCalibrationRmsM = 1.0;    // calibration.marker_rms_m
}  // namespace subject_limits

// A subject value outside subject_limits: where it is in the subject file (a JSON pointer such as
// "/markers/3/attachments/0/offset") and the rule it breaks ("|offset| 5.6e+21 m (offset x lab.scale)
// must be <= 3 m").
struct SubjectProblem {
  std::string pointer;
  std::string rule;
};
// The first value of `subject` outside subject_limits, or nothing when all are inside.
std::optional<SubjectProblem> find_subject_range_problem(const Subject& subject);

// The text of a subject file (format above), pretty-printed, ending in a newline; doubles are written
// so that they read back bit-identical.
std::string subject_file_text(const Subject& subject);
// A subject from the text of a subject file. Throws FileError naming `path_for_messages` on JSON syntax
// errors (with the parser's byte offset), on numbers too large for a double, and as
// FileError(path_for_messages, ..., "<JSON pointer>: <what was expected>") for another format or
// version, missing fields, wrong types, non-finite numbers, unknown or duplicate joint names, parents
// that are not earlier joints, values outside subject_limits and what Subject::validate rejects.
Subject parse_subject(std::string_view text, const std::string& path_for_messages);
// read_file + parse_subject.
Subject read_subject(const std::filesystem::path& path);
// validate, then subject_file_text written atomically (write_file_atomically).
void write_subject(const std::filesystem::path& path, const Subject& subject);

}  // namespace kinrepair
