// The neural model: hand-built forward pass, file round trip, loader errors, the shipped model
// against LibTorch's outputs (tests/neural).
#include <cmath>
#include <string>

#include <Eigen/Geometry>
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "kinrepair/core/error.h"
#include "kinrepair/neural/features.h"
#include "kinrepair/neural/model.h"

namespace kinrepair {
namespace {

// 3 markers, 1 joint, width 2, 1 block: every number chosen so the output can be followed by hand.
NeuralModel tiny_model() {
  NeuralModel m;
  m.marker_set = "tiny";
  m.markers = {"A", "B", "C"};
  m.attachments = {{{"root", 1.0}}, {{"root", 1.0}}, {{"root", 0.5}, {"root", 0.5}}};
  m.joints = {"root"};
  m.parents = {-1};
  m.torso_markers = {"A", "B", "C"};
  m.torso_layout = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}};
  m.width = 2;
  m.blocks = 1;
  m.input_mean = Eigen::VectorXf::Zero(18);
  m.input_std = Eigen::VectorXf::Ones(18);
  m.input_std(0) = 2.0f;
  m.output_mean = Eigen::VectorXf::Ones(12);
  m.output_std = Eigen::VectorXf::Constant(12, 2.0f);
  m.allocate_layers();
  // h = relu(W_in x + b_in): row 0 takes x0, row 1 takes -x1, b = (0, 0.5).
  m.layers[0].weight(0, 0) = 1.0f;
  m.layers[0].weight(1, 1) = -1.0f;
  m.layers[0].bias << 0.0f, 0.5f;
  // Block: t = relu(W1 h + b1) with W1 = [[1, 0], [0, 0]], b1 = (0, -1); h = relu(h + W2 t + b2),
  // W2 = [[0, 0], [-3, 0]], b2 = 0.
  m.layers[1].weight(0, 0) = 1.0f;
  m.layers[1].bias << 0.0f, -1.0f;
  m.layers[2].weight(1, 0) = -3.0f;
  // y_i = i * h0 + 0.5 * h1 + 0.1.
  for (int i = 0; i < 12; ++i) {
    m.layers[3].weight(i, 0) = static_cast<float>(i);
    m.layers[3].weight(i, 1) = 0.5f;
    m.layers[3].bias(i) = 0.1f;
  }
  return m;
}

TEST(NeuralModel, HandBuiltForward) {
  const NeuralModel m = tiny_model();
  ASSERT_NO_THROW(m.validate());
  std::vector<float> x(18, 7.0f);  // features other than x0, x1 have zero weights
  x[0] = 2.0f;                     // normalised: 2 / 2 = 1
  x[1] = 0.25f;
  // h = relu(1, -0.25 + 0.5) = (1, 0.25); t = relu(1, -1) = (1, 0); h = relu(1 + 0, 0.25 - 3) = (1, 0);
  // y_i = i + 0.1; output = 2 y_i + 1 = 2 i + 1.2.
  std::vector<float> y(12);
  m.forward(x.data(), 1, y.data(), 1);
  for (int i = 0; i < 12; ++i) EXPECT_NEAR(y[i], 2.0f * i + 1.2f, 1e-6f) << i;
  // Batched over many frames and threads: the same answer per frame.
  const int frames = 1000;
  std::vector<float> xs(static_cast<std::size_t>(frames) * 18), ys(static_cast<std::size_t>(frames) * 12);
  for (int f = 0; f < frames; ++f) std::copy(x.begin(), x.end(), xs.begin() + 18 * f);
  m.forward(xs.data(), frames, ys.data(), 2);
  for (int f = 0; f < frames; ++f)
    for (int i = 0; i < 12; ++i) ASSERT_EQ(ys[static_cast<std::size_t>(12 * f + i)], y[i]);
}

TEST(NeuralModel, RoundTrip) {
  NeuralModel m = tiny_model();
  m.check_inputs = {std::vector<float>(18, 0.5f)};
  m.check_outputs = {std::vector<float>(12, -0.25f)};
  m.training_json = R"({"seed":3})";
  const std::string bytes = serialize_neural_model(m);
  const NeuralModel r = parse_neural_model(bytes, "tiny.krnn");
  EXPECT_EQ(r.markers, m.markers);
  EXPECT_EQ(r.joints, m.joints);
  EXPECT_EQ(r.torso_markers, m.torso_markers);
  EXPECT_EQ(r.width, 2);
  EXPECT_EQ(r.blocks, 1);
  EXPECT_EQ(nlohmann::json::parse(r.training_json)["seed"], 3);
  ASSERT_EQ(r.layers.size(), m.layers.size());
  for (std::size_t i = 0; i < m.layers.size(); ++i) {
    EXPECT_EQ(r.layers[i].weight, m.layers[i].weight);
    EXPECT_EQ(r.layers[i].bias, m.layers[i].bias);
  }
  EXPECT_EQ(r.input_std, m.input_std);
  EXPECT_EQ(r.check_outputs, m.check_outputs);
  EXPECT_EQ(serialize_neural_model(r), bytes);
}

TEST(NeuralModel, LoaderRejectsDamagedFiles) {
  const std::string bytes = serialize_neural_model(tiny_model());
  // Every truncation.
  for (std::size_t n = 0; n < bytes.size(); ++n) {
    EXPECT_THROW(parse_neural_model(std::string_view(bytes).substr(0, n), "t.krnn"), FileError) << n;
  }
  // Every single flipped byte (the hash catches the weights; the header fields fail before).
  for (std::size_t i = 0; i < bytes.size(); ++i) {
    std::string b = bytes;
    b[i] = static_cast<char>(b[i] ^ 0x5a);
    EXPECT_THROW(parse_neural_model(b, "t.krnn"), FileError) << i;
  }
  EXPECT_THROW(parse_neural_model(bytes + "x", "t.krnn"), FileError);
  try {
    parse_neural_model("KRNNMODL", "short.krnn");
    FAIL();
  } catch (const FileError& e) {
    EXPECT_NE(std::string(e.what()).find("short.krnn"), std::string::npos);
    EXPECT_NE(std::string(e.what()).find("file ends"), std::string::npos);
  }
  // A header that does not fit (width changed, hash recomputed by serialising another model).
  NeuralModel bad = tiny_model();
  bad.input_std(3) = 0.0f;
  EXPECT_THROW(serialize_neural_model(bad), Error);
}

TEST(NeuralFeatures, RigidFrameAndNearestRotation) {
  const Eigen::Matrix3d r = Eigen::AngleAxisd(0.7, Eigen::Vector3d(1, 2, 3).normalized()).toRotationMatrix();
  const Eigen::Vector3d t(0.3, -1.0, 2.0);
  std::vector<Eigen::Vector3d> a = {{0, 0, 0}, {0.2, 0, 0}, {0, 0.3, 0}, {0.1, 0.1, 0.2}, {-0.1, 0.2, 0.1}};
  std::vector<Eigen::Vector3d> b;
  for (const auto& p : a) b.push_back(r * p + t);
  b[4] += Eigen::Vector3d(5, 5, 5);  // invalid below: must be ignored
  std::vector<std::uint8_t> valid = {1, 1, 1, 1, 0};
  RigidTransform f;
  ASSERT_TRUE(fit_rigid_frame(a.data(), b.data(), valid.data(), 5, f));
  EXPECT_LT((f.rotation - r).norm(), 1e-12);
  EXPECT_LT((f.translation - t).norm(), 1e-12);
  valid = {1, 1, 0, 0, 0};
  EXPECT_FALSE(fit_rigid_frame(a.data(), b.data(), valid.data(), 5, f));
  std::vector<Eigen::Vector3d> line = {{0, 0, 0}, {1, 0, 0}, {2, 0, 0}};
  valid = {1, 1, 1};
  EXPECT_FALSE(fit_rigid_frame(line.data(), line.data(), valid.data(), 3, f));

  Eigen::Matrix3d noisy = r;
  noisy(0, 1) += 0.01;
  noisy(2, 2) -= 0.02;
  const Eigen::Matrix3d q = nearest_rotation(noisy);
  EXPECT_LT((q.transpose() * q - Eigen::Matrix3d::Identity()).norm(), 1e-12);
  EXPECT_NEAR(q.determinant(), 1.0, 1e-12);
  EXPECT_LT((q - r).norm(), 0.03);
  EXPECT_LT((nearest_rotation(-r) - r).norm(), 10.0);  // a reflection still gives a proper rotation
  EXPECT_NEAR(nearest_rotation(-r).determinant(), 1.0, 1e-12);

  float v[12];
  RigidTransform x;
  x.rotation = r;
  x.translation = t;
  transform_to_floats(x, v);
  const RigidTransform y = floats_to_transform(v);
  EXPECT_LT((y.rotation - r).norm(), 1e-6);
  EXPECT_LT((y.translation - t).norm(), 1e-6);
}

// The shipped model: the Eigen forward pass reproduces LibTorch's outputs stored by the trainer.
TEST(NeuralModel, ShippedModelMatchesLibTorch) {
  const std::filesystem::path path = default_model_path("cmu41");
  if (!std::filesystem::exists(path)) GTEST_SKIP() << "no shipped model at " << path;
  const NeuralModel m = load_default_model("cmu41");
  ASSERT_GE(m.check_inputs.size(), 4u);
  EXPECT_EQ(m.num_markers(), 41);
  EXPECT_EQ(m.num_joints(), 31);
  const int n = static_cast<int>(m.check_inputs.size());
  std::vector<float> in, out(static_cast<std::size_t>(n) * m.num_outputs());
  for (const auto& v : m.check_inputs) in.insert(in.end(), v.begin(), v.end());
  m.forward(in.data(), n, out.data(), 2);
  double worst = 0.0;
  for (int i = 0; i < n; ++i) {
    for (int k = 0; k < m.num_outputs(); ++k) {
      const double want = m.check_outputs[static_cast<std::size_t>(i)][static_cast<std::size_t>(k)];
      const double got = out[static_cast<std::size_t>(i) * m.num_outputs() + k];
      worst = std::max(worst, std::abs(got - want) / std::max(1.0, std::abs(want)));
    }
  }
  EXPECT_LT(worst, 1e-4);
  EXPECT_THROW(load_default_model("no-such-set"), Error);
}

}  // namespace
}  // namespace kinrepair
