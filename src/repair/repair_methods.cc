#include "kinrepair/repair/repair_methods.h"

namespace kinrepair {

// PLACEHOLDER until the repair pipeline lands: no rows yet.
std::vector<RepairMethodPtr> make_repair_methods() { return {}; }

}  // namespace kinrepair
