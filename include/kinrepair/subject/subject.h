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
//     "lab": { "scale": 0.0564, "rotation": [[...], [...], [...]], "translation": [x, y, z] } }
// Joints are listed parents first (their array order is the joint index); parents and attachment
// joints are named. Angles (limits) in radians; lengths in skeleton units except lab.translation.
#pragma once

#include <filesystem>
#include <string>

#include <Eigen/Core>
#include <nlohmann/json.hpp>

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

  // Throws kinrepair::Error when the layout does not fit the skeleton (MarkerLayout::validate),
  // the scale is not finite and > 0, or the rotation is not a proper rotation (|R^T R - I| and
  // |det R - 1| within 1e-6), or the translation is not finite.
  void validate() const;
};

// Serialisation (format above). to_json writes doubles so that they read back bit-identical.
nlohmann::json subject_to_json(const Subject& subject);
// Throws FileError(path_for_messages, ..., "<JSON pointer>: <what was expected>") for another
// format or version, missing fields, wrong types, non-finite numbers, unknown or duplicate joint
// names, parents that are not earlier joints, and what Subject::validate rejects.
Subject subject_from_json(const nlohmann::json& json, const std::string& path_for_messages);
// read_file + JSON parse (FileError on syntax errors, with the parser's byte offset) + from_json.
Subject read_subject(const std::filesystem::path& path);
// Pretty-printed JSON, written atomically (write_file_atomically).
void write_subject(const std::filesystem::path& path, const Subject& subject);

}  // namespace kinrepair
