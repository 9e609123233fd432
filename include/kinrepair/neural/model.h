// The neural solver's network (Holden 2018's residual MLP) and its file format; inference with Eigen.
//
// Network (float32), x the normalised input (features.h), y the normalised output:
//   h = relu(W_in x + b_in)                                    width units
//   for each of `blocks` residual blocks:
//     h = relu(h + W_b2 relu(W_b1 h + b_b1) + b_b2)
//   y = W_out h + b_out
// input normalisation x = (input - input_mean) / input_std, output de-normalisation
// output = y * output_std + output_mean (per feature).
//
// File format (`.krnn`, all integers and floats little-endian):
//   bytes 0..7    magic "KRNNMODL"
//   uint32        format version (1)
//   uint32        0 (reserved)
//   uint64        n: byte length of the JSON header
//   n bytes       JSON header (UTF-8), the fields of NeuralModel below:
//                 { "format": "kinrepair-neural", "version": 1, "marker_set": "cmu41",
//                   "markers": [labels], "attachments": [[{"joint": "head", "weight": 1.0}, ...], ...],
//                   "joints": [names], "parents": [-1, 0, ...],
//                   "torso_markers": [labels], "torso_layout": [[x, y, z], ...],
//                   "network": { "inputs": 246, "outputs": 372, "width": 512, "blocks": 3 },
//                   "normalisation": { "input_mean": [...], "input_std": [...],
//                                      "output_mean": [...], "output_std": [...] },
//                   "check": { "inputs": [[...], ...], "outputs": [[...], ...] },
//                   "training": { free-form facts: command, data, seed, steps, losses ... } }
//   uint64        w: number of float32 weights that follow
//   w * 4 bytes   the weights, layer by layer (input, block 1 first, block 1 second, ..., output),
//                 each layer its weight matrix (rows = outputs, cols = inputs, row-major) then its bias
//   uint64        FNV-1a 64-bit hash of every byte before it
// The check block holds a few raw (un-normalised) input vectors and the trainer's (LibTorch)
// de-normalised outputs for them: the Eigen forward pass must reproduce them (tests/neural).
#pragma once

#include <filesystem>
#include <string>
#include <string_view>
#include <vector>

#include <Eigen/Core>

namespace kinrepair {

struct NeuralLayer {
  Eigen::MatrixXf weight;  // outputs x inputs
  Eigen::VectorXf bias;    // outputs
};

struct NeuralAttachment {
  std::string joint;  // one of NeuralModel::joints
  double weight = 1.0;
};

struct NeuralModel {
  std::string marker_set;                                 // e.g. "cmu41"
  std::vector<std::string> markers;                       // m labels, input order
  std::vector<std::vector<NeuralAttachment>> attachments; // per marker: the joints its Z^ refers to
  std::vector<std::string> joints;                        // j joint names, output order
  std::vector<int> parents;                               // per joint, -1 for the root
  std::vector<std::string> torso_markers;                 // labels (subset of markers)
  std::vector<Eigen::Vector3d> torso_layout;              // their mean layout, metres (frame F)
  int width = 0;
  int blocks = 0;
  Eigen::VectorXf input_mean, input_std;    // 6 m
  Eigen::VectorXf output_mean, output_std;  // 12 j
  std::vector<NeuralLayer> layers;          // 2 + 2 * blocks
  std::vector<std::vector<float>> check_inputs, check_outputs;
  std::string training_json = "{}";  // the header's "training" object, as JSON text

  int num_markers() const { return static_cast<int>(markers.size()); }
  int num_joints() const { return static_cast<int>(joints.size()); }
  int num_inputs() const { return 6 * num_markers(); }
  int num_outputs() const { return 12 * num_joints(); }
  std::size_t num_weights() const;

  // Layers of the right shapes for width/blocks with zero weights (the trainer fills them).
  void allocate_layers();
  // Throws kinrepair::Error naming the first inconsistency (sizes, names, non-finite numbers, std <= 0).
  void validate() const;

  // Raw inputs (frames x num_inputs, frame-major) -> de-normalised outputs (frames x num_outputs).
  // Frames are processed in blocks of 256 on num_threads threads (0: all cores); the result does not
  // depend on the thread count.
  void forward(const float* inputs, int frames, float* outputs, int num_threads = 0) const;
};

// Serialises (format above). Throws kinrepair::Error when the model does not validate.
std::string serialize_neural_model(const NeuralModel& model);
// Parses; `path` only names the source in errors. Throws FileError(path, byte N, what) for a wrong
// magic or version, truncation, a hash mismatch, bad JSON or a header that does not fit the weights.
NeuralModel parse_neural_model(std::string_view bytes, const std::string& path);
NeuralModel read_neural_model(const std::filesystem::path& path);
// Written atomically.
void write_neural_model(const std::filesystem::path& path, const NeuralModel& model);

// Where the shipped model of a marker set lives: $KINREPAIR_MODEL_DIR/<set>.krnn when that variable
// is set, else the source tree's models/<set>.krnn (compile definition KINREPAIR_MODEL_DIR).
std::filesystem::path default_model_path(std::string_view marker_set);
// read_neural_model(default_model_path(set)); kinrepair::Error naming the path when it is absent.
NeuralModel load_default_model(std::string_view marker_set);

}  // namespace kinrepair
