// glTF export: the .glb read back by tinygltf's own loader, its node hierarchy evaluated here by the
// glTF rules (node matrix = T * R * S, world = parent world * local; animation keys at frame times),
// and compared with the project's forward kinematics placed in the lab and turned Y-up.
#include "kinrepair/io/gltf.h"

#include <gtest/gtest.h>
#include <tiny_gltf.h>

#include <Eigen/Geometry>
#include <cmath>
#include <cstring>
#include <functional>

#include "kinrepair/core/error.h"
#include "kinrepair/core/file_io.h"
#include "kinrepair/io/asf_amc.h"
#include "kinrepair/io/bvh.h"
#include "kinrepair/io/convert.h"
#include "kinrepair/skeleton/forward_kinematics.h"
#include "test_support.h"

namespace kinrepair {
namespace {

using testing::TempDir;

tinygltf::Model load_glb(const std::string& bytes) {
  tinygltf::Model model;
  tinygltf::TinyGLTF loader;
  std::string err, warn;
  const bool ok = loader.LoadBinaryFromMemory(&model, &err, &warn, reinterpret_cast<const unsigned char*>(bytes.data()),
                                              static_cast<unsigned int>(bytes.size()));
  EXPECT_TRUE(ok) << err;
  EXPECT_EQ(warn, "");
  return model;
}

// Element i of a float accessor with n components.
std::vector<double> read_floats(const tinygltf::Model& model, int accessor_index, std::size_t i, int n) {
  const tinygltf::Accessor& a = model.accessors[accessor_index];
  const tinygltf::BufferView& v = model.bufferViews[a.bufferView];
  EXPECT_EQ(a.componentType, TINYGLTF_COMPONENT_TYPE_FLOAT);
  const unsigned char* p = model.buffers[v.buffer].data.data() + v.byteOffset + a.byteOffset + i * n * sizeof(float);
  std::vector<double> out(n);
  for (int k = 0; k < n; ++k) {
    float f;
    std::memcpy(&f, p + k * sizeof(float), sizeof(float));
    out[k] = f;
  }
  return out;
}

// World transforms of every node at key `key` of animation 0 (the static TRS where not animated).
std::vector<Eigen::Affine3d> world_at_key(const tinygltf::Model& model, std::size_t key) {
  const std::size_t n = model.nodes.size();
  std::vector<Eigen::Vector3d> t(n, Eigen::Vector3d::Zero()), s(n, Eigen::Vector3d::Ones());
  std::vector<Eigen::Quaterniond> r(n, Eigen::Quaterniond::Identity());
  for (std::size_t i = 0; i < n; ++i) {
    const tinygltf::Node& node = model.nodes[i];
    if (node.translation.size() == 3) t[i] = {node.translation[0], node.translation[1], node.translation[2]};
    if (node.rotation.size() == 4) r[i] = Eigen::Quaterniond(node.rotation[3], node.rotation[0], node.rotation[1], node.rotation[2]);
    if (node.scale.size() == 3) s[i] = {node.scale[0], node.scale[1], node.scale[2]};
  }
  if (!model.animations.empty())
    for (const auto& channel : model.animations[0].channels) {
      const int out = model.animations[0].samplers[channel.sampler].output;
      if (channel.target_path == "translation") {
        const auto v = read_floats(model, out, key, 3);
        t[channel.target_node] = {v[0], v[1], v[2]};
      } else if (channel.target_path == "rotation") {
        const auto v = read_floats(model, out, key, 4);
        r[channel.target_node] = Eigen::Quaterniond(v[3], v[0], v[1], v[2]);
      } else if (channel.target_path == "scale") {
        const auto v = read_floats(model, out, key, 3);
        s[channel.target_node] = {v[0], v[1], v[2]};
      }
    }
  std::vector<int> parent(n, -1);
  for (std::size_t i = 0; i < n; ++i)
    for (int c : model.nodes[i].children) parent[c] = static_cast<int>(i);
  std::vector<Eigen::Affine3d> world(n);
  std::vector<bool> done(n, false);
  std::function<void(int)> solve = [&](int i) {
    if (done[i]) return;
    Eigen::Affine3d local = Eigen::Translation3d(t[i]) * r[i].normalized() * Eigen::Scaling(s[i]);
    if (parent[i] >= 0) {
      solve(parent[i]);
      world[i] = world[parent[i]] * local;
    } else {
      world[i] = local;
    }
    done[i] = true;
  };
  for (std::size_t i = 0; i < n; ++i) solve(static_cast<int>(i));
  return world;
}

int node_named(const tinygltf::Model& model, const std::string& name) {
  for (std::size_t i = 0; i < model.nodes.size(); ++i)
    if (model.nodes[i].name == name) return static_cast<int>(i);
  return -1;
}

// A small skeleton with every kind of joint: a root with translations, a 3-dof joint, a 1-dof joint
// with pre/post rotations (as ASF bones have), a joint without channels and an end site.
Skeleton test_skeleton() {
  std::vector<Joint> joints(4);
  joints[0].name = "root";
  joints[0].channels = {Dof::kTx, Dof::kTy, Dof::kTz, Dof::kRz, Dof::kRy, Dof::kRx};
  joints[1].name = "thigh";
  joints[1].parent = 0;
  joints[1].offset = {0.1, -0.05, 0.0};
  joints[1].channels = {Dof::kRx, Dof::kRy, Dof::kRz};
  joints[2].name = "shin";
  joints[2].parent = 1;
  joints[2].offset = {0.0, -0.4, 0.02};
  const Eigen::Matrix3d c = Eigen::AngleAxisd(0.3, Eigen::Vector3d(1, 2, 3).normalized()).toRotationMatrix();
  joints[2].pre_rotation = c;
  joints[2].post_rotation = c.transpose();
  joints[2].channels = {Dof::kRx};
  joints[2].end_site = Eigen::Vector3d(0.0, -0.42, 0.0);
  joints[3].name = "spine";
  joints[3].parent = 0;
  joints[3].offset = {0.0, 0.2, 0.0};
  joints[3].end_site = Eigen::Vector3d(0.0, 0.3, 0.0);
  return Skeleton(joints, 1.0);
}

Motion test_motion(const Skeleton& s, int frames) {
  Motion m(frames, s.num_channels(), 1.0 / 100.0);
  for (int f = 0; f < frames; ++f)
    for (int c = 0; c < s.num_channels(); ++c)
      m.at(f, c) = is_rotation(s.channel_dof(c)) ? 1.2 * std::sin(0.05 * f + c) : 10.0 * std::cos(0.03 * f + c);
  return m;
}

TEST(Gltf, NodesFollowForwardKinematicsInTheLab) {
  const Skeleton skeleton = test_skeleton();
  const Motion motion = test_motion(skeleton, 80);
  GltfWriteOptions options;
  options.placement.scale = 0.01;  // centimetres
  options.placement.rotation = Eigen::AngleAxisd(0.7, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  options.placement.translation = {0.5, -1.0, 0.02};
  options.up_axis = 2;
  const tinygltf::Model model = load_glb(format_glb(skeleton, motion, options));
  ASSERT_EQ(model.animations.size(), 1u);
  // Z-up lab to Y-up by hand: (x, y, z) -> (x, z, -y).
  auto to_gltf = [](const Eigen::Vector3d& lab) { return Eigen::Vector3d(lab.x(), lab.z(), -lab.y()); };
  std::vector<RigidTransform> g(static_cast<std::size_t>(skeleton.num_joints()));
  double worst = 0.0;
  for (int f : {0, 1, 37, 79}) {
    forward_kinematics(skeleton, motion.frame(f), g.data());
    const auto world = world_at_key(model, static_cast<std::size_t>(f));
    for (int j = 0; j < skeleton.num_joints(); ++j) {
      const int node = node_named(model, skeleton.joint(j).name);
      ASSERT_GE(node, 0) << skeleton.joint(j).name;
      const Eigen::Vector3d expected = to_gltf(options.placement.to_lab(g[j].translation));
      worst = std::max(worst, (world[node].translation() - expected).norm());
      // Orientation too: a joint's frame axes, in the lab, turned Y-up.
      const Eigen::Matrix3d expected_rotation =
          gltf_up_rotation(2) * options.placement.rotation * g[j].rotation;
      EXPECT_LT((world[node].linear() - expected_rotation).norm(), 1e-5) << skeleton.joint(j).name << " frame " << f;
    }
  }
  EXPECT_LT(worst, 1e-6);  // float32 keys of centimetre lengths: far below 0.1 mm
  // Key times are the frame times.
  const int input = model.animations[0].samplers[0].input;
  EXPECT_NEAR(read_floats(model, input, 37, 1)[0], 0.37, 1e-6);
  EXPECT_EQ(model.accessors[input].count, 80u);
}

TEST(Gltf, StickFigureSkinIsBoundInTheRestPose) {
  const Skeleton skeleton = test_skeleton();
  const Motion motion = test_motion(skeleton, 5);
  GltfWriteOptions options;
  options.up_axis = 1;
  const tinygltf::Model model = load_glb(format_glb(skeleton, motion, options));
  ASSERT_EQ(model.skins.size(), 1u);
  const tinygltf::Skin& skin = model.skins[0];
  ASSERT_EQ(skin.joints.size(), 4u);
  // Each inverse bind matrix undoes its joint's rest world transform (the static node TRS).
  std::vector<RigidTransform> rest(4);
  const std::vector<double> zeros(static_cast<std::size_t>(skeleton.num_channels()), 0.0);
  forward_kinematics(skeleton, zeros.data(), rest.data());
  for (int j = 0; j < 4; ++j) {
    const auto m = read_floats(model, skin.inverseBindMatrices, static_cast<std::size_t>(j), 16);
    Eigen::Matrix4d ibm;
    for (int c = 0; c < 4; ++c)
      for (int r = 0; r < 4; ++r) ibm(r, c) = m[c * 4 + r];
    EXPECT_LT((ibm * rest[j].matrix() - Eigen::Matrix4d::Identity()).norm(), 1e-5) << j;
    EXPECT_EQ(model.nodes[skin.joints[j]].name, skeleton.joint(j).name);
  }
  // Bones: thigh -> shin, shin -> its end site, root -> thigh and spine, spine -> its end site: 5 shapes.
  const int mesh_node = node_named(model, "stick figure");
  ASSERT_GE(mesh_node, 0);
  const auto& primitive = model.meshes[model.nodes[mesh_node].mesh].primitives[0];
  EXPECT_EQ(model.accessors[primitive.attributes.at("POSITION")].count, 5u * 6u);
  EXPECT_TRUE(primitive.attributes.count("JOINTS_0") && primitive.attributes.count("WEIGHTS_0"));
}

TEST(Gltf, MarkersAreAnimatedAndHiddenWhereNotSeen) {
  const Skeleton skeleton = test_skeleton();
  const Motion motion = test_motion(skeleton, 10);
  MarkerTake markers(10, 2);
  markers.labels = {"LASI", ""};
  for (int f = 0; f < 10; ++f) {
    markers.set(f, 0, {0.1 * f, 0.2, 1.0});
    if (f < 3 || f > 6) markers.set(f, 1, {1.0, 2.0, 0.5 + f});
  }
  const tinygltf::Model model = load_glb(format_glb(skeleton, motion, {}, &markers));
  const int always = node_named(model, "LASI"), sometimes = node_named(model, "marker 2");
  ASSERT_GE(always, 0);
  ASSERT_GE(sometimes, 0);
  for (int f : {0, 4, 9}) {
    const auto world = world_at_key(model, static_cast<std::size_t>(f));
    const Eigen::Vector3d lab(0.1 * f, 0.2, 1.0);
    EXPECT_LT((world[always].translation() - Eigen::Vector3d(lab.x(), lab.z(), -lab.y())).norm(), 1e-6);
    const double s = world[sometimes].linear().norm();
    if (f == 4) {
      EXPECT_EQ(s, 0.0);  // not seen: scaled to nothing
    } else {
      EXPECT_GT(s, 1.0);
    }
  }
  // The always-seen marker has no scale channel; the other one has a STEP one.
  int scale_channels = 0;
  for (const auto& c : model.animations[0].channels)
    if (c.target_path == "scale") {
      ++scale_channels;
      EXPECT_EQ(c.target_node, sometimes);
      EXPECT_EQ(model.animations[0].samplers[c.sampler].interpolation, "STEP");
    }
  EXPECT_EQ(scale_channels, 1);
}

TEST(Gltf, BadInputIsRefused) {
  const Skeleton skeleton = test_skeleton();
  Motion motion = test_motion(skeleton, 4);
  GltfWriteOptions options;
  EXPECT_THROW(format_glb(skeleton, Motion(4, 3, 0.01), options), Error);
  EXPECT_THROW(format_glb(skeleton, Motion(0, skeleton.num_channels(), 0.01), options), Error);
  EXPECT_THROW(format_glb(skeleton, Motion(4, skeleton.num_channels(), 0.0), options), Error);
  options.placement.scale = 0.0;
  EXPECT_THROW(format_glb(skeleton, motion, options), Error);
  options.placement.scale = 1.0;
  options.up_axis = 3;
  EXPECT_THROW(format_glb(skeleton, motion, options), Error);
  options.up_axis = 2;
  options.placement.rotation(0, 0) = 2.0;
  EXPECT_THROW(format_glb(skeleton, motion, options), Error);
  options.placement.rotation.setIdentity();
  motion.at(2, 4) = std::nan("");
  try {
    format_glb(skeleton, motion, options);
    FAIL() << "a NaN was written";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("frame 2, channel 4"), std::string::npos) << e.what();
  }
  MarkerTake short_take(3, 1);
  EXPECT_THROW(format_glb(skeleton, test_motion(skeleton, 4), {}, &short_take), Error);
}

TEST(GltfReal, AmcOfCmu135MatchesForwardKinematics) {
  if (!testing::have_data()) GTEST_SKIP() << "no data";
  const auto asf_path = testing::data_file("takes/cmu-135_02/135.asf");
  const auto amc_path = testing::data_file("takes/cmu-135_02/135_02.amc");
  TempDir dir;
  convert_file(amc_path, dir / "135_02.glb", {.skeleton = asf_path});
  const tinygltf::Model model = load_glb(read_file(dir / "135_02.glb"));
  const AsfSkeleton asf = read_asf(asf_path);
  const Motion motion = read_amc(amc_path, asf).motion;
  const double mpu = asf.skeleton.metres_per_unit();
  ASSERT_GT(mpu, 0.05);
  ASSERT_EQ(model.accessors[model.animations[0].samplers[0].input].count, static_cast<std::size_t>(motion.num_frames));
  std::vector<RigidTransform> g(static_cast<std::size_t>(asf.skeleton.num_joints()));
  double worst = 0.0;
  for (int f : {0, motion.num_frames / 2, motion.num_frames - 1}) {
    forward_kinematics(asf.skeleton, motion.frame(f), g.data());
    const auto world = world_at_key(model, static_cast<std::size_t>(f));
    for (int j = 0; j < asf.skeleton.num_joints(); ++j) {
      const int node = node_named(model, asf.skeleton.joint(j).name);
      ASSERT_GE(node, 0);
      worst = std::max(worst, (world[node].translation() - mpu * g[j].translation).norm());  // Y-up already
    }
  }
  EXPECT_LT(worst, 1e-5);  // metres: 0.01 mm
}

TEST(GltfReal, BvhUnitIsGuessedFromTheSkeletonSize) {
  if (!testing::have_data()) GTEST_SKIP() << "no data";
  // CMU's BVH conversion of 01_01: its hips-to-head and foot-to-hand sizes are those of a person in
  // CMU ASF units (the ASF 01.asf of the same subject says 0.0254 / 0.45 m per unit).
  const BvhFile bvh = read_bvh(testing::data_file("takes/cmu-01_01/01_01.bvh"));
  const BvhUnitGuess guess = bvh_unit_guess(bvh.skeleton);
  EXPECT_EQ(guess.name, "CMU ASF units (0.0564 m)") << guess.extent_units;
  EXPECT_NEAR(guess.extent_units * guess.metres_per_unit, 1.7, 0.6);
  // The same skeleton in centimetres and in millimetres.
  std::vector<Joint> joints = bvh.skeleton.joints();
  for (double to_cm : {0.0254 / 0.45 / 0.01, 0.0254 / 0.45 / 0.001}) {
    std::vector<Joint> scaled = joints;
    for (Joint& j : scaled) {
      j.offset *= to_cm;
      if (j.end_site) *j.end_site *= to_cm;
    }
    const BvhUnitGuess g = bvh_unit_guess(Skeleton(scaled));
    EXPECT_EQ(g.name, to_cm < 10 ? "centimetres" : "millimetres");
  }
}

}  // namespace
}  // namespace kinrepair
