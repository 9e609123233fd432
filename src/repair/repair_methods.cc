// The repair pipeline as rows of the evaluation table.
#include "kinrepair/repair/repair_methods.h"

#include "kinrepair/core/error.h"
#include "kinrepair/repair/repair.h"

namespace kinrepair {
namespace {

class PipelineMethod : public RepairMethod {
 public:
  PipelineMethod(std::string name, BlendKind blend) : name_(std::move(name)) { options_.fill.blend = blend; }
  std::string name() const override { return name_; }
  MarkerTake repair(const MarkerTake& corrupted, const RepairContext& context) const override {
    if (context.subject == nullptr) throw Error(name_ + ": needs the take's subject");
    RepairOptions o = options_;
    o.num_threads = context.num_threads;
    o.final_solve = false;  // the harness solves the repaired markers itself
    return repair_take(*context.subject, corrupted, o).repaired;
  }

 private:
  std::string name_;
  RepairOptions options_;
};

}  // namespace

std::vector<RepairMethodPtr> make_repair_methods() {
  std::vector<RepairMethodPtr> out;
  out.push_back(std::make_unique<PipelineMethod>("reference-robust", BlendKind::kNone));
  out.push_back(std::make_unique<PipelineMethod>("kinematic-robust", BlendKind::kCubic));
  out.push_back(std::make_unique<PipelineMethod>("kinematic-robust-quintic", BlendKind::kQuintic));
  return out;
}

}  // namespace kinrepair
