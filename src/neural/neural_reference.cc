// The neural kinematic reference (neural/neural_reference.h).
#include "kinrepair/neural/neural_reference.h"

#include <algorithm>
#include <thread>

#include <fmt/format.h>
#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>
#include <tbb/task_arena.h>

#include "kinrepair/core/error.h"
#include "kinrepair/neural/features.h"
#include "kinrepair/skeleton/forward_kinematics.h"

namespace kinrepair {
namespace {

int resolve_threads(int n) {
  return n > 0 ? n : static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
}

template <typename Body>
void parallel_frames(int n, int threads, Body&& body) {
  if (n <= 0) return;
  tbb::task_arena arena(resolve_threads(threads));
  arena.execute([&] {
    tbb::parallel_for(tbb::blocked_range<int>(0, n, 256),
                      [&](const tbb::blocked_range<int>& r) { body(r.begin(), r.end()); });
  });
}

}  // namespace

NeuralReference::NeuralReference(std::shared_ptr<const NeuralModel> model, NeuralReferenceOptions options)
    : model_(std::move(model)), options_(options) {
  if (!model_) throw Error("neural reference: no model");
  model_->validate();
}

NeuralReference NeuralReference::with_default_model(const std::string& marker_set, NeuralReferenceOptions options) {
  return NeuralReference(std::make_shared<const NeuralModel>(load_default_model(marker_set)), options);
}

JointTrajectory NeuralReference::solve_markers(const Subject& subject, const std::vector<Eigen::Vector3d>& observed,
                                               const std::vector<std::uint8_t>& valid, int n, int num_threads,
                                               bool compact) const {
  const NeuralModel& model = *model_;
  const Skeleton& sk = subject.skeleton;
  const int lm_count = subject.layout.num_markers();
  if (observed.size() != static_cast<std::size_t>(n) * lm_count || valid.size() != observed.size())
    throw Error("neural reference: observed/valid sizes do not match frames x layout markers");
  const int m = model.num_markers(), nj = model.num_joints();
  // Model marker -> layout marker, model joint -> skeleton joint.
  std::vector<int> marker_of(static_cast<std::size_t>(m)), joint_of(static_cast<std::size_t>(nj));
  std::vector<std::string> missing;
  for (int k = 0; k < m; ++k) {
    marker_of[k] = subject.layout.find(model.markers[k]);
    if (marker_of[k] < 0) missing.push_back(model.markers[k]);
  }
  if (!missing.empty())
    throw Error(fmt::format("neural reference: the subject's layout lacks the model's ({}) markers {}",
                            model.marker_set, fmt::join(missing, ", ")));
  for (int j = 0; j < nj; ++j) {
    joint_of[j] = sk.find_joint(model.joints[j]);
    if (joint_of[j] < 0) missing.push_back(model.joints[j]);
  }
  if (!missing.empty())
    throw Error(fmt::format("neural reference: the subject's skeleton lacks the model's joints {}",
                            fmt::join(missing, ", ")));
  std::vector<int> model_joint_of_skeleton(static_cast<std::size_t>(sk.num_joints()), -1);
  for (int j = 0; j < nj; ++j) model_joint_of_skeleton[joint_of[j]] = j;

  // Offsets Z^ (metres): each marker's rest-pose position in the model's attachment joints' frames.
  std::vector<double> zeros(static_cast<std::size_t>(sk.num_channels()), 0.0);
  std::vector<RigidTransform> rest(static_cast<std::size_t>(sk.num_joints()));
  forward_kinematics(sk, zeros.data(), rest.data());
  std::vector<Eigen::Vector3d> zhat(static_cast<std::size_t>(m));
  for (int k = 0; k < m; ++k) {
    Eigen::Vector3d p = Eigen::Vector3d::Zero();
    for (const MarkerAttachment& a : subject.layout.markers[static_cast<std::size_t>(marker_of[k])].attachments)
      p += a.weight * rest[a.joint].apply(a.offset);
    Eigen::Vector3d z = Eigen::Vector3d::Zero();
    for (const NeuralAttachment& a : model.attachments[k]) {
      const int j = sk.find_joint(a.joint);
      if (j < 0) throw Error(fmt::format("neural reference: the subject's skeleton lacks joint {}", a.joint));
      z += a.weight * rest[j].inverse().apply(p);
    }
    zhat[k] = z * subject.lab.scale;
  }

  // Frames F from the valid torso markers.
  const int nt = static_cast<int>(model.torso_markers.size());
  std::vector<int> torso_layout_index(static_cast<std::size_t>(nt));
  for (int t = 0; t < nt; ++t) torso_layout_index[t] = subject.layout.find(model.torso_markers[t]);
  std::vector<RigidTransform> frames(static_cast<std::size_t>(n));
  std::vector<std::uint8_t> has_frame(static_cast<std::size_t>(n), 0);
  const int min_torso = std::max(3, options_.min_torso_markers);
  parallel_frames(n, num_threads, [&](int first, int last) {
    std::vector<Eigen::Vector3d> obs(static_cast<std::size_t>(nt));
    std::vector<std::uint8_t> ok(static_cast<std::size_t>(nt));
    for (int f = first; f < last; ++f) {
      int count = 0;
      for (int t = 0; t < nt; ++t) {
        const std::size_t i = static_cast<std::size_t>(f) * lm_count + torso_layout_index[t];
        ok[t] = valid[i];
        obs[t] = observed[i];
        count += ok[t];
      }
      if (count >= min_torso)
        has_frame[f] = fit_rigid_frame(model.torso_layout.data(), obs.data(), ok.data(), nt, frames[f]) ? 1 : 0;
    }
  });
  // Frames without: F of the nearest frame that has one (the earlier on ties).
  {
    std::vector<int> source(static_cast<std::size_t>(n), -1);
    int last = -1;
    for (int f = 0; f < n; ++f) {
      if (has_frame[f]) last = f;
      source[f] = last;
    }
    int next = -1;
    for (int f = n - 1; f >= 0; --f) {
      if (has_frame[f]) next = f;
      if (has_frame[f]) continue;
      const int prev = source[f];
      if (prev < 0 && next < 0) throw Error(fmt::format("neural reference: no frame has {} valid torso markers ({})",
                                                        min_torso, fmt::join(model.torso_markers, ", ")));
      source[f] = prev < 0 ? next : (next < 0 || f - prev <= next - f ? prev : next);
    }
    for (int f = 0; f < n; ++f)
      if (!has_frame[f]) frames[f] = frames[static_cast<std::size_t>(source[f])];
  }

  // Network inputs, the forward pass, and back to skeleton space.
  const int ni = model.num_inputs(), no = model.num_outputs();
  std::vector<float> in(static_cast<std::size_t>(n) * ni), out(static_cast<std::size_t>(n) * no);
  parallel_frames(n, num_threads, [&](int first, int last) {
    for (int f = first; f < last; ++f) {
      const RigidTransform inv = frames[f].inverse();
      float* x = in.data() + static_cast<std::size_t>(f) * ni;
      for (int k = 0; k < m; ++k) {
        const std::size_t i = static_cast<std::size_t>(f) * lm_count + marker_of[k];
        const Eigen::Vector3d p = valid[i] ? inv.apply(observed[i]) : Eigen::Vector3d::Zero();
        for (int a = 0; a < 3; ++a) {
          x[3 * k + a] = static_cast<float>(p(a));
          x[3 * m + 3 * k + a] = static_cast<float>(zhat[k](a));
        }
      }
    }
  });
  model.forward(in.data(), n, out.data(), num_threads);

  JointTrajectory traj(n, sk.num_joints(), compact);
  const LabTransform& lab = subject.lab;
  parallel_frames(n, num_threads, [&](int first, int last) {
    std::vector<RigidTransform> row(static_cast<std::size_t>(sk.num_joints()));
    for (int f = first; f < last; ++f) {
      RigidTransform* g = row.data();
      const float* y = out.data() + static_cast<std::size_t>(f) * no;
      for (int j = 0; j < sk.num_joints(); ++j) {
        const int mj = model_joint_of_skeleton[j];
        if (mj < 0) {  // not in the model: follows its parent at rest
          const RigidTransform local = local_transform(sk, j, zeros.data());
          g[j] = sk.joint(j).parent < 0 ? local : g[sk.joint(j).parent].compose(local);
          continue;
        }
        RigidTransform t = floats_to_transform(y + 12 * mj);
        t.rotation = nearest_rotation(t.rotation);
        const RigidTransform in_lab = frames[f].compose(t);
        g[j].rotation = lab.rotation.transpose() * in_lab.rotation;
        g[j].translation = lab.to_skeleton(in_lab.translation);
      }
      for (int j = 0; j < sk.num_joints(); ++j) {
        if (compact)
          traj.set(f, j, Eigen::Quaterniond(g[j].rotation), g[j].translation);
        else
          traj.set(f, j, g[j]);
      }
    }
  });
  return traj;
}

ReferenceSolve NeuralReference::solve(const Subject& subject, const MarkerTake& take, const MarkerMatch& match,
                                      const Motion* ordinary, const RunContext& run) const {
  std::vector<std::uint8_t> rejected;
  const LayoutMarkers markers =
      remove_take_outliers(subject, take, match, ordinary, options_.outliers, run.num_threads, &rejected, "neural reference");
  const int n = take.num_frames();
  ReferenceSolve out;
  out.globals = solve_markers(subject, markers.observed, markers.valid, n, run.num_threads,
                              smooth_trajectory_rewrites(options_.smoothing_window, n));
  smooth_trajectory(out.globals, options_.smoothing_window);
  out.rejected = FrameGrid<std::uint8_t>(n, subject.layout.num_markers(), std::move(rejected));
  return out;
}

}  // namespace kinrepair
