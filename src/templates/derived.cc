// Templates derived from cmu41 by placement rules (see templates/derived.h).
#include "kinrepair/templates/derived.h"

#include <algorithm>
#include <map>

#include <Eigen/Geometry>
#include <fmt/format.h>
#include <fmt/ranges.h>

#include "kinrepair/core/error.h"
#include "kinrepair/skeleton/forward_kinematics.h"
#include "kinrepair/subject/skinning.h"

namespace kinrepair {
namespace {

// cmu41's rest pose: joint transforms and marker positions (skeleton space).
struct Rest {
  const Subject& base;
  std::string set;
  std::vector<RigidTransform> globals;
  std::vector<Eigen::Vector3d> markers;

  Rest(const Subject& s, std::string_view set_name) : base(s), set(set_name) {
    const std::vector<double> zero(static_cast<std::size_t>(s.skeleton.num_channels()), 0.0);
    globals.resize(static_cast<std::size_t>(s.skeleton.num_joints()));
    forward_kinematics(s.skeleton, zero.data(), globals.data());
    markers.resize(static_cast<std::size_t>(s.layout.num_markers()));
    skin_markers_skeleton(s, globals.data(), markers.data());
  }
  int joint(const char* name) const {
    const int j = base.skeleton.find_joint(name);
    if (j < 0) throw Error(fmt::format("template {}: the base subject has no joint '{}'", set, name));
    return j;
  }
  int marker_index(const std::string& label) const {
    const int m = base.layout.find(label);
    if (m < 0) throw Error(fmt::format("template {}: the base subject has no marker '{}'", set, label));
    return m;
  }
  Eigen::Vector3d marker(const std::string& label) const { return markers[static_cast<std::size_t>(marker_index(label))]; }
  Eigen::Vector3d origin(const char* name) const { return globals[static_cast<std::size_t>(joint(name))].translation; }
  // A marker at rest point p, rigidly on joint `name`.
  LayoutMarker placed(std::string label, const char* name, const Eigen::Vector3d& p) const {
    const int j = joint(name);
    MarkerAttachment a;
    a.joint = j;
    a.offset = globals[static_cast<std::size_t>(j)].inverse().apply(p);
    return {std::move(label), {a}};
  }
  LayoutMarker shared(const std::string& label) const { return base.layout.markers[static_cast<std::size_t>(marker_index(label))]; }
};

// The pelvis markers of Plug-in Gait, at the CMU waist markers' rest positions.
void add_pelvis(const Rest& r, std::vector<LayoutMarker>& out, bool with_psis) {
  out.push_back(r.placed("LASI", "root", r.marker("LFWT")));
  out.push_back(r.placed("RASI", "root", r.marker("RFWT")));
  if (with_psis) {
    out.push_back(r.placed("LPSI", "root", r.marker("LBWT")));
    out.push_back(r.placed("RPSI", "root", r.marker("RBWT")));
  }
  out.push_back(r.placed("SACR", "root", 0.5 * (r.marker("LBWT") + r.marker("RBWT"))));
}

// LTIB/RTIB: two thirds of the way from the knee marker to the ankle marker.
LayoutMarker tibia_marker(const Rest& r, char side) {
  const std::string s(1, side);
  const Eigen::Vector3d knee = r.marker(s + "KNE"), ankle = r.marker(s + "ANK");
  return r.placed(s + "TIB", side == 'L' ? "ltibia" : "rtibia", knee + (2.0 / 3.0) * (ankle - knee));
}

std::vector<LayoutMarker> pig_full_markers(const Rest& r) {
  std::vector<LayoutMarker> out;
  for (const char* l : {"LFHD", "RFHD", "LBHD", "RBHD", "C7", "T10", "CLAV", "STRN"}) out.push_back(r.shared(l));
  {
    // RBAK: the scapula landmark cmu41 calls RBAC, on the same joint(s).
    LayoutMarker m = r.shared("RBAC");
    m.label = "RBAK";
    out.push_back(std::move(m));
  }
  for (const char* side : {"L", "R"})
    for (const char* l : {"SHO", "UPA", "ELB", "FRM", "WRA", "WRB", "FIN"}) out.push_back(r.shared(std::string(side) + l));
  add_pelvis(r, out, true);
  for (char side : {'L', 'R'}) {
    const std::string s(1, side);
    out.push_back(r.shared(s + "THI"));
    out.push_back(r.shared(s + "KNE"));
    out.push_back(tibia_marker(r, side));
    for (const char* l : {"ANK", "HEE", "TOE"}) out.push_back(r.shared(s + l));
  }
  return out;
}

std::vector<LayoutMarker> pig_lower_markers(const Rest& r) {
  std::vector<LayoutMarker> out;
  add_pelvis(r, out, true);
  for (char side : {'L', 'R'}) {
    const std::string s(1, side);
    out.push_back(r.shared(s + "THI"));
    out.push_back(r.shared(s + "KNE"));
    out.push_back(tibia_marker(r, side));
    for (const char* l : {"ANK", "HEE", "TOE"}) out.push_back(r.shared(s + l));
  }
  return out;
}

// A flat 4-marker cluster on the bone from joint `proximal` to joint `distal`, centred halfway, facing
// the lateral direction of `lateral_point` at its distance from the bone plus a 1 cm standoff.
void add_cluster(const Rest& r, std::vector<LayoutMarker>& out, const std::string& prefix, const char* proximal,
                 const char* distal, const Eigen::Vector3d& lateral_point) {
  const double units_per_m = 1.0 / r.base.lab.scale;
  const Eigen::Vector3d p0 = r.origin(proximal), p1 = r.origin(distal);
  const Eigen::Vector3d d = (p1 - p0).normalized();
  const Eigen::Vector3d mid = 0.5 * (p0 + p1);
  Eigen::Vector3d u = lateral_point - mid;
  u -= u.dot(d) * d;
  const double radius = u.norm();
  if (!(radius > 1e-9)) throw Error(fmt::format("template {}: {} has no lateral direction", r.set, prefix));
  u /= radius;
  // The in-plane direction pointing forwards (+Z in a CMU skeleton's rest pose): markers 1 and 3.
  Eigen::Vector3d w = d.cross(u).normalized();
  if (w.z() < 0) w = -w;
  const Eigen::Vector3d centre = mid + (radius + 0.01 * units_per_m) * u;
  const double a = 0.04 * units_per_m, b = 0.03 * units_per_m;
  const Eigen::Vector3d corners[4] = {centre - a * d + b * w, centre - a * d - b * w, centre + a * d + b * w,
                                      centre + a * d - b * w};
  for (int k = 0; k < 4; ++k) out.push_back(r.placed(fmt::format("{}_{}", prefix, k + 1), proximal, corners[k]));
}

std::vector<LayoutMarker> cluster_lower_markers(const Rest& r) {
  std::vector<LayoutMarker> out;
  // Qualisys hybrid order: pelvis, thigh clusters, shank clusters, feet (right side first).
  out.push_back(r.placed("R_ASIS", "root", r.marker("RFWT")));
  out.push_back(r.placed("L_ASIS", "root", r.marker("LFWT")));
  out.push_back(r.placed("SACRUM", "root", 0.5 * (r.marker("LBWT") + r.marker("RBWT"))));
  for (char side : {'R', 'L'})
    add_cluster(r, out, std::string(1, side) + "_THIGH", side == 'L' ? "lfemur" : "rfemur",
                side == 'L' ? "ltibia" : "rtibia", r.marker(std::string(1, side) + "THI"));
  for (char side : {'R', 'L'}) {
    const std::string s(1, side);
    add_cluster(r, out, s + "_SHANK", side == 'L' ? "ltibia" : "rtibia", side == 'L' ? "lfoot" : "rfoot",
                0.5 * (r.marker(s + "KNE") + r.marker(s + "ANK")));
  }
  for (char side : {'R', 'L'}) {
    const std::string s(1, side);
    const char* foot = side == 'L' ? "lfoot" : "rfoot";
    const Eigen::Vector3d toe = r.marker(s + "TOE"), mt5 = r.marker(s + "MT5");
    out.push_back(r.placed(s + "_HEEL", foot, r.marker(s + "HEE")));
    out.push_back(r.placed(s + "_MT_1", foot, toe + 0.5 * (toe - mt5)));
    out.push_back(r.placed(s + "_MT_5", foot, mt5));
  }
  return out;
}

// The base skeleton cut to the lower body; attachments re-indexed.
Subject lower_body(const Rest& r, std::vector<LayoutMarker> markers) {
  const std::vector<std::string> keep = {"root",  "lhipjoint", "lfemur", "ltibia", "lfoot", "ltoes",
                                         "rhipjoint", "rfemur", "rtibia", "rfoot", "rtoes"};
  std::vector<int> new_index(static_cast<std::size_t>(r.base.skeleton.num_joints()), -1);
  std::vector<Joint> joints;
  for (int j = 0; j < r.base.skeleton.num_joints(); ++j) {
    const Joint& jt = r.base.skeleton.joint(j);
    const bool kept = std::find(keep.begin(), keep.end(), jt.name) != keep.end();
    if (!kept) continue;
    if (j > 0 && (jt.parent < 0 || new_index[static_cast<std::size_t>(jt.parent)] < 0))
      throw Error(fmt::format("template {}: joint '{}' of the lower body hangs off a removed joint", r.set, jt.name));
    Joint copy = jt;
    copy.parent = j == 0 ? -1 : new_index[static_cast<std::size_t>(jt.parent)];
    new_index[static_cast<std::size_t>(j)] = static_cast<int>(joints.size());
    joints.push_back(std::move(copy));
  }
  for (auto& m : markers)
    for (auto& a : m.attachments) {
      const int j = new_index[static_cast<std::size_t>(a.joint)];
      if (j < 0)
        throw Error(fmt::format("template {}: marker {} rides on joint '{}', which the lower body lacks", r.set,
                                m.label, r.base.skeleton.joint(a.joint).name));
      a.joint = j;
    }
  Subject s;
  s.skeleton = Skeleton(std::move(joints), r.base.skeleton.metres_per_unit());
  s.layout.markers = std::move(markers);
  s.lab = r.base.lab;
  return s;
}

}  // namespace

std::vector<std::string> derived_template_names() { return {"cluster-lower", "pig-full", "pig-lower"}; }

Subject derive_template(std::string_view name, const Subject& cmu41) {
  const Rest r(cmu41, name);
  Subject s;
  if (name == "pig-full") {
    s = cmu41;
    s.layout.markers = pig_full_markers(r);
  } else if (name == "pig-lower") {
    s = lower_body(r, pig_lower_markers(r));
  } else if (name == "cluster-lower") {
    s = lower_body(r, cluster_lower_markers(r));
  } else {
    const auto names = derived_template_names();
    throw Error(fmt::format("unknown derived template '{}' (known: {})", name, fmt::join(names, ", ")));
  }
  s.name = std::string(name);
  s.validate();
  return s;
}

}  // namespace kinrepair
