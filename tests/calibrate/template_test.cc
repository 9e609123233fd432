// The built-in cmu41 template: loads, has the CMU marker set and skeleton, matches real takes' labels.
#include <gtest/gtest.h>

#include <algorithm>

#include "kinrepair/calibrate/inputs.h"
#include "kinrepair/calibrate/template.h"
#include "kinrepair/templates/builtin.h"
#include "test_support.h"

namespace kinrepair {
namespace {

bool have_cmu41() {
  const auto names = builtin_template_names();
  return std::find(names.begin(), names.end(), "cmu41") != names.end();
}

#define REQUIRE_CMU41()                                                                           \
  do {                                                                                            \
    if (!have_cmu41()) GTEST_SKIP() << "templates/cmu41.json is not built in (see templates/README.md)"; \
  } while (0)

TEST(Template, UnknownNameListsTheAvailableOnes) {
  try {
    load_template("no-such-set");
    FAIL() << "an unknown template must be an error";
  } catch (const Error& e) {
    const std::string msg = e.what();
    EXPECT_NE(msg.find("unknown template 'no-such-set'"), std::string::npos) << msg;
    for (const auto& n : builtin_template_names()) EXPECT_NE(msg.find(n), std::string::npos) << msg;
  }
}

TEST(Template, Cmu41HasTheCmuMarkerSetAndSkeleton) {
  REQUIRE_CMU41();
  const Subject s = load_template("cmu41");
  EXPECT_EQ(s.layout.num_markers(), 41);
  EXPECT_EQ(s.skeleton.num_joints(), 31);
  for (const auto& m : s.layout.markers) EXPECT_EQ(m.label.find(':'), std::string::npos) << m.label;
  EXPECT_GE(s.layout.find("LFHD"), 0);
  EXPECT_GE(s.skeleton.find_joint("lhumerus"), 0);
  // CMU: Y-up skeleton in a Z-up lab, ASF unit 0.0254 / 0.45 m to within 2%.
  EXPECT_GT((s.lab.rotation * Eigen::Vector3d::UnitY()).z(), 0.999);
  EXPECT_NEAR(s.lab.scale / (0.0254 / 0.45), 1.0, 0.02);
}

TEST(Template, Cmu41MatchesRealTakesWithPrefixes) {
  KINREPAIR_REQUIRE_DATA();
  REQUIRE_CMU41();
  const Subject s = load_template("cmu41");
  for (const char* take : {"takes/cmu-135_02/135_02.c3d", "takes/cmu-01_01/01_01.c3d",
                           "takes/hdm05-dg/HDM_dg_06-03_03_120.c3d"}) {
    const MarkerTake t = read_marker_take(testing::data_file(take));
    const MarkerMatch match = match_markers(s.layout, t);
    EXPECT_TRUE(match.missing.empty()) << take;
    for (int m = 0; m < s.layout.num_markers(); ++m)
      EXPECT_EQ(strip_subject_prefix(t.labels[match.take_column[m]]), s.layout.markers[m].label) << take;
  }
}

TEST(Template, TakeMissingMarkersIsListed) {
  REQUIRE_CMU41();
  const Subject s = load_template("cmu41");
  std::vector<std::string> labels;
  for (const auto& m : s.layout.markers)
    if (m.label != "LFHD" && m.label != "RKNE") labels.push_back("x:" + m.label);
  try {
    match_markers(s.layout, labels);
    FAIL() << "missing markers must be an error";
  } catch (const Error& e) {
    const std::string msg = e.what();
    EXPECT_NE(msg.find("LFHD"), std::string::npos) << msg;
    EXPECT_NE(msg.find("RKNE"), std::string::npos) << msg;
  }
}

}  // namespace
}  // namespace kinrepair
