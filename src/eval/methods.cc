// The harness's method registry: the baselines, the fills and the repair pipeline's rows.
#include "kinrepair/eval/methods.h"

#include <algorithm>
#include <utility>

#include <fmt/format.h>

#include "kinrepair/core/error.h"
#include "kinrepair/eval/repair_methods.h"
#include "kinrepair/subject/skinning.h"

namespace kinrepair {

namespace {

class OriginalMethod : public RepairMethod {
 public:
  std::string name() const override { return "original"; }
  MarkerTake repair(const MarkerTake& corrupted, const RepairContext&) const override { return corrupted; }
};

class FillRepairMethod : public RepairMethod {
 public:
  FillRepairMethod(FillMethod method, FillOptions options) : method_(method), options_(std::move(options)) {}
  std::string name() const override { return std::string(fill_method_name(method_)); }
  MarkerTake repair(const MarkerTake& corrupted, const RepairContext&) const override {
    MarkerTake out = corrupted;
    fill_gaps(out, method_, options_);
    return out;
  }

 private:
  FillMethod method_;
  FillOptions options_;
};

class OrdinarySolveMethod : public RepairMethod {
 public:
  explicit OrdinarySolveMethod(const SolveOptions& options) : options_(options) {}
  std::string name() const override { return "ordinary-solve"; }
  MarkerTake repair(const MarkerTake& corrupted, const RepairContext& context) const override {
    if (context.subject == nullptr) throw Error("ordinary-solve needs a subject");
    SolveOptions options = options_;
    options.num_threads = context.num_threads;
    options.allow_missing_markers = true;
    const SolveResult solve = solve_take(*context.subject, corrupted, options);
    const MarkerTake skinned = skin_markers(*context.subject, solve.motion);
    // Every layout marker rebuilt; take columns outside the layout kept as they are.
    MarkerTake out = corrupted;
    for (int i = 0; i < static_cast<int>(solve.match.take_column.size()); ++i) {
      const int column = solve.match.take_column[i];
      if (column < 0) continue;
      for (int f = 0; f < out.num_frames(); ++f) out.set(f, column, skinned.position(f, i));
    }
    return out;
  }

 private:
  SolveOptions options_;
};

}  // namespace

RepairMethodPtr make_original_method() { return std::make_unique<OriginalMethod>(); }
RepairMethodPtr make_ordinary_solve_method(const SolveOptions& options) {
  return std::make_unique<OrdinarySolveMethod>(options);
}
RepairMethodPtr make_fill_repair_method(FillMethod method, const FillOptions& options) {
  return std::make_unique<FillRepairMethod>(method, options);
}

namespace {

std::vector<RepairMethodPtr> all_methods() {
  std::vector<RepairMethodPtr> methods;
  methods.push_back(make_original_method());
  methods.push_back(make_ordinary_solve_method());
  for (FillMethod m : all_fill_methods()) methods.push_back(make_fill_repair_method(m));
  for (RepairMethodPtr& m : make_repair_methods()) methods.push_back(std::move(m));
  return methods;
}

}  // namespace

std::vector<std::string> method_names() {
  std::vector<std::string> names;
  for (const RepairMethodPtr& m : all_methods()) names.push_back(m->name());
  return names;
}

std::vector<RepairMethodPtr> make_methods(std::string_view list) {
  std::vector<RepairMethodPtr> known = all_methods();
  if (list == "all") return known;
  std::vector<RepairMethodPtr> out;
  std::vector<std::string> seen;
  std::size_t begin = 0;
  while (begin <= list.size()) {
    const std::size_t comma = std::min(list.find(',', begin), list.size());
    const std::string name(list.substr(begin, comma - begin));
    begin = comma + 1;
    if (name.empty()) continue;
    if (std::find(seen.begin(), seen.end(), name) != seen.end()) continue;
    auto it = std::find_if(known.begin(), known.end(), [&](const RepairMethodPtr& m) { return m && m->name() == name; });
    if (it == known.end()) {
      std::string names;
      for (const RepairMethodPtr& m : all_methods()) names += (names.empty() ? "" : ", ") + m->name();
      throw Error(fmt::format("unknown method \"{}\" (known: {}; or all)", name, names));
    }
    seen.push_back(name);
    out.push_back(std::move(*it));
  }
  if (out.empty()) throw Error("no method given (a comma-separated list of names, or all)");
  return out;
}

}  // namespace kinrepair
