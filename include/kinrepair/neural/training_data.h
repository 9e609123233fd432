// Training data of the neural solver (Holden 2018 §4, algorithms.md): poses of real motions on their
// own (randomly scaled) skeletons, markers placed by the cmu41 layout with varied offsets, skinned
// (LBS), corrupted, and expressed in the torso frame F (features.h). No LibTorch here: the trainer
// (tools/train) and the tests use it alike. See docs/neural.md for the numbers and where they come from.
#pragma once

#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "kinrepair/neural/model.h"
#include "kinrepair/subject/subject.h"

namespace kinrepair {

// One motion file and its skeleton (ASF + AMC).
struct NeuralMotionFile {
  std::filesystem::path asf, amc;
};

struct NeuralDataSplit {
  std::vector<NeuralMotionFile> train, validation;
};

// The fixed split of the shared data folder (motions/ only; SOURCES.md): validation = every HDM05
// test/N/*.amc clip plus CMU 07_12-walk and 131_14; training = every other CMU (07, 09, 11, 131, 135)
// and HDM05 train/N/*.amc clip. Never the benchmark takes (takes/ is not read; a clip named like
// HDM_dg_06-03_03_120 is left out should one appear). Sorted by path. Error when nothing is found.
NeuralDataSplit neural_data_split(const std::filesystem::path& data_dir);

// Poses of many motions, reduced to what the sampler needs: per frame the global joint rotations
// (skeleton space) and the root translation (metres); per skeleton the joint offsets (metres).
struct NeuralCorpus {
  std::vector<std::string> joints;  // joint names (the model's joint order)
  std::vector<int> parents;
  struct SkeletonOffsets {
    std::string name;
    std::vector<Eigen::Vector3f> offsets;  // per joint, metres, in the parent's frame (root: 0)
  };
  std::vector<SkeletonOffsets> skeletons;
  struct Frame {
    int skeleton = 0;
    Eigen::Vector3f root;  // metres
  };
  std::vector<Frame> frames;
  std::vector<float> rotations;  // frames * joints * 9, row-major 3x3
  std::vector<std::string> files;  // the motion files read, in order
  int num_joints() const { return static_cast<int>(joints.size()); }

  // Reads every file (ASF once per path), keeps every `frame_step`-th frame. Joints are matched by
  // name to `joint_names` (Error when a skeleton lacks one, or has another parent). Parallel over
  // files (num_threads, 0 = all cores); the result does not depend on it.
  static NeuralCorpus load(const std::vector<NeuralMotionFile>& files, const std::vector<std::string>& joint_names,
                           int frame_step, int num_threads = 0);
};

// Marker placements: the template layout (joints by name, weights, offsets in metres) and a
// per-marker, per-axis standard deviation of the offset (metres) for new subjects.
struct NeuralPlacement {
  std::vector<std::string> labels;
  struct Attachment {
    int joint = 0;  // index into the corpus / model joints
    float weight = 1.0f;
    Eigen::Vector3f offset;  // metres, joint frame
  };
  std::vector<std::vector<Attachment>> attachments;
  std::vector<Eigen::Vector3f> sigma;  // per marker, metres
  std::vector<Eigen::Vector3f> measured_sigma;  // the spread measured over the calibrated subjects

  // From a template subject (offsets * lab.scale) and calibrated subjects of the same marker labels:
  // each subject's rest-pose marker position relative to the template attachment joints' rest origins
  // (in metres, skeleton axes: joint frames are world-aligned at rest for ASF skeletons) is compared
  // with the template's; sigma = clamp(widen * measured standard deviation over subjects (template
  // included), min_sigma, max_sigma). The cap: the measure also holds the subjects' bone-length
  // differences (large for markers far from their joints or blended between distant joints, e.g. LSHN
  // between lfemur and lfoot), which the sampler varies separately. Joints are matched by name.
  static NeuralPlacement from_subjects(const Subject& template_subject, const std::vector<Subject>& calibrated,
                                       const std::vector<std::string>& joint_names, double min_sigma = 0.015,
                                       double widen = 1.5, double max_sigma = 0.04);
};

struct NeuralSampleOptions {
  // Subject variation: a uniform scale ~ N(1, scale_sigma) (clipped to +-3 sigma) and per bone a
  // factor U(1 - bone_jitter, 1 + bone_jitter), on top of each motion's own ASF skeleton.
  double scale_sigma = 0.05;
  double bone_jitter = 0.05;
  bool vary_offsets = true;  // offsets + N(0, placement sigma)
  double noise_m = 0.002;    // Gaussian noise per coordinate on every marker (capture noise)
  // Corruption. Holden 2018's per-frame model: alpha_o, alpha_s ~ |N(0, holden_sigma)| clipped at
  // 2 sigma; each marker occluded with probability alpha_o, else shifted by U(-beta, beta)^3 with
  // probability alpha_s. Ours on top: a group gap (1..max_group markers of one body region occluded,
  // as when the actor turns away) with probability group_probability, and a swap of two markers
  // closer than swap_max_distance_m with probability swap_probability.
  bool corrupt = true;
  bool holden = true;
  double holden_sigma = 0.1;
  double beta_m = 0.5;
  double group_probability = 0.15;
  int max_group = 6;
  double swap_probability = 0.1;
  double swap_max_distance_m = 0.3;
};

// Draws training samples. Sample i of a call with `seed` depends only on (seed, i, the corpus, the
// placement, the layout and the options), never on the thread count.
class NeuralSampler {
 public:
  NeuralSampler(const NeuralCorpus& corpus, NeuralPlacement placement, std::vector<std::string> torso_markers,
                NeuralSampleOptions options = {});

  int num_markers() const { return static_cast<int>(placement_.labels.size()); }
  int num_joints() const { return corpus_->num_joints(); }
  int num_inputs() const { return 6 * num_markers(); }
  int num_outputs() const { return 12 * num_joints(); }
  const NeuralPlacement& placement() const { return placement_; }
  const std::vector<int>& torso_indices() const { return torso_; }
  const std::vector<Eigen::Vector3d>& torso_layout() const { return torso_layout_; }
  NeuralSampleOptions& options() { return options_; }

  // The mean torso layout (generalised Procrustes over `samples` clean samples), centred; used for F.
  // Computed once in the constructor with seed 1 and 4096 samples; set_torso_layout replaces it
  // (e.g. with a model's).
  void set_torso_layout(std::vector<Eigen::Vector3d> layout) { torso_layout_ = std::move(layout); }

  // n samples: inputs (n x num_inputs, raw) and outputs (n x num_outputs), frame-major.
  // `corrupt` overrides options().corrupt for this call (-1: use the option).
  void sample(std::uint64_t seed, int n, float* inputs, float* outputs, int num_threads = 0, int corrupt = -1) const;

  // Mean and standard deviation (floored at min_std) of inputs and outputs over n clean samples.
  void statistics(std::uint64_t seed, int n, Eigen::VectorXf& input_mean, Eigen::VectorXf& input_std,
                  Eigen::VectorXf& output_mean, Eigen::VectorXf& output_std, int num_threads = 0) const;

  // A model header for this data (markers, attachments, joints, torso layout; no weights).
  NeuralModel model_header(std::string marker_set, int width, int blocks) const;

 private:
  void sample_one(std::uint64_t seed, std::uint64_t index, float* input, float* output, bool corrupt) const;
  const NeuralCorpus* corpus_;
  NeuralPlacement placement_;
  std::vector<int> torso_;
  std::vector<Eigen::Vector3d> torso_layout_;
  std::vector<int> region_;  // body region per marker (corrupt/corrupt.h body_region)
  NeuralSampleOptions options_;
};

// Accuracy of a model on samples: mean joint position error (metres) and mean geodesic rotation error
// (radians) over every joint of n samples of the sampler (seed; clean or corrupted), after
// re-orthogonalisation of the network's rotations (positions in F: F is rigid, so they are lab errors).
struct NeuralAccuracy {
  double position_m = 0.0;
  double rotation_rad = 0.0;
  int samples = 0;
  std::vector<double> joint_position_m, joint_rotation_rad;  // per joint (sampler joint order)
};
NeuralAccuracy evaluate_neural_model(const NeuralModel& model, const NeuralSampler& sampler, std::uint64_t seed, int n,
                                     bool corrupt, int num_threads = 0);

}  // namespace kinrepair
