// The methods the evaluation harness knows by name (the rows of every table).
//
//   original         the corrupted take as it is (scored like any method: gaps held, see evaluate.h)
//   ordinary-solve   solve_take with default SolveOptions (plain least squares, the "commercial"
//                    solve) on the corrupted take; every layout marker rebuilt by skinning, markers
//                    outside the layout left as they are
//   linear, spline, quintic, pattern, rigid, pca, polynomial   the marker-level fills (fill/fill.h)
//                    with their default options
//   the repair pipeline's rows (eval/repair_methods.h), e.g. reference-robust, kinematic-robust
#pragma once

#include <string>
#include <string_view>
#include <vector>

#include "kinrepair/eval/method.h"
#include "kinrepair/fill/fill.h"
#include "kinrepair/solve/solver.h"

namespace kinrepair {

RepairMethodPtr make_original_method();
// Needs RepairContext::subject. options.num_threads is replaced by the context's.
RepairMethodPtr make_ordinary_solve_method(const SolveOptions& options = {});

// RepairMethod adapter of a marker-level fill: name() == fill_method_name(method); repair() copies the
// take, fills it with `options` and returns it (the context is not used).
RepairMethodPtr make_fill_repair_method(FillMethod method, const FillOptions& options = {});

// Every known method name, in table order.
std::vector<std::string> method_names();

// "all" or a comma-separated list of names (order kept, duplicates dropped). Throws kinrepair::Error
// naming an unknown method and listing the known ones, or for an empty list.
std::vector<RepairMethodPtr> make_methods(std::string_view list);

}  // namespace kinrepair
