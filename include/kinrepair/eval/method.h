// RepairMethod: what the evaluation harness runs on a corrupted take.
//
// Every row of the evaluation table (a marker-level fill, the ordinary solve, the paper's method with
// a robust or a neural reference) is one implementation. The harness gives each the same corrupted
// take and scores what comes back against the clean take (eval/evaluate.h).
#pragma once

#include <memory>
#include <string>
#include <vector>

#include "kinrepair/core/marker_take.h"
#include "kinrepair/subject/subject.h"

namespace kinrepair {

// What a method may use besides the corrupted markers.
struct RepairContext {
  const Subject* subject = nullptr;  // the take's subject (marker layout + skeleton); may be null for fills
  int num_threads = 0;               // 0: all hardware threads
};

class RepairMethod {
 public:
  virtual ~RepairMethod() = default;
  // The name used on the command line and in every table ("linear", "kinematic-robust", ...).
  virtual std::string name() const = 0;
  // The repaired take: same frames, markers, labels and rate as `corrupted`. Samples the method
  // leaves invalid count as not repaired (the harness reports their share and scores them as
  // described in eval/evaluate.h). Throws kinrepair::Error for input it cannot work on.
  virtual MarkerTake repair(const MarkerTake& corrupted, const RepairContext& context) const = 0;
};

using RepairMethodPtr = std::unique_ptr<RepairMethod>;

}  // namespace kinrepair
