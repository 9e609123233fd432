// Point roles: the label rules, classification of made and real files, marker-only takes written back.
#include "kinrepair/io/point_roles.h"

#include <gtest/gtest.h>

#include <set>

#include "kinrepair/calibrate/inputs.h"
#include "kinrepair/core/error.h"
#include "kinrepair/io/c3d.h"
#include "test_support.h"

namespace kinrepair {
namespace {

using testing::data_file;

TEST(PointRoles, Names) {
  EXPECT_EQ(point_role_name(PointRole::kMarker), "marker");
  EXPECT_EQ(point_role_name(PointRole::kModelOutput), "model-output");
  EXPECT_EQ(point_role_name(PointRole::kUnlabelled), "unlabelled");
  EXPECT_EQ(point_role_name(PointRole::kNeverValid), "never-valid");
}

TEST(PointRoles, UnlabelledLabels) {
  for (const char* l : {"", "   ", "*", "*12", "Matt:*3", "#", "--", "Unlabeled 4", "unlabelled 12", "UNLABELED"})
    EXPECT_TRUE(is_unlabelled_label(l)) << "'" << l << "'";
  for (const char* l : {"LFHD", "P1", "*12a", "Unlabeled marker", "C7", "Matt:LASI", "R_ASIS"})
    EXPECT_FALSE(is_unlabelled_label(l)) << "'" << l << "'";
}

TEST(PointRoles, ComputedPointLabels) {
  for (const char* l : {"LFEO", "RTIP", "PELA", "TRXL", "HEDO", "Matt:LTOO", "rfep", "LHNP", "RCLA", "CentreOfMass",
                        "CentreOfMassFloor", "LeftHipCenter", "Matt:RightHipCenterScore"})
    EXPECT_TRUE(is_computed_point_label(l)) << l;
  // The Plug-in Gait, CMU and HDM05 markers whose names come closest: segment letters, other last letter.
  for (const char* l : {"LTIB", "RTOE", "LTOE", "LFHD", "PELV", "LFEM", "RFIN", "LHEE", "RCLAV", "C7", "STRN", "LKNE",
                        "LFWT", "RBWT", "LTHI", "RSHN", "LFRM", "Matt:LTIB"})
    EXPECT_FALSE(is_computed_point_label(l)) << l;
}

// A made file: five points, two model lists (ANGLES and one named only by TYPE_GROUPS).
c3d::C3dFile made_file() {
  MarkerTake t(4, 6);
  t.labels = {"LFHD", "LHipAngles", "*3", "RFHD", "Custom1", "LFEO"};
  t.rate = 100;
  t.source_units = "mm";
  for (int f = 0; f < 4; ++f)
    for (int m = 0; m < 6; ++m)
      if (m != 3) t.set(f, m, Eigen::Vector3d(0.001 * (f + 1), 0.002 * (m + 1), 0.5));
  t.set_valid(2, 1, false);  // a gap in the angles
  c3d::C3dFile file = c3d::from_marker_take(t);
  file.set_parameter("POINT", c3d::Parameter::chars("ANGLES", std::vector<std::string>{"LHipAngles", "RHipAngles"}));
  file.set_parameter("POINT", c3d::Parameter::chars("MYLIST", std::vector<std::string>{"Custom1"}));
  file.set_parameter("POINT", c3d::Parameter::chars("TYPE_GROUPS", std::vector<std::string>{"MYLIST", "MYTYPE"}));
  return file;
}

TEST(PointRoles, ClassifiesEveryPointOfAFile) {
  const c3d::C3dFile file = made_file();
  const std::vector<PointRole> roles = classify_points(file);
  using R = PointRole;
  EXPECT_EQ(roles, (std::vector<R>{R::kMarker, R::kModelOutput, R::kUnlabelled, R::kNeverValid, R::kModelOutput,
                                   R::kModelOutput}));
  EXPECT_EQ(count_roles(roles), (std::array<int, kNumPointRoles>{1, 3, 1, 1}));
  EXPECT_EQ(marker_points(roles), (std::vector<int>{0}));
  // Without TYPE_GROUPS, the parameter it named is no model list.
  c3d::C3dFile plain = file;
  auto& params = plain.find_group("POINT")->parameters;
  std::erase_if(params, [](const c3d::Parameter& p) { return p.name == "TYPE_GROUPS"; });
  EXPECT_EQ(classify_points(plain)[4], R::kMarker);
  // An empty label is unlabelled although the take names it P<n>.
  c3d::C3dFile unnamed = file;
  unnamed.set_parameter("POINT", c3d::Parameter::chars("LABELS", std::vector<std::string>{"LFHD", "LHipAngles", "*3",
                                                                                           "RFHD", "Custom1", " "}));
  EXPECT_EQ(c3d::to_marker_take(unnamed).labels[5], "P6");
  EXPECT_EQ(classify_points(unnamed)[5], R::kUnlabelled);
}

TEST(PointRoles, TrcTakesAreMarkersUnlessUnlabelledOrNeverValid) {
  MarkerTake t(3, 4);
  t.labels = {"LFHD", "*1", "RFHD", "LHipAngles"};
  for (int f = 0; f < 3; ++f) t.set(f, 0, Eigen::Vector3d(1, 2, 3)), t.set(f, 1, Eigen::Vector3d(1, 2, 3));
  t.set(1, 3, Eigen::Vector3d(1, 2, 3));
  using R = PointRole;
  EXPECT_EQ(classify_points(t), (std::vector<R>{R::kMarker, R::kUnlabelled, R::kNeverValid, R::kMarker}));
  const MarkerTake m = marker_columns(t);
  EXPECT_EQ(m.labels, (std::vector<std::string>{"LFHD", "LHipAngles"}));
  EXPECT_EQ(m.source_points, (std::vector<int>{0, 3}));
  EXPECT_TRUE(m.valid(1, 1));
  EXPECT_FALSE(m.valid(0, 1));
}

TEST(PointRoles, MarkerOnlyTakeWritesBackOnlyItsPoints) {
  c3d::C3dFile file = made_file();
  // Bytes a rewrite of every point would not keep: coordinates on a missing sample of the angles.
  file.points.position(2, 1)[0] = 123.25f;
  const c3d::C3dFile before = file;
  c3d::TakeOptions options;
  options.markers_only = true;
  MarkerTake take = c3d::to_marker_take(file, options);
  ASSERT_EQ(take.num_markers(), 1);
  EXPECT_EQ(take.labels[0], "LFHD");
  EXPECT_EQ(take.source_points, (std::vector<int>{0}));
  take.set(1, 0, Eigen::Vector3d(0.25, 0.5, 0.75));
  take.set_valid(3, 0, false);
  c3d::replace_points(file, take, options);
  EXPECT_FLOAT_EQ(file.points.position(1, 0)[0], 250.0f);
  EXPECT_FLOAT_EQ(file.points.position(1, 0)[2], 750.0f);
  EXPECT_FALSE(file.points.valid(3, 0));
  for (int f = 0; f < 4; ++f) {
    for (int p = 1; p < 6; ++p) {
      const std::size_t i = file.points.index(f, p);
      for (int k = 0; k < 3; ++k) EXPECT_EQ(file.points.xyz[3 * i + k], before.points.xyz[3 * i + k]) << f << " " << p;
      EXPECT_EQ(file.points.residual[i], before.points.residual[i]);
      EXPECT_EQ(file.points.cameras[i], before.points.cameras[i]);
    }
  }
  EXPECT_EQ(file.points.position(2, 1)[0], 123.25f);
  // A take whose columns name other points than the file's is refused.
  MarkerTake wrong = take;
  wrong.source_points = {2};
  EXPECT_THROW(c3d::replace_points(file, wrong), Error);
  wrong.source_points = {9};
  EXPECT_THROW(c3d::replace_points(file, wrong), Error);
  std::vector<std::uint8_t> filled(4 * 6, 0);  // sized for the file, not the take
  EXPECT_THROW(c3d::replace_points(file, take, options, &filled), Error);
}

TEST(PointRoles, SelectAndPutColumns) {
  MarkerTake t(2, 3);
  t.labels = {"A", "B", "C"};
  t.set(0, 2, Eigen::Vector3d(1, 2, 3));
  MarkerTake part = select_columns(t, {2, 0});
  EXPECT_EQ(part.labels, (std::vector<std::string>{"C", "A"}));
  EXPECT_EQ(part.source_points, (std::vector<int>{2, 0}));
  EXPECT_TRUE(part.valid(0, 0));
  // A selection of a selection still names the original points.
  EXPECT_EQ(select_columns(part, {1}).source_points, (std::vector<int>{0}));
  part.set(1, 1, Eigen::Vector3d(4, 5, 6));
  put_columns(t, part);
  EXPECT_TRUE(t.valid(1, 0));
  EXPECT_EQ(t.position(1, 0), Eigen::Vector3d(4, 5, 6));
  EXPECT_FALSE(t.valid(1, 1));
  EXPECT_THROW(select_columns(t, {0, 0}), Error);
  EXPECT_THROW(select_columns(t, {3}), Error);
  part.labels[0] = "X";
  EXPECT_THROW(put_columns(t, part), Error);
}

// The Plug-in Gait full-body marker set (Vicon's manual), as this file's markers.
const std::set<std::string> kPigMarkers = {
    "LFHD", "RFHD", "LBHD", "RBHD", "C7",   "T10",  "CLAV", "STRN", "RBAK", "LSHO", "LELB", "LWRA",
    "LWRB", "LFIN", "RSHO", "RELB", "RWRA", "RWRB", "RFIN", "LASI", "RASI", "LPSI", "RPSI", "LTHI",
    "LKNE", "LTIB", "LANK", "LHEE", "LTOE", "RTHI", "RKNE", "RTIB", "RANK", "RHEE", "RTOE"};

TEST(PointRoles, PlugInGaitTakeHas35MarkersAndEverythingElseIsModelOutput) {
  KINREPAIR_REQUIRE_DATA();
  const c3d::C3dFile file = c3d::read(data_file("c3d/btk/PiG/PiG_Motion-FlatFoot-Full.c3d"));
  const std::vector<std::string> labels = file.point_labels();
  ASSERT_EQ(labels.size(), 193u);
  const std::vector<PointRole> roles = classify_points(file);
  std::set<std::string> listed;
  for (const char* list : {"ANGLES", "FORCES", "MOMENTS", "POWERS"})
    for (const std::string& s : file.find("POINT", list)->strings()) listed.insert(s);
  EXPECT_EQ(listed.size(), 80u);  // 26 + 20 + 18 + 16
  for (std::size_t k = 0; k < labels.size(); ++k) {
    const bool marker = kPigMarkers.count(labels[k]) > 0;
    EXPECT_EQ(roles[k], marker ? PointRole::kMarker : PointRole::kModelOutput) << labels[k];
    if (listed.count(labels[k])) EXPECT_EQ(roles[k], PointRole::kModelOutput) << labels[k];
  }
  EXPECT_EQ(count_roles(roles), (std::array<int, kNumPointRoles>{35, 158, 0, 0}));
  const MarkerTake take = read_marker_take(data_file("c3d/btk/PiG/PiG_Motion-FlatFoot-Full.c3d"), TakePoints::kMarkers);
  EXPECT_EQ(take.num_markers(), 35);
  EXPECT_EQ(take.labels.back(), "LFHD");
  EXPECT_EQ(take.source_points.back(), 110);
}

TEST(PointRoles, UnlabelledTrajectoriesOfARealTake) {
  KINREPAIR_REQUIRE_DATA();
  // Nexus names unlabelled trajectories "*<n>": this one holds 24 of them (*17 ... *40).
  const c3d::C3dFile file = c3d::read(data_file("c3d/btk/others/parameterOverflow.c3d"));
  const std::vector<std::string> labels = file.point_labels();
  const std::vector<PointRole> roles = classify_points(file);
  int stars = 0;
  for (std::size_t k = 0; k < labels.size(); ++k) {
    if (!labels[k].empty() && labels[k][0] == '*') {
      ++stars;
      EXPECT_EQ(roles[k], PointRole::kUnlabelled) << labels[k];
    }
  }
  EXPECT_EQ(stars, 24);
  EXPECT_EQ(count_roles(roles)[static_cast<int>(PointRole::kUnlabelled)], stars + 1);  // and a "#"
}

}  // namespace
}  // namespace kinrepair
