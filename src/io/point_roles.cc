// Point roles (see io/point_roles.h).
#include "kinrepair/io/point_roles.h"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <unordered_set>

namespace kinrepair {
namespace {

std::string lower(std::string_view s) {
  std::string out(s);
  for (char& c : out) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return out;
}

std::string_view trimmed(std::string_view s) {
  while (!s.empty() && std::isspace(static_cast<unsigned char>(s.front()))) s.remove_prefix(1);
  while (!s.empty() && std::isspace(static_cast<unsigned char>(s.back()))) s.remove_suffix(1);
  return s;
}

bool all_digits(std::string_view s) {
  return std::all_of(s.begin(), s.end(), [](unsigned char c) { return std::isdigit(c) != 0; });
}

// The point-type parameters of the C3D spec and of Vicon's and BTK's writers.
constexpr std::string_view kTypeLists[] = {"ANGLES", "FORCES", "MOMENTS", "POWERS", "SCALARS", "REACTIONS"};

bool valid_sample(const c3d::PointData& p, std::size_t i, bool zero_missing) {
  if (p.residual[i] < 0.0f) return false;
  const float* x = &p.xyz[3 * i];
  if (!std::isfinite(x[0]) || !std::isfinite(x[1]) || !std::isfinite(x[2])) return false;
  return !(zero_missing && x[0] == 0.0f && x[1] == 0.0f && x[2] == 0.0f);
}

}  // namespace

std::string_view point_role_name(PointRole role) {
  switch (role) {
    case PointRole::kMarker: return "marker";
    case PointRole::kModelOutput: return "model-output";
    case PointRole::kUnlabelled: return "unlabelled";
    case PointRole::kNeverValid: return "never-valid";
  }
  return "marker";
}

bool is_unlabelled_label(std::string_view label) {
  const std::string_view bare = trimmed(strip_subject_prefix(trimmed(label)));
  if (bare.empty()) return true;
  if (bare[0] == '*' && all_digits(bare.substr(1))) return true;
  const std::string l = lower(bare);
  for (std::string_view word : {"unlabeled", "unlabelled"}) {
    if (l.starts_with(word)) {
      const std::string_view rest = trimmed(std::string_view(l).substr(word.size()));
      if (all_digits(rest)) return true;
    }
  }
  return std::none_of(bare.begin(), bare.end(), [](unsigned char c) { return std::isalnum(c) != 0; });
}

bool is_computed_point_label(std::string_view label) {
  const std::string l = lower(trimmed(strip_subject_prefix(label)));
  if (l.find("centre") != std::string::npos || l.find("center") != std::string::npos) return true;
  if (l.size() != 4) return false;
  const char axis = l[3];
  if (axis != 'o' && axis != 'a' && axis != 'l' && axis != 'p') return false;
  const std::string_view code = std::string_view(l).substr(0, 3);
  if (code == "pel" || code == "trx" || code == "hed") return true;
  if (code[0] != 'l' && code[0] != 'r') return false;
  const std::string_view segment = code.substr(1);
  for (std::string_view s : {"cl", "hu", "ra", "hn", "fe", "ti", "fo", "to"})
    if (segment == s) return true;
  return false;
}

std::vector<std::string> model_output_labels(const c3d::C3dFile& file) {
  const c3d::Group* point = file.find_group("POINT");
  if (point == nullptr) return {};
  std::vector<std::string> lists(std::begin(kTypeLists), std::end(kTypeLists));
  if (const c3d::Parameter* groups = point->find("TYPE_GROUPS");
      groups != nullptr && groups->type == c3d::ParameterType::kChar) {
    // Pairs of (parameter name, type name); any entry naming a POINT char parameter counts.
    for (const std::string& s : groups->strings())
      if (!s.empty()) lists.push_back(s);
  }
  std::vector<std::string> labels;
  std::unordered_set<std::string> seen_lists;
  for (const std::string& name : lists) {
    const std::string key = lower(name);
    // LABELS and DESCRIPTIONS name every point: never a model list, whatever TYPE_GROUPS says.
    if (key.starts_with("labels") || key.starts_with("descriptions") || !seen_lists.insert(key).second) continue;
    const c3d::Parameter* p = point->find(name);
    if (p == nullptr || p->type != c3d::ParameterType::kChar) continue;
    for (std::string& s : p->strings())
      if (!s.empty()) labels.push_back(std::move(s));
  }
  return labels;
}

std::vector<PointRole> classify_points(const c3d::C3dFile& file, const c3d::TakeOptions& options) {
  const auto& p = file.points;
  const std::vector<std::string> labels = file.point_labels();
  const std::vector<std::string> listed = model_output_labels(file);
  const std::unordered_set<std::string> outputs(listed.begin(), listed.end());
  bool zero_missing = false;
  switch (options.zero_gaps) {
    case c3d::ZeroGaps::kAuto: zero_missing = c3d::count_zero_samples(file) > 0; break;
    case c3d::ZeroGaps::kMissing: zero_missing = true; break;
    case c3d::ZeroGaps::kValid: zero_missing = false; break;
  }
  std::vector<char> seen(static_cast<std::size_t>(p.points), 0);
  for (int f = 0; f < p.frames; ++f)
    for (int k = 0; k < p.points; ++k)
      if (!seen[static_cast<std::size_t>(k)] && valid_sample(p, p.index(f, k), zero_missing)) seen[k] = 1;
  std::vector<PointRole> roles(static_cast<std::size_t>(p.points), PointRole::kMarker);
  for (int k = 0; k < p.points; ++k) {
    const std::string& label = labels[static_cast<std::size_t>(k)];
    PointRole& r = roles[static_cast<std::size_t>(k)];
    if (outputs.count(label) || is_computed_point_label(label)) {
      r = PointRole::kModelOutput;
    } else if (is_unlabelled_label(label)) {
      r = PointRole::kUnlabelled;
    } else if (!seen[static_cast<std::size_t>(k)]) {
      r = PointRole::kNeverValid;
    }
  }
  return roles;
}

std::vector<PointRole> classify_points(const MarkerTake& take) {
  std::vector<PointRole> roles(static_cast<std::size_t>(take.num_markers()), PointRole::kMarker);
  for (int m = 0; m < take.num_markers(); ++m) {
    const std::string_view label =
        static_cast<std::size_t>(m) < take.labels.size() ? std::string_view(take.labels[m]) : std::string_view();
    if (is_unlabelled_label(label)) {
      roles[static_cast<std::size_t>(m)] = PointRole::kUnlabelled;
    } else if (take.valid_frames(m) == 0) {
      roles[static_cast<std::size_t>(m)] = PointRole::kNeverValid;
    }
  }
  return roles;
}

std::array<int, kNumPointRoles> count_roles(const std::vector<PointRole>& roles) {
  std::array<int, kNumPointRoles> counts{};
  for (const PointRole r : roles) ++counts[static_cast<std::size_t>(r)];
  return counts;
}

std::vector<int> marker_points(const std::vector<PointRole>& roles) {
  std::vector<int> out;
  for (std::size_t k = 0; k < roles.size(); ++k)
    if (roles[k] == PointRole::kMarker) out.push_back(static_cast<int>(k));
  return out;
}

MarkerTake marker_columns(const MarkerTake& take) { return select_columns(take, marker_points(classify_points(take))); }

}  // namespace kinrepair
