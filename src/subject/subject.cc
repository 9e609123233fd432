#include "kinrepair/subject/subject.h"
#include "subject/subject_json.h"

#include <cmath>
#include <unordered_map>

#include <Eigen/LU>
#include <fmt/format.h>

#include "kinrepair/core/error.h"
#include "core/json_text.h"
#include "kinrepair/core/file_io.h"
#include "kinrepair/core/text.h"

namespace kinrepair {
namespace {

using nlohmann::json;

constexpr const char* kFormat = "kinrepair-subject";
constexpr int kVersion = 1;

json vec_to_json(const Eigen::Vector3d& v) { return json::array({v.x(), v.y(), v.z()}); }

json mat_to_json(const Eigen::Matrix3d& m) {
  json rows = json::array();
  for (int r = 0; r < 3; ++r) rows.push_back(json::array({m(r, 0), m(r, 1), m(r, 2)}));
  return rows;
}

// JSON has no infinity: an unbounded side is null.
json bound_to_json(double b) { return std::isfinite(b) ? json(b) : json(nullptr); }

bool is_rotation_matrix(const Eigen::Matrix3d& r) {
  return r.allFinite() && (r.transpose() * r - Eigen::Matrix3d::Identity()).cwiseAbs().maxCoeff() <= 1e-6 &&
         std::abs(r.determinant() - 1.0) <= 1e-6;
}

// Typed access to a JSON document that throws FileError naming the file and the JSON pointer.
class Reader {
 public:
  explicit Reader(const std::string& path) : path_(path) {}

  [[noreturn]] void fail(const std::string& where, const std::string& what) const {
    throw FileError(path_, FileLocation{}, fmt::format("{}: {}", where.empty() ? "/" : where, what));
  }

  const json& member(const json& obj, const std::string& where, const char* key) const {
    if (!obj.is_object()) fail(where, "expected an object");
    auto it = obj.find(key);
    if (it == obj.end()) fail(where, fmt::format("missing field \"{}\"", key));
    return *it;
  }
  const json* optional_member(const json& obj, const char* key) const {
    auto it = obj.find(key);
    return it == obj.end() ? nullptr : &*it;
  }

  double number(const json& j, const std::string& where) const {
    if (!j.is_number()) fail(where, "expected a number");
    const double v = j.get<double>();
    if (!std::isfinite(v)) fail(where, "expected a finite number");
    return v;
  }
  std::string string(const json& j, const std::string& where) const {
    if (!j.is_string()) fail(where, "expected a string");
    return j.get<std::string>();
  }
  const json& array(const json& j, const std::string& where) const {
    if (!j.is_array()) fail(where, "expected an array");
    return j;
  }
  Eigen::Vector3d vec3(const json& j, const std::string& where) const {
    if (!j.is_array() || j.size() != 3) fail(where, "expected an array of 3 numbers");
    Eigen::Vector3d v;
    for (int i = 0; i < 3; ++i) v[i] = number(j[static_cast<std::size_t>(i)], fmt::format("{}/{}", where, i));
    return v;
  }
  Eigen::Matrix3d rotation(const json& j, const std::string& where) const {
    if (!j.is_array() || j.size() != 3) fail(where, "expected a 3x3 rotation matrix (3 rows of 3 numbers)");
    Eigen::Matrix3d m;
    for (int r = 0; r < 3; ++r) m.row(r) = vec3(j[static_cast<std::size_t>(r)], fmt::format("{}/{}", where, r));
    if (!is_rotation_matrix(m)) fail(where, "not a rotation matrix (orthonormal, determinant 1)");
    return m;
  }

 private:
  const std::string& path_;
};

Dof parse_dof(const Reader& in, const json& j, const std::string& where) {
  const std::string name = in.string(j, where);
  for (int d = 0; d <= static_cast<int>(Dof::kRz); ++d)
    if (name == dof_name(static_cast<Dof>(d))) return static_cast<Dof>(d);
  in.fail(where, fmt::format("unknown channel \"{}\" (expected tx, ty, tz, rx, ry or rz)", name));
}

Skeleton parse_skeleton(const Reader& in, const json& j, const std::string& where) {
  const double mpu = in.number(in.member(j, where, "metres_per_unit"), where + "/metres_per_unit");
  if (mpu < 0.0) in.fail(where + "/metres_per_unit", "must be >= 0");
  const json& jj = in.array(in.member(j, where, "joints"), where + "/joints");
  if (jj.empty()) in.fail(where + "/joints", "a skeleton needs at least one joint");
  std::vector<Joint> joints;
  std::unordered_map<std::string, int> index;
  for (std::size_t k = 0; k < jj.size(); ++k) {
    const std::string w = fmt::format("{}/joints/{}", where, k);
    const json& o = jj[k];
    Joint joint;
    joint.name = in.string(in.member(o, w, "name"), w + "/name");
    if (joint.name.empty()) in.fail(w + "/name", "empty joint name");
    if (!index.emplace(joint.name, static_cast<int>(k)).second)
      in.fail(w + "/name", fmt::format("duplicate joint name \"{}\"", joint.name));
    // Parent by name; the root (and only the root) has null.
    const json& parent = in.member(o, w, "parent");
    if (parent.is_null()) {
      if (k != 0) in.fail(w + "/parent", "only the first joint may be the root (parent null)");
    } else {
      const std::string pname = in.string(parent, w + "/parent");
      auto it = index.find(pname);
      if (it == index.end() || it->second == static_cast<int>(k))
        in.fail(w + "/parent", fmt::format("unknown joint \"{}\" (parents must be listed before their children)",
                                           pname));
      if (k == 0) in.fail(w + "/parent", "the first joint must be the root (parent null)");
      joint.parent = it->second;
    }
    joint.offset = in.vec3(in.member(o, w, "offset"), w + "/offset");
    if (const json* r = in.optional_member(o, "pre_rotation")) joint.pre_rotation = in.rotation(*r, w + "/pre_rotation");
    if (const json* r = in.optional_member(o, "post_rotation"))
      joint.post_rotation = in.rotation(*r, w + "/post_rotation");
    const json& ch = in.array(in.member(o, w, "channels"), w + "/channels");
    for (std::size_t c = 0; c < ch.size(); ++c) joint.channels.push_back(parse_dof(in, ch[c], fmt::format("{}/channels/{}", w, c)));
    if (const json* lim = in.optional_member(o, "limits")) {
      in.array(*lim, w + "/limits");
      if (lim->size() != ch.size())
        in.fail(w + "/limits", fmt::format("{} limits for {} channels", lim->size(), ch.size()));
      for (std::size_t c = 0; c < lim->size(); ++c) {
        const std::string lw = fmt::format("{}/limits/{}", w, c);
        const json& l = (*lim)[c];
        if (!l.is_array() || l.size() != 2) in.fail(lw, "expected [lo, hi] (numbers or null)");
        ChannelLimit cl;
        if (!l[0].is_null()) cl.lo = in.number(l[0], lw + "/0");
        if (!l[1].is_null()) cl.hi = in.number(l[1], lw + "/1");
        if (cl.lo > cl.hi) in.fail(lw, fmt::format("lower limit {} above upper limit {}", cl.lo, cl.hi));
        joint.limits.push_back(cl);
      }
    }
    if (const json* e = in.optional_member(o, "end_site"); e && !e->is_null())
      joint.end_site = in.vec3(*e, w + "/end_site");
    joints.push_back(std::move(joint));
  }
  try {
    return Skeleton(std::move(joints), mpu);
  } catch (const FileError&) {
    throw;
  } catch (const Error& e) {
    in.fail(where, e.what());
  }
}

MarkerLayout parse_layout(const Reader& in, const json& j, const std::string& where, const Skeleton& skeleton) {
  MarkerLayout layout;
  in.array(j, where);
  for (std::size_t m = 0; m < j.size(); ++m) {
    const std::string w = fmt::format("{}/{}", where, m);
    LayoutMarker marker;
    marker.label = in.string(in.member(j[m], w, "label"), w + "/label");
    if (marker.label.empty()) in.fail(w + "/label", "empty label");
    if (layout.find(marker.label) >= 0) in.fail(w + "/label", fmt::format("duplicate label \"{}\"", marker.label));
    const json& att = in.array(in.member(j[m], w, "attachments"), w + "/attachments");
    if (att.empty()) in.fail(w + "/attachments", "a marker needs at least one attachment");
    double sum = 0.0;
    for (std::size_t a = 0; a < att.size(); ++a) {
      const std::string aw = fmt::format("{}/attachments/{}", w, a);
      MarkerAttachment attachment;
      const std::string joint = in.string(in.member(att[a], aw, "joint"), aw + "/joint");
      attachment.joint = skeleton.find_joint(joint);
      if (attachment.joint < 0) in.fail(aw + "/joint", fmt::format("unknown joint \"{}\"", joint));
      attachment.weight = in.number(in.member(att[a], aw, "weight"), aw + "/weight");
      if (attachment.weight <= 0.0) in.fail(aw + "/weight", "weight must be > 0");
      attachment.offset = in.vec3(in.member(att[a], aw, "offset"), aw + "/offset");
      sum += attachment.weight;
      marker.attachments.push_back(attachment);
    }
    if (std::abs(sum - 1.0) > 1e-9) in.fail(w + "/attachments", fmt::format("weights sum to {}, not 1", sum));
    layout.markers.push_back(std::move(marker));
  }
  return layout;
}

}  // namespace

Eigen::Matrix3d y_up_to_z_up() {
  Eigen::Matrix3d r;
  r << 1, 0, 0, 0, 0, -1, 0, 1, 0;
  return r;
}

std::optional<SubjectProblem> find_subject_range_problem(const Subject& subject) {
  namespace L = subject_limits;
  const Skeleton& s = subject.skeleton;
  const double scale = subject.lab.scale;
  auto problem = [](std::string pointer, std::string rule) { return std::optional<SubjectProblem>({std::move(pointer), std::move(rule)}); };
  // Scale first: every length below is measured with it.
  if (!std::isfinite(scale) || scale < L::kMinLabScale || scale > L::kMaxLabScale)
    return problem("/lab/scale", fmt::format("lab.scale {} must be between {} and {} (metres per skeleton unit)",
                                             scale, L::kMinLabScale, L::kMaxLabScale));
  if (!subject.lab.translation.allFinite() || subject.lab.translation.norm() > L::kMaxLabDistanceM)
    return problem("/lab/translation", fmt::format("|translation| {} m must be <= {} m",
                                                   subject.lab.translation.norm(), L::kMaxLabDistanceM));
  const double mpu = s.metres_per_unit();
  if (!std::isfinite(mpu) || mpu < 0.0 || mpu > L::kMaxMetresPerUnit)
    return problem("/skeleton/metres_per_unit",
                   fmt::format("metres_per_unit {} must be between 0 and {}", mpu, L::kMaxMetresPerUnit));
  for (int k = 0; k < s.num_joints(); ++k) {
    const Joint& joint = s.joint(k);
    const std::string w = fmt::format("/skeleton/joints/{}", k);
    const double bound = joint.parent < 0 ? L::kMaxLabDistanceM : L::kMaxBoneM;
    const double len = joint.offset.norm() * scale;
    if (!std::isfinite(len) || len > bound)
      return problem(w + "/offset", fmt::format("|offset| {} m (offset x lab.scale) must be <= {} m{}", len, bound,
                                                joint.parent < 0 ? "" : " for a bone"));
    if (joint.end_site) {
      const double e = joint.end_site->norm() * scale;
      if (!std::isfinite(e) || e > L::kMaxBoneM)
        return problem(w + "/end_site", fmt::format("|end_site| {} m (end_site x lab.scale) must be <= {} m", e, L::kMaxBoneM));
    }
    for (std::size_t c = 0; c < joint.limits.size() && c < joint.channels.size(); ++c) {
      const bool rotation = joint.channels[c] == Dof::kRx || joint.channels[c] == Dof::kRy || joint.channels[c] == Dof::kRz;
      const double lim_bound = rotation ? L::kMaxAngleLimitRad : L::kMaxLabDistanceM;
      const double k_scale = rotation ? 1.0 : scale;
      for (int side = 0; side < 2; ++side) {
        const double v = side == 0 ? joint.limits[c].lo : joint.limits[c].hi;
        if (std::isinf(v) || std::abs(v) * k_scale <= lim_bound) continue;  // infinite = no limit
        return problem(fmt::format("{}/limits/{}/{}", w, c, side),
                       rotation ? fmt::format("rotation limit {} rad must be within +-{} (4 pi) or null", v, lim_bound)
                                : fmt::format("translation limit {} m must be within +-{} m or null", v * k_scale, lim_bound));
      }
    }
  }
  for (int m = 0; m < subject.layout.num_markers(); ++m) {
    const LayoutMarker& marker = subject.layout.markers[static_cast<std::size_t>(m)];
    for (std::size_t a = 0; a < marker.attachments.size(); ++a) {
      const MarkerAttachment& at = marker.attachments[a];
      const std::string w = fmt::format("/markers/{}/attachments/{}", m, a);
      if (!std::isfinite(at.weight) || at.weight <= 0.0 || at.weight > 1.0)
        return problem(w + "/weight", fmt::format("weight {} must be > 0 and <= 1", at.weight));
      const double len = at.offset.norm() * scale;
      if (!std::isfinite(len) || len > L::kMaxMarkerOffsetM)
        return problem(w + "/offset", fmt::format("|offset| {} m (offset x lab.scale) must be <= {} m for a marker",
                                                  len, L::kMaxMarkerOffsetM));
    }
  }
  if (!std::isfinite(subject.calibration_rms_m) || subject.calibration_rms_m < 0.0 ||
      subject.calibration_rms_m > L::kMaxCalibrationRmsM)
    return problem("/calibration/marker_rms_m", fmt::format("marker_rms_m {} must be between 0 and {}",
                                                            subject.calibration_rms_m, L::kMaxCalibrationRmsM));
  return std::nullopt;
}

void Subject::validate() const {
  layout.validate(skeleton);
  if (!std::isfinite(lab.scale) || lab.scale <= 0.0)
    throw Error(fmt::format("subject '{}': lab scale {} must be finite and > 0", name, lab.scale));
  if (!is_rotation_matrix(lab.rotation))
    throw Error(fmt::format("subject '{}': lab rotation is not a rotation matrix", name));
  if (!lab.translation.allFinite()) throw Error(fmt::format("subject '{}': lab translation must be finite", name));
  if (const auto p = find_subject_range_problem(*this))
    throw Error(fmt::format("subject '{}': {}: {}", name, p->pointer, p->rule));
}

json subject_to_json(const Subject& subject) {
  const Skeleton& s = subject.skeleton;
  json joints = json::array();
  for (const Joint& joint : s.joints()) {
    json o;
    o["name"] = joint.name;
    o["parent"] = joint.parent < 0 ? json(nullptr) : json(s.joint(joint.parent).name);
    o["offset"] = vec_to_json(joint.offset);
    if (joint.pre_rotation != Eigen::Matrix3d::Identity()) o["pre_rotation"] = mat_to_json(joint.pre_rotation);
    if (joint.post_rotation != Eigen::Matrix3d::Identity()) o["post_rotation"] = mat_to_json(joint.post_rotation);
    json ch = json::array(), lim = json::array();
    for (std::size_t c = 0; c < joint.channels.size(); ++c) {
      ch.push_back(dof_name(joint.channels[c]));
      lim.push_back(json::array({bound_to_json(joint.limits[c].lo), bound_to_json(joint.limits[c].hi)}));
    }
    o["channels"] = ch;
    o["limits"] = lim;
    if (joint.end_site) o["end_site"] = vec_to_json(*joint.end_site);
    joints.push_back(std::move(o));
  }
  json markers = json::array();
  for (const LayoutMarker& marker : subject.layout.markers) {
    json att = json::array();
    for (const MarkerAttachment& a : marker.attachments)
      att.push_back({{"joint", s.joint(a.joint).name}, {"weight", a.weight}, {"offset", vec_to_json(a.offset)}});
    markers.push_back({{"label", marker.label}, {"attachments", att}});
  }
  json out;
  out["format"] = kFormat;
  out["version"] = kVersion;
  out["name"] = subject.name;
  out["skeleton"] = {{"metres_per_unit", s.metres_per_unit()}, {"joints", joints}};
  out["markers"] = markers;
  out["lab"] = {{"scale", subject.lab.scale},
                {"rotation", mat_to_json(subject.lab.rotation)},
                {"translation", vec_to_json(subject.lab.translation)}};
  if (subject.calibration_rms_m > 0.0) out["calibration"] = {{"marker_rms_m", subject.calibration_rms_m}};
  return out;
}

Subject subject_from_json(const json& j, const std::string& path) {
  const Reader in(path);
  // Format and version first, so that another file type gets a clear message.
  if (!j.is_object()) in.fail("", "expected a JSON object (a kinrepair-subject file)");
  const json& format = in.member(j, "", "format");
  if (!format.is_string() || format.get<std::string>() != kFormat)
    in.fail("/format", fmt::format("expected \"{}\", got {}", kFormat, format.dump()));
  const json& version = in.member(j, "", "version");
  if (!version.is_number_integer() || version.get<long long>() != kVersion)
    in.fail("/version", fmt::format("unsupported version {} (this build reads version {})", version.dump(), kVersion));
  Subject subject;
  if (const json* name = in.optional_member(j, "name")) subject.name = in.string(*name, "/name");
  subject.skeleton = parse_skeleton(in, in.member(j, "", "skeleton"), "/skeleton");
  subject.layout = parse_layout(in, in.member(j, "", "markers"), "/markers", subject.skeleton);
  const json& lab = in.member(j, "", "lab");
  subject.lab.scale = in.number(in.member(lab, "/lab", "scale"), "/lab/scale");
  if (subject.lab.scale <= 0.0) in.fail("/lab/scale", "scale (metres per skeleton unit) must be > 0");
  subject.lab.rotation = in.rotation(in.member(lab, "/lab", "rotation"), "/lab/rotation");
  subject.lab.translation = in.vec3(in.member(lab, "/lab", "translation"), "/lab/translation");
  if (const json* cal = in.optional_member(j, "calibration")) {
    if (!cal->is_object()) in.fail("/calibration", "expected an object");
    if (const json* rms = in.optional_member(*cal, "marker_rms_m"))
      subject.calibration_rms_m = in.number(*rms, "/calibration/marker_rms_m");
  }
  // Ranges before validate(), so that the message carries the value's JSON pointer.
  if (const auto p = find_subject_range_problem(subject)) in.fail(p->pointer, p->rule);
  try {
    subject.validate();
  } catch (const Error& e) {
    in.fail("", e.what());
  }
  return subject;
}

Subject parse_subject(std::string_view text, const std::string& path) {
  return subject_from_json(parse_json_text(text, path), path);
}

Subject read_subject(const std::filesystem::path& path) { return parse_subject(read_file(path), path.string()); }

std::string subject_file_text(const Subject& subject) { return dump_json(subject_to_json(subject), 2) + "\n"; }

void write_subject(const std::filesystem::path& path, const Subject& subject) {
  subject.validate();
  write_file_atomically(path, subject_file_text(subject));
}

}  // namespace kinrepair
