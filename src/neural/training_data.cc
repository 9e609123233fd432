// Training data of the neural solver (neural/training_data.h).
#include "kinrepair/neural/training_data.h"

#include <algorithm>
#include <cmath>
#include <map>
#include <mutex>
#include <numeric>
#include <thread>

#include <Eigen/Geometry>
#include <fmt/format.h>
#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>
#include <tbb/task_arena.h>

#include "corrupt/random.h"
#include "kinrepair/core/error.h"
#include "kinrepair/corrupt/corrupt.h"
#include "kinrepair/io/asf_amc.h"
#include "kinrepair/neural/features.h"
#include "kinrepair/skeleton/forward_kinematics.h"

namespace kinrepair {

using corrupt_detail::Random;

namespace {

int resolve_threads(int n) {
  return n > 0 ? n : static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
}

template <typename Body>
void parallel_range(int n, int threads, int grain, Body&& body) {
  if (n <= 0) return;
  const int t = resolve_threads(threads);
  if (t <= 1) {
    body(0, n);
    return;
  }
  tbb::task_arena arena(t);
  arena.execute([&] {
    tbb::parallel_for(tbb::blocked_range<int>(0, n, grain),
                      [&](const tbb::blocked_range<int>& r) { body(r.begin(), r.end()); });
  });
}

std::uint64_t splitmix(std::uint64_t x) {
  x += 0x9e3779b97f4a7c15ull;
  x = (x ^ (x >> 30)) * 0xbf58476d1ce4e5b9ull;
  x = (x ^ (x >> 27)) * 0x94d049bb133111ebull;
  return x ^ (x >> 31);
}

bool is_benchmark_clip(const std::filesystem::path& p) {
  const std::string name = p.filename().string();
  return name.find("HDM_dg_06-03_03_120") != std::string::npos || name.find("135_02") != std::string::npos ||
         name.find("01_01") == 0;
}

}  // namespace

NeuralDataSplit neural_data_split(const std::filesystem::path& data_dir) {
  namespace fs = std::filesystem;
  NeuralDataSplit split;
  const fs::path motions = data_dir / "motions";
  std::error_code ec;
  // CMU: one ASF per subject folder.
  for (const char* subject : {"07", "09", "11", "131", "135"}) {
    const fs::path dir = motions / "cmu" / subject;
    const fs::path asf = dir / (std::string(subject) + ".asf");
    if (!fs::exists(asf, ec)) continue;
    std::vector<fs::path> amcs;
    for (const auto& e : fs::directory_iterator(dir, ec))
      if (e.path().extension() == ".amc" && !is_benchmark_clip(e.path())) amcs.push_back(e.path());
    std::sort(amcs.begin(), amcs.end());
    for (const fs::path& amc : amcs) {
      const std::string name = amc.filename().string();
      const bool val = name == "07_12-walk.amc" || name == "131_14.amc";
      (val ? split.validation : split.train).push_back({asf, amc});
    }
  }
  // HDM05: asf/HDM_<actor>.asf, train/N/*.amc and test/N/*.amc (HDM_<actor>_...).
  const fs::path hdm = motions / "hdm05";
  for (const char* part : {"train", "test"}) {
    const fs::path root = hdm / part;
    if (!fs::exists(root, ec)) continue;
    std::vector<fs::path> amcs;
    for (const auto& e : fs::recursive_directory_iterator(root, ec))
      if (e.path().extension() == ".amc" && !is_benchmark_clip(e.path())) amcs.push_back(e.path());
    std::sort(amcs.begin(), amcs.end());
    for (const fs::path& amc : amcs) {
      const std::string name = amc.filename().string();  // HDM_bd_01-01_01_120.amc
      const std::size_t us = name.find('_', 4);
      if (name.rfind("HDM_", 0) != 0 || us == std::string::npos) continue;
      const fs::path asf = hdm / "asf" / (name.substr(0, us) + ".asf");
      if (!fs::exists(asf, ec)) continue;
      (std::string(part) == "test" ? split.validation : split.train).push_back({asf, amc});
    }
  }
  if (split.train.empty() || split.validation.empty())
    throw Error(fmt::format("neural training data: no motions found under {}", motions.string()));
  return split;
}

NeuralCorpus NeuralCorpus::load(const std::vector<NeuralMotionFile>& files, const std::vector<std::string>& joint_names,
                                const int frame_step, int num_threads) {
  if (frame_step < 1) throw Error("neural corpus: frame_step must be >= 1");
  NeuralCorpus corpus;
  corpus.joints = joint_names;
  const int nj = static_cast<int>(joint_names.size());
  // ASFs, once per path.
  std::map<std::string, int> asf_index;
  std::vector<AsfSkeleton> asfs;
  std::vector<std::vector<int>> maps;  // per ASF: model joint -> skeleton joint
  for (const NeuralMotionFile& f : files) {
    const std::string key = f.asf.string();
    if (asf_index.count(key)) continue;
    AsfSkeleton asf = read_asf(f.asf);
    const Skeleton& sk = asf.skeleton;
    std::vector<int> map(static_cast<std::size_t>(nj));
    for (int j = 0; j < nj; ++j) {
      map[j] = sk.find_joint(joint_names[j]);
      if (map[j] < 0) throw Error(fmt::format("{}: no joint '{}'", key, joint_names[j]));
      if (j > 0 && sk.joint(map[j]).num_channels() > 0) {
        for (Dof d : sk.joint(map[j]).channels)
          if (is_translation(d)) throw Error(fmt::format("{}: joint '{}' has translation channels", key, joint_names[j]));
      }
    }
    SkeletonOffsets so;
    so.name = key;
    so.offsets.resize(static_cast<std::size_t>(nj), Eigen::Vector3f::Zero());
    const double mpu = sk.metres_per_unit() > 0.0 ? sk.metres_per_unit() : 0.0254 / 0.45;
    for (int j = 1; j < nj; ++j) so.offsets[j] = (sk.joint(map[j]).offset * mpu).cast<float>();
    if (corpus.parents.empty()) {
      corpus.parents.resize(static_cast<std::size_t>(nj));
      for (int j = 0; j < nj; ++j) {
        const int p = sk.joint(map[j]).parent;
        const auto it = p < 0 ? joint_names.end()
                              : std::find(joint_names.begin(), joint_names.end(), sk.joint(p).name);
        corpus.parents[j] = p < 0 ? -1 : static_cast<int>(it - joint_names.begin());
        if (p >= 0 && it == joint_names.end())
          throw Error(fmt::format("{}: parent of '{}' is not a model joint", key, joint_names[j]));
      }
    }
    for (int j = 0; j < nj; ++j) {
      const int p = sk.joint(map[j]).parent;
      const int expect = corpus.parents[j];
      if ((p < 0) != (expect < 0) || (p >= 0 && sk.joint(p).name != joint_names[expect]))
        throw Error(fmt::format("{}: joint '{}' has another parent than in the model", key, joint_names[j]));
      if (j > 0 && expect >= j) throw Error("neural corpus: joint names must list parents first");
    }
    asf_index[key] = static_cast<int>(asfs.size());
    asfs.push_back(std::move(asf));
    maps.push_back(std::move(map));
    corpus.skeletons.push_back(std::move(so));
  }
  // Motions, in parallel; concatenated in file order.
  struct Part {
    std::vector<Frame> frames;
    std::vector<float> rotations;
  };
  std::vector<Part> parts(files.size());
  std::mutex error_mutex;
  std::string first_error;
  parallel_range(static_cast<int>(files.size()), num_threads, 1, [&](int first, int last) {
    for (int i = first; i < last; ++i) {
      try {
        const int s = asf_index.at(files[i].asf.string());
        const AsfSkeleton& asf = asfs[s];
        const AmcFile amc = read_amc(files[i].amc, asf);
        const Skeleton& sk = asf.skeleton;
        const double mpu = sk.metres_per_unit() > 0.0 ? sk.metres_per_unit() : 0.0254 / 0.45;
        std::vector<RigidTransform> g(static_cast<std::size_t>(sk.num_joints()));
        Part& part = parts[i];
        for (int f = 0; f < amc.motion.num_frames; f += frame_step) {
          forward_kinematics(sk, amc.motion.frame(f), g.data());
          Frame fr;
          fr.skeleton = s;
          fr.root = (g[maps[s][0]].translation * mpu).cast<float>();
          part.frames.push_back(fr);
          for (int j = 0; j < nj; ++j) {
            const Eigen::Matrix3d& r = g[maps[s][j]].rotation;
            for (int a = 0; a < 3; ++a)
              for (int b = 0; b < 3; ++b) part.rotations.push_back(static_cast<float>(r(a, b)));
          }
        }
      } catch (const std::exception& e) {
        std::lock_guard<std::mutex> lock(error_mutex);
        if (first_error.empty()) first_error = e.what();
      }
    }
  });
  if (!first_error.empty()) throw Error(first_error);
  for (std::size_t i = 0; i < files.size(); ++i) {
    corpus.frames.insert(corpus.frames.end(), parts[i].frames.begin(), parts[i].frames.end());
    corpus.rotations.insert(corpus.rotations.end(), parts[i].rotations.begin(), parts[i].rotations.end());
    corpus.files.push_back(files[i].amc.string());
  }
  if (corpus.frames.empty()) throw Error("neural corpus: no frames");
  return corpus;
}

NeuralPlacement NeuralPlacement::from_subjects(const Subject& template_subject, const std::vector<Subject>& calibrated,
                                               const std::vector<std::string>& joint_names, double min_sigma,
                                               double widen, double max_sigma) {
  NeuralPlacement p;
  const MarkerLayout& layout = template_subject.layout;
  const int m = layout.num_markers();
  const double scale = template_subject.lab.scale;
  for (int k = 0; k < m; ++k) {
    const LayoutMarker& lm = layout.markers[static_cast<std::size_t>(k)];
    p.labels.push_back(lm.label);
    std::vector<Attachment> list;
    for (const MarkerAttachment& a : lm.attachments) {
      const std::string& jn = template_subject.skeleton.joint(a.joint).name;
      const auto it = std::find(joint_names.begin(), joint_names.end(), jn);
      if (it == joint_names.end()) throw Error(fmt::format("placement: template joint '{}' is not a model joint", jn));
      list.push_back({static_cast<int>(it - joint_names.begin()), static_cast<float>(a.weight),
                      (a.offset * scale).cast<float>()});
    }
    p.attachments.push_back(std::move(list));
  }
  // Rest-pose marker positions relative to the template attachment joints' rest origins, per subject.
  std::vector<const Subject*> subjects{&template_subject};
  for (const Subject& s : calibrated) subjects.push_back(&s);
  std::vector<std::vector<Eigen::Vector3d>> rel(static_cast<std::size_t>(m));
  for (const Subject* s : subjects) {
    const Skeleton& sk = s->skeleton;
    std::vector<double> zeros(static_cast<std::size_t>(sk.num_channels()), 0.0);
    std::vector<RigidTransform> g(static_cast<std::size_t>(sk.num_joints()));
    forward_kinematics(sk, zeros.data(), g.data());
    for (int k = 0; k < m; ++k) {
      const int sm = s->layout.find(p.labels[k]);
      if (sm < 0) continue;
      Eigen::Vector3d pos = Eigen::Vector3d::Zero();
      for (const MarkerAttachment& a : s->layout.markers[static_cast<std::size_t>(sm)].attachments)
        pos += a.weight * g[a.joint].apply(a.offset);
      Eigen::Vector3d ref = Eigen::Vector3d::Zero();
      bool ok = true;
      for (const MarkerAttachment& a : layout.markers[static_cast<std::size_t>(k)].attachments) {
        const int j = sk.find_joint(template_subject.skeleton.joint(a.joint).name);
        if (j < 0) {
          ok = false;
          break;
        }
        ref += a.weight * g[j].translation;
      }
      if (ok) rel[k].push_back((pos - ref) * s->lab.scale);
    }
  }
  for (int k = 0; k < m; ++k) {
    Eigen::Vector3d sd = Eigen::Vector3d::Zero();
    const auto& v = rel[k];
    if (v.size() >= 2) {
      Eigen::Vector3d mean = Eigen::Vector3d::Zero();
      for (const auto& x : v) mean += x;
      mean /= static_cast<double>(v.size());
      for (const auto& x : v) sd += (x - mean).cwiseAbs2();
      sd = (sd / static_cast<double>(v.size())).cwiseSqrt();
    }
    p.measured_sigma.push_back(sd.cast<float>());
    p.sigma.push_back((widen * sd).cwiseMax(min_sigma).cwiseMin(std::max(min_sigma, max_sigma)).cast<float>());
  }
  return p;
}

NeuralSampler::NeuralSampler(const NeuralCorpus& corpus, NeuralPlacement placement,
                             std::vector<std::string> torso_markers, NeuralSampleOptions options)
    : corpus_(&corpus), placement_(std::move(placement)), options_(options) {
  for (const std::string& t : torso_markers) {
    const auto it = std::find(placement_.labels.begin(), placement_.labels.end(), t);
    if (it == placement_.labels.end()) throw Error(fmt::format("neural sampler: torso marker '{}' not in the layout", t));
    torso_.push_back(static_cast<int>(it - placement_.labels.begin()));
  }
  if (torso_.size() < 3) throw Error("neural sampler: at least 3 torso markers needed");
  for (const std::string& l : placement_.labels) region_.push_back(static_cast<int>(body_region(l)));
  // Mean torso layout: torso markers of clean samples in the root's frame, then two rounds of
  // generalised Procrustes (align every sample to the mean, average), centred.
  const int n = 4096, nt = static_cast<int>(torso_.size()), m = num_markers();
  std::vector<Eigen::Vector3d> samples(static_cast<std::size_t>(n) * nt);
  {
    std::vector<float> in(static_cast<std::size_t>(num_inputs())), out(static_cast<std::size_t>(num_outputs()));
    // Bootstrap layout: unit frame (the sample in F = identity when the layout is empty).
    torso_layout_.clear();
    for (int i = 0; i < n; ++i) {
      sample_one(1, static_cast<std::uint64_t>(i), in.data(), out.data(), false);  // markers in the root frame
      for (int t = 0; t < nt; ++t)
        samples[static_cast<std::size_t>(i) * nt + t] =
            Eigen::Vector3d(in[3 * torso_[t]], in[3 * torso_[t] + 1], in[3 * torso_[t] + 2]);
    }
  }
  (void)m;
  std::vector<Eigen::Vector3d> mean(static_cast<std::size_t>(nt), Eigen::Vector3d::Zero());
  for (int i = 0; i < n; ++i)
    for (int t = 0; t < nt; ++t) mean[t] += samples[static_cast<std::size_t>(i) * nt + t] / n;
  std::vector<std::uint8_t> all(static_cast<std::size_t>(nt), 1);
  for (int round = 0; round < 2; ++round) {
    std::vector<Eigen::Vector3d> acc(static_cast<std::size_t>(nt), Eigen::Vector3d::Zero());
    for (int i = 0; i < n; ++i) {
      RigidTransform f;
      const Eigen::Vector3d* s = samples.data() + static_cast<std::size_t>(i) * nt;
      if (!fit_rigid_frame(mean.data(), s, all.data(), nt, f)) continue;
      const RigidTransform inv = f.inverse();
      for (int t = 0; t < nt; ++t) acc[t] += inv.apply(s[t]) / n;
    }
    mean = acc;
  }
  Eigen::Vector3d c = Eigen::Vector3d::Zero();
  for (const auto& p : mean) c += p / nt;
  for (auto& p : mean) p -= c;
  torso_layout_ = mean;
}

void NeuralSampler::sample_one(std::uint64_t seed, std::uint64_t index, float* input, float* output,
                               bool corrupt) const {
  const NeuralCorpus& c = *corpus_;
  const NeuralSampleOptions& o = options_;
  const int nj = c.num_joints(), m = num_markers();
  Random rng(splitmix(splitmix(seed) ^ (index * 0xd1b54a32d192ed03ull + 0x632be59bd9b4e019ull)));
  const int fi = rng.integer(0, static_cast<int>(c.frames.size()) - 1);
  const NeuralCorpus::Frame& fr = c.frames[static_cast<std::size_t>(fi)];
  const auto& offsets = c.skeletons[static_cast<std::size_t>(fr.skeleton)].offsets;
  const double g = 1.0 + std::clamp(rng.normal(), -3.0, 3.0) * o.scale_sigma;

  // Joints (metres, skeleton axes).
  RigidTransform joints[64];
  if (nj > 64) throw Error("neural sampler: at most 64 joints");
  const float* rot = c.rotations.data() + static_cast<std::size_t>(fi) * nj * 9;
  for (int j = 0; j < nj; ++j) {
    for (int a = 0; a < 3; ++a)
      for (int b = 0; b < 3; ++b) joints[j].rotation(a, b) = rot[9 * j + 3 * a + b];
    const double k = 1.0 + o.bone_jitter * rng.uniform(-1.0, 1.0);
    if (j == 0) {
      joints[j].translation = g * fr.root.cast<double>();
    } else {
      const RigidTransform& p = joints[c.parents[j]];
      joints[j].translation = p.translation + p.rotation * (g * k * offsets[j].cast<double>());
    }
  }
  // Markers and offsets.
  Eigen::Vector3d x[128], zhat[128], clean_torso[32];
  std::uint8_t valid[128], bad[128];
  if (m > 128 || torso_.size() > 32) throw Error("neural sampler: too many markers");
  for (int k = 0; k < m; ++k) {
    Eigen::Vector3d delta = Eigen::Vector3d::Zero();
    if (o.vary_offsets) {
      const Eigen::Vector3f& s = placement_.sigma[k];
      delta = Eigen::Vector3d(s.x() * rng.normal(), s.y() * rng.normal(), s.z() * rng.normal());
    }
    Eigen::Vector3d pos = Eigen::Vector3d::Zero(), zh = Eigen::Vector3d::Zero();
    for (const NeuralPlacement::Attachment& a : placement_.attachments[k]) {
      const Eigen::Vector3d z = g * (a.offset.cast<double>() + delta);
      pos += a.weight * joints[a.joint].apply(z);
      zh += a.weight * z;
    }
    if (o.noise_m > 0.0) pos += rng.normal3(o.noise_m);
    x[k] = pos;
    zhat[k] = zh;
    valid[k] = 1;
    bad[k] = 0;
  }
  for (std::size_t t = 0; t < torso_.size(); ++t) clean_torso[t] = x[torso_[t]];

  if (corrupt) {
    if (o.group_probability > 0.0 && rng.chance(o.group_probability)) {
      const int seed_marker = rng.integer(0, m - 1);
      int members[128], count = 0;
      for (int k = 0; k < m; ++k)
        if (region_[k] == region_[seed_marker]) members[count++] = k;
      const int take = std::min(count, rng.integer(1, o.max_group));
      for (int i = 0; i < take; ++i) {  // partial Fisher-Yates
        const int r = rng.integer(i, count - 1);
        std::swap(members[i], members[r]);
        valid[members[i]] = 0;
      }
    }
    if (o.holden) {
      const double ao = std::min(std::abs(rng.normal()) * o.holden_sigma, 2.0 * o.holden_sigma);
      const double as = std::min(std::abs(rng.normal()) * o.holden_sigma, 2.0 * o.holden_sigma);
      for (int k = 0; k < m; ++k) {
        const double u = rng.uniform(), v = rng.uniform();
        if (!valid[k]) continue;
        if (u < ao) {
          valid[k] = 0;
        } else if (v < as) {
          x[k] += rng.uniform_box(o.beta_m);
          bad[k] = 1;
        }
      }
    }
    if (o.swap_probability > 0.0 && rng.chance(o.swap_probability)) {
      const int a = rng.integer(0, m - 1);
      int near[128], count = 0;
      for (int k = 0; k < m; ++k)
        if (k != a && valid[k] && !bad[k] && (x[k] - x[a]).norm() < o.swap_max_distance_m) near[count++] = k;
      if (valid[a] && !bad[a] && count > 0) {
        const int b = near[rng.integer(0, count - 1)];
        std::swap(x[a], x[b]);
        bad[a] = bad[b] = 1;
      }
    }
  }

  // Frame F: the layout fitted to the sound torso markers; the clean ones when too few are left (at run
  // time the nearest frame with enough gives F). Before a layout exists (the constructor's bootstrap),
  // F is the root joint.
  RigidTransform frame = joints[0];
  if (!torso_layout_.empty()) {
    const int nt = static_cast<int>(torso_.size());
    Eigen::Vector3d obs[32];
    std::uint8_t ok[32];
    for (int t = 0; t < nt; ++t) {
      obs[t] = x[torso_[t]];
      ok[t] = valid[torso_[t]] && !bad[torso_[t]];
    }
    if (!fit_rigid_frame(torso_layout_.data(), obs, ok, nt, frame)) {
      std::fill(ok, ok + nt, std::uint8_t{1});
      fit_rigid_frame(torso_layout_.data(), clean_torso, ok, nt, frame);
    }
  }
  const RigidTransform inv = frame.inverse();
  for (int k = 0; k < m; ++k) {
    const Eigen::Vector3d p = valid[k] ? inv.apply(x[k]) : Eigen::Vector3d::Zero();
    for (int a = 0; a < 3; ++a) {
      input[3 * k + a] = static_cast<float>(p(a));
      input[3 * m + 3 * k + a] = static_cast<float>(zhat[k](a));
    }
  }
  for (int j = 0; j < nj; ++j) transform_to_floats(inv.compose(joints[j]), output + 12 * j);
}

void NeuralSampler::sample(std::uint64_t seed, int n, float* inputs, float* outputs, int num_threads,
                           int corrupt) const {
  const bool c = corrupt < 0 ? options_.corrupt : corrupt != 0;
  const int ni = num_inputs(), no = num_outputs();
  parallel_range(n, num_threads, 64, [&](int first, int last) {
    for (int i = first; i < last; ++i)
      sample_one(seed, static_cast<std::uint64_t>(i), inputs + static_cast<std::size_t>(i) * ni,
                 outputs + static_cast<std::size_t>(i) * no, c);
  });
}

void NeuralSampler::statistics(std::uint64_t seed, int n, Eigen::VectorXf& input_mean, Eigen::VectorXf& input_std,
                               Eigen::VectorXf& output_mean, Eigen::VectorXf& output_std, int num_threads) const {
  const int ni = num_inputs(), no = num_outputs();
  std::vector<float> in(static_cast<std::size_t>(n) * ni), out(static_cast<std::size_t>(n) * no);
  sample(seed, n, in.data(), out.data(), num_threads, 0);
  auto stats = [n](const std::vector<float>& v, int dim, Eigen::VectorXf& mean, Eigen::VectorXf& sd) {
    Eigen::Map<const Eigen::MatrixXf> a(v.data(), dim, n);
    const Eigen::VectorXd mu = a.cast<double>().rowwise().mean();
    const Eigen::VectorXd var = (a.cast<double>().colwise() - mu).array().square().rowwise().mean();
    mean = mu.cast<float>();
    sd = var.cwiseSqrt().cwiseMax(1e-3).cast<float>();
  };
  stats(in, ni, input_mean, input_std);
  stats(out, no, output_mean, output_std);
}

NeuralModel NeuralSampler::model_header(std::string marker_set, int width, int blocks) const {
  NeuralModel model;
  model.marker_set = std::move(marker_set);
  model.markers = placement_.labels;
  for (const auto& list : placement_.attachments) {
    std::vector<NeuralAttachment> a;
    for (const auto& x : list) a.push_back({corpus_->joints[static_cast<std::size_t>(x.joint)], x.weight});
    model.attachments.push_back(std::move(a));
  }
  model.joints = corpus_->joints;
  model.parents = corpus_->parents;
  for (int t : torso_) model.torso_markers.push_back(placement_.labels[static_cast<std::size_t>(t)]);
  model.torso_layout = torso_layout_;
  model.width = width;
  model.blocks = blocks;
  model.allocate_layers();
  return model;
}

NeuralAccuracy evaluate_neural_model(const NeuralModel& model, const NeuralSampler& sampler, std::uint64_t seed, int n,
                                     bool corrupt, int num_threads) {
  if (model.num_inputs() != sampler.num_inputs() || model.num_outputs() != sampler.num_outputs())
    throw Error("evaluate_neural_model: the model does not fit the sampler's markers and joints");
  const int ni = sampler.num_inputs(), no = sampler.num_outputs(), nj = sampler.num_joints();
  std::vector<float> in(static_cast<std::size_t>(n) * ni), truth(static_cast<std::size_t>(n) * no),
      pred(static_cast<std::size_t>(n) * no);
  sampler.sample(seed, n, in.data(), truth.data(), num_threads, corrupt ? 1 : 0);
  model.forward(in.data(), n, pred.data(), num_threads);
  double pos = 0.0, rot = 0.0;
  std::vector<double> jpos(static_cast<std::size_t>(nj), 0.0), jrot(static_cast<std::size_t>(nj), 0.0);
  for (int i = 0; i < n; ++i) {
    for (int j = 0; j < nj; ++j) {
      const std::size_t o = static_cast<std::size_t>(i) * no + 12 * j;
      const RigidTransform t = floats_to_transform(truth.data() + o);
      RigidTransform p = floats_to_transform(pred.data() + o);
      p.rotation = nearest_rotation(p.rotation);
      const double dp = (p.translation - t.translation).norm();
      const double c = std::clamp(((t.rotation.transpose() * p.rotation).trace() - 1.0) / 2.0, -1.0, 1.0);
      const double dr = std::acos(c);
      pos += dp;
      rot += dr;
      jpos[j] += dp / n;
      jrot[j] += dr / n;
    }
  }
  NeuralAccuracy a;
  a.samples = n;
  a.position_m = pos / (static_cast<double>(n) * nj);
  a.rotation_rad = rot / (static_cast<double>(n) * nj);
  a.joint_position_m = std::move(jpos);
  a.joint_rotation_rad = std::move(jrot);
  return a;
}

}  // namespace kinrepair
