// End-to-end tests of the CLI's glTF outputs: `solve --gltf`, `repair --gltf`, `convert ... .glb`, and their
// errors. Where the joints land in real viewers is tested by tests/browser (three.js) and tests/blender.
#include <gtest/gtest.h>
#include <tiny_gltf.h>

#include <filesystem>

#include "kinrepair/core/file_io.h"
#include "kinrepair/core/marker_take.h"
#include "kinrepair/calibrate/inputs.h"
#include "test_support.h"

namespace kinrepair {
namespace {

using testing::quoted;
using testing::run_cli;
using testing::TempDir;

tinygltf::Model load(const std::filesystem::path& path) {
  const std::string bytes = read_file(path);
  tinygltf::Model model;
  tinygltf::TinyGLTF loader;
  std::string err, warn;
  EXPECT_TRUE(loader.LoadBinaryFromMemory(&model, &err, &warn, reinterpret_cast<const unsigned char*>(bytes.data()),
                                          static_cast<unsigned int>(bytes.size())))
      << err;
  return model;
}

int count_named(const tinygltf::Model& model, const std::string& name) {
  int n = 0;
  for (const auto& node : model.nodes) n += node.name == name;
  return n;
}

class CliGltf : public ::testing::Test {
 protected:
  void SetUp() override {
    take_ = dir_ / "walk.c3d";
    ASSERT_EQ(run_cli("synth -o " + quoted(take_) + " --template cmu41 --frames 120 -q").exit_code, 0);
  }
  TempDir dir_;
  std::filesystem::path take_;
};

TEST_F(CliGltf, SolveWritesTheSkeletonAndTheMarkers) {
  const auto glb = dir_ / "walk.glb";
  const auto r = run_cli("solve " + quoted(take_) + " --template cmu41 --gltf " + quoted(glb));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.err.find("wrote " + glb.string()), std::string::npos) << r.err;
  const tinygltf::Model model = load(glb);
  const MarkerTake take = read_marker_take(take_);
  ASSERT_EQ(count_named(model, "markers"), 1);
  int markers_node = 0;
  while (model.nodes[markers_node].name != "markers") ++markers_node;
  EXPECT_EQ(model.nodes[markers_node].children.size(), static_cast<std::size_t>(take.num_markers()));
  EXPECT_EQ(count_named(model, "root"), 1);  // the cmu41 skeleton's root joint
  ASSERT_EQ(model.animations.size(), 1u);
  EXPECT_EQ(model.accessors[model.animations[0].samplers[0].input].count, 120u);

  const auto bare = dir_ / "bare.glb";
  ASSERT_EQ(run_cli("solve " + quoted(take_) + " --template cmu41 --gltf " + quoted(bare) + " --gltf-no-markers -q")
                .exit_code,
            0);
  EXPECT_EQ(count_named(load(bare), "markers"), 0);
}

TEST_F(CliGltf, SolveNeedsAnOutput) {
  const auto r = run_cli("solve " + quoted(take_) + " --template cmu41");
  EXPECT_NE(r.exit_code, 0);
  EXPECT_NE(r.err.find("give -o OUT.bvh, --gltf OUT.glb or both"), std::string::npos) << r.err;
  // Never over the input.
  const auto over = run_cli("solve " + quoted(take_) + " --template cmu41 --gltf " + quoted(take_));
  EXPECT_NE(over.exit_code, 0);
  EXPECT_TRUE(read_marker_take(take_).num_frames() == 120);
}

TEST_F(CliGltf, RepairWritesTheFinalSolveWithTheRepairedMarkers) {
  const auto glb = dir_ / "repaired.glb";
  const auto r = run_cli("repair " + quoted(take_) + " --template cmu41 -o " + quoted(dir_ / "repaired.c3d") +
                         " --gltf " + quoted(glb) + " -q");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const tinygltf::Model model = load(glb);
  EXPECT_EQ(count_named(model, "markers"), 1);
  EXPECT_EQ(model.skins.size(), 1u);

  const auto many = run_cli("repair " + quoted(take_) + " " + quoted(take_) + " --template cmu41 --out-dir " +
                            quoted(dir_ / "out") + " --gltf " + quoted(glb));
  EXPECT_NE(many.exit_code, 0);
  EXPECT_NE(many.err.find("--gltf belongs to one take"), std::string::npos) << many.err;

  // Many takes into a folder: --gltf-each writes DIR/<take>.glb beside each take's other outputs.
  const auto second = dir_ / "run.c3d";
  ASSERT_EQ(run_cli("synth -o " + quoted(second) + " --template cmu41 --frames 90 -q").exit_code, 0);
  const auto out = dir_ / "out";
  const auto each = run_cli("repair " + quoted(take_) + " " + quoted(second) + " --template cmu41 --out-dir " +
                            quoted(out) + " --gltf-each -q");
  ASSERT_EQ(each.exit_code, 0) << each.err;
  for (const auto& [stem, frames] : {std::pair<std::string, std::size_t>{"walk", 120}, {"run", 90}}) {
    for (const char* ext : {".c3d", ".bvh", ".json", ".html"}) EXPECT_TRUE(std::filesystem::exists(out / (stem + ext))) << stem << ext;
    const tinygltf::Model m = load(out / (stem + ".glb"));
    EXPECT_EQ(count_named(m, "markers"), 1) << stem;
    ASSERT_EQ(m.animations.size(), 1u) << stem;
    EXPECT_EQ(m.accessors[m.animations[0].samplers[0].input].count, frames) << stem;
  }
  const auto alone = run_cli("repair " + quoted(take_) + " --template cmu41 -o " + quoted(dir_ / "a.c3d") + " --gltf-each");
  EXPECT_NE(alone.exit_code, 0);
  EXPECT_NE(alone.err.find("--gltf-each goes with --out-dir"), std::string::npos) << alone.err;
  EXPECT_FALSE(std::filesystem::exists(dir_ / "a.c3d"));
}

TEST_F(CliGltf, ConvertTakesSkeletonsNotMarkers) {
  const auto markers = run_cli("convert " + quoted(take_) + " " + quoted(dir_ / "x.glb"));
  EXPECT_NE(markers.exit_code, 0);
  EXPECT_NE(markers.err.find("markers need a solve first"), std::string::npos) << markers.err;
  EXPECT_FALSE(std::filesystem::exists(dir_ / "x.glb"));

  const auto bvh = dir_ / "walk.bvh";
  ASSERT_EQ(run_cli("solve " + quoted(take_) + " --template cmu41 -o " + quoted(bvh) + " -q").exit_code, 0);
  // The unit guessed and said; given, nothing to say; a bad one refused before anything is written.
  const auto guessed = run_cli("convert " + quoted(bvh) + " " + quoted(dir_ / "g.glb"));
  ASSERT_EQ(guessed.exit_code, 0) << guessed.err;
  EXPECT_NE(guessed.err.find("a BVH does not say its unit: taken as CMU ASF units"), std::string::npos) << guessed.err;
  const auto given = run_cli("convert " + quoted(bvh) + " " + quoted(dir_ / "c.glb") + " --bvh-unit cm");
  ASSERT_EQ(given.exit_code, 0) << given.err;
  EXPECT_EQ(given.err.find("does not say its unit"), std::string::npos) << given.err;
  const auto bad = run_cli("convert " + quoted(bvh) + " " + quoted(dir_ / "b.glb") + " --bvh-unit furlong");
  EXPECT_NE(bad.exit_code, 0);
  EXPECT_NE(bad.err.find("--bvh-unit furlong: give m, cm, mm, in or metres per unit"), std::string::npos) << bad.err;
  EXPECT_FALSE(std::filesystem::exists(dir_ / "b.glb"));
  // The same motion in centimetres is 1/0.0564 of the guessed size: compare a joint's rest offset.
  const tinygltf::Model g = load(dir_ / "g.glb"), c = load(dir_ / "c.glb");
  int lfemur = 0;
  while (g.nodes[lfemur].name != "lfemur") ++lfemur;
  ASSERT_EQ(g.nodes[lfemur].translation.size(), 3u);
  EXPECT_NEAR(g.nodes[lfemur].translation[1] / c.nodes[lfemur].translation[1], 0.0254 / 0.45 / 0.01, 1e-4);
}

}  // namespace
}  // namespace kinrepair
