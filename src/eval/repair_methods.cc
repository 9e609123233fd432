// The repair pipeline as rows of the evaluation table.
#include "kinrepair/eval/repair_methods.h"

#include <filesystem>
#include <memory>
#include <mutex>
#include <string>

#include "kinrepair/core/error.h"
#include "kinrepair/neural/neural_reference.h"
#include "kinrepair/repair/repair.h"

namespace kinrepair {
namespace {

// The shipped neural model, read the first time a neural row repairs a take (not when the rows are
// listed: every command lists them, and a damaged model file must not stop those that never use it).
class LazyNeuralReference {
 public:
  std::shared_ptr<const KinematicReference> get() const {
    std::call_once(once_, [this] {
      try {
        reference_ = std::make_shared<const NeuralReference>(NeuralReference::with_default_model("cmu41"));
      } catch (const Error& e) {
        error_ = e.what();
      }
    });
    if (!reference_) throw Error("the neural reference's model: " + error_);
    return reference_;
  }

 private:
  mutable std::once_flag once_;
  mutable std::shared_ptr<const KinematicReference> reference_;
  mutable std::string error_;
};

class PipelineMethod : public RepairMethod {
 public:
  PipelineMethod(std::string name, BlendKind blend, std::shared_ptr<const LazyNeuralReference> neural = nullptr)
      : name_(std::move(name)), neural_(std::move(neural)) {
    options_.fill.blend = blend;
  }
  std::string name() const override { return name_; }
  MarkerTake repair(const MarkerTake& corrupted, const RepairContext& context) const override {
    if (context.subject == nullptr) throw Error(name_ + ": needs the take's subject");
    RepairOptions o = options_;
    o.run.num_threads = context.num_threads;
    o.final_solve = false;  // the harness solves the repaired markers itself
    const std::shared_ptr<const KinematicReference> reference = neural_ ? neural_->get() : nullptr;
    return repair_take(*context.subject, corrupted, o, reference.get()).repaired;
  }

 private:
  std::string name_;
  RepairOptions options_;
  std::shared_ptr<const LazyNeuralReference> neural_;  // null: the robust solve
};

}  // namespace

std::vector<RepairMethodPtr> make_repair_methods() {
  std::vector<RepairMethodPtr> out;
  out.push_back(std::make_unique<PipelineMethod>("reference-robust", BlendKind::kNone));
  out.push_back(std::make_unique<PipelineMethod>("kinematic-robust", BlendKind::kCubic));
  out.push_back(std::make_unique<PipelineMethod>("kinematic-robust-quintic", BlendKind::kQuintic));
  // The neural reference's rows when the shipped cmu41 model is there (models/, KINREPAIR_MODEL_DIR).
  if (std::filesystem::exists(default_model_path("cmu41"))) {
    auto neural = std::make_shared<const LazyNeuralReference>();
    out.push_back(std::make_unique<PipelineMethod>("reference-neural", BlendKind::kNone, neural));
    out.push_back(std::make_unique<PipelineMethod>("kinematic-neural", BlendKind::kCubic, neural));
  }
  return out;
}

}  // namespace kinrepair
