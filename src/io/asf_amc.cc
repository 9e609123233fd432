#include "kinrepair/io/asf_amc.h"

#include <fmt/format.h>

#include <charconv>
#include <cmath>
#include <numbers>
#include <optional>
#include <unordered_map>

#include "kinrepair/core/file_io.h"
#include "kinrepair/skeleton/euler.h"

namespace kinrepair {
namespace {

constexpr double kDeg = std::numbers::pi / 180.0;

bool is_blank(char c) { return c == ' ' || c == '\t' || c == '\r' || c == '\f' || c == '\v'; }

std::string lower(std::string_view s) {
  std::string r(s);
  for (char& c : r)
    if (c >= 'A' && c <= 'Z') c = static_cast<char>(c - 'A' + 'a');
  return r;
}

std::string shorten(std::string_view s) {
  return s.size() > 40 ? std::string(s.substr(0, 40)) + "..." : std::string(s);
}

// A number filling the whole token; `allow_inf` for limits ("inf", "-inf").
bool parse_number(std::string_view tok, double& out, bool allow_inf = false) {
  if (!tok.empty() && tok[0] == '+') tok.remove_prefix(1);
  if (tok.empty()) return false;
  const auto [end, ec] = std::from_chars(tok.data(), tok.data() + tok.size(), out);
  if (ec != std::errc() || end != tok.data() + tok.size() || std::isnan(out)) return false;
  return allow_inf || std::isfinite(out);
}

bool parse_int(std::string_view tok, long long& out) {
  if (tok.empty()) return false;
  const auto [end, ec] = std::from_chars(tok.data(), tok.data() + tok.size(), out);
  return ec == std::errc() && end == tok.data() + tok.size();
}

// Whitespace-separated tokens of one line.
class Tokens {
 public:
  explicit Tokens(std::string_view s) : s_(s) {}
  bool next(std::string_view& tok) {
    while (p_ < s_.size() && is_blank(s_[p_])) ++p_;
    if (p_ >= s_.size()) return false;
    const std::size_t start = p_;
    while (p_ < s_.size() && !is_blank(s_[p_])) ++p_;
    tok = s_.substr(start, p_ - start);
    return true;
  }
  std::string_view rest() {
    while (p_ < s_.size() && is_blank(s_[p_])) ++p_;
    return s_.substr(p_);
  }

 private:
  std::string_view s_;
  std::size_t p_ = 0;
};

// Meaningful lines: CR and '#' comments stripped, trimmed, blank lines skipped.
class Lines {
 public:
  Lines(std::string_view text, const std::string& path) : text_(text), path_(path) {}
  bool next(std::string_view& out) {
    while (pos_ < text_.size()) {
      const std::size_t start = pos_;
      const std::size_t nl = text_.find('\n', pos_);
      const std::size_t end = nl == std::string_view::npos ? text_.size() : nl;
      pos_ = nl == std::string_view::npos ? text_.size() : nl + 1;
      ++line_;
      std::string_view s = text_.substr(start, end - start);
      const std::size_t hash = s.find('#');
      if (hash != std::string_view::npos) s = s.substr(0, hash);
      while (!s.empty() && is_blank(s.front())) s.remove_prefix(1);
      while (!s.empty() && is_blank(s.back())) s.remove_suffix(1);
      if (!s.empty()) {
        out = s;
        return true;
      }
    }
    return false;
  }
  // Puts the last line back (one step of look-ahead).
  void save() { saved_pos_ = pos_, saved_line_ = line_; }
  void restore() { pos_ = saved_pos_, line_ = saved_line_; }
  std::int64_t line() const { return line_; }
  [[noreturn]] void fail(const std::string& message) const {
    throw FileError(path_, FileLocation::line(line_), message);
  }
  [[noreturn]] void fail_at(std::int64_t line, const std::string& message) const {
    throw FileError(path_, FileLocation::line(line), message);
  }
  const std::string& path() const { return path_; }

 private:
  std::string_view text_;
  const std::string& path_;
  std::size_t pos_ = 0, saved_pos_ = 0;
  std::int64_t line_ = 0, saved_line_ = 0;
};

double expect_number(Lines& lines, Tokens& t, const char* what) {
  std::string_view tok;
  if (!t.next(tok)) lines.fail(fmt::format("expected {}, found the end of the line", what));
  double v = 0.0;
  if (!parse_number(tok, v)) lines.fail(fmt::format("expected {}, found '{}'", what, shorten(tok)));
  return v;
}

Eigen::Vector3d expect_vector(Lines& lines, Tokens& t, const char* what) {
  Eigen::Vector3d v;
  for (int i = 0; i < 3; ++i) v[i] = expect_number(lines, t, what);
  return v;
}

void expect_end_of_line(Lines& lines, Tokens& t) {
  std::string_view tok;
  if (t.next(tok)) lines.fail(fmt::format("unexpected '{}' at the end of the line", shorten(tok)));
}

// The rotation of an ASF axis/orientation: angles about x, y, z, applied in `order` (row-vector
// Acclaim convention, so the first letter is the right-most factor with column vectors).
Eigen::Matrix3d acclaim_rotation(const Eigen::Vector3d& xyz_radians, const EulerOrder& order) {
  const EulerOrder reversed{order[2], order[1], order[0]};
  const Eigen::Vector3d angles(xyz_radians[static_cast<int>(reversed[0])],
                               xyz_radians[static_cast<int>(reversed[1])],
                               xyz_radians[static_cast<int>(reversed[2])]);
  return euler_to_matrix(reversed, angles);
}

std::optional<Dof> dof_from_asf(std::string_view tok) {
  const std::string s = lower(tok);
  if (s == "tx") return Dof::kTx;
  if (s == "ty") return Dof::kTy;
  if (s == "tz") return Dof::kTz;
  if (s == "rx") return Dof::kRx;
  if (s == "ry") return Dof::kRy;
  if (s == "rz") return Dof::kRz;
  return std::nullopt;
}

std::optional<bool> parse_angle_unit(std::string_view tok) {
  const std::string s = lower(tok);
  if (s == "deg" || s == "degree" || s == "degrees") return true;
  if (s == "rad" || s == "radian" || s == "radians") return false;
  return std::nullopt;
}

struct Bone {
  std::string name;
  int id = -1;
  std::int64_t line = 0;
  Eigen::Vector3d direction = Eigen::Vector3d::Zero();
  double length = 0.0;
  Eigen::Vector3d axis_angles = Eigen::Vector3d::Zero();  // file angle units
  EulerOrder axis_order{Axis::kX, Axis::kY, Axis::kZ};
  std::vector<Dof> dofs;             // file order
  std::vector<ChannelLimit> limits;  // file order, file units
  std::vector<int> children;         // bone indices (root = -1 is never a child)
  bool has_parent = false;
};

// Turns dofs listed in file order into model channels: translations first (file order), then the
// rotations reversed. map[k] = channel index (relative to the joint) of file value k.
void model_channels(const std::vector<Dof>& dofs, const std::vector<ChannelLimit>& limits, bool degrees,
                    Joint& joint, std::vector<int>& map) {
  map.assign(dofs.size(), 0);
  for (std::size_t k = 0; k < dofs.size(); ++k)
    if (is_translation(dofs[k])) {
      map[k] = static_cast<int>(joint.channels.size());
      joint.channels.push_back(dofs[k]);
      joint.limits.push_back(k < limits.size() ? limits[k] : ChannelLimit{});
    }
  for (std::size_t r = dofs.size(); r-- > 0;)
    if (is_rotation(dofs[r])) {
      map[r] = static_cast<int>(joint.channels.size());
      joint.channels.push_back(dofs[r]);
      ChannelLimit l = r < limits.size() ? limits[r] : ChannelLimit{};
      if (degrees) l.lo *= kDeg, l.hi *= kDeg;
      joint.limits.push_back(l);
    }
}

}  // namespace

AsfSkeleton parse_asf(std::string_view text, const std::string& path, Diagnostics* diag) {
  Lines lines(text, path);
  AsfSkeleton asf;
  std::vector<std::string_view> root_order_tokens;
  std::vector<Dof> root_dofs;
  Eigen::Vector3d root_position = Eigen::Vector3d::Zero(), root_orientation = Eigen::Vector3d::Zero();
  EulerOrder root_axis{Axis::kX, Axis::kY, Axis::kZ};
  bool have_root = false, have_bonedata = false, have_hierarchy = false;
  std::vector<Bone> bones;
  std::unordered_map<std::string, int> bone_index;
  std::vector<std::pair<std::int64_t, std::string>> hierarchy_lines;

  std::string_view line;
  bool pending = lines.next(line);
  while (pending) {
    if (line.front() != ':')
      lines.fail(fmt::format("expected a ':' section keyword, found '{}'", shorten(line)));
    Tokens t(line);
    std::string_view key;
    t.next(key);
    const std::string section = lower(key);
    const std::int64_t section_line = lines.line();
    pending = lines.next(line);
    // Lines up to the next ':' keyword belong to this section.
    auto in_section = [&]() { return pending && line.front() != ':'; };
    if (section == ":version") {
      asf.version = std::string(t.rest());
    } else if (section == ":name") {
      asf.name = std::string(t.rest());
    } else if (section == ":units") {
      for (; in_section(); pending = lines.next(line)) {
        Tokens u(line);
        std::string_view k, v;
        u.next(k);
        if (!u.next(v)) lines.fail(fmt::format("expected a value after '{}'", shorten(k)));
        const std::string name = lower(k);
        if (name == "angle") {
          const auto deg = parse_angle_unit(v);
          if (!deg) lines.fail(fmt::format("expected angle deg or rad, found '{}'", shorten(v)));
          asf.degrees = *deg;
        } else if (name == "length" || name == "mass") {
          double x = 0.0;
          if (!parse_number(v, x) || x <= 0.0)
            lines.fail(fmt::format("expected a positive {} unit, found '{}'", name, shorten(v)));
          (name == "length" ? asf.length_unit : asf.mass_unit) = x;
        } else if (diag) {
          diag->warn(FileLocation::line(lines.line()), fmt::format("unknown unit '{}' ignored", shorten(k)));
        }
      }
    } else if (section == ":documentation") {
      for (; in_section(); pending = lines.next(line)) {
        if (!asf.documentation.empty()) asf.documentation += '\n';
        asf.documentation += line;
      }
    } else if (section == ":root") {
      // order (the AMC root values), axis (order of the orientation angles), position, orientation.
      have_root = true;
      for (; in_section(); pending = lines.next(line)) {
        Tokens r(line);
        std::string_view k;
        r.next(k);
        const std::string name = lower(k);
        if (name == "order") {
          std::string_view d;
          root_dofs.clear();
          while (r.next(d)) {
            const auto dof = dof_from_asf(d);
            if (!dof)
              lines.fail(fmt::format("expected root order TX TY TZ RX RY RZ, found '{}'", shorten(d)));
            root_dofs.push_back(*dof);
          }
        } else if (name == "axis") {
          std::string_view o;
          if (!r.next(o)) lines.fail("expected a root axis order such as XYZ");
          const auto order = parse_euler_order(o);
          if (!order || (*order)[0] == (*order)[2])
            lines.fail(
                fmt::format("expected a root axis order of three different axes, found '{}'", shorten(o)));
          root_axis = *order;
          expect_end_of_line(lines, r);
        } else if (name == "position") {
          root_position = expect_vector(lines, r, "a root position value");
          expect_end_of_line(lines, r);
        } else if (name == "orientation") {
          root_orientation = expect_vector(lines, r, "a root orientation angle");
          expect_end_of_line(lines, r);
        } else if (diag) {
          diag->warn(FileLocation::line(lines.line()),
                     fmt::format("unknown root keyword '{}' ignored", shorten(k)));
        }
      }
    } else if (section == ":bonedata") {
      // "begin ... end" blocks, one per bone; keywords in any order.
      have_bonedata = true;
      while (in_section()) {
        if (lower(line) != "begin")
          lines.fail(fmt::format("expected 'begin' of a bone, found '{}'", shorten(line)));
        Bone bone;
        bone.line = lines.line();
        bool have_name = false, have_dof = false, have_limits = false;
        bool closed = false;
        pending = lines.next(line);
        while (pending) {
          if (line.front() == ':') break;
          Tokens b(line);
          std::string_view k;
          b.next(k);
          const std::string name = lower(k);
          if (name == "end") {
            expect_end_of_line(lines, b);
            closed = true;
            pending = lines.next(line);
            break;
          }
          if (name == "id") {
            long long id = 0;
            std::string_view v;
            if (!b.next(v) || !parse_int(v, id) || id < 0 || id > 1000000000)
              lines.fail("expected a bone id (a non-negative integer)");
            bone.id = static_cast<int>(id);
          } else if (name == "name") {
            std::string_view v;
            if (!b.next(v)) lines.fail("expected a bone name");
            bone.name = std::string(v);
            have_name = true;
          } else if (name == "direction") {
            bone.direction = expect_vector(lines, b, "a direction component");
          } else if (name == "length") {
            bone.length = expect_number(lines, b, "a bone length");
            if (bone.length < 0.0) lines.fail("expected a bone length >= 0");
          } else if (name == "axis") {
            bone.axis_angles = expect_vector(lines, b, "an axis angle");
            std::string_view o;
            if (!b.next(o)) lines.fail("expected an axis order such as XYZ after the three axis angles");
            const auto order = parse_euler_order(o);
            if (!order || (*order)[0] == (*order)[2])
              lines.fail(
                  fmt::format("expected an axis order of three different axes, found '{}'", shorten(o)));
            bone.axis_order = *order;
          } else if (name == "dof") {
            if (have_dof) lines.fail("second dof line in one bone");
            have_dof = true;
            std::string_view d;
            while (b.next(d)) {
              if (lower(d) == "l") lines.fail("dof 'l' (bone stretch) is not supported");
              const auto dof = dof_from_asf(d);
              if (!dof) lines.fail(fmt::format("expected a dof (rx ry rz tx ty tz), found '{}'", shorten(d)));
              bone.dofs.push_back(*dof);
            }
            if (bone.dofs.size() > 6) lines.fail("more than 6 dofs in one bone");
          } else if (name == "limits") {
            if (!have_dof) lines.fail("limits before the dof line");
            if (have_limits) lines.fail("second limits entry in one bone");
            have_limits = true;
            // "(lo hi)" pairs, one per dof, on this and the following lines that start with '('.
            std::string_view rest = b.rest();
            while (true) {
              std::string cleaned(rest);
              for (char& c : cleaned)
                if (c == '(' || c == ')') c = ' ';
              Tokens n(cleaned);
              std::string_view v;
              std::vector<double> values;
              while (n.next(v)) {
                double x = 0.0;
                if (!parse_number(v, x, true))
                  lines.fail(fmt::format("expected a limit value, found '{}'", shorten(v)));
                values.push_back(x);
              }
              if (values.empty() || values.size() % 2 != 0) lines.fail("expected limit pairs '(lo hi)'");
              for (std::size_t i = 0; i < values.size(); i += 2) {
                if (values[i] > values[i + 1]) lines.fail("limit lower bound above upper bound");
                bone.limits.push_back({values[i], values[i + 1]});
              }
              if (bone.limits.size() > bone.dofs.size())
                lines.fail(
                    fmt::format("expected {} limit pairs (one per dof), found more", bone.dofs.size()));
              lines.save();
              pending = lines.next(line);
              if (!pending || line.front() != '(') {
                lines.restore();
                break;
              }
              rest = line;
            }
            if (bone.limits.size() != bone.dofs.size())
              lines.fail(fmt::format("expected {} limit pairs (one per dof), found {}", bone.dofs.size(),
                                     bone.limits.size()));
          } else if (name == "bodymass" || name == "cofmass") {
            // Mass properties: not used by kinematics.
          } else if (diag) {
            diag->warn(FileLocation::line(lines.line()),
                       fmt::format("unknown bone keyword '{}' ignored", shorten(k)));
          }
          pending = lines.next(line);
        }
        // The block is complete: check it and register the name.
        if (!closed) lines.fail_at(bone.line, "bone block has no 'end'");
        if (!have_name) lines.fail_at(bone.line, "bone without a name");
        if (lower(bone.name) == "root") lines.fail_at(bone.line, "a bone may not be called 'root'");
        if (!bone_index.emplace(bone.name, static_cast<int>(bones.size())).second)
          lines.fail_at(bone.line, fmt::format("second bone named '{}'", shorten(bone.name)));
        bones.push_back(std::move(bone));
      }
    } else if (section == ":hierarchy") {
      // Kept as text until every bone is known; resolved below.
      have_hierarchy = true;
      if (!in_section() || lower(line) != "begin") lines.fail("expected 'begin' after :hierarchy");
      bool closed = false;
      for (pending = lines.next(line); in_section(); pending = lines.next(line)) {
        if (lower(line) == "end") {
          closed = true;
          pending = lines.next(line);
          break;
        }
        hierarchy_lines.emplace_back(lines.line(), std::string(line));
      }
      if (!closed) lines.fail("hierarchy has no 'end'");
    } else {
      if (diag)
        diag->warn(FileLocation::line(section_line), fmt::format("section '{}' ignored", shorten(key)));
      while (in_section()) pending = lines.next(line);
    }
  }
  if (!have_root) lines.fail("no :root section");
  if (!have_bonedata) lines.fail("no :bonedata section");
  if (!have_hierarchy) lines.fail("no :hierarchy section");

  // Hierarchy: "parent child child ...".
  std::vector<int> root_children;
  for (const auto& [line_no, text_line] : hierarchy_lines) {
    Tokens h(text_line);
    std::string_view parent_name, child;
    h.next(parent_name);
    int parent = -1;
    if (lower(parent_name) != "root") {
      const auto it = bone_index.find(std::string(parent_name));
      if (it == bone_index.end())
        lines.fail_at(line_no, fmt::format("unknown bone '{}'", shorten(parent_name)));
      parent = it->second;
    }
    while (h.next(child)) {
      const auto it = bone_index.find(std::string(child));
      if (it == bone_index.end()) lines.fail_at(line_no, fmt::format("unknown bone '{}'", shorten(child)));
      Bone& c = bones[static_cast<std::size_t>(it->second)];
      if (c.has_parent) lines.fail_at(line_no, fmt::format("bone '{}' has a second parent", shorten(child)));
      c.has_parent = true;
      (parent < 0 ? root_children : bones[static_cast<std::size_t>(parent)].children).push_back(it->second);
    }
  }

  // Joints: root, then the bones depth-first.
  std::vector<Joint> joints;
  asf.amc_channels.clear();
  {
    Joint root;
    root.name = "root";
    root.offset = root_position;
    const double ang = asf.degrees ? kDeg : 1.0;
    root.pre_rotation = acclaim_rotation(root_orientation * ang, root_axis);
    root.post_rotation = root.pre_rotation.transpose();
    std::vector<int> map;
    model_channels(root_dofs, {}, asf.degrees, root, map);
    joints.push_back(std::move(root));
    asf.amc_channels.push_back(std::move(map));
    asf.bone_ids.push_back(0);
  }
  struct Item {
    int bone;
    int parent_joint;
    int parent_bone;  // -1: root
  };
  std::vector<Item> stack;
  for (auto it = root_children.rbegin(); it != root_children.rend(); ++it) stack.push_back({*it, 0, -1});
  const double ang = asf.degrees ? kDeg : 1.0;
  while (!stack.empty()) {
    const Item item = stack.back();
    stack.pop_back();
    const Bone& bone = bones[static_cast<std::size_t>(item.bone)];
    Joint j;
    j.name = bone.name;
    j.parent = item.parent_joint;
    if (item.parent_bone >= 0) {
      const Bone& pb = bones[static_cast<std::size_t>(item.parent_bone)];
      j.offset = pb.direction * pb.length;
    }
    j.pre_rotation = acclaim_rotation(bone.axis_angles * ang, bone.axis_order);
    j.post_rotation = j.pre_rotation.transpose();
    if (bone.children.empty()) j.end_site = bone.direction * bone.length;
    std::vector<int> map;
    model_channels(bone.dofs, bone.limits, asf.degrees, j, map);
    const int index = static_cast<int>(joints.size());
    joints.push_back(std::move(j));
    asf.amc_channels.push_back(std::move(map));
    asf.bone_ids.push_back(bone.id);
    for (auto it = bone.children.rbegin(); it != bone.children.rend(); ++it)
      stack.push_back({*it, index, item.bone});
  }
  for (const Bone& b : bones)
    if (!b.has_parent)
      lines.fail_at(b.line, fmt::format("bone '{}' is not in the :hierarchy", shorten(b.name)));
  if (joints.size() != bones.size() + 1)
    lines.fail("the :hierarchy has a cycle that does not reach the root");

  // Frame-vector indices: first_channel is known once the Skeleton is built.
  asf.skeleton = Skeleton(std::move(joints), 0.0254 / asf.length_unit);
  for (std::size_t j = 0; j < asf.amc_channels.size(); ++j)
    for (int& c : asf.amc_channels[j]) c += asf.skeleton.joint(static_cast<int>(j)).first_channel;
  return asf;
}

AsfSkeleton read_asf(const std::filesystem::path& path, Diagnostics* diagnostics) {
  const std::string text = read_file(path);
  return parse_asf(text, path.string(), diagnostics);
}

AmcFile parse_amc(std::string_view text, const std::string& path, const AsfSkeleton& asf,
                  const AmcReadOptions& options, Diagnostics* diag) {
  const Skeleton& s = asf.skeleton;
  if (asf.amc_channels.size() != static_cast<std::size_t>(s.num_joints()))
    throw Error("AMC reader: the ASF skeleton has no AMC channel map");
  if (!(options.frame_time >= 0.0) || !std::isfinite(options.frame_time))
    throw Error("AMC reader: frame time must be >= 0");
  Lines lines(text, path);
  AmcFile amc;
  Motion& m = amc.motion;
  m.frame_time = options.frame_time;
  m.num_channels = s.num_channels();
  const std::size_t nc = static_cast<std::size_t>(s.num_channels());
  const int nj = s.num_joints();

  std::unordered_map<std::string_view, int> index;
  for (int j = 0; j < nj; ++j) index.emplace(s.joint(j).name, j);

  double angle = asf.degrees ? kDeg : 1.0;
  std::vector<double> value_scale(nc, 1.0);
  auto set_angle_scale = [&]() {
    for (std::size_t c = 0; c < nc; ++c)
      value_scale[c] = is_rotation(s.channel_dof(static_cast<int>(c))) ? angle : 1.0;
  };
  set_angle_scale();

  // seen[j] == frame counter when joint j was given in the current frame.
  std::vector<int> seen(static_cast<std::size_t>(nj), -1);
  // Bone order of the previous frame: a cheap guess before the hash lookup.
  std::vector<int> order, current_order;
  int frames = 0;
  long long last_number = 0;
  bool warned_numbering = false;
  std::int64_t frame_line = 0;
  std::size_t base = 0;

  // Names the first bone with dofs that the current frame lacks, or -1.
  auto missing_joint = [&]() {
    for (int j = 0; j < nj; ++j)
      if (!asf.amc_channels[static_cast<std::size_t>(j)].empty() &&
          seen[static_cast<std::size_t>(j)] != frames - 1)
        return j;
    return -1;
  };

  std::string_view line;
  while (lines.next(line)) {
    if (line.front() == ':') {
      if (frames > 0) lines.fail(fmt::format("keyword '{}' after the first frame", shorten(line)));
      const std::string k = lower(line);
      if (k == ":degrees") {
        angle = kDeg;
        set_angle_scale();
      } else if (k == ":radians") {
        angle = 1.0;
        set_angle_scale();
      } else if (k != ":fully-specified" && diag) {
        diag->warn(FileLocation::line(lines.line()), fmt::format("keyword '{}' ignored", shorten(line)));
      }
      continue;
    }
    Tokens t(line);
    std::string_view first;
    t.next(first);
    long long number = 0;
    if (first.front() >= '0' && first.front() <= '9' && parse_int(first, number)) {
      // A frame number: close the previous frame, open the next.
      std::string_view extra;
      if (t.next(extra))
        lines.fail(fmt::format("expected a frame number alone on its line, found '{}'", shorten(line)));
      if (frames > 0) {
        const int missing = missing_joint();
        if (missing >= 0)
          lines.fail_at(frame_line, fmt::format("frame {} has no values for bone '{}'", last_number,
                                                s.joint(missing).name));
        if (number != last_number + 1 && !warned_numbering && diag) {
          diag->warn(FileLocation::line(lines.line()),
                     fmt::format("frame number {} follows {}", number, last_number));
          warned_numbering = true;
        }
        order.swap(current_order);
      } else {
        amc.first_frame = static_cast<int>(std::clamp<long long>(number, INT32_MIN, INT32_MAX));
      }
      current_order.clear();
      last_number = number;
      frame_line = lines.line();
      ++frames;
      base = m.values.size();
      m.values.resize(base + nc, 0.0);
      continue;
    }
    if (frames == 0) lines.fail(fmt::format("expected a frame number before '{}'", shorten(first)));
    // "bone v0 v1 ...": guess from the previous frame's order, then look up.
    int j = -1;
    const std::size_t k = current_order.size();
    if (k < order.size() && s.joint(order[k]).name == first) {
      j = order[k];
    } else {
      const auto it = index.find(first);
      if (it == index.end()) lines.fail(fmt::format("unknown bone '{}'", shorten(first)));
      j = it->second;
    }
    if (seen[static_cast<std::size_t>(j)] == frames - 1)
      lines.fail(fmt::format("bone '{}' given twice in frame {}", shorten(first), last_number));
    seen[static_cast<std::size_t>(j)] = frames - 1;
    current_order.push_back(j);
    const std::vector<int>& map = asf.amc_channels[static_cast<std::size_t>(j)];
    double* frame = m.values.data() + base;
    std::size_t n = 0;
    std::string_view v;
    while (t.next(v)) {
      double x = 0.0;
      if (!parse_number(v, x))
        lines.fail(fmt::format("bone '{}': expected a number, found '{}'", shorten(first), shorten(v)));
      if (n >= map.size())
        lines.fail(fmt::format("bone '{}': expected {} values, found more", shorten(first), map.size()));
      const std::size_t c = static_cast<std::size_t>(map[n]);
      frame[c] = x * value_scale[c];
      ++n;
    }
    if (n != map.size())
      lines.fail(fmt::format("bone '{}': expected {} values, found {}", shorten(first), map.size(), n));
  }
  // The last frame: complete, or cut off by the end of the file.
  if (frames > 0) {
    const int missing = missing_joint();
    if (missing >= 0) {
      if (!options.allow_truncated)
        lines.fail_at(frame_line, fmt::format("frame {} has no values for bone '{}' (file ends)", last_number,
                                              s.joint(missing).name));
      if (diag)
        diag->warn(FileLocation::line(frame_line),
                   fmt::format("last frame {} is incomplete (no bone '{}'): file cut off, frame dropped",
                               last_number, s.joint(missing).name));
      --frames;
      m.values.resize(base);
    }
  }
  m.num_frames = frames;
  return amc;
}

AmcFile read_amc(const std::filesystem::path& path, const AsfSkeleton& asf, const AmcReadOptions& options,
                 Diagnostics* diagnostics) {
  const std::string text = read_file(path);
  return parse_amc(text, path.string(), asf, options, diagnostics);
}

void convert_amc_to_bvh(const std::filesystem::path& asf_path, const std::filesystem::path& amc_path,
                        const std::filesystem::path& bvh_path, const AmcToBvhOptions& options,
                        Diagnostics* diagnostics) {
  const AsfSkeleton asf = read_asf(asf_path, diagnostics);
  const AmcFile amc = read_amc(amc_path, asf, options.amc, diagnostics);
  BvhWriteOptions bvh = options.bvh;
  if (!(options.output_metres_per_unit >= 0.0) || !std::isfinite(options.output_metres_per_unit))
    throw Error("AMC to BVH: output metres per unit must be >= 0");
  bvh.scale = options.output_metres_per_unit > 0.0
                  ? asf.skeleton.metres_per_unit() / options.output_metres_per_unit
                  : 1.0;
  write_bvh(bvh_path, asf.skeleton, amc.motion, bvh, {asf_path, amc_path});
}

}  // namespace kinrepair
