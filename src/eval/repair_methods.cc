// The repair pipeline as rows of the evaluation table.
#include "kinrepair/eval/repair_methods.h"

#include <filesystem>
#include <memory>

#include "kinrepair/core/error.h"
#include "kinrepair/neural/neural_reference.h"
#include "kinrepair/repair/repair.h"

namespace kinrepair {
namespace {

class PipelineMethod : public RepairMethod {
 public:
  PipelineMethod(std::string name, BlendKind blend, std::shared_ptr<const KinematicReference> reference = nullptr)
      : name_(std::move(name)), reference_(std::move(reference)) {
    options_.fill.blend = blend;
  }
  std::string name() const override { return name_; }
  MarkerTake repair(const MarkerTake& corrupted, const RepairContext& context) const override {
    if (context.subject == nullptr) throw Error(name_ + ": needs the take's subject");
    RepairOptions o = options_;
    o.run.num_threads = context.num_threads;
    o.final_solve = false;  // the harness solves the repaired markers itself
    return repair_take(*context.subject, corrupted, o, reference_.get()).repaired;
  }

 private:
  std::string name_;
  RepairOptions options_;
  std::shared_ptr<const KinematicReference> reference_;  // null: the robust solve
};

}  // namespace

std::vector<RepairMethodPtr> make_repair_methods() {
  std::vector<RepairMethodPtr> out;
  out.push_back(std::make_unique<PipelineMethod>("reference-robust", BlendKind::kNone));
  out.push_back(std::make_unique<PipelineMethod>("kinematic-robust", BlendKind::kCubic));
  out.push_back(std::make_unique<PipelineMethod>("kinematic-robust-quintic", BlendKind::kQuintic));
  // The neural reference's rows when the shipped cmu41 model is there (models/, KINREPAIR_MODEL_DIR).
  if (std::filesystem::exists(default_model_path("cmu41"))) {
    auto neural = std::make_shared<const NeuralReference>(NeuralReference::with_default_model("cmu41"));
    out.push_back(std::make_unique<PipelineMethod>("reference-neural", BlendKind::kNone, neural));
    out.push_back(std::make_unique<PipelineMethod>("kinematic-neural", BlendKind::kCubic, neural));
  }
  return out;
}

}  // namespace kinrepair
