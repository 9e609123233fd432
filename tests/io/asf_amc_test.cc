#include "kinrepair/io/asf_amc.h"

#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <map>
#include <numbers>

#include "kinrepair/core/file_io.h"
#include "kinrepair/io/bvh.h"
#include "kinrepair/io/c3d.h"
#include "kinrepair/skeleton/euler.h"
#include "kinrepair/skeleton/forward_kinematics.h"
#include "test_support.h"

namespace kinrepair {
namespace {

namespace fs = std::filesystem;
using testing::data_file;
constexpr double kDeg = std::numbers::pi / 180.0;

// A two-bone skeleton in the shared files' style (CRLF, comments, multi-line limits).
const char* const kAsf =
    "# test skeleton\r\n"
    ":version 1.10\r\n"
    ":name TEST\r\n"
    ":units\r\n"
    "  mass 1.0\r\n"
    "  length 0.45\r\n"
    "  angle deg\r\n"
    ":documentation\r\n"
    "   free text\r\n"
    ":root\r\n"
    "   order TX TY TZ RX RY RZ\r\n"
    "   axis XYZ\r\n"
    "   position 0 0 0\r\n"
    "   orientation 0 0 0\r\n"
    ":bonedata\r\n"
    "  begin\r\n"
    "     id 1\r\n"
    "     name upper\r\n"
    "     direction 0 -1 0\r\n"
    "     length 2\r\n"
    "     axis 0 0 90  XYZ\r\n"
    "    dof rx ry rz\r\n"
    "    limits (-160.0 20.0)\r\n"
    "           (-70.0 70.0)\r\n"
    "           (-60.0 70.0)\r\n"
    "  end\r\n"
    "  begin\r\n"
    "     id 2\r\n"
    "     name lower\r\n"
    "     direction 1 0 0\r\n"
    "     length 3\r\n"
    "     axis 0 0 0 XYZ\r\n"
    "    dof rx\r\n"
    "    limits (-10 170)\r\n"
    "  end\r\n"
    ":hierarchy\r\n"
    "  begin\r\n"
    "    root upper\r\n"
    "    upper lower\r\n"
    "  end\r\n";

const char* const kAmc =
    "#!OML:ASF test.asf\r\n"
    "# comment on line 2\r\n"
    ":FULLY-SPECIFIED\r\n"
    ":DEGREES\r\n"
    "1\r\n"
    "root 1 2 3 0 0 90\r\n"
    "upper 90 0 0\r\n"
    "lower 0\r\n"
    "2\r\n"
    "lower 45\r\n"
    "upper 0 0 0\r\n"
    "root 0 0 0 0 0 0\r\n";

TEST(AsfRead, SmallFileModel) {
  Diagnostics diag;
  const AsfSkeleton asf = parse_asf(kAsf, "t.asf", &diag);
  EXPECT_TRUE(diag.empty());
  const Skeleton& s = asf.skeleton;
  EXPECT_EQ(asf.name, "TEST");
  EXPECT_EQ(asf.version, "1.10");
  EXPECT_EQ(asf.documentation, "free text");
  EXPECT_DOUBLE_EQ(asf.length_unit, 0.45);
  EXPECT_DOUBLE_EQ(s.metres_per_unit(), 0.0254 / 0.45);
  ASSERT_EQ(s.num_joints(), 3);
  EXPECT_EQ(s.joint(0).name, "root");
  EXPECT_EQ(s.joint(2).parent, 1);
  EXPECT_EQ(asf.bone_ids, (std::vector<int>{0, 1, 2}));
  // Rotation dofs reversed: "rx ry rz" -> channels rz ry rx.
  EXPECT_EQ(s.joint(0).channels,
            (std::vector<Dof>{Dof::kTx, Dof::kTy, Dof::kTz, Dof::kRz, Dof::kRy, Dof::kRx}));
  EXPECT_EQ(s.joint(1).channels, (std::vector<Dof>{Dof::kRz, Dof::kRy, Dof::kRx}));
  EXPECT_EQ(asf.amc_channels[1], (std::vector<int>{8, 7, 6}));
  // Limits follow their channels, in radians: rx (-160, 20) is the third channel of `upper`.
  EXPECT_NEAR(s.joint(1).limits[2].lo, -160 * kDeg, 1e-15);
  EXPECT_NEAR(s.joint(1).limits[2].hi, 20 * kDeg, 1e-15);
  EXPECT_NEAR(s.joint(1).limits[0].lo, -60 * kDeg, 1e-15);
  EXPECT_NEAR(s.channel_limit(9).hi, 170 * kDeg, 1e-15);
  // Offsets: upper starts at the root; lower at the end of upper = direction * length.
  EXPECT_EQ(s.joint(1).offset, Eigen::Vector3d::Zero());
  EXPECT_EQ(s.joint(2).offset, Eigen::Vector3d(0, -2, 0));
  EXPECT_EQ(*s.joint(2).end_site, Eigen::Vector3d(3, 0, 0));
  EXPECT_FALSE(s.joint(1).end_site.has_value());
  // axis 0 0 90 -> C = Rz(90); pre = C, post = C^T.
  EXPECT_LT((s.joint(1).pre_rotation - axis_rotation(Axis::kZ, std::numbers::pi / 2)).norm(), 1e-15);
  EXPECT_LT((s.joint(1).post_rotation * s.joint(1).pre_rotation - Eigen::Matrix3d::Identity()).norm(), 1e-15);
}

TEST(AmcRead, SmallFileValuesAndHandFk) {
  const AsfSkeleton asf = parse_asf(kAsf, "t.asf");
  const AmcFile amc = parse_amc(kAmc, "t.amc", asf);
  const Motion& m = amc.motion;
  ASSERT_EQ(m.num_frames, 2);
  EXPECT_EQ(amc.first_frame, 1);
  EXPECT_DOUBLE_EQ(m.frame_time, 1.0 / 120.0);
  EXPECT_DOUBLE_EQ(m.at(0, 0), 1.0);
  EXPECT_DOUBLE_EQ(m.at(0, 3), 90 * kDeg);  // root rz is channel 3
  EXPECT_DOUBLE_EQ(m.at(0, 8), 90 * kDeg);  // upper rx is channel 8
  EXPECT_DOUBLE_EQ(m.at(1, 9), 45 * kDeg);  // bones in any order
  // Hand FK, frame 0: root at (1,2,3) turned Rz(90). upper: C Rx(90) C^T with C = Rz(90) is a
  // rotation of 90 degrees about C x = y. lower sits at upper + Rz(90) Ry(90) (0,-2,0)
  // = (1,2,3) + Rz(90) (0,-2,0) = (1,2,3) + (2,0,0) = (3,2,3).
  // Its end: + Rz(90) Ry(90) (3,0,0) = Rz(90) (0,0,-3) = (0,0,-3) -> (3,2,0).
  RigidTransform g[3];
  forward_kinematics(asf.skeleton, m.frame(0), g);
  EXPECT_LT((g[2].translation - Eigen::Vector3d(3, 2, 3)).norm(), 1e-12);
  Eigen::Vector3d tip;
  end_site_positions(asf.skeleton, g, &tip);
  EXPECT_LT((tip - Eigen::Vector3d(3, 2, 0)).norm(), 1e-12);
}

// Expects FileError on `line` containing `what`.
template <typename F>
void expect_error(F&& parse, std::int64_t line, const std::string& what) {
  try {
    parse();
    ADD_FAILURE() << "no error, expected: " << what;
  } catch (const FileError& e) {
    EXPECT_EQ(e.where().kind, FileLocation::Kind::kLine) << e.what();
    EXPECT_EQ(e.where().value, line) << e.what();
    EXPECT_NE(e.message().find(what), std::string::npos) << e.what();
  }
}

std::string replace(std::string s, const std::string& from, const std::string& to) {
  const std::size_t p = s.find(from);
  EXPECT_NE(p, std::string::npos) << from;
  return s.replace(p, from.size(), to);
}

TEST(AsfRead, BadInputGivesLineNumbers) {
  const std::string asf = kAsf;
  auto bad = [](const std::string& text) { return [text] { parse_asf(text, "bad.asf"); }; };
  expect_error(bad(replace(asf, "length 2\r", "length two\r")), 20, "bone length");
  expect_error(bad(replace(asf, "direction 0 -1 0", "direction 0 -1")), 19, "direction");
  expect_error(bad(replace(asf, "axis 0 0 90  XYZ", "axis 0 0 90 XXY")), 21, "axis order");
  expect_error(bad(replace(asf, "dof rx ry rz", "dof rx qq rz")), 22, "dof");
  expect_error(bad(replace(asf, "dof rx ry rz", "dof rx ry rz l")), 22, "'l'");
  expect_error(bad(replace(asf, "           (-60.0 70.0)\r\n", "")), 24, "3 limit pairs");
  expect_error(bad(replace(asf, "(-10 170)", "(-10 170) (0 1)")), 34, "found more");
  expect_error(bad(replace(asf, "(-10 170)", "(170 -10)")), 34, "lower bound");
  expect_error(bad(replace(asf, "root upper", "root uper")), 38, "unknown bone 'uper'");
  expect_error(bad(replace(asf, "upper lower", "upper lower upper")), 39, "'upper' has a second parent");
  expect_error(bad(replace(asf, "    upper lower\r\n", "")), 27, "'lower' is not in the :hierarchy");
  expect_error(bad(replace(asf, "name lower", "name upper")), 27, "second bone named");
  expect_error(bad(replace(asf, "angle deg", "angle grad")), 7, "deg or rad");
  expect_error(bad(replace(asf, "length 0.45", "length -1")), 6, "positive length");
  expect_error(bad(replace(asf, "order TX TY TZ RX RY RZ", "order TX TY TZ RX RY QZ")), 11, "root order");
  // Truncated inside a bone block and before the hierarchy.
  expect_error(bad(asf.substr(0, asf.find("  end\r\n  begin"))), 16, "no 'end'");
  expect_error(bad(asf.substr(0, asf.find(":hierarchy"))), 35, "no :hierarchy");
  expect_error(bad(asf.substr(0, asf.find("  end\r\n", asf.find(":hierarchy")))), 39,
               "hierarchy has no 'end'");
  expect_error(bad("junk\n"), 1, "section keyword");
}

TEST(AmcRead, BadInputGivesLineNumbers) {
  const AsfSkeleton asf = parse_asf(kAsf, "t.asf");
  const std::string amc = kAmc;
  auto bad = [&asf](const std::string& text, bool lenient = true) {
    return [text, &asf, lenient] {
      AmcReadOptions o;
      o.allow_truncated = lenient;
      parse_amc(text, "bad.amc", asf, o);
    };
  };
  expect_error(bad(replace(amc, "upper 90 0 0", "uper 90 0 0")), 7, "unknown bone 'uper'");
  expect_error(bad(replace(amc, "upper 90 0 0", "upper 90 0")), 7, "expected 3 values, found 2");
  expect_error(bad(replace(amc, "upper 90 0 0", "upper 90 0 0 1")), 7, "found more");
  expect_error(bad(replace(amc, "upper 90 0 0", "upper 90 O 0")), 7, "expected a number");
  expect_error(bad(replace(amc, "lower 0\r", "upper 1 2 3\r")), 8, "given twice");
  // A bone missing in a frame followed by another frame: error at the incomplete frame's number.
  expect_error(bad(replace(amc, "lower 0\r\n", "")), 5, "no values for bone 'lower'");
  expect_error(bad(replace(amc, "1\r\nroot", "root")), 5, "frame number before");
  expect_error(bad(replace(amc, "\n2\r\n", "\n2 3\r\n")), 9, "frame number alone");
  expect_error(bad(replace(amc, "\n2\r\n", "\n:DEGREES\r\n")), 9, "after the first frame");
  // Cut off in the last frame: strict error, lenient warning and the complete frames.
  const std::string cut = amc.substr(0, amc.find("root 0 0 0"));
  expect_error(bad(cut, false), 9, "no values for bone 'root'");
  Diagnostics diag;
  const AmcFile f = parse_amc(cut, "cut.amc", asf, {}, &diag);
  EXPECT_EQ(f.motion.num_frames, 1);
  EXPECT_EQ(f.motion.values.size(), 10u);
  ASSERT_EQ(diag.warnings.size(), 1u);
  EXPECT_EQ(diag.warnings[0].where.value, 9);
}

TEST(AmcRead, RadiansAndNumbering) {
  const AsfSkeleton asf = parse_asf(kAsf, "t.asf");
  Diagnostics diag;
  const AmcFile f = parse_amc(replace(replace(kAmc, ":DEGREES", ":RADIANS"), "\n2\r\n", "\n5\r\n"), "r.amc",
                              asf, {}, &diag);
  EXPECT_DOUBLE_EQ(f.motion.at(0, 3), 90.0);  // taken as radians
  ASSERT_EQ(diag.warnings.size(), 1u);        // 5 follows 1
  EXPECT_NE(diag.warnings[0].message.find("5 follows 1"), std::string::npos);
}

TEST(AsfAmcRead, EveryPrefixIsAFileErrorOrParses) {
  // Cutting the files anywhere never gives anything but a FileError (or a shorter valid file).
  const std::string asf_text = kAsf;
  for (std::size_t n = 0; n <= asf_text.size(); ++n) {
    try {
      parse_asf(std::string_view(asf_text).substr(0, n), "cut.asf");
    } catch (const FileError&) {
    }
  }
  const AsfSkeleton asf = parse_asf(kAsf, "t.asf");
  const std::string amc_text = kAmc;
  for (std::size_t n = 0; n <= amc_text.size(); ++n) {
    try {
      parse_amc(std::string_view(amc_text).substr(0, n), "cut.amc", asf);
    } catch (const FileError&) {
    }
  }
}

// The 31 joints shared by every CMU and HDM05 skeleton.
const std::vector<std::string> kCmuJoints = {
    "root",      "lhipjoint", "lfemur",   "ltibia",    "lfoot",     "ltoes",    "rhipjoint", "rfemur",
    "rtibia",    "rfoot",     "rtoes",    "lowerback", "upperback", "thorax",   "lowerneck", "upperneck",
    "head",      "lclavicle", "lhumerus", "lradius",   "lwrist",    "lhand",    "lfingers",  "lthumb",
    "rclavicle", "rhumerus",  "rradius",  "rwrist",    "rhand",     "rfingers", "rthumb"};

TEST(AsfAmcCorpus, EveryFileParses) {
  KINREPAIR_REQUIRE_DATA();
  const auto start = std::chrono::steady_clock::now();
  std::map<fs::path, AsfSkeleton> skeletons;  // by folder, or HDM05 actor
  std::vector<fs::path> amcs;
  for (const char* root : {"motions", "takes"})
    for (const auto& e : fs::recursive_directory_iterator(data_file(root))) {
      if (e.path().extension() == ".asf") {
        Diagnostics diag;
        AsfSkeleton asf = read_asf(e.path(), &diag);
        std::vector<std::string> names;
        for (const Joint& j : asf.skeleton.joints()) names.push_back(j.name);
        std::vector<std::string> sorted = names, expected = kCmuJoints;
        std::sort(sorted.begin(), sorted.end());
        std::sort(expected.begin(), expected.end());
        EXPECT_EQ(sorted, expected) << e.path();
        EXPECT_EQ(asf.skeleton.num_channels(), 62) << e.path();
        EXPECT_NEAR(asf.skeleton.metres_per_unit(), 0.0254 / 0.45, 1e-12) << e.path();
        const bool hdm = e.path().parent_path().filename() == "asf";
        skeletons[hdm ? fs::path(e.path().stem()) : e.path().parent_path()] = std::move(asf);
      } else if (e.path().extension() == ".amc") {
        amcs.push_back(e.path());
      }
    }
  EXPECT_EQ(skeletons.size(), 13u);
  std::size_t frames = 0, warned = 0;
  for (const fs::path& p : amcs) {
    // HDM05 clips are named after their actor: HDM_dg_..., CMU ones share the folder.
    const std::string stem = p.filename().string();
    auto it = skeletons.find(p.parent_path());
    if (it == skeletons.end() && stem.rfind("HDM_", 0) == 0) it = skeletons.find(stem.substr(0, 6));
    ASSERT_NE(it, skeletons.end()) << p;
    Diagnostics diag;
    const AmcFile amc = read_amc(p, it->second, {}, &diag);
    EXPECT_GT(amc.motion.num_frames, 0) << p;
    frames += static_cast<std::size_t>(amc.motion.num_frames);
    if (!diag.empty()) {
      ++warned;
      // The only odd file: CMU 07_12-walk.amc ends in the middle of its last frame.
      EXPECT_EQ(p.filename(), "07_12-walk.amc");
    }
  }
  const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  EXPECT_GT(amcs.size(), 300u);
  EXPECT_EQ(warned, 1u);
  // SOURCES.md: 5202 + 2751 + 202 frames in takes/, 18,146 + 17,605 + 4,022 + 2,059 + 597 + 70,996 in
  // motions/ (07_12 loses its cut-off last frame).
  EXPECT_EQ(frames, 5202u + 2751u + 202u + 18146u + 17605u + 4022u + 2059u + 597u + 70996u - 1u);
  std::printf("parsed %zu ASF and %zu AMC files (%zu frames) in %.2f s\n", skeletons.size(), amcs.size(),
              frames, seconds);
}

TEST(AmcRead, RealValuesLandOnTheirChannels) {
  KINREPAIR_REQUIRE_DATA();
  const AsfSkeleton asf = read_asf(data_file("takes/cmu-01_01/01.asf"));
  const AmcFile amc = read_amc(data_file("takes/cmu-01_01/01_01.amc"), asf);
  EXPECT_EQ(amc.motion.num_frames, 2751);
  // Frame 1 of the file: "root 9.37216 17.8693 -17.3198 -2.01677 -7.59696 -3.23164",
  // "lfemur 4.00236 1.20472 -13.8412", "rclavicle 3.64024e-015 -6.75868e-015" (ry rz).
  const Skeleton& s = asf.skeleton;
  const double* f = amc.motion.frame(0);
  EXPECT_DOUBLE_EQ(f[0], 9.37216);
  EXPECT_DOUBLE_EQ(f[2], -17.3198);
  EXPECT_DOUBLE_EQ(f[3], -3.23164 * kDeg);  // rz first
  EXPECT_DOUBLE_EQ(f[5], -2.01677 * kDeg);
  const int lfemur = s.joint(s.find_joint("lfemur")).first_channel;
  EXPECT_DOUBLE_EQ(f[lfemur], -13.8412 * kDeg);
  EXPECT_DOUBLE_EQ(f[lfemur + 2], 4.00236 * kDeg);
  const Joint& rclav = s.joint(s.find_joint("rclavicle"));
  EXPECT_EQ(rclav.channels, (std::vector<Dof>{Dof::kRz, Dof::kRy}));
  EXPECT_DOUBLE_EQ(f[rclav.first_channel], -6.75868e-15 * kDeg);
}

// Largest angle (degrees) between two rotations.
double angle_deg(const Eigen::Matrix3d& a, const Eigen::Matrix3d& b) {
  const double c = std::clamp(((a.transpose() * b).trace() - 1.0) / 2.0, -1.0, 1.0);
  return std::acos(c) / kDeg;
}

struct Agreement {
  double rotation_deg = 0.0;  // worst global joint rotation difference
  double position = 0.0;      // worst position difference of joints whose offset chain agrees
  int same_offset_joints = 0;
};

// FK of the ASF/AMC vs the third-party BVH of the same take (its frame k+1 = AMC frame k).
Agreement compare_with_bvh(const Skeleton& s, const Motion& m, const BvhFile& bvh, double scale) {
  const int nj = s.num_joints();
  std::vector<bool> same(static_cast<std::size_t>(nj));
  Agreement a;
  for (int j = 0; j < nj; ++j) {
    const bool here = (s.joint(j).offset * scale - bvh.skeleton.joint(j).offset).norm() < 1e-3;
    same[static_cast<std::size_t>(j)] = j == 0 || (here && same[static_cast<std::size_t>(s.joint(j).parent)]);
    a.same_offset_joints += same[static_cast<std::size_t>(j)];
  }
  std::vector<RigidTransform> ga(static_cast<std::size_t>(nj)), gb(static_cast<std::size_t>(nj));
  for (int f = 0; f < m.num_frames; ++f) {
    forward_kinematics(s, m.frame(f), ga.data());
    forward_kinematics(bvh.skeleton, bvh.motion.frame(f + 1), gb.data());
    for (std::size_t j = 0; j < ga.size(); ++j) {
      a.rotation_deg = std::max(a.rotation_deg, angle_deg(ga[j].rotation, gb[j].rotation));
      if (same[j]) a.position = std::max(a.position, (ga[j].translation * scale - gb[j].translation).norm());
    }
  }
  return a;
}

TEST(AsfSemantics, MatchesThirdPartyBvhOfTheSameTake) {
  KINREPAIR_REQUIRE_DATA();
  const AsfSkeleton asf = read_asf(data_file("takes/cmu-01_01/01.asf"));
  const AmcFile amc = read_amc(data_file("takes/cmu-01_01/01_01.amc"), asf);
  const BvhFile bvh = read_bvh(data_file("takes/cmu-01_01/01_01.bvh"));
  ASSERT_EQ(bvh.motion.num_frames, amc.motion.num_frames + 1);
  ASSERT_EQ(bvh.skeleton.num_joints(), asf.skeleton.num_joints());
  // Frame 1 of the BVH is a T-pose: every rotation zero.
  for (int c = 3; c < bvh.skeleton.num_channels(); ++c) EXPECT_NEAR(bvh.motion.at(0, c), 0.0, 17.01 * kDeg);
  // Unit: least-squares scale of the BVH offsets against ASF direction * length.
  double num = 0.0, den = 0.0;
  for (int j = 1; j < asf.skeleton.num_joints(); ++j) {
    const double a = asf.skeleton.joint(j).offset.norm(), b = bvh.skeleton.joint(j).offset.norm();
    if (b > 1e-6) num += a * b, den += a * a;
  }
  const double scale = num / den;
  EXPECT_NEAR(scale, 1.0, 1e-4);
  const Agreement ok = compare_with_bvh(asf.skeleton, amc.motion, bvh, scale);
  // The BVH prints 4 decimals of a degree; every joint of every frame agrees to well under 0.01 degree.
  EXPECT_LT(ok.rotation_deg, 0.01);
  // The conversion drops the thorax and wrist bone lengths (zero offsets for the neck, clavicles,
  // hand); the 14 joints of legs and lower spine keep theirs and agree in position.
  EXPECT_EQ(ok.same_offset_joints, 14);
  EXPECT_LT(ok.position, 1e-3);

  // Controls: each plausible misreading of the Acclaim semantics is far off.
  std::vector<Joint> swapped = asf.skeleton.joints();  // C^T R C instead of C R C^T
  for (Joint& j : swapped) std::swap(j.pre_rotation, j.post_rotation);
  EXPECT_GT(compare_with_bvh(Skeleton(swapped), amc.motion, bvh, scale).rotation_deg, 10.0);
  std::vector<Joint> axis_reversed = asf.skeleton.joints();  // C = Rx Ry Rz for "XYZ"
  for (Joint& j : axis_reversed) {
    const Eigen::Matrix3d c = j.pre_rotation;
    const Eigen::Vector3d zyx = matrix_to_euler(c, {Axis::kZ, Axis::kY, Axis::kX});
    j.pre_rotation = euler_to_matrix({Axis::kX, Axis::kY, Axis::kZ}, {zyx[2], zyx[1], zyx[0]});
    j.post_rotation = j.pre_rotation.transpose();
  }
  EXPECT_GT(compare_with_bvh(Skeleton(axis_reversed), amc.motion, bvh, scale).rotation_deg, 10.0);
  // dof rotations composed in listed order (Rx Ry Rz for "rx ry rz"): same values, channel order flipped.
  std::vector<Joint> listed = asf.skeleton.joints();
  Motion m = amc.motion;
  for (Joint& j : listed) {
    const auto first_rot =
        std::find_if(j.channels.begin(), j.channels.end(), [](Dof d) { return is_rotation(d); });
    const auto offset = first_rot - j.channels.begin();
    std::reverse(first_rot, j.channels.end());
    for (int f = 0; f < m.num_frames; ++f)
      std::reverse(m.frame(f) + j.first_channel + offset, m.frame(f) + j.first_channel + j.num_channels());
  }
  EXPECT_GT(compare_with_bvh(Skeleton(listed), m, bvh, scale).rotation_deg, 10.0);
}

TEST(AsfUnits, TibiaLengthMatchesKneeAnkleMarkers) {
  KINREPAIR_REQUIRE_DATA();
  // metres = value / length * 0.0254: the tibia (knee joint to ankle joint) against the mean
  // distance of the lateral knee and ankle markers (both on the joint axes) of the same take.
  const AsfSkeleton asf = read_asf(data_file("takes/cmu-135_02/135.asf"));
  const Skeleton& s = asf.skeleton;
  const double tibia = s.joint(s.find_joint("lfoot")).offset.norm() * s.metres_per_unit();
  const MarkerTake take = c3d::to_marker_take(c3d::read(data_file("takes/cmu-135_02/135_02.c3d")));
  const int knee = take.find_marker("LKNE"), ankle = take.find_marker("LANK");
  ASSERT_GE(knee, 0);
  ASSERT_GE(ankle, 0);
  double sum = 0.0;
  int n = 0;
  for (int f = 0; f < take.num_frames(); ++f)
    if (take.valid(f, knee) && take.valid(f, ankle)) {
      sum += (take.position(f, knee) - take.position(f, ankle)).norm();
      ++n;
    }
  ASSERT_GT(n, 5000);
  // Measured 0.428 m (joints) vs 0.435 m (markers); a centimetre or a value*length reading would be
  // off by a factor > 2.
  EXPECT_NEAR(sum / n / tibia, 1.0, 0.05);
}

// Done-when: AMC+ASF -> BVH -> FK equals AMC+ASF -> FK for all joints and frames within 1e-6 m.
TEST(AmcToBvh, ConversionKeepsFkWithinMicrometre) {
  KINREPAIR_REQUIRE_DATA();
  testing::TempDir tmp;
  const fs::path asf_path = data_file("takes/cmu-135_02/135.asf"),
                 amc_path = data_file("takes/cmu-135_02/135_02.amc");
  const AsfSkeleton asf = read_asf(asf_path);
  const AmcFile amc = read_amc(amc_path, asf);
  ASSERT_EQ(amc.motion.num_frames, 5202);
  const auto reference = joint_positions(asf.skeleton, amc.motion);
  for (const double out_unit : {0.0, 1.0, 0.01}) {
    SCOPED_TRACE(out_unit);
    AmcToBvhOptions options;
    options.output_metres_per_unit = out_unit;
    const fs::path out = tmp / "out.bvh";
    convert_amc_to_bvh(asf_path, amc_path, out, options);
    const double mpu = out_unit > 0 ? out_unit : asf.skeleton.metres_per_unit();
    const BvhFile bvh = read_bvh(out, {mpu, false});
    ASSERT_EQ(bvh.motion.num_frames, 5202);
    ASSERT_EQ(bvh.skeleton.num_joints(), 31);
    EXPECT_DOUBLE_EQ(bvh.motion.frame_time, 1.0 / 120.0);
    for (int j = 0; j < 31; ++j) EXPECT_EQ(bvh.skeleton.joint(j).name, asf.skeleton.joint(j).name);
    // Every joint with a rotation has three distinct rotation channels (Blender's importer takes
    // 0 or 3): CMU's 1- and 2-dof bones (clavicles, knees, feet, ...) get zeros for the others;
    // translations are the ASF's (the root's three).
    int padded = 0;
    for (int j = 0; j < 31; ++j) {
      std::vector<int> axes, translations;
      for (Dof d : bvh.skeleton.joint(j).channels) (is_rotation(d) ? axes : translations).push_back(dof_axis(d));
      int own = 0, own_translations = 0;
      for (Dof d : asf.skeleton.joint(j).channels) (is_rotation(d) ? own : own_translations) += 1;
      SCOPED_TRACE(bvh.skeleton.joint(j).name);
      EXPECT_EQ(translations.size(), static_cast<std::size_t>(own_translations));
      ASSERT_EQ(axes.size(), 3u);  // joints without channels (hip joints) get three zeros too (pad_empty_joints)
      if (own == 0) continue;
      EXPECT_TRUE(axes[0] != axes[1] && axes[1] != axes[2] && axes[0] != axes[2]);
      if (own < 3) ++padded;
    }
    EXPECT_EQ(padded, 18);
    const auto converted = joint_positions(bvh.skeleton, bvh.motion);
    double worst = 0.0;
    for (std::size_t i = 0; i < reference.size(); ++i)
      worst = std::max(worst, (reference[i] * asf.skeleton.metres_per_unit() - converted[i] * mpu).norm());
    EXPECT_LT(worst, 1e-6);
    // End sites too, in the last frame.
    std::vector<RigidTransform> ga(31), gb(31);
    std::vector<Eigen::Vector3d> ea(7), eb(7);
    forward_kinematics(asf.skeleton, amc.motion.frame(5201), ga.data());
    forward_kinematics(bvh.skeleton, bvh.motion.frame(5201), gb.data());
    ASSERT_EQ(bvh.skeleton.num_end_sites(), 7);
    end_site_positions(asf.skeleton, ga.data(), ea.data());
    end_site_positions(bvh.skeleton, gb.data(), eb.data());
    for (int e = 0; e < 7; ++e)
      EXPECT_LT((ea[e] * asf.skeleton.metres_per_unit() - eb[e] * mpu).norm(), 1e-6);
  }
  // Never over an input.
  EXPECT_THROW(convert_amc_to_bvh(asf_path, amc_path, amc_path), FileError);
}

}  // namespace
}  // namespace kinrepair
