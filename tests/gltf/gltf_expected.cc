// Test fixture of the glTF viewer tests: the joint positions a viewer must show, computed without the
// glTF writer (from the BVH written by the same run, or the AMC and ASF read directly), by the
// project's forward kinematics, placed in the lab by the subject and turned Y-up as glTF is.
//
//   gltf_expected OUT.json --frames 0,100,-1 (--bvh X.bvh (--bvh-unit M | --subject S.json [--skeleton-space 1]) |
//                                             --asf A.asf [--amc M.amc])
//
// OUT.json: {"frames": [...], "frame_time": s, "metres_per_unit": u, "joints": {"name": [[x, y, z] per
// frame]}}: in metres in glTF's Y-up world (u = 1). With --subject, the BVH's skeleton units placed in
// the lab by subject.lab; without, the file's skeleton space times --bvh-unit (Y-up already). With
// --skeleton-space, the BVH's own units and axes, as Blender's BVH importer places them (u = lab.scale).
#include <cstdio>
#include <exception>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>
#include <vector>

#include "kinrepair/core/file_io.h"
#include "kinrepair/io/asf_amc.h"
#include "kinrepair/io/bvh.h"
#include "kinrepair/skeleton/forward_kinematics.h"
#include "kinrepair/subject/subject.h"

using namespace kinrepair;

int main(int argc, char** argv) {
  try {
    if (argc < 2) throw std::runtime_error("usage: gltf_expected OUT.json --frames F,F (--bvh X --bvh-unit M [--subject S] | --asf A [--amc M])");
    std::string out = argv[1], frames_text, bvh_path, subject_path, asf_path, amc_path;
    double bvh_unit = 0.0;
    bool skeleton_space = false;
    for (int i = 2; i + 1 < argc; i += 2) {
      const std::string k = argv[i], v = argv[i + 1];
      if (k == "--frames") frames_text = v;
      else if (k == "--bvh") bvh_path = v;
      else if (k == "--bvh-unit") bvh_unit = std::stod(v);
      else if (k == "--subject") subject_path = v;
      else if (k == "--asf") asf_path = v;
      else if (k == "--amc") amc_path = v;
      else if (k == "--skeleton-space") skeleton_space = v == "1";
      else throw std::runtime_error("unknown option " + k);
    }
    Skeleton skeleton;
    Motion motion;
    LabTransform lab;  // skeleton units -> the lab, metres
    bool z_up = false;
    double metres_per_unit = 1.0;  // of the positions written
    if (!bvh_path.empty()) {
      BvhFile bvh = read_bvh(bvh_path);
      skeleton = bvh.skeleton;
      motion = bvh.motion;
      if (!subject_path.empty()) {
        lab = read_subject(subject_path).lab;
        z_up = true;
        if (skeleton_space) {
          metres_per_unit = lab.scale;
          lab = LabTransform{};
          z_up = false;
        }
      } else {
        if (!(bvh_unit > 0)) throw std::runtime_error("--bvh needs --bvh-unit or --subject");
        lab.scale = bvh_unit;
      }
    } else {
      const AsfSkeleton asf = read_asf(asf_path);
      skeleton = asf.skeleton;
      motion = amc_path.empty() ? Motion(1, skeleton.num_channels(), 1.0 / 120.0) : read_amc(amc_path, asf).motion;
      lab.scale = skeleton.metres_per_unit();
    }
    std::vector<int> frames;
    std::stringstream ss(frames_text);
    for (std::string item; std::getline(ss, item, ',');) {
      int f = std::stoi(item);
      if (f < 0) f += motion.num_frames;  // -1: the last frame
      if (f < 0 || f >= motion.num_frames) throw std::runtime_error("frame " + item + " is outside the motion");
      frames.push_back(f);
    }
    nlohmann::json result;
    result["frames"] = frames;
    result["frame_time"] = motion.frame_time;
    result["num_frames"] = motion.num_frames;
    result["metres_per_unit"] = metres_per_unit;
    nlohmann::json joints = nlohmann::json::object();
    std::vector<RigidTransform> g(static_cast<std::size_t>(skeleton.num_joints()));
    for (int f : frames) {
      forward_kinematics(skeleton, motion.frame(f), g.data());
      for (int j = 0; j < skeleton.num_joints(); ++j) {
        const Eigen::Vector3d p = lab.to_lab(g[j].translation);
        // A Z-up lab seen Y-up: (x, y, z) -> (x, z, -y).
        const Eigen::Vector3d w = z_up ? Eigen::Vector3d(p.x(), p.z(), -p.y()) : p;
        joints[skeleton.joint(j).name].push_back({w.x(), w.y(), w.z()});
      }
    }
    result["joints"] = std::move(joints);
    write_file_atomically(out, result.dump(1) + "\n");
    return 0;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "gltf_expected: %s\n", e.what());
    return 1;
  }
}
