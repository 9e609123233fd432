#include "kinrepair/io/bvh.h"

#include <fmt/format.h>

#include <algorithm>
#include <charconv>
#include <cmath>
#include <limits>
#include <numbers>

#include "kinrepair/core/file_io.h"

namespace kinrepair {
namespace {

constexpr double kDeg = std::numbers::pi / 180.0;

bool is_space(char c) { return c == ' ' || c == '\t' || c == '\r' || c == '\n' || c == '\f' || c == '\v'; }

bool iequals(std::string_view a, std::string_view b) {
  if (a.size() != b.size()) return false;
  for (std::size_t i = 0; i < a.size(); ++i) {
    const char x = a[i] >= 'A' && a[i] <= 'Z' ? static_cast<char>(a[i] - 'A' + 'a') : a[i];
    const char y = b[i] >= 'A' && b[i] <= 'Z' ? static_cast<char>(b[i] - 'A' + 'a') : b[i];
    if (x != y) return false;
  }
  return true;
}

// A finite decimal number filling the whole token ("+" allowed in front).
bool parse_number(std::string_view tok, double& out) {
  if (!tok.empty() && tok[0] == '+') tok.remove_prefix(1);
  if (tok.empty()) return false;
  const auto [end, ec] = std::from_chars(tok.data(), tok.data() + tok.size(), out);
  return ec == std::errc() && end == tok.data() + tok.size() && std::isfinite(out);
}

bool parse_int(std::string_view tok, long long& out) {
  if (!tok.empty() && tok[0] == '+') tok.remove_prefix(1);
  if (tok.empty()) return false;
  const auto [end, ec] = std::from_chars(tok.data(), tok.data() + tok.size(), out);
  return ec == std::errc() && end == tok.data() + tok.size();
}

// Whitespace-separated tokens with line numbers.
class Lexer {
 public:
  Lexer(std::string_view text, const std::string& path) : text_(text), path_(path) {}

  // Next token, or false at the end; token_line() is its line.
  bool next(std::string_view& tok) {
    skip_space();
    if (pos_ >= text_.size()) return false;
    const std::size_t start = pos_;
    while (pos_ < text_.size() && !is_space(text_[pos_])) ++pos_;
    tok = text_.substr(start, pos_ - start);
    token_line_ = line_;
    return true;
  }
  // Next token, or FileError naming what was expected.
  std::string_view expect(const char* what) {
    std::string_view tok;
    // At the end, name the line of the last token: that is where the file stops making sense.
    if (!next(tok)) fail(token_line_, fmt::format("unexpected end of file, expected {}", what));
    return tok;
  }
  double expect_number(const char* what) {
    const std::string_view tok = expect(what);
    double v = 0.0;
    if (!parse_number(tok, v)) fail(token_line_, fmt::format("expected {}, found '{}'", what, shorten(tok)));
    return v;
  }
  // The rest of the current line (trimmed); the lexer moves to the end of that line.
  std::string_view rest_of_line() {
    while (pos_ < text_.size() && (text_[pos_] == ' ' || text_[pos_] == '\t')) ++pos_;
    const std::size_t start = pos_;
    while (pos_ < text_.size() && text_[pos_] != '\n') ++pos_;
    std::string_view s = text_.substr(start, pos_ - start);
    while (!s.empty() && is_space(s.back())) s.remove_suffix(1);
    return s;
  }
  // Moves past the end of the current line.
  void skip_line() {
    while (pos_ < text_.size() && text_[pos_] != '\n') ++pos_;
  }
  // Next line of raw text (without CR/LF); false at the end.
  bool next_line(std::string_view& line) {
    if (pos_ < text_.size() && text_[pos_] == '\n') {
      ++pos_;
      ++line_;
    }
    if (pos_ >= text_.size()) return false;
    const std::size_t start = pos_;
    while (pos_ < text_.size() && text_[pos_] != '\n') ++pos_;
    line = text_.substr(start, pos_ - start);
    token_line_ = line_;
    return true;
  }
  std::size_t remaining() const { return text_.size() - pos_; }
  std::int64_t token_line() const { return token_line_; }
  std::int64_t line() const { return line_; }
  [[noreturn]] void fail(std::int64_t line, const std::string& message) const {
    throw FileError(path_, FileLocation::line(line), message);
  }
  static std::string shorten(std::string_view s) {
    return s.size() > 40 ? std::string(s.substr(0, 40)) + "..." : std::string(s);
  }

 private:
  void skip_space() {
    while (pos_ < text_.size() && is_space(text_[pos_])) {
      if (text_[pos_] == '\n') ++line_;
      ++pos_;
    }
  }
  std::string_view text_;
  const std::string& path_;
  std::size_t pos_ = 0;
  std::int64_t line_ = 1;
  std::int64_t token_line_ = 1;
};

bool channel_from_name(std::string_view name, Dof& d) {
  static const std::pair<const char*, Dof> kNames[] = {{"Xposition", Dof::kTx}, {"Yposition", Dof::kTy},
                                                       {"Zposition", Dof::kTz}, {"Xrotation", Dof::kRx},
                                                       {"Yrotation", Dof::kRy}, {"Zrotation", Dof::kRz}};
  for (const auto& [n, dof] : kNames)
    if (iequals(name, n)) {
      d = dof;
      return true;
    }
  return false;
}

const char* channel_name(Dof d) {
  static const char* const kNames[] = {"Xposition", "Yposition", "Zposition",
                                       "Xrotation", "Yrotation", "Zrotation"};
  return kNames[static_cast<int>(d)];
}

// Reads "{ OFFSET ... CHANNELS ... children }" of the joint just named; children iteratively.
std::vector<Joint> parse_hierarchy(Lexer& lex, Diagnostics* diag) {
  std::vector<Joint> joints;
  struct Open {
    int joint;  // -1 for an End Site block
    bool has_offset = false;
    bool has_channels = false;
  };
  std::vector<Open> stack;
  std::string_view tok = lex.expect("ROOT");
  if (!iequals(tok, "ROOT"))
    lex.fail(lex.token_line(), fmt::format("expected ROOT, found '{}'", Lexer::shorten(tok)));

  // Starts a named joint: name is the rest of the line (names may hold spaces), then '{'.
  auto open_joint = [&](int parent) {
    const std::int64_t line = lex.token_line();
    std::string_view name = lex.rest_of_line();
    bool brace = false;
    if (!name.empty() && name.back() == '{') {
      brace = true;
      name.remove_suffix(1);
      while (!name.empty() && is_space(name.back())) name.remove_suffix(1);
    }
    if (name.empty()) lex.fail(line, "expected a joint name");
    Joint j;
    j.name = std::string(name);
    j.parent = parent;
    joints.push_back(std::move(j));
    if (!brace) {
      const std::string_view b = lex.expect("'{'");
      if (b != "{") lex.fail(lex.token_line(), fmt::format("expected '{{', found '{}'", Lexer::shorten(b)));
    }
    stack.push_back({static_cast<int>(joints.size()) - 1});
  };
  open_joint(-1);

  while (!stack.empty()) {
    tok = lex.expect("OFFSET, CHANNELS, JOINT, End Site or '}'");
    const std::int64_t line = lex.token_line();
    Open& top = stack.back();
    if (iequals(tok, "OFFSET")) {
      if (top.has_offset) lex.fail(line, "second OFFSET in one block");
      top.has_offset = true;
      Eigen::Vector3d o;
      for (int i = 0; i < 3; ++i) o[i] = lex.expect_number("an OFFSET value");
      if (top.joint >= 0) {
        joints[static_cast<std::size_t>(top.joint)].offset = o;
      } else {
        // End Site: belongs to the joint below it on the stack; a second one is dropped.
        Joint& owner = joints[static_cast<std::size_t>(stack[stack.size() - 2].joint)];
        if (owner.end_site) {
          if (diag)
            diag->warn(FileLocation::line(line), "second End Site of joint '" + owner.name + "' ignored");
        } else {
          owner.end_site = o;
        }
      }
    } else if (iequals(tok, "CHANNELS")) {
      if (top.joint < 0) lex.fail(line, "CHANNELS inside an End Site");
      if (top.has_channels) lex.fail(line, "second CHANNELS in one joint");
      top.has_channels = true;
      long long n = 0;
      const std::string_view count = lex.expect("a channel count");
      if (!parse_int(count, n) || n < 0 || static_cast<unsigned long long>(n) > lex.remaining())
        lex.fail(lex.token_line(),
                 fmt::format("expected a channel count, found '{}'", Lexer::shorten(count)));
      Joint& j = joints[static_cast<std::size_t>(top.joint)];
      for (long long c = 0; c < n; ++c) {
        const std::string_view name = lex.expect("a channel name");
        Dof d;
        if (!channel_from_name(name, d))
          lex.fail(lex.token_line(),
                   fmt::format("expected a channel name (Xposition ... Zrotation), found '{}'",
                               Lexer::shorten(name)));
        j.channels.push_back(d);
      }
    } else if (iequals(tok, "JOINT")) {
      if (top.joint < 0) lex.fail(line, "JOINT inside an End Site");
      open_joint(top.joint);
    } else if (iequals(tok, "End")) {
      if (top.joint < 0) lex.fail(line, "End Site inside an End Site");
      const std::string_view site = lex.rest_of_line();
      bool brace = false;
      if (site == "Site{" || site == "Site {" || iequals(site, "site {") || iequals(site, "site{")) {
        brace = true;
      } else if (!iequals(site, "Site")) {
        lex.fail(line, fmt::format("expected 'End Site', found 'End {}'", Lexer::shorten(site)));
      }
      if (!brace) {
        const std::string_view b = lex.expect("'{'");
        if (b != "{") lex.fail(lex.token_line(), fmt::format("expected '{{', found '{}'", Lexer::shorten(b)));
      }
      stack.push_back({-1});
    } else if (tok == "}") {
      if (!top.has_offset) lex.fail(line, "block closed without an OFFSET");
      stack.pop_back();
    } else if (iequals(tok, "ROOT")) {
      lex.fail(line, "only one ROOT is supported (found a ROOT inside the hierarchy)");
    } else {
      lex.fail(line, fmt::format("expected OFFSET, CHANNELS, JOINT, End Site or '}}', found '{}'",
                                 Lexer::shorten(tok)));
    }
  }
  return joints;
}

}  // namespace

BvhFile parse_bvh(std::string_view text, const std::string& path, const BvhReadOptions& options,
                  Diagnostics* diag) {
  Lexer lex(text, path);
  std::string_view tok = lex.expect("HIERARCHY");
  if (!iequals(tok, "HIERARCHY"))
    lex.fail(lex.token_line(), fmt::format("expected HIERARCHY, found '{}'", Lexer::shorten(tok)));
  std::vector<Joint> joints = parse_hierarchy(lex, diag);

  // A second ROOT after the first closes is not supported either.
  tok = lex.expect("MOTION");
  if (iequals(tok, "ROOT")) lex.fail(lex.token_line(), "only one ROOT is supported");
  if (!iequals(tok, "MOTION"))
    lex.fail(lex.token_line(), fmt::format("expected MOTION, found '{}'", Lexer::shorten(tok)));

  Skeleton skeleton;
  try {
    skeleton = Skeleton(std::move(joints), options.metres_per_unit);
  } catch (const FileError&) {
    throw;
  } catch (const Error& e) {
    throw FileError(path, FileLocation::line(lex.token_line()), e.what());
  }

  // "Frames: N" (also "Frames:N").
  tok = lex.expect("Frames:");
  long long frames = -1;
  std::string_view count;
  if (iequals(tok, "Frames:")) {
    count = lex.expect("a frame count");
  } else if (tok.size() > 7 && iequals(tok.substr(0, 7), "Frames:")) {
    count = tok.substr(7);
  } else {
    lex.fail(lex.token_line(), fmt::format("expected 'Frames:', found '{}'", Lexer::shorten(tok)));
  }
  if (!parse_int(count, frames) || frames < 0 || frames > std::numeric_limits<int>::max())
    lex.fail(lex.token_line(), fmt::format("expected a frame count, found '{}'", Lexer::shorten(count)));
  const std::int64_t frames_line = lex.token_line();

  // "Frame Time: t".
  tok = lex.expect("Frame Time:");
  if (!iequals(tok, "Frame"))
    lex.fail(lex.token_line(), fmt::format("expected 'Frame Time:', found '{}'", Lexer::shorten(tok)));
  tok = lex.expect("Time:");
  double frame_time = 0.0;
  if (iequals(tok, "Time:")) {
    frame_time = lex.expect_number("a frame time in seconds");
  } else if (tok.size() > 5 && iequals(tok.substr(0, 5), "Time:")) {
    if (!parse_number(tok.substr(5), frame_time))
      lex.fail(lex.token_line(), "expected a frame time in seconds");
  } else {
    lex.fail(lex.token_line(), fmt::format("expected 'Frame Time:', found 'Frame {}'", Lexer::shorten(tok)));
  }
  if (frame_time < 0.0) lex.fail(lex.token_line(), "expected a frame time >= 0 seconds");
  lex.skip_line();

  const int nc = skeleton.num_channels();
  Motion motion;
  motion.frame_time = frame_time;
  motion.num_channels = nc;
  // Each value needs at least two bytes ("0 "), so a lying count cannot make us reserve much.
  const std::size_t per_frame = static_cast<std::size_t>(std::max(nc, 1)) * 2;
  const std::size_t fit = lex.remaining() / per_frame + 1;
  if (nc > 0) motion.values.reserve(std::min<std::size_t>(static_cast<std::size_t>(frames), fit) * nc);
  std::vector<double> scale(static_cast<std::size_t>(nc));
  for (int c = 0; c < nc; ++c)
    scale[static_cast<std::size_t>(c)] = is_rotation(skeleton.channel_dof(c)) ? kDeg : 1.0;

  // One frame per non-blank line.
  int done = 0;
  std::string_view line;
  std::int64_t last_line = lex.line();
  if (nc == 0) {
    done = static_cast<int>(frames);
  }
  while (done < frames && lex.next_line(line)) {
    last_line = lex.token_line();
    std::size_t p = 0;
    int c = 0;
    const std::size_t base = motion.values.size();
    while (true) {
      while (p < line.size() && is_space(line[p])) ++p;
      if (p >= line.size()) break;
      const std::size_t start = p;
      while (p < line.size() && !is_space(line[p])) ++p;
      const std::string_view v = line.substr(start, p - start);
      double x = 0.0;
      if (!parse_number(v, x))
        lex.fail(last_line,
                 fmt::format("frame {}: expected a number, found '{}'", done + 1, Lexer::shorten(v)));
      if (c >= nc)
        lex.fail(last_line,
                 fmt::format("frame {}: more than the {} values the hierarchy declares", done + 1, nc));
      motion.values.push_back(x * scale[static_cast<std::size_t>(c)]);
      ++c;
    }
    if (c == 0) continue;  // blank line
    if (c < nc) {
      // A short line at the very end is a cut-off file; anywhere else it is an error.
      std::string_view rest;
      bool more = false;
      while (lex.next_line(rest)) {
        if (rest.find_first_not_of(" \t\r\f\v") != std::string_view::npos) {
          more = true;
          break;
        }
      }
      if (more || !options.allow_truncated)
        lex.fail(last_line, fmt::format("frame {}: expected {} values, found {}", done + 1, nc, c));
      motion.values.resize(base);
      break;
    }
    ++done;
  }
  if (done < frames) {
    if (!options.allow_truncated)
      lex.fail(last_line, fmt::format("file ends after {} of the {} frames declared on line {}", done, frames,
                                      frames_line));
    if (diag)
      diag->warn(FileLocation::line(last_line),
                 fmt::format("file ends after {} of the {} frames declared on line "
                             "{}; kept the complete frames",
                             done, frames, frames_line));
  } else {
    // Anything after the declared frames is ignored.
    std::string_view rest;
    while (lex.next_line(rest)) {
      if (rest.find_first_not_of(" \t\r\f\v") != std::string_view::npos) {
        if (diag)
          diag->warn(FileLocation::line(lex.token_line()),
                     fmt::format("text after the {} declared frames ignored", frames));
        break;
      }
    }
  }
  motion.num_frames = done;
  if (nc == 0) motion.values.clear();
  return {std::move(skeleton), std::move(motion)};
}

BvhFile read_bvh(const std::filesystem::path& path, const BvhReadOptions& options, Diagnostics* diagnostics) {
  const std::string text = read_file(path);
  return parse_bvh(text, path.string(), options, diagnostics);
}

// ---------------------------------------------------------------------------------------------
// Writer

namespace {

bool near_identity(const Eigen::Matrix3d& m) {
  return (m - Eigen::Matrix3d::Identity()).cwiseAbs().maxCoeff() < 1e-12;
}

class NumberWriter {
 public:
  NumberWriter(std::string& out, int precision) : out_(out), precision_(precision) {}
  void put(double v) {
    if (v == 0.0) v = 0.0;  // no "-0"
    char buf[64];
    const auto res = precision_ > 0
                         ? std::to_chars(buf, buf + sizeof buf, v, std::chars_format::general, precision_)
                         : std::to_chars(buf, buf + sizeof buf, v);
    out_.append(buf, res.ptr);
  }

 private:
  std::string& out_;
  int precision_;
};

// How one joint is written.
struct JointPlan {
  bool direct = true;                                  // channels written as they are
  Eigen::Matrix3d q = Eigen::Matrix3d::Identity();     // F_j = G_j * q
  Eigen::Matrix3d qp_t = Eigen::Matrix3d::Identity();  // Q_parent^T
  Eigen::Matrix3d a = Eigen::Matrix3d::Identity();     // A = Q_parent^T * pre
  std::vector<Dof> channels;                           // as written
  // Direct joint: for each written channel, its index in the joint's channels, or -1 for a
  // rotation axis padded with zeros (empty = the joint's channels as they are).
  std::vector<int> source;
  bool all_translations = false;  // converted joint writing Xposition Yposition Zposition
  bool has_rotation = false;      // converted joint writing three rotations in `order`
  EulerOrder order{};
};

// Three distinct axes whose order keeps `have` (distinct, 1 or 2 axes) in its order: `pref` when
// `have` is a subsequence of it, else `have` followed by the missing axes in `pref` order.
EulerOrder complete_order(const std::vector<Axis>& have, const EulerOrder& pref) {
  std::size_t k = 0;
  for (Axis a : pref)
    if (k < have.size() && a == have[k]) ++k;
  if (k == have.size()) return pref;
  EulerOrder o{};
  std::size_t n = 0;
  for (Axis a : have) o[n++] = a;
  for (Axis a : pref)
    if (std::find(have.begin(), have.end(), a) == have.end()) o[n++] = a;
  return o;
}

Dof rotation_dof(Axis a) { return static_cast<Dof>(static_cast<int>(Dof::kRx) + static_cast<int>(a)); }

}  // namespace

std::string format_bvh(const Skeleton& skeleton, const Motion& motion, const BvhWriteOptions& options) {
  const int nj = skeleton.num_joints();
  if (nj == 0) throw Error("BVH writer: the skeleton has no joints");
  if (motion.num_channels != skeleton.num_channels() || motion.num_frames < 0 ||
      motion.values.size() !=
          static_cast<std::size_t>(motion.num_frames) * static_cast<std::size_t>(motion.num_channels))
    throw Error(fmt::format("BVH writer: motion has {} frames x {} channels, skeleton has {} channels",
                            motion.num_frames, motion.num_channels, skeleton.num_channels()));
  if (!std::isfinite(options.scale) || options.scale <= 0.0) throw Error("BVH writer: scale must be > 0");
  if (options.precision < 0 || options.precision > 17) throw Error("BVH writer: precision must be 0..17");
  if (!is_valid_euler_order(options.default_order) || options.default_order[0] == options.default_order[2] ||
      !is_valid_euler_order(options.pad_order))
    throw Error("BVH writer: default and pad orders must be three distinct axes");

  // Plan every joint (see format_bvh in bvh.h for the algebra).
  std::vector<JointPlan> plans(static_cast<std::size_t>(nj));
  for (int j = 0; j < nj; ++j) {
    const Joint& joint = skeleton.joint(j);
    JointPlan& p = plans[static_cast<std::size_t>(j)];
    const Eigen::Matrix3d qp =
        joint.parent >= 0 ? plans[static_cast<std::size_t>(joint.parent)].q : Eigen::Matrix3d::Identity();
    const bool parent_identity = near_identity(qp);
    p.direct = parent_identity && !skeleton.has_pre_rotation(j) && !skeleton.has_post_rotation(j);
    std::vector<Axis> own_axes;
    for (Dof d : joint.channels)
      if (is_rotation(d)) own_axes.push_back(static_cast<Axis>(dof_axis(d)));
    const bool distinct_axes =
        own_axes.size() <= 3 && std::all_of(own_axes.begin(), own_axes.end(), [&](Axis a) {
          return std::count(own_axes.begin(), own_axes.end(), a) == 1;
        });
    // A repeated rotation axis (e.g. Zrotation Xrotation Zrotation) is no order an importer
    // takes: such a joint is re-expressed in default_order like a converted one.
    if (p.direct && options.pad_rotations && !distinct_axes) p.direct = false;
    if (p.direct && options.pad_rotations && !own_axes.empty() && own_axes.size() < 3) {
      // Pad to three rotation channels: the missing axes hold 0, so R is the same product.
      const EulerOrder order = complete_order(own_axes, options.pad_order);
      bool rotations_done = false;
      for (std::size_t c = 0; c < joint.channels.size(); ++c) {
        const Dof d = joint.channels[c];
        if (!is_rotation(d)) {
          p.channels.push_back(d);
          p.source.push_back(static_cast<int>(c));
        } else if (!rotations_done) {
          // All rotations at the first one's place (translations move along the parent's axes
          // wherever they stand in the list, so moving them past rotations changes nothing).
          rotations_done = true;
          for (Axis a : order) {
            p.channels.push_back(rotation_dof(a));
            int src = -1;
            for (std::size_t k = 0; k < joint.channels.size(); ++k)
              if (joint.channels[k] == rotation_dof(a)) src = static_cast<int>(k);
            p.source.push_back(src);
          }
        }
      }
    } else if (p.direct) {
      p.channels = joint.channels;
    } else {
      p.qp_t = qp.transpose();
      p.a = p.qp_t * joint.pre_rotation;
      p.q = joint.post_rotation.transpose() * joint.pre_rotation.transpose() * qp;
      if (near_identity(p.q)) p.q.setIdentity();
      std::vector<Axis> rot_axes;
      bool any_translation = false;
      for (Dof d : joint.channels) {
        if (is_rotation(d))
          rot_axes.push_back(static_cast<Axis>(dof_axis(d)));
        else
          any_translation = true;
      }
      // Translations: the original subset when the parent frame is unchanged, else all three.
      if (any_translation) {
        if (parent_identity) {
          for (Dof d : joint.channels)
            if (is_translation(d)) p.channels.push_back(d);
        } else {
          p.all_translations = true;
          p.channels.insert(p.channels.end(), {Dof::kTx, Dof::kTy, Dof::kTz});
        }
      }
      if (!rot_axes.empty()) {
        p.has_rotation = true;
        p.order = options.default_order;
        if (rot_axes.size() == 3 && rot_axes[0] != rot_axes[1] && rot_axes[1] != rot_axes[2] &&
            rot_axes[0] != rot_axes[2])
          p.order = {rot_axes[0], rot_axes[1], rot_axes[2]};
        for (Axis a : p.order)
          p.channels.push_back(static_cast<Dof>(static_cast<int>(Dof::kRx) + static_cast<int>(a)));
      }
    }
  }

  std::string out;
  out.reserve(4096 + static_cast<std::size_t>(motion.num_frames) *
                         (static_cast<std::size_t>(skeleton.num_channels()) * 14 + 2));
  NumberWriter num(out, options.precision);
  auto indent = [&](int depth) { out.append(static_cast<std::size_t>(depth), '\t'); };
  auto put_vector = [&](const Eigen::Vector3d& v) {
    for (int i = 0; i < 3; ++i) {
      out += ' ';
      num.put(v[i] * options.scale);
    }
  };

  // Hierarchy: depth-first in joint order (parents come first, children in index order).
  out += "HIERARCHY\n";
  std::vector<std::pair<int, bool>> todo{{0, false}};  // (joint, closing)
  std::vector<int> depth(static_cast<std::size_t>(nj), 0);
  while (!todo.empty()) {
    const auto [j, closing] = todo.back();
    todo.pop_back();
    const Joint& joint = skeleton.joint(j);
    const JointPlan& p = plans[static_cast<std::size_t>(j)];
    const int d = depth[static_cast<std::size_t>(j)];
    if (closing) {
      if (joint.end_site) {
        indent(d + 1);
        out += "End Site\n";
        indent(d + 1);
        out += "{\n";
        indent(d + 2);
        out += "OFFSET";
        put_vector(p.q.transpose() * *joint.end_site);
        out += '\n';
        indent(d + 1);
        out += "}\n";
      }
      indent(d);
      out += "}\n";
      continue;
    }
    indent(d);
    out += j == 0 ? "ROOT " : "JOINT ";
    out += joint.name;
    out += '\n';
    indent(d);
    out += "{\n";
    indent(d + 1);
    out += "OFFSET";
    put_vector(p.qp_t * joint.offset);
    out += '\n';
    indent(d + 1);
    const bool pad = p.channels.empty() && options.pad_empty_joints;
    out += fmt::format("CHANNELS {}", pad ? 3 : p.channels.size());
    if (pad) {
      for (Axis a : options.pad_order) {
        out += ' ';
        out += channel_name(static_cast<Dof>(static_cast<int>(Dof::kRx) + static_cast<int>(a)));
      }
    }
    for (Dof c : p.channels) {
      out += ' ';
      out += channel_name(c);
    }
    out += '\n';
    todo.push_back({j, true});
    const auto& kids = skeleton.children(j);
    for (auto it = kids.rbegin(); it != kids.rend(); ++it) {
      depth[static_cast<std::size_t>(*it)] = d + 1;
      todo.push_back({*it, false});
    }
  }
  // Joint order as written (depth-first), which is also the channel order of the frame lines.
  std::vector<int> written;
  written.reserve(static_cast<std::size_t>(nj));
  {
    std::vector<int> st{0};
    while (!st.empty()) {
      const int j = st.back();
      st.pop_back();
      written.push_back(j);
      const auto& kids = skeleton.children(j);
      for (auto it = kids.rbegin(); it != kids.rend(); ++it) st.push_back(*it);
    }
  }

  out += "MOTION\n";
  out += fmt::format("Frames: {}\n", motion.num_frames);
  out += "Frame Time: ";
  {
    NumberWriter exact(out, 0);
    exact.put(motion.frame_time);
  }
  out += '\n';

  // Frames. prev holds each converted joint's last angles for continuous decomposition.
  std::vector<Eigen::Vector3d> prev(static_cast<std::size_t>(nj));
  std::vector<bool> have_prev(static_cast<std::size_t>(nj), false);
  // Dividing by the reader's factor (not multiplying by 180/pi) makes read -> write -> read exact
  // in nearly all cases.
  auto to_deg = [](double radians) { return radians / kDeg; };
  for (int f = 0; f < motion.num_frames; ++f) {
    const double* frame = motion.frame(f);
    bool first_value = true;
    auto put_value = [&](double v) {
      if (!first_value) out += ' ';
      first_value = false;
      num.put(v);
    };
    for (int j : written) {
      const Joint& joint = skeleton.joint(j);
      const JointPlan& p = plans[static_cast<std::size_t>(j)];
      const double* v = frame + joint.first_channel;
      if (p.channels.empty()) {
        if (options.pad_empty_joints)
          for (int k = 0; k < 3; ++k) put_value(0.0);
        continue;
      }
      if (p.direct && !p.source.empty()) {
        for (int c : p.source) {
          if (c < 0)
            put_value(0.0);
          else
            put_value(is_rotation(joint.channels[static_cast<std::size_t>(c)]) ? to_deg(v[c]) : v[c] * options.scale);
        }
        continue;
      }
      if (p.direct) {
        for (std::size_t c = 0; c < joint.channels.size(); ++c)
          put_value(is_rotation(joint.channels[c]) ? to_deg(v[c]) : v[c] * options.scale);
        continue;
      }
      // Converted joint: sum translations, compose rotations, re-express both.
      Eigen::Vector3d t = Eigen::Vector3d::Zero();
      Eigen::Matrix3d r = Eigen::Matrix3d::Identity();
      for (std::size_t c = 0; c < joint.channels.size(); ++c) {
        const Dof dof = joint.channels[c];
        if (is_rotation(dof))
          right_multiply_axis_rotation(r, static_cast<Axis>(dof_axis(dof)), v[c]);
        else
          t[dof_axis(dof)] += v[c];
      }
      if (p.all_translations) {
        const Eigen::Vector3d tw = p.qp_t * t;
        for (int k = 0; k < 3; ++k) put_value(tw[k] * options.scale);
      } else {
        for (std::size_t c = 0; c < joint.channels.size(); ++c)
          if (is_translation(joint.channels[c])) put_value(v[c] * options.scale);
      }
      if (p.has_rotation) {
        const Eigen::Matrix3d rw = p.a * r * p.a.transpose();
        const std::size_t js = static_cast<std::size_t>(j);
        const Eigen::Vector3d e = matrix_to_euler(rw, p.order, have_prev[js] ? &prev[js] : nullptr);
        prev[js] = e;
        have_prev[js] = true;
        for (int k = 0; k < 3; ++k) put_value(to_deg(e[k]));
      }
    }
    out += '\n';
  }
  return out;
}

void write_bvh(const std::filesystem::path& path, const Skeleton& skeleton, const Motion& motion,
               const BvhWriteOptions& options, const std::vector<std::filesystem::path>& inputs) {
  write_file_atomically(path, format_bvh(skeleton, motion, options), inputs);
}

}  // namespace kinrepair
