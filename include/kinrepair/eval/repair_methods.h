// The repair pipeline's rows of the evaluation table (see eval/method.h):
//   "reference-robust"  markers rebuilt from the robust reference solve everywhere in the intervals,
//   "kinematic-robust"  the paper's method with the robust-solve reference,
//   "kinematic-robust-quintic"  the same with the degree-5 blend,
//   "reference-neural", "kinematic-neural"  the same two with the neural reference (neural/), when the
//                       shipped cmu41 model is present.
#pragma once

#include <string_view>
#include <vector>

#include "kinrepair/eval/method.h"

namespace kinrepair {

// Every repair-pipeline method the harness knows, in table order.
std::vector<RepairMethodPtr> make_repair_methods();

}  // namespace kinrepair
