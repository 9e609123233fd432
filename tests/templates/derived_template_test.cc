// The templates derived from cmu41 (templates/derived.h): the shipped JSON is what the code makes,
// and the placement rules hold at the rest pose.
#include <gtest/gtest.h>

#include <algorithm>
#include <set>

#include <nlohmann/json.hpp>

#include "kinrepair/calibrate/template.h"
#include "kinrepair/core/error.h"
#include "kinrepair/skeleton/forward_kinematics.h"
#include "kinrepair/subject/skinning.h"
#include "kinrepair/templates/builtin.h"
#include "kinrepair/templates/derived.h"
#include "subject/subject_json.h"

namespace kinrepair {
namespace {

// Rest-pose marker positions (skeleton space) by label.
struct RestMarkers {
  const Subject& s;
  std::vector<Eigen::Vector3d> p;
  explicit RestMarkers(const Subject& subject) : s(subject) {
    const std::vector<double> zero(static_cast<std::size_t>(s.skeleton.num_channels()), 0.0);
    std::vector<RigidTransform> g(static_cast<std::size_t>(s.skeleton.num_joints()));
    forward_kinematics(s.skeleton, zero.data(), g.data());
    p.resize(static_cast<std::size_t>(s.layout.num_markers()));
    skin_markers_skeleton(s, g.data(), p.data());
  }
  Eigen::Vector3d operator[](const std::string& label) const {
    const int m = s.layout.find(label);
    EXPECT_GE(m, 0) << label;
    return m < 0 ? Eigen::Vector3d::Zero() : p[static_cast<std::size_t>(m)];
  }
};

std::string joint_of(const Subject& s, const std::string& label) {
  const auto& m = s.layout.markers[static_cast<std::size_t>(s.layout.find(label))];
  return m.attachments.size() == 1 ? s.skeleton.joint(m.attachments[0].joint).name : "(blend)";
}

TEST(DerivedTemplate, ShippedFilesAreWhatTheCodeMakes) {
  const Subject cmu41 = load_template("cmu41");
  const auto builtin = builtin_template_names();
  for (const auto& name : derived_template_names()) {
    ASSERT_NE(std::find(builtin.begin(), builtin.end(), name), builtin.end()) << name << " is not built in";
    const nlohmann::json made = subject_to_json(derive_template(name, cmu41));
    const nlohmann::json shipped = nlohmann::json::parse(*builtin_template(name));
    EXPECT_EQ(made, shipped) << "templates/" << name
                             << ".json differs from derive_template: rerun the command in templates/README.md";
  }
}

TEST(DerivedTemplate, PigFullHasThePlugInGaitLabels) {
  const Subject s = load_template("pig-full");
  std::set<std::string> labels;
  for (const auto& m : s.layout.markers) labels.insert(m.label);
  const std::set<std::string> expected = {
      "LFHD", "RFHD", "LBHD", "RBHD", "C7",   "T10",  "CLAV", "STRN", "RBAK", "LSHO", "LUPA", "LELB", "LFRM", "LWRA",
      "LWRB", "LFIN", "RSHO", "RUPA", "RELB", "RFRM", "RWRA", "RWRB", "RFIN", "LASI", "RASI", "LPSI", "RPSI", "SACR",
      "LTHI", "LKNE", "LTIB", "LANK", "LHEE", "LTOE", "RTHI", "RKNE", "RTIB", "RANK", "RHEE", "RTOE"};
  EXPECT_EQ(labels, expected);
  EXPECT_EQ(s.skeleton.num_joints(), 31);
}

TEST(DerivedTemplate, PigFullPlacesItsOwnMarkersByTheRules) {
  const Subject cmu41 = load_template("cmu41");
  const Subject s = load_template("pig-full");
  const RestMarkers c(cmu41), p(s);
  for (const char* side : {"L", "R"}) {
    const std::string l(side);
    // Two thirds of the way from the knee marker down to the ankle marker, on the tibia.
    const Eigen::Vector3d expect = p[l + "KNE"] + (2.0 / 3.0) * (p[l + "ANK"] - p[l + "KNE"]);
    EXPECT_LT((p[l + "TIB"] - expect).norm(), 1e-9) << l << "TIB";
    EXPECT_EQ(joint_of(s, l + "TIB"), l == "L" ? "ltibia" : "rtibia");
    EXPECT_LT((p[l + "ASI"] - c[l + "FWT"]).norm(), 1e-9) << l << "ASI";
    EXPECT_LT((p[l + "PSI"] - c[l + "BWT"]).norm(), 1e-9) << l << "PSI";
    EXPECT_EQ(joint_of(s, l + "ASI"), "root");
    EXPECT_EQ(joint_of(s, l + "PSI"), "root");
  }
  EXPECT_LT((p["SACR"] - 0.5 * (p["LPSI"] + p["RPSI"])).norm(), 1e-9);
  EXPECT_LT((p["RBAK"] - c["RBAC"]).norm(), 1e-9);
  // Shared labels keep cmu41's attachments exactly.
  for (const char* label : {"LFHD", "C7", "LUPA", "RFRM", "LTHI", "RHEE"}) {
    const auto& a = s.layout.markers[static_cast<std::size_t>(s.layout.find(label))].attachments;
    const auto& b = cmu41.layout.markers[static_cast<std::size_t>(cmu41.layout.find(label))].attachments;
    ASSERT_EQ(a.size(), b.size()) << label;
    for (std::size_t k = 0; k < a.size(); ++k) {
      EXPECT_EQ(a[k].joint, b[k].joint) << label;
      EXPECT_EQ(a[k].offset, b[k].offset) << label;
    }
  }
}

TEST(DerivedTemplate, LowerBodySetsKeepOnlyTheLegs) {
  const Subject cmu41 = load_template("cmu41");
  for (const char* name : {"pig-lower", "cluster-lower"}) {
    const Subject s = load_template(name);
    EXPECT_EQ(s.skeleton.num_joints(), 11) << name;
    EXPECT_LT(s.skeleton.find_joint("lowerback"), 0) << name;
    EXPECT_GE(s.skeleton.find_joint("rtoes"), 0) << name;
    // Same rest geometry as cmu41 where both have the marker.
    const RestMarkers c(cmu41), p(s);
    if (s.layout.find("LKNE") >= 0) EXPECT_LT((p["LKNE"] - c["LKNE"]).norm(), 1e-9) << name;
  }
  EXPECT_EQ(load_template("pig-lower").layout.num_markers(), 17);
  EXPECT_EQ(load_template("cluster-lower").layout.num_markers(), 25);
}

TEST(DerivedTemplate, ClustersAreRigidRectanglesOutsideTheBone) {
  const Subject s = load_template("cluster-lower");
  const RestMarkers p(s);
  const double cm = 0.01 / s.lab.scale;  // skeleton units per centimetre
  for (const char* cluster : {"L_THIGH", "R_THIGH", "L_SHANK", "R_SHANK"}) {
    const std::string c(cluster);
    auto at = [&](int k) { return p[c + "_" + std::to_string(k)]; };
    EXPECT_NEAR((at(1) - at(2)).norm(), 6 * cm, 1e-9) << c;
    EXPECT_NEAR((at(1) - at(3)).norm(), 8 * cm, 1e-9) << c;
    EXPECT_NEAR((at(1) - at(4)).norm(), 10 * cm, 1e-9) << c;
    EXPECT_NEAR((at(2) - at(3)).norm(), 10 * cm, 1e-9) << c;
    const std::string joint = joint_of(s, c + "_1");
    for (int k = 2; k <= 4; ++k) EXPECT_EQ(joint_of(s, c + "_" + std::to_string(k)), joint) << c;
  }
  // Thigh plates: centred halfway down the femur, 1 cm further from its axis than cmu41's thigh marker,
  // on the same (lateral) side.
  const Subject cmu41 = load_template("cmu41");
  const RestMarkers c(cmu41);
  const std::vector<double> zero(static_cast<std::size_t>(cmu41.skeleton.num_channels()), 0.0);
  std::vector<RigidTransform> g(static_cast<std::size_t>(cmu41.skeleton.num_joints()));
  forward_kinematics(cmu41.skeleton, zero.data(), g.data());
  for (const char* side : {"L", "R"}) {
    const std::string l(side);
    const Eigen::Vector3d hip = g[cmu41.skeleton.find_joint(l == "L" ? "lfemur" : "rfemur")].translation;
    const Eigen::Vector3d knee = g[cmu41.skeleton.find_joint(l == "L" ? "ltibia" : "rtibia")].translation;
    const Eigen::Vector3d d = (knee - hip).normalized();
    auto off_axis = [&](const Eigen::Vector3d& x) {
      Eigen::Vector3d v = x - hip;
      return Eigen::Vector3d(v - v.dot(d) * d);
    };
    Eigen::Vector3d centre = Eigen::Vector3d::Zero();
    for (int k = 1; k <= 4; ++k) centre += 0.25 * p[l + "_THIGH_" + std::to_string(k)];
    EXPECT_NEAR((centre - hip).dot(d), 0.5 * (knee - hip).norm(), 1e-9) << l;
    EXPECT_NEAR(off_axis(centre).norm(), off_axis(c[l + "THI"]).norm() + cm, 1e-9) << l;
    EXPECT_GT(off_axis(centre).normalized().dot(off_axis(c[l + "THI"]).normalized()), 0.999) << l;
  }
}

TEST(DerivedTemplate, BadNamesAndBasesAreErrors) {
  const Subject cmu41 = load_template("cmu41");
  EXPECT_THROW(derive_template("pig-upper", cmu41), Error);
  Subject broken = cmu41;
  broken.layout.markers.erase(broken.layout.markers.begin() + broken.layout.find("LKNE"));
  try {
    derive_template("pig-full", broken);
    FAIL() << "a base without LKNE must be an error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("LKNE"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace kinrepair
