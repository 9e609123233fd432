#include "kinrepair/subject/subject.h"

#include <fstream>

#include <gtest/gtest.h>

#include "kinrepair/core/error.h"
#include "kinrepair/core/marker_take.h"
#include "kinrepair/skeleton/euler.h"
#include "test_support.h"
#include "subject/subject_json.h"

namespace kinrepair {
namespace {

using nlohmann::json;

// A small skeleton with everything the format must carry: pre/post rotations, limits (finite and
// one-sided), end sites, a unit factor.
Subject make_subject() {
  std::vector<Joint> joints(3);
  joints[0].name = "root";
  joints[0].offset = {0.1, 0.2, 0.3};
  joints[0].channels = {Dof::kTx, Dof::kTy, Dof::kTz, Dof::kRz, Dof::kRy, Dof::kRx};
  joints[1].name = "spine";
  joints[1].parent = 0;
  joints[1].offset = {0.0, 1.0 / 3.0, 0.0};
  joints[1].pre_rotation = axis_rotation(Axis::kZ, 0.3);
  joints[1].post_rotation = joints[1].pre_rotation.transpose();
  joints[1].channels = {Dof::kRx, Dof::kRz};
  joints[1].limits = {{-0.5, 0.25}, {-std::numeric_limits<double>::infinity(), 1.0}};
  joints[2].name = "head";
  joints[2].parent = 1;
  joints[2].offset = {0.0, 2.0, 0.0};
  joints[2].end_site = Eigen::Vector3d(0.0, 0.7, 0.1);
  Subject s;
  s.name = "test";
  s.skeleton = Skeleton(joints, 0.0254);
  s.layout.markers = {{"HEAD", {{2, 1.0, {0.0, 0.5, 0.1}}}},
                      {"BACK", {{1, 0.25, {0.1, 0.2, -0.3}}, {2, 0.75, {-0.1, 0.0, 0.2}}}}};
  s.lab.scale = 0.0254;
  s.lab.rotation = y_up_to_z_up();
  s.lab.translation = {1.5, -2.0, 0.01};
  return s;
}

// Expects from_json to throw a FileError whose message contains every fragment.
void expect_rejected(const json& j, const std::vector<std::string>& fragments) {
  try {
    subject_from_json(j, "subj.json");
    FAIL() << "accepted: " << j.dump();
  } catch (const FileError& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find("subj.json"), std::string::npos) << what;
    for (const auto& f : fragments) EXPECT_NE(what.find(f), std::string::npos) << "'" << f << "' not in: " << what;
  }
}

TEST(SubjectJson, RoundTripIsExact) {
  const Subject s = make_subject();
  const json j = subject_to_json(s);
  EXPECT_EQ(j["format"], "kinrepair-subject");
  EXPECT_EQ(j["version"], 1);
  // Through text, as in a file.
  const Subject r = subject_from_json(json::parse(j.dump(2)), "mem");
  EXPECT_EQ(r.name, "test");
  ASSERT_EQ(r.skeleton.num_joints(), 3);
  EXPECT_EQ(r.skeleton.metres_per_unit(), 0.0254);
  for (int k = 0; k < 3; ++k) {
    const Joint& a = s.skeleton.joint(k);
    const Joint& b = r.skeleton.joint(k);
    EXPECT_EQ(a.name, b.name);
    EXPECT_EQ(a.parent, b.parent);
    EXPECT_EQ(a.offset, b.offset);  // bit-identical, 1/3 included
    EXPECT_EQ(a.pre_rotation, b.pre_rotation);
    EXPECT_EQ(a.post_rotation, b.post_rotation);
    EXPECT_EQ(a.channels, b.channels);
    ASSERT_EQ(a.limits.size(), b.limits.size());
    for (std::size_t c = 0; c < a.limits.size(); ++c) {
      EXPECT_EQ(a.limits[c].lo, b.limits[c].lo);
      EXPECT_EQ(a.limits[c].hi, b.limits[c].hi);
    }
    EXPECT_EQ(a.end_site.has_value(), b.end_site.has_value());
    if (a.end_site) EXPECT_EQ(*a.end_site, *b.end_site);
  }
  EXPECT_TRUE(std::isinf(r.skeleton.joint(1).limits[1].lo));
  ASSERT_EQ(r.layout.num_markers(), 2);
  EXPECT_EQ(r.layout.markers[1].label, "BACK");
  ASSERT_EQ(r.layout.markers[1].attachments.size(), 2u);
  EXPECT_EQ(r.layout.markers[1].attachments[1].joint, 2);
  EXPECT_EQ(r.layout.markers[1].attachments[1].weight, 0.75);
  EXPECT_EQ(r.layout.markers[1].attachments[0].offset, Eigen::Vector3d(0.1, 0.2, -0.3));
  EXPECT_EQ(r.lab.scale, s.lab.scale);
  EXPECT_EQ(r.lab.rotation, s.lab.rotation);
  EXPECT_EQ(r.lab.translation, s.lab.translation);
  // And the JSON of the copy is the same document.
  EXPECT_EQ(subject_to_json(r), j);
}

TEST(SubjectJson, FileRoundTripAndSyntaxError) {
  testing::TempDir dir;
  const Subject s = make_subject();
  write_subject(dir / "s.json", s);
  EXPECT_EQ(subject_to_json(read_subject(dir / "s.json")), subject_to_json(s));
  std::ofstream(dir / "bad.json") << "{\"format\": \"kinrepair-subject\",\n \"version\": 1,, }";
  try {
    read_subject(dir / "bad.json");
    FAIL();
  } catch (const FileError& e) {
    EXPECT_NE(std::string(e.what()).find("bad.json"), std::string::npos);
    EXPECT_EQ(e.where().kind, FileLocation::Kind::kByte);
    EXPECT_NE(e.message().find("invalid JSON"), std::string::npos);
  }
  EXPECT_THROW(read_subject(dir / "absent.json"), FileError);
}

TEST(SubjectJson, RejectsOtherFormatsAndVersions) {
  json j = subject_to_json(make_subject());
  json k = j;
  k["format"] = "kinrepair-take";
  expect_rejected(k, {"/format", "kinrepair-subject"});
  k = j;
  k["version"] = 2;
  expect_rejected(k, {"/version", "unsupported version 2"});
  k = j;
  k.erase("version");
  expect_rejected(k, {"missing field \"version\""});
  expect_rejected(json::array(), {"expected a JSON object"});
}

TEST(SubjectJson, RejectsMissingFieldsAndBadNumbers) {
  const json j = subject_to_json(make_subject());
  json k = j;
  k["skeleton"]["joints"][1].erase("offset");
  expect_rejected(k, {"/skeleton/joints/1", "missing field \"offset\""});
  k = j;
  k["skeleton"]["joints"][1]["offset"][2] = "0.5";
  expect_rejected(k, {"/skeleton/joints/1/offset/2", "expected a number"});
  k = j;
  k["skeleton"]["joints"][2]["offset"] = json::array({1, 2});
  expect_rejected(k, {"/skeleton/joints/2/offset", "3 numbers"});
  k = j;
  k["markers"][0]["attachments"][0]["offset"][0] = 1e308 * 10;  // inf: not JSON, but reachable in memory
  expect_rejected(k, {"/markers/0/attachments/0/offset/0", "finite"});
  k = j;
  k["lab"]["scale"] = -1.0;
  expect_rejected(k, {"/lab/scale", "> 0"});
  k = j;
  k["lab"]["rotation"][0][0] = 2.0;
  expect_rejected(k, {"/lab/rotation", "rotation matrix"});
  k = j;
  k["skeleton"]["joints"][1]["channels"][0] = "rw";
  expect_rejected(k, {"/skeleton/joints/1/channels/0", "unknown channel \"rw\""});
  k = j;
  k["skeleton"]["joints"][1]["limits"] = json::array({json::array({0.0, 1.0})});
  expect_rejected(k, {"/skeleton/joints/1/limits", "1 limits for 2 channels"});
  k = j;
  k["skeleton"]["joints"][1]["limits"][0] = json::array({1.0, 0.0});
  expect_rejected(k, {"/skeleton/joints/1/limits/0", "above upper limit"});
  k = j;
  k["markers"][1]["attachments"][0]["weight"] = 0.5;
  expect_rejected(k, {"/markers/1/attachments", "weights sum to 1.25"});
  k = j;
  k.erase("lab");
  expect_rejected(k, {"missing field \"lab\""});
}

TEST(SubjectJson, RejectsUnknownAndDuplicateJoints) {
  const json j = subject_to_json(make_subject());
  json k = j;
  k["markers"][0]["attachments"][0]["joint"] = "neck";
  expect_rejected(k, {"/markers/0/attachments/0/joint", "unknown joint \"neck\""});
  k = j;
  k["skeleton"]["joints"][1]["parent"] = "head";  // listed after spine
  expect_rejected(k, {"/skeleton/joints/1/parent", "unknown joint \"head\""});
  k = j;
  k["skeleton"]["joints"][2]["name"] = "spine";
  expect_rejected(k, {"/skeleton/joints/2/name", "duplicate joint name"});
  k = j;
  k["skeleton"]["joints"][1]["parent"] = nullptr;
  expect_rejected(k, {"/skeleton/joints/1/parent", "only the first joint"});
  k = j;
  k["markers"][1]["label"] = "HEAD";
  expect_rejected(k, {"/markers/1/label", "duplicate label"});
}

TEST(SubjectValidate, RejectsBadLayoutsAndLabTransforms) {
  Subject s = make_subject();
  EXPECT_NO_THROW(s.validate());
  s.layout.markers[0].attachments[0].joint = 3;
  EXPECT_THROW(s.validate(), Error);
  s = make_subject();
  s.layout.markers[1].attachments[0].weight = 0.3;
  EXPECT_THROW(s.validate(), Error);
  s = make_subject();
  s.layout.markers[0].attachments.clear();
  EXPECT_THROW(s.validate(), Error);
  s = make_subject();
  s.lab.rotation(0, 0) = -1.0;  // a reflection
  EXPECT_THROW(s.validate(), Error);
  s = make_subject();
  s.lab.scale = 0.0;
  EXPECT_THROW(s.validate(), Error);
}

TEST(SubjectLab, MapsBothWays) {
  const Subject s = make_subject();
  // (x, y, z) -> (x, -z, y), then scale and shift.
  const Eigen::Vector3d lab = s.lab.to_lab({1.0, 2.0, 3.0});
  EXPECT_NEAR(lab.x(), 0.0254 * 1.0 + 1.5, 1e-15);
  EXPECT_NEAR(lab.y(), 0.0254 * -3.0 - 2.0, 1e-15);
  EXPECT_NEAR(lab.z(), 0.0254 * 2.0 + 0.01, 1e-15);
  EXPECT_TRUE(s.lab.to_skeleton(lab).isApprox(Eigen::Vector3d(1.0, 2.0, 3.0), 1e-14));
}

TEST(SubjectMatch, FindsColumnsWithAndWithoutPrefix) {
  const Subject s = make_subject();
  const std::vector<std::string> labels = {"male:BACK", "C7", "HEAD", "male:HEAD"};
  const MarkerMatch match = match_markers(s.layout, labels);
  EXPECT_EQ(match.take_column, (std::vector<int>{2, 0}));  // exact "HEAD" wins over "male:HEAD"
  EXPECT_TRUE(match.missing.empty());
  EXPECT_EQ(match.extra, (std::vector<int>{1, 3}));
  EXPECT_EQ(match.describe(s.layout, labels), "2 of 2 layout markers found; 2 extra take markers: C7, male:HEAD");
  MarkerTake take(1, 2);
  take.labels = {"p:HEAD", "p:BACK"};
  EXPECT_EQ(match_markers(s.layout, take).take_column, (std::vector<int>{0, 1}));
}

TEST(SubjectMatch, MissingMarkersAreAnErrorUnlessAllowed) {
  const Subject s = make_subject();
  const std::vector<std::string> labels = {"male:HEAD", "T10"};
  try {
    match_markers(s.layout, labels);
    FAIL();
  } catch (const Error& e) {
    EXPECT_STREQ(e.what(), "the take's markers do not match the subject's layout: 1 of 2 layout markers found; "
                           "missing: BACK; 1 extra take markers: T10");
  }
  MatchOptions allow;
  allow.allow_missing = true;
  const MarkerMatch match = match_markers(s.layout, labels, allow);
  EXPECT_EQ(match.take_column, (std::vector<int>{0, -1}));
  EXPECT_EQ(match.missing, (std::vector<int>{1}));
}

TEST(SubjectMatch, TwoSubjectsInOneTakeAreAmbiguous) {
  const Subject s = make_subject();
  const std::vector<std::string> labels = {"a:HEAD", "b:HEAD", "a:BACK"};
  try {
    match_markers(s.layout, labels);
    FAIL();
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("'HEAD' matches 2 take labels"), std::string::npos) << e.what();
  }
}

TEST(SubjectMatch, LabelsAsPeopleWriteThem) {
  const Subject s = make_subject();
  // Case, spaces, underscores and hyphens are ignored, also behind a prefix.
  const std::vector<std::string> labels = {"b_a-c k", "Male:head"};
  const MarkerMatch match = match_markers(s.layout, labels);
  EXPECT_EQ(match.take_column, (std::vector<int>{1, 0}));
  EXPECT_TRUE(match.extra.empty());
  EXPECT_TRUE(match.duplicates.empty());
  // A better rank wins over a normalised one, and the loser is an extra take marker.
  const std::vector<std::string> ranked = {"Head", "x:HEAD", "BACK_"};
  const MarkerMatch r = match_markers(s.layout, ranked);
  EXPECT_EQ(r.take_column, (std::vector<int>{1, 2}));
  EXPECT_EQ(r.extra, (std::vector<int>{0}));
  // Other letters do not match.
  MatchOptions allow;
  allow.allow_missing = true;
  EXPECT_EQ(match_markers(s.layout, std::vector<std::string>{"HEADX", "BAK"}, allow).missing, (std::vector<int>{0, 1}));
}

TEST(SubjectMatch, DuplicatesKeepTheColumnWithTheMostSamples) {
  const Subject s = make_subject();
  const std::vector<std::string> labels = {"HEAD", "BACK", "HEAD", "head"};
  MarkerMatch m = match_markers(s.layout, labels, {10, 5, 20, 50}, {});
  // The exact duplicates compete; the normalised "head" is a worse rank, not a duplicate.
  EXPECT_EQ(m.take_column, (std::vector<int>{2, 1}));
  EXPECT_EQ(m.duplicates, (std::vector<int>{0}));
  EXPECT_EQ(m.extra, (std::vector<int>{3}));
  EXPECT_EQ(m.describe(s.layout, labels),
            "2 of 2 layout markers found; 1 extra take markers: head; 1 unused duplicate: HEAD (column 0)");
  // Ties: the first.
  m = match_markers(s.layout, labels, {10, 5, 10, 0}, {});
  EXPECT_EQ(m.take_column[0], 0);
  EXPECT_EQ(m.duplicates, (std::vector<int>{2}));
  // One subject's set held twice (same prefix, any case), decided by a take's valid samples.
  MarkerTake take(3, 4);
  take.labels = {"Q:HEAD", "q:HEAD", "Q:BACK", "Q:BACK"};
  for (int f = 0; f < 3; ++f) take.set(f, 1, Eigen::Vector3d::Zero()), take.set(f, 2, Eigen::Vector3d::Zero());
  take.set(0, 3, Eigen::Vector3d::Zero());
  m = match_markers(s.layout, take);
  EXPECT_EQ(m.take_column, (std::vector<int>{1, 2}));
  EXPECT_EQ(m.duplicates, (std::vector<int>{0, 3}));
  EXPECT_TRUE(m.extra.empty());
  EXPECT_THROW(match_markers(s.layout, labels, {1, 2}, {}), Error);  // counts for other labels
}

TEST(SubjectMatch, NormalisedLabelsOfTwoSubjectsAreAmbiguous) {
  const Subject s = make_subject();
  try {
    match_markers(s.layout, std::vector<std::string>{"a:head", "b:Head", "a:back"});
    FAIL();
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("several subjects"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace kinrepair
