// The evaluation report as JSON (internal: for the CLI's eval --json and the tests; the public
// headers carry no JSON library types).
#pragma once

#include <nlohmann/json.hpp>

#include "kinrepair/eval/evaluate.h"

namespace kinrepair {

// {"rows": [{"method", "dpos_cm", "drot_deg", "seconds", "unrepaired", "samples",
//            "clean_samples", "clean_moved", "clean_moved_pct", "clean_moved_mean_mm", "clean_changed_pct", "precision",
//            "buckets": {"short": {"dpos_cm", "drot_deg", "samples"}, ...},
//            "kinds": {"gap": {..., "recall"}, ...}}],
//  "rotations": bool}. NaN means are written as null.
nlohmann::json report_to_json(const EvalReport& report);

}  // namespace kinrepair
