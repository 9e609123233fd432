#include "kinrepair/io/bvh.h"

#include <gtest/gtest.h>

#include <cmath>
#include <numbers>
#include <random>

#include "kinrepair/core/file_io.h"
#include "kinrepair/skeleton/euler.h"
#include "kinrepair/skeleton/forward_kinematics.h"
#include "test_support.h"

namespace kinrepair {
namespace {

using testing::data_file;
constexpr double kDeg = std::numbers::pi / 180.0;

// Mixed channel orders, a position channel on a non-root joint, a joint without channels,
// End Sites, CRLF line ends, tabs and blank lines.
const char* const kSmall =
    "HIERARCHY\r\n"
    "ROOT Hips\r\n"
    "{\r\n"
    "\tOFFSET 0 1 0\r\n"
    "\tCHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation\r\n"
    "\tJOINT Spine\r\n"
    "\t{\r\n"
    "\t\tOFFSET 0 2 0\r\n"
    "\t\tCHANNELS 4 Yposition Xrotation Yrotation Zrotation\r\n"
    "\t\tEnd Site\r\n"
    "\t\t{\r\n"
    "\t\t\tOFFSET 0 3 0\r\n"
    "\t\t}\r\n"
    "\t}\r\n"
    "\tJOINT Fixed\r\n"
    "\t{\r\n"
    "\t\tOFFSET 1 0 0\r\n"
    "\t\tCHANNELS 0\r\n"
    "\t\tJOINT Leaf\r\n"
    "\t\t{\r\n"
    "\t\t\tOFFSET 0 0 1\r\n"
    "\t\t\tCHANNELS 1 Xrotation\r\n"
    "\t\t}\r\n"
    "\t}\r\n"
    "}\r\n"
    "MOTION\r\n"
    "Frames: 2\r\n"
    "Frame Time: .0083333\r\n"
    "1 2 3 90 0 0 0.5 10 20 30 45\r\n"
    "\r\n"
    "-1 -2 -3 0 0 0 0 0 0 0 0   \r\n";

TEST(BvhRead, SmallFileStructureAndValues) {
  Diagnostics diag;
  const BvhFile f = parse_bvh(kSmall, "small.bvh", {0.01, true}, &diag);
  EXPECT_TRUE(diag.empty());
  const Skeleton& s = f.skeleton;
  ASSERT_EQ(s.num_joints(), 4);
  EXPECT_EQ(s.joint(0).name, "Hips");
  EXPECT_EQ(s.joint(3).name, "Leaf");
  EXPECT_EQ(s.joint(3).parent, 2);
  EXPECT_EQ(s.joint(2).num_channels(), 0);
  EXPECT_EQ(s.num_channels(), 11);
  EXPECT_EQ(s.joint(1).channels, (std::vector<Dof>{Dof::kTy, Dof::kRx, Dof::kRy, Dof::kRz}));
  EXPECT_EQ(s.joint(0).channels[3], Dof::kRz);
  EXPECT_EQ(s.joint(1).offset, Eigen::Vector3d(0, 2, 0));
  ASSERT_TRUE(s.joint(1).end_site.has_value());
  EXPECT_EQ(*s.joint(1).end_site, Eigen::Vector3d(0, 3, 0));
  EXPECT_FALSE(s.joint(3).end_site.has_value());
  EXPECT_DOUBLE_EQ(s.metres_per_unit(), 0.01);
  EXPECT_EQ(f.motion.num_frames, 2);
  EXPECT_DOUBLE_EQ(f.motion.frame_time, 0.0083333);
  EXPECT_DOUBLE_EQ(f.motion.at(0, 0), 1.0);
  EXPECT_DOUBLE_EQ(f.motion.at(0, 3), 90 * kDeg);  // rotations in radians
  EXPECT_DOUBLE_EQ(f.motion.at(0, 6), 0.5);        // Spine Yposition stays in file units
  EXPECT_DOUBLE_EQ(f.motion.at(0, 10), 45 * kDeg);
  EXPECT_DOUBLE_EQ(f.motion.at(1, 2), -3.0);

  // FK by hand, frame 0: Hips at (0,1,0) + (1,2,3) = (1,3,3), turned Rz(90). Spine: offset (0,2,0)
  // plus Yposition 0.5 -> (0,2.5,0) in Hips' frame -> Rz(90) maps it to (-2.5,0,0).
  RigidTransform g[4];
  forward_kinematics(s, f.motion.frame(0), g);
  EXPECT_LT((g[0].translation - Eigen::Vector3d(1, 3, 3)).norm(), 1e-12);
  EXPECT_LT((g[1].translation - Eigen::Vector3d(-1.5, 3, 3)).norm(), 1e-12);
  // Fixed: (1,0,0) -> Rz(90) -> (0,1,0) => (1,4,3).
  EXPECT_LT((g[2].translation - Eigen::Vector3d(1, 4, 3)).norm(), 1e-12);
}

TEST(BvhRead, TolerantSpellings) {
  // "{" on the name line, "Frames:N", "Frame Time:t", names with spaces, lower-case channel names.
  const char* text =
      "HIERARCHY\nROOT my root {\n OFFSET 0 0 0\n CHANNELS 3 xposition yposition zposition\n"
      " End Site {\n OFFSET 1 0 0\n }\n}\nMOTION\nFrames:1\nFrame Time:0.04\n1 2 3\n";
  const BvhFile f = parse_bvh(text, "t.bvh");
  EXPECT_EQ(f.skeleton.joint(0).name, "my root");
  EXPECT_EQ(f.motion.num_frames, 1);
  EXPECT_DOUBLE_EQ(f.motion.frame_time, 0.04);
  EXPECT_DOUBLE_EQ(f.motion.at(0, 2), 3.0);
}

// Expects a FileError on the given line whose message contains `what`.
void expect_error(const std::string& text, std::int64_t line, const std::string& what,
                  const BvhReadOptions& options = {}) {
  try {
    parse_bvh(text, "bad.bvh", options);
    ADD_FAILURE() << "no error for:\n" << text;
  } catch (const FileError& e) {
    EXPECT_EQ(e.path(), "bad.bvh");
    EXPECT_EQ(e.where().kind, FileLocation::Kind::kLine) << e.what();
    EXPECT_EQ(e.where().value, line) << e.what();
    EXPECT_NE(e.message().find(what), std::string::npos) << e.what();
  }
}

std::string header(const std::string& channels = "CHANNELS 3 Xposition Yposition Zposition") {
  return "HIERARCHY\nROOT r\n{\nOFFSET 0 0 0\n" + channels + "\n}\nMOTION\n";
}

TEST(BvhRead, BadInputGivesLineNumbers) {
  expect_error("", 1, "HIERARCHY");
  expect_error("HIERARCHY\nJOINT a\n", 2, "ROOT");
  expect_error("HIERARCHY\nROOT r\n{\nOFFSET 0 x 0\n", 4, "OFFSET value");
  expect_error("HIERARCHY\nROOT r\n{\nOFFSET 0 0 0\nCHANNELS 2 Xposition Wrotation\n", 5, "channel name");
  expect_error("HIERARCHY\nROOT r\n{\nOFFSET 0 0 0\nCHANNELS -1\n", 5, "channel count");
  expect_error("HIERARCHY\nROOT r\n{\nOFFSET 0 0 0\nCHANNELS 99999999 Xposition\n", 5, "channel count");
  expect_error("HIERARCHY\nROOT r\n{\nOFFSET 0 0 0\nJOINT a\n{\nOFFSET 1 0 0\n", 7, "end of file");
  expect_error("HIERARCHY\nROOT r\n{\nOFFSET 0 0 0\nBOGUS\n}\n", 5, "expected OFFSET");
  expect_error("HIERARCHY\nROOT r\n{\nCHANNELS 0\n}\n", 5, "without an OFFSET");
  expect_error("HIERARCHY\nROOT r\n{\nOFFSET 0 0 0\n}\nROOT s\n", 6, "one ROOT");
  expect_error(header() + "Frames: -3\nFrame Time: 0.1\n", 8, "frame count");
  expect_error(header() + "Frames: 1\nFrame Time: x\n", 9, "frame time");
  expect_error(header() + "Frames: 1\nFrame Time: -1\n", 9, "frame time");
  expect_error(header() + "Frames: 2\nFrame Time: 0.1\n1 2 3\n1 2 x\n", 11, "expected a number");
  expect_error(header() + "Frames: 2\nFrame Time: 0.1\n1 2 3 4\n1 2 3\n", 10, "more than the 3");
  expect_error(header() + "Frames: 3\nFrame Time: 0.1\n1 2 3\n1 2\n1 2 3\n", 11,
               "expected 3 values, found 2");
  expect_error(header() + "Frames: 1\nFrame Time: 0.1\n1 nan 3\n", 10, "expected a number");
}

TEST(BvhRead, TruncatedFrames) {
  const std::string text = header() + "Frames: 4\nFrame Time: 0.1\n1 2 3\n4 5 6\n7 8";
  // Strict: error on the last line.
  expect_error(text, 12, "expected 3 values, found 2", {0.0, false});
  expect_error(header() + "Frames: 4\nFrame Time: 0.1\n1 2 3\n4 5 6\n", 11, "after 2 of the 4 frames",
               {0.0, false});
  // Lenient (default): the complete frames and a warning naming the declared count.
  Diagnostics diag;
  const BvhFile f = parse_bvh(text, "t.bvh", {}, &diag);
  EXPECT_EQ(f.motion.num_frames, 2);
  EXPECT_EQ(f.motion.values.size(), 6u);
  ASSERT_EQ(diag.warnings.size(), 1u);
  EXPECT_NE(diag.warnings[0].message.find("2 of the 4"), std::string::npos);
  // Extra frames: kept to the declared count, with a warning.
  Diagnostics extra;
  const BvhFile g = parse_bvh(header() + "Frames: 1\nFrame Time: 0.1\n1 2 3\n4 5 6\n", "t.bvh", {}, &extra);
  EXPECT_EQ(g.motion.num_frames, 1);
  EXPECT_EQ(extra.warnings.size(), 1u);
}

TEST(BvhRead, HugeDeclaredCountDoesNotAllocate) {
  // 2e9 frames declared in a file of a hundred bytes: nothing big is reserved, the count is refused.
  const std::string text = header() + "Frames: 2000000000\nFrame Time: 0.1\n1 2 3\n";
  expect_error(text, 10, "after 1 of the 2000000000", {0.0, false});
  Diagnostics diag;
  const BvhFile f = parse_bvh(text, "t.bvh", {}, &diag);
  EXPECT_EQ(f.motion.num_frames, 1);
  EXPECT_LT(f.motion.values.capacity(), 1000u);
}

TEST(BvhRead, EveryPrefixOfARealFileIsAFileErrorOrParses) {
  KINREPAIR_REQUIRE_DATA();
  const std::string text = read_file(data_file("motions/cmu/bvh/02_01.bvh")).substr(0, 12000);
  for (std::size_t n = 0; n < text.size(); n += 7) {
    try {
      parse_bvh(std::string_view(text).substr(0, n), "cut.bvh", {0.0, false});
    } catch (const FileError& e) {
      ASSERT_EQ(e.where().kind, FileLocation::Kind::kLine);
    }
  }
}

// Same joints (names, parents, offsets, channels, end sites).
void expect_same_hierarchy(const Skeleton& a, const Skeleton& b, double tol) {
  ASSERT_EQ(a.num_joints(), b.num_joints());
  for (int j = 0; j < a.num_joints(); ++j) {
    const Joint& x = a.joint(j);
    const Joint& y = b.joint(j);
    EXPECT_EQ(x.name, y.name);
    EXPECT_EQ(x.parent, y.parent);
    EXPECT_LT((x.offset - y.offset).norm(), tol) << x.name;
    EXPECT_EQ(x.channels, y.channels) << x.name;
    ASSERT_EQ(x.end_site.has_value(), y.end_site.has_value()) << x.name;
    if (x.end_site) {
      EXPECT_LT((*x.end_site - *y.end_site).norm(), tol) << x.name;
    }
  }
}

TEST(BvhRoundTrip, RealFilesReadWriteRead) {
  KINREPAIR_REQUIRE_DATA();
  testing::TempDir tmp;
  for (const char* name :
       {"motions/cmu/bvh/02_01.bvh", "motions/cmu/bvh/05_06.bvh", "takes/cmu-01_01/01_01.bvh"}) {
    SCOPED_TRACE(name);
    Diagnostics diag;
    const BvhFile a = read_bvh(data_file(name), {}, &diag);
    EXPECT_TRUE(diag.empty());
    ASSERT_GT(a.motion.num_frames, 300);
    ASSERT_EQ(a.skeleton.num_joints(), 31);
    const auto out = tmp / "out.bvh";
    write_bvh(out, a.skeleton, a.motion, {}, {data_file(name)});
    const BvhFile b = read_bvh(out);
    expect_same_hierarchy(a.skeleton, b.skeleton, 1e-9);
    ASSERT_EQ(b.motion.num_frames, a.motion.num_frames);
    EXPECT_DOUBLE_EQ(b.motion.frame_time, a.motion.frame_time);
    // Channels within 1e-6 in file units (degrees for rotations).
    double worst = 0.0;
    for (std::size_t i = 0; i < a.motion.values.size(); ++i) {
      const int c = static_cast<int>(i % static_cast<std::size_t>(a.motion.num_channels));
      const double unit = is_rotation(a.skeleton.channel_dof(c)) ? 1.0 / kDeg : 1.0;
      worst = std::max(worst, std::abs(a.motion.values[i] - b.motion.values[i]) * unit);
    }
    EXPECT_LT(worst, 1e-6);
    // Shortest exact numbers: positions bit-identical, angles within the degree conversion's rounding.
    BvhWriteOptions exact;
    exact.precision = 0;
    const BvhFile c = parse_bvh(format_bvh(a.skeleton, a.motion, exact), "exact.bvh");
    ASSERT_EQ(c.motion.values.size(), a.motion.values.size());
    for (std::size_t i = 0; i < a.motion.values.size(); ++i) {
      const int ch = static_cast<int>(i % static_cast<std::size_t>(a.motion.num_channels));
      if (is_rotation(a.skeleton.channel_dof(ch))) {
        ASSERT_NEAR(c.motion.values[i], a.motion.values[i], 1e-15 * (1.0 + std::abs(a.motion.values[i])));
      } else {
        ASSERT_EQ(c.motion.values[i], a.motion.values[i]);
      }
    }
  }
}

TEST(BvhWrite, RefusesToOverwriteItsInput) {
  KINREPAIR_REQUIRE_DATA();
  testing::TempDir tmp;
  const auto copy = tmp / "in.bvh";
  write_file_atomically(copy, read_file(data_file("motions/cmu/bvh/02_01.bvh")));
  const BvhFile a = read_bvh(copy);
  EXPECT_THROW(write_bvh(copy, a.skeleton, a.motion, {}, {copy}), FileError);
}

TEST(BvhWrite, StandardLayout) {
  const BvhFile f = parse_bvh(kSmall, "small.bvh");
  const std::string out = format_bvh(f.skeleton, f.motion);
  EXPECT_EQ(out.rfind("HIERARCHY\nROOT Hips\n{\n\tOFFSET 0 1 0\n\tCHANNELS 6 Xposition Yposition Zposition "
                      "Zrotation Xrotation Yrotation\n\tJOINT Spine\n",
                      0),
            0u)
      << out;
  EXPECT_NE(out.find("\t\tEnd Site\n\t\t{\n\t\t\tOFFSET 0 3 0\n\t\t}\n"), std::string::npos) << out;
  // The joint without channels gets three zero rotations (Blender / three.js want CHANNELS).
  EXPECT_NE(out.find("\tJOINT Fixed\n\t{\n\t\tOFFSET 1 0 0\n\t\tCHANNELS 3 Zrotation Xrotation Yrotation\n"),
            std::string::npos)
      << out;
  // The 1-rotation leaf gets three rotations too (Blender takes 0 or 3 per joint): X with zeros
  // around it in Zrotation Xrotation Yrotation order.
  EXPECT_NE(out.find("\t\tJOINT Leaf\n\t\t{\n\t\t\tOFFSET 0 0 1\n\t\t\tCHANNELS 3 Zrotation Xrotation Yrotation\n"),
            std::string::npos)
      << out;
  EXPECT_NE(out.find("MOTION\nFrames: 2\nFrame Time: 0.0083333\n1 2 3 90 0 0 0.5 10 20 30 0 0 0 0 45 0\n"),
            std::string::npos)
      << out;
  // Reading it back gives the same FK (the padded joints' zeros change nothing).
  const BvhFile g = parse_bvh(out, "out.bvh");
  EXPECT_EQ(g.skeleton.num_channels(), 16);
  RigidTransform a[4], b[4];
  for (int fr = 0; fr < 2; ++fr) {
    forward_kinematics(f.skeleton, f.motion.frame(fr), a);
    forward_kinematics(g.skeleton, g.motion.frame(fr), b);
    for (int j = 0; j < 4; ++j) EXPECT_LT((a[j].translation - b[j].translation).norm(), 1e-12);
  }
  BvhWriteOptions no_pad;
  no_pad.pad_empty_joints = false;
  EXPECT_NE(format_bvh(f.skeleton, f.motion, no_pad).find("CHANNELS 0\n"), std::string::npos);
  // Sizes that disagree are refused.
  Motion wrong(1, 3, 0.1);
  EXPECT_THROW(format_bvh(f.skeleton, wrong), Error);
}

// Blender's importer takes 0 or 3 rotation channels per joint (KeyError: (2, 1, None) otherwise):
// every joint with a rotation is written with three distinct rotation axes, the joint's own axes in
// their order, the missing ones 0 in every frame; translations as they were; FK unchanged.
TEST(BvhWrite, EveryJointWithARotationGetsThreeDistinctRotationChannels) {
  const std::vector<std::vector<Dof>> channels = {
      {Dof::kTx, Dof::kTy, Dof::kTz, Dof::kRz, Dof::kRx, Dof::kRy},
      {Dof::kRy, Dof::kRz},             // not in Z X Y order: X goes after them
      {Dof::kRz, Dof::kRy},             // in Z X Y order: X between
      {Dof::kTy, Dof::kRx},             // a translation kept as it is
      {Dof::kRz, Dof::kRx, Dof::kRz},   // repeated axis: re-expressed
      {Dof::kRx, Dof::kTz, Dof::kRy},   // translation between rotations
      {Dof::kTx}};                      // translation only: no rotation channels
  std::vector<Joint> joints(channels.size());
  for (std::size_t j = 0; j < joints.size(); ++j) {
    joints[j].name = "j" + std::to_string(j);
    joints[j].parent = static_cast<int>(j) - 1;
    joints[j].offset = {0.1 * static_cast<double>(j), 1.0, -0.3};
    joints[j].channels = channels[j];
  }
  joints.back().end_site = Eigen::Vector3d(0.2, 0.4, 0.1);
  const Skeleton s(joints);
  std::mt19937 rng(5);
  std::uniform_real_distribution<double> u(-3.0, 3.0);
  Motion m(40, s.num_channels(), 0.01);
  for (double& v : m.values) v = u(rng);
  const std::string out = format_bvh(s, m);
  for (const char* line :
       {"CHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation\n",
        "CHANNELS 3 Yrotation Zrotation Xrotation\n", "CHANNELS 3 Zrotation Xrotation Yrotation\n",
        "CHANNELS 4 Yposition Zrotation Xrotation Yrotation\n", "CHANNELS 3 Zrotation Yrotation Xrotation\n",
        "CHANNELS 4 Zrotation Xrotation Yrotation Zposition\n", "CHANNELS 1 Xposition\n"})
    EXPECT_NE(out.find(line), std::string::npos) << line << out;
  const BvhFile b = parse_bvh(out, "padded.bvh");
  ASSERT_EQ(b.skeleton.num_joints(), s.num_joints());
  for (int j = 0; j < b.skeleton.num_joints(); ++j) {
    std::vector<int> axes;
    for (Dof d : b.skeleton.joint(j).channels)
      if (is_rotation(d)) axes.push_back(dof_axis(d));
    EXPECT_TRUE(axes.empty() || (axes.size() == 3 && axes[0] != axes[1] && axes[1] != axes[2] && axes[0] != axes[2]))
        << b.skeleton.joint(j).name;
  }
  // Padded joints: the joint's own values exactly (degrees round trip), zeros elsewhere.
  RigidTransform ga[7], gb[7];
  Eigen::Vector3d ea[1], eb[1];
  double worst = 0.0;
  for (int f = 0; f < m.num_frames; ++f) {
    // Written j1 = Yrotation Zrotation Xrotation (channels 6..8), j2 = Zrotation Xrotation Yrotation (9..11).
    EXPECT_EQ(b.motion.at(f, 8), 0.0);
    EXPECT_EQ(b.motion.at(f, 10), 0.0);
    EXPECT_NEAR(b.motion.at(f, 6), m.at(f, 6), 1e-10);  // 12 digits of degrees  // j1's Yrotation, as given
    EXPECT_NEAR(b.motion.at(f, 11), m.at(f, 9), 1e-10);  // j2's Yrotation (its second channel in s)
    forward_kinematics(s, m.frame(f), ga);
    forward_kinematics(b.skeleton, b.motion.frame(f), gb);
    end_site_positions(s, ga, ea);
    end_site_positions(b.skeleton, gb, eb);
    for (int j = 0; j < 7; ++j) worst = std::max(worst, (ga[j].translation - gb[j].translation).norm());
    worst = std::max(worst, (ea[0] - eb[0]).norm());
  }
  EXPECT_LT(worst, 1e-9);
  // pad_rotations = false writes the channels as they are.
  BvhWriteOptions as_is;
  as_is.pad_rotations = false;
  const std::string raw = format_bvh(s, m, as_is);
  EXPECT_NE(raw.find("CHANNELS 2 Yrotation Zrotation\n"), std::string::npos);
  EXPECT_NE(raw.find("CHANNELS 3 Zrotation Xrotation Zrotation\n"), std::string::npos);
  EXPECT_EQ(parse_bvh(raw, "raw.bvh").skeleton.num_channels(), s.num_channels());
}

TEST(BvhWrite, PrePostRotationsAreReexpressedExactly) {
  // Random pre/post rotations (not inverse of each other), channel subsets including 1- and 2-dof
  // joints, translations on a child: the written BVH must give the same joint and end-site
  // positions in every frame.
  std::mt19937 rng(11);
  std::uniform_real_distribution<double> ang(-3.1, 3.1);
  auto random_rotation = [&]() {
    return euler_to_matrix({Axis::kZ, Axis::kX, Axis::kY}, {ang(rng), ang(rng) / 2, ang(rng)});
  };
  std::vector<Joint> joints(5);
  const std::vector<std::vector<Dof>> channels = {
      {Dof::kTx, Dof::kTy, Dof::kTz, Dof::kRx, Dof::kRy, Dof::kRz},
      {Dof::kRx},
      {Dof::kRz, Dof::kRx},
      {Dof::kTy, Dof::kRy, Dof::kRz, Dof::kRx},
      {}};
  for (int j = 0; j < 5; ++j) {
    Joint& jt = joints[static_cast<std::size_t>(j)];
    jt.name = "j" + std::to_string(j);
    jt.parent = j == 0 ? -1 : (j == 4 ? 1 : j - 1);
    jt.offset = {ang(rng), ang(rng), ang(rng)};
    jt.pre_rotation = random_rotation();
    jt.post_rotation = j == 2 ? jt.pre_rotation.transpose() : random_rotation();
    jt.channels = channels[static_cast<std::size_t>(j)];
    if (j == 3 || j == 4) jt.end_site = Eigen::Vector3d(0.3, -0.2, 0.5);
  }
  const Skeleton s(joints);
  Motion m(60, s.num_channels(), 0.01);
  for (double& v : m.values) v = ang(rng);
  // Near gimbal lock for one joint in some frames (middle ZYX angle near 90 degrees is likely
  // somewhere in random data; force exact zeros too).
  for (int c = 0; c < s.num_channels(); ++c) m.at(0, c) = 0.0;
  for (const int precision : {0, 12}) {
    BvhWriteOptions opt;
    opt.precision = precision;
    const BvhFile b = parse_bvh(format_bvh(s, m, opt), "conv.bvh");
    ASSERT_EQ(b.skeleton.num_joints(), 5);
    RigidTransform ga[5], gb[5];
    Eigen::Vector3d ea[2], eb[2];
    double worst = 0.0;
    for (int f = 0; f < m.num_frames; ++f) {
      forward_kinematics(s, m.frame(f), ga);
      forward_kinematics(b.skeleton, b.motion.frame(f), gb);
      end_site_positions(s, ga, ea);
      end_site_positions(b.skeleton, gb, eb);
      for (int j = 0; j < 5; ++j) worst = std::max(worst, (ga[j].translation - gb[j].translation).norm());
      for (int e = 0; e < 2; ++e) worst = std::max(worst, (ea[e] - eb[e]).norm());
    }
    EXPECT_LT(worst, precision == 0 ? 1e-12 : 1e-9) << "precision " << precision;
  }
}

TEST(BvhWrite, ScaleMultipliesLengths) {
  const BvhFile f = parse_bvh(kSmall, "small.bvh");
  BvhWriteOptions opt;
  opt.scale = 10.0;
  const BvhFile g = parse_bvh(format_bvh(f.skeleton, f.motion, opt), "scaled.bvh");
  RigidTransform a[4], b[4];
  forward_kinematics(f.skeleton, f.motion.frame(0), a);
  forward_kinematics(g.skeleton, g.motion.frame(0), b);
  for (int j = 0; j < 4; ++j) EXPECT_LT((a[j].translation * 10.0 - b[j].translation).norm(), 1e-12);
  opt.scale = 0.0;
  EXPECT_THROW(format_bvh(f.skeleton, f.motion, opt), Error);
}

}  // namespace
}  // namespace kinrepair
