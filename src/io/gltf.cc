// glTF 2.0 export (see kinrepair/io/gltf.h). The scene is built here; tinygltf serialises it.
#include "kinrepair/io/gltf.h"

#include <fmt/format.h>
#include <tiny_gltf.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <array>
#include <cmath>
#include <cstring>
#include <sstream>

#include "kinrepair/core/error.h"
#include "kinrepair/core/file_io.h"
#include "kinrepair/skeleton/forward_kinematics.h"

namespace kinrepair {

Eigen::Matrix3d gltf_up_rotation(int up_axis) {
  Eigen::Matrix3d u;
  switch (up_axis) {
    case 0: u << 0, -1, 0, 1, 0, 0, 0, 0, 1; break;   // +x -> +y
    case 1: u.setIdentity(); break;                    // already +y
    case 2: u << 1, 0, 0, 0, 0, 1, 0, -1, 0; break;    // +z -> +y: (x, y, z) -> (x, z, -y)
    default: throw Error(fmt::format("glTF: up axis {} is not 0, 1 or 2 (x, y, z)", up_axis));
  }
  return u;
}

GltfWriteOptions gltf_options_in_lab(const Subject& subject, std::string name) {
  GltfWriteOptions options;
  options.placement = subject.lab;
  options.up_axis = 2;
  options.name = std::move(name);
  return options;
}

namespace {

// glTF component and element types (the numbers of the spec).
constexpr int kFloat = TINYGLTF_COMPONENT_TYPE_FLOAT;
constexpr int kUnsignedShort = TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT;
constexpr int kUnsignedInt = TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT;
constexpr int kUnsignedByte = TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE;

// Appends accessors to the model's single buffer, each in its own 4-byte aligned buffer view.
class BinaryBuilder {
 public:
  explicit BinaryBuilder(tinygltf::Model& model) : model_(model) {
    model_.buffers.emplace_back();
  }

  // `count` elements of `type` (TINYGLTF_TYPE_*) with components of `component_type`, from `bytes`.
  // `target`: TINYGLTF_TARGET_ARRAY_BUFFER for vertex attributes, ..._ELEMENT_ARRAY_BUFFER for
  // indices, 0 for animation and skin data. min / max are written when given (the spec requires them
  // for POSITION and animation inputs).
  int add(const void* bytes, std::size_t byte_length, int component_type, int type, std::size_t count,
          int target = 0, std::vector<double> min = {}, std::vector<double> max = {}) {
    std::vector<unsigned char>& data = model_.buffers[0].data;
    while (data.size() % 4 != 0) data.push_back(0);
    tinygltf::BufferView view;
    view.buffer = 0;
    view.byteOffset = data.size();
    view.byteLength = byte_length;
    view.target = target;
    const auto* p = static_cast<const unsigned char*>(bytes);
    data.insert(data.end(), p, p + byte_length);
    model_.bufferViews.push_back(view);

    tinygltf::Accessor accessor;
    accessor.bufferView = static_cast<int>(model_.bufferViews.size()) - 1;
    accessor.byteOffset = 0;
    accessor.componentType = component_type;
    accessor.type = type;
    accessor.count = count;
    accessor.minValues = std::move(min);
    accessor.maxValues = std::move(max);
    model_.accessors.push_back(accessor);
    return static_cast<int>(model_.accessors.size()) - 1;
  }

  int add_floats(const std::vector<float>& values, int type, int components, int target = 0,
                 bool with_bounds = false) {
    std::vector<double> min, max;
    if (with_bounds) bounds(values, components, min, max);
    return add(values.data(), values.size() * sizeof(float), kFloat, type, values.size() / components, target,
               std::move(min), std::move(max));
  }

 private:
  static void bounds(const std::vector<float>& v, int components, std::vector<double>& min, std::vector<double>& max) {
    min.assign(components, std::numeric_limits<double>::infinity());
    max.assign(components, -std::numeric_limits<double>::infinity());
    for (std::size_t i = 0; i < v.size(); ++i) {
      const auto c = i % components;
      min[c] = std::min(min[c], static_cast<double>(v[i]));
      max[c] = std::max(max[c], static_cast<double>(v[i]));
    }
  }
  tinygltf::Model& model_;
};

std::vector<double> quaternion_xyzw(const Eigen::Quaterniond& q) { return {q.x(), q.y(), q.z(), q.w()}; }
std::vector<double> vector3(const Eigen::Vector3d& v) { return {v.x(), v.y(), v.z()}; }

// A rotation matrix as a unit quaternion, on the same side as `previous` (q and -q are the same
// rotation; keys on one side keep the interpolation between frames on the short path).
Eigen::Quaterniond continuous_quaternion(const Eigen::Matrix3d& r, const Eigen::Quaterniond& previous) {
  Eigen::Quaterniond q(r);
  q.normalize();
  if (q.coeffs().dot(previous.coeffs()) < 0.0) q.coeffs() = -q.coeffs();
  return q;
}

// Triangle shapes as plain vertex and index lists (metres, in the frame they are built in).
struct Shape {
  std::vector<Eigen::Vector3d> vertices;
  std::vector<int> joints;  // per vertex: the joint it is skinned to (stick figure only)
  std::vector<std::uint32_t> indices;
};

// A thin double pyramid from `a` to `b` (a bone), with its widest ring near `a`.
void add_bone_shape(Shape& shape, const Eigen::Vector3d& a, const Eigen::Vector3d& b, int joint) {
  const Eigen::Vector3d d = b - a;
  const double length = d.norm();
  const double radius = std::clamp(0.1 * length, 0.004, 0.02);
  const Eigen::Vector3d axis = d / length;
  Eigen::Vector3d u = axis.unitOrthogonal();
  Eigen::Vector3d v = axis.cross(u);
  const auto base = static_cast<std::uint32_t>(shape.vertices.size());
  shape.vertices.push_back(a);
  shape.vertices.push_back(b);
  const Eigen::Vector3d ring = a + 0.15 * d;
  shape.vertices.push_back(ring + radius * u);
  shape.vertices.push_back(ring + radius * v);
  shape.vertices.push_back(ring - radius * u);
  shape.vertices.push_back(ring - radius * v);
  for (int k = 0; k < 6; ++k) shape.joints.push_back(joint);
  for (std::uint32_t k = 0; k < 4; ++k) {
    const std::uint32_t p = base + 2 + k, q = base + 2 + (k + 1) % 4;
    shape.indices.insert(shape.indices.end(), {base, q, p, base + 1, p, q});
  }
}

// An octahedron of radius r about the origin (a marker).
Shape marker_shape(double r) {
  Shape s;
  s.vertices = {{r, 0, 0}, {-r, 0, 0}, {0, r, 0}, {0, -r, 0}, {0, 0, r}, {0, 0, -r}};
  s.indices = {0, 2, 4, 2, 1, 4, 1, 3, 4, 3, 0, 4, 2, 0, 5, 1, 2, 5, 3, 1, 5, 0, 3, 5};
  return s;
}

std::vector<float> to_floats(const std::vector<Eigen::Vector3d>& points) {
  std::vector<float> out;
  out.reserve(points.size() * 3);
  for (const auto& p : points)
    for (int k = 0; k < 3; ++k) out.push_back(static_cast<float>(p[k]));
  return out;
}

int add_material(tinygltf::Model& model, const std::string& name, std::array<double, 4> colour) {
  tinygltf::Material m;
  m.name = name;
  m.doubleSided = true;
  m.pbrMetallicRoughness.baseColorFactor = {colour[0], colour[1], colour[2], colour[3]};
  m.pbrMetallicRoughness.metallicFactor = 0.0;
  m.pbrMetallicRoughness.roughnessFactor = 0.8;
  model.materials.push_back(m);
  return static_cast<int>(model.materials.size()) - 1;
}

// A mesh of one triangle primitive from `shape`; with `skinned`, JOINTS_0 / WEIGHTS_0 of weight 1.
int add_mesh(tinygltf::Model& model, BinaryBuilder& bin, const std::string& name, const Shape& shape, int material,
             bool skinned) {
  tinygltf::Primitive primitive;
  primitive.mode = TINYGLTF_MODE_TRIANGLES;
  primitive.material = material;
  primitive.attributes["POSITION"] =
      bin.add_floats(to_floats(shape.vertices), TINYGLTF_TYPE_VEC3, 3, TINYGLTF_TARGET_ARRAY_BUFFER, true);
  if (skinned) {
    const bool small = std::all_of(shape.joints.begin(), shape.joints.end(), [](int j) { return j < 256; });
    std::vector<float> weights;
    weights.reserve(shape.joints.size() * 4);
    for (std::size_t i = 0; i < shape.joints.size(); ++i) weights.insert(weights.end(), {1.0f, 0.0f, 0.0f, 0.0f});
    if (small) {
      std::vector<std::uint8_t> joints;
      for (int j : shape.joints) joints.insert(joints.end(), {static_cast<std::uint8_t>(j), 0, 0, 0});
      primitive.attributes["JOINTS_0"] = bin.add(joints.data(), joints.size(), kUnsignedByte, TINYGLTF_TYPE_VEC4,
                                                 shape.joints.size(), TINYGLTF_TARGET_ARRAY_BUFFER);
    } else {
      std::vector<std::uint16_t> joints;
      for (int j : shape.joints) joints.insert(joints.end(), {static_cast<std::uint16_t>(j), 0, 0, 0});
      primitive.attributes["JOINTS_0"] =
          bin.add(joints.data(), joints.size() * 2, kUnsignedShort, TINYGLTF_TYPE_VEC4, shape.joints.size(),
                  TINYGLTF_TARGET_ARRAY_BUFFER);
    }
    primitive.attributes["WEIGHTS_0"] = bin.add_floats(weights, TINYGLTF_TYPE_VEC4, 4, TINYGLTF_TARGET_ARRAY_BUFFER);
  }
  if (shape.vertices.size() <= 65535) {
    std::vector<std::uint16_t> idx(shape.indices.begin(), shape.indices.end());
    primitive.indices = bin.add(idx.data(), idx.size() * 2, kUnsignedShort, TINYGLTF_TYPE_SCALAR, idx.size(),
                                TINYGLTF_TARGET_ELEMENT_ARRAY_BUFFER);
  } else {
    primitive.indices = bin.add(shape.indices.data(), shape.indices.size() * 4, kUnsignedInt, TINYGLTF_TYPE_SCALAR,
                                shape.indices.size(), TINYGLTF_TARGET_ELEMENT_ARRAY_BUFFER);
  }
  tinygltf::Mesh mesh;
  mesh.name = name;
  mesh.primitives.push_back(primitive);
  model.meshes.push_back(mesh);
  return static_cast<int>(model.meshes.size()) - 1;
}

int add_node(tinygltf::Model& model, tinygltf::Node node) {
  model.nodes.push_back(std::move(node));
  return static_cast<int>(model.nodes.size()) - 1;
}

void check_inputs(const Skeleton& skeleton, const Motion& motion, const GltfWriteOptions& options,
                  const MarkerTake* markers) {
  if (motion.num_channels != skeleton.num_channels() ||
      motion.values.size() != static_cast<std::size_t>(motion.num_frames) * static_cast<std::size_t>(motion.num_channels))
    throw Error(fmt::format("glTF: the motion has {} channels, the skeleton {}", motion.num_channels,
                            skeleton.num_channels()));
  if (motion.num_frames < 1) throw Error("glTF: the motion has no frames");
  if (!(motion.frame_time > 0.0) || !std::isfinite(motion.frame_time))
    throw Error(fmt::format("glTF: the frame time {} s is not a positive number", motion.frame_time));
  const LabTransform& p = options.placement;
  if (!(p.scale > 0.0) || !std::isfinite(p.scale))
    throw Error(fmt::format("glTF: the placement scale {} (metres per skeleton unit) is not a positive number",
                            p.scale));
  if (!p.rotation.allFinite() || !p.translation.allFinite() ||
      (p.rotation.transpose() * p.rotation - Eigen::Matrix3d::Identity()).norm() > 1e-6 ||
      std::abs(p.rotation.determinant() - 1.0) > 1e-6)
    throw Error("glTF: the placement rotation is not a proper rotation or its translation is not finite");
  gltf_up_rotation(options.up_axis);  // throws for a bad axis
  for (std::size_t i = 0; i < motion.values.size(); ++i)
    if (!std::isfinite(motion.values[i]))
      throw Error(fmt::format("glTF: frame {}, channel {} is not a finite number", i / motion.num_channels,
                              i % motion.num_channels));
  if (markers && markers->num_frames() != motion.num_frames)
    throw Error(fmt::format("glTF: the markers have {} frames, the motion {}", markers->num_frames(),
                            motion.num_frames));
}

}  // namespace

std::string format_glb(const Skeleton& skeleton, const Motion& motion, const GltfWriteOptions& options,
                       const MarkerTake* markers) {
  check_inputs(skeleton, motion, options, markers);
  const double scale = options.placement.scale;
  const int joints = skeleton.num_joints();
  const int frames = motion.num_frames;

  tinygltf::Model model;
  model.asset.version = "2.0";
  model.asset.generator = "kinrepair " KINREPAIR_VERSION;
  BinaryBuilder bin(model);

  // Top node: the lab's up axis to glTF's +Y. Under it the skeleton's place in the lab and the markers.
  const Eigen::Matrix3d up = gltf_up_rotation(options.up_axis);
  tinygltf::Node top;
  top.name = "kinrepair";
  if (options.up_axis != 1) top.rotation = quaternion_xyzw(Eigen::Quaterniond(up).normalized());
  const int top_node = add_node(model, top);

  tinygltf::Node lab;
  lab.name = "skeleton";
  const Eigen::Quaterniond lab_rotation(options.placement.rotation);
  if (!options.placement.rotation.isIdentity(0.0)) lab.rotation = quaternion_xyzw(lab_rotation.normalized());
  if (!options.placement.translation.isZero(0.0)) lab.translation = vector3(options.placement.translation);
  const int lab_node = add_node(model, lab);
  model.nodes[top_node].children.push_back(lab_node);

  // Joint nodes in the rest pose (all channels 0), the bind pose of the skin; node index = first + joint.
  const std::vector<double> rest_values(static_cast<std::size_t>(skeleton.num_channels()), 0.0);
  const int first_joint_node = static_cast<int>(model.nodes.size());
  std::vector<Eigen::Quaterniond> rest_rotation(joints);
  for (int j = 0; j < joints; ++j) {
    const RigidTransform local = local_transform(skeleton, j, rest_values.data());
    tinygltf::Node node;
    node.name = skeleton.joint(j).name;
    const Eigen::Vector3d t = local.translation * scale;
    if (!t.isZero(0.0)) node.translation = vector3(t);
    rest_rotation[j] = Eigen::Quaterniond(local.rotation).normalized();
    if (!local.rotation.isIdentity(0.0)) node.rotation = quaternion_xyzw(rest_rotation[j]);
    add_node(model, node);
  }
  for (int j = 1; j < joints; ++j)
    model.nodes[first_joint_node + skeleton.joint(j).parent].children.push_back(first_joint_node + j);
  model.nodes[lab_node].children.push_back(first_joint_node);

  // The animation: one shared time input, a key per frame.
  tinygltf::Animation animation;
  animation.name = options.name;
  std::vector<float> times(static_cast<std::size_t>(frames));
  for (int f = 0; f < frames; ++f) times[f] = static_cast<float>(f * motion.frame_time);
  const int time_input = bin.add_floats(times, TINYGLTF_TYPE_SCALAR, 1, 0, true);
  auto add_channel = [&](int node, const char* path, const std::vector<float>& values, int type, int components,
                         const char* interpolation) {
    tinygltf::AnimationSampler sampler;
    sampler.input = time_input;
    sampler.output = bin.add_floats(values, type, components);
    sampler.interpolation = interpolation;
    animation.samplers.push_back(sampler);
    tinygltf::AnimationChannel channel;
    channel.sampler = static_cast<int>(animation.samplers.size()) - 1;
    channel.target_node = node;
    channel.target_path = path;
    animation.channels.push_back(channel);
  };
  for (int j = 0; j < joints; ++j) {
    const Joint& joint = skeleton.joint(j);
    const bool rotates = std::any_of(joint.channels.begin(), joint.channels.end(), is_rotation);
    const bool moves = std::any_of(joint.channels.begin(), joint.channels.end(), is_translation);
    if (!rotates && !moves) continue;
    std::vector<float> rotations, translations;
    if (rotates) rotations.reserve(static_cast<std::size_t>(frames) * 4);
    if (moves) translations.reserve(static_cast<std::size_t>(frames) * 3);
    Eigen::Quaterniond previous = rest_rotation[j];
    for (int f = 0; f < frames; ++f) {
      const RigidTransform local = local_transform(skeleton, j, motion.frame(f));
      if (rotates) {
        previous = continuous_quaternion(local.rotation, previous);
        for (double c : quaternion_xyzw(previous)) rotations.push_back(static_cast<float>(c));
      }
      if (moves)
        for (int k = 0; k < 3; ++k) translations.push_back(static_cast<float>(local.translation[k] * scale));
    }
    if (rotates) add_channel(first_joint_node + j, "rotation", rotations, TINYGLTF_TYPE_VEC4, 4, "LINEAR");
    if (moves) add_channel(first_joint_node + j, "translation", translations, TINYGLTF_TYPE_VEC3, 3, "LINEAR");
  }

  std::vector<int> scene_nodes = {top_node};

  // The stick figure: a bone shape from each joint to each child and end site, built in the rest pose
  // in glTF's world (metres), skinned to the joint with weight 1.
  if (options.stick_figure) {
    std::vector<RigidTransform> rest(joints);
    forward_kinematics(skeleton, rest_values.data(), rest.data());
    RigidTransform placement;
    placement.rotation = up * options.placement.rotation;
    placement.translation = up * options.placement.translation;
    std::vector<RigidTransform> world(joints);
    for (int j = 0; j < joints; ++j) {
      RigidTransform g = rest[j];
      g.translation *= scale;
      world[j] = placement * g;
    }
    Shape figure;
    for (int j = 0; j < joints; ++j) {
      std::vector<Eigen::Vector3d> tips;
      for (int c : skeleton.children(j)) tips.push_back(skeleton.joint(c).offset * scale);
      if (skeleton.joint(j).end_site) tips.push_back(*skeleton.joint(j).end_site * scale);
      for (const Eigen::Vector3d& tip : tips)
        if (tip.norm() > 1e-4) add_bone_shape(figure, world[j].translation, world[j].apply(tip), j);
    }
    if (!figure.vertices.empty()) {
      std::vector<float> inverse_bind;
      inverse_bind.reserve(static_cast<std::size_t>(joints) * 16);
      for (int j = 0; j < joints; ++j) {
        const Eigen::Matrix4d m = world[j].inverse().matrix();
        for (int c = 0; c < 4; ++c)
          for (int r = 0; r < 4; ++r) inverse_bind.push_back(static_cast<float>(m(r, c)));  // column-major
      }
      tinygltf::Skin skin;
      skin.name = "skeleton";
      skin.inverseBindMatrices = bin.add_floats(inverse_bind, TINYGLTF_TYPE_MAT4, 16);
      skin.skeleton = first_joint_node;
      for (int j = 0; j < joints; ++j) skin.joints.push_back(first_joint_node + j);
      model.skins.push_back(skin);
      tinygltf::Node mesh_node;
      mesh_node.name = "stick figure";
      mesh_node.mesh = add_mesh(model, bin, "stick figure", figure,
                                add_material(model, "bones", {0.45, 0.47, 0.52, 1.0}), true);
      mesh_node.skin = 0;
      scene_nodes.push_back(add_node(model, mesh_node));
    }
  }

  // The markers: a node each under "markers" (lab frame), a translation key per frame and, for a marker
  // not always seen, a STEP scale key of 0 where it is not seen (its place held from the last sample seen).
  if (markers && markers->num_markers() > 0) {
    const int marker_mesh =
        add_mesh(model, bin, "marker", marker_shape(0.012), add_material(model, "markers", {0.1, 0.6, 1.0, 1.0}), false);
    tinygltf::Node group;
    group.name = "markers";
    const int group_node = add_node(model, group);
    model.nodes[top_node].children.push_back(group_node);
    for (int m = 0; m < markers->num_markers(); ++m) {
      tinygltf::Node node;
      node.name = m < static_cast<int>(markers->labels.size()) && !markers->labels[m].empty()
                      ? markers->labels[m]
                      : fmt::format("marker {}", m + 1);
      node.mesh = marker_mesh;
      const int node_index = add_node(model, node);
      model.nodes[group_node].children.push_back(node_index);
      // First sample seen (the place before it), then held through each gap.
      Eigen::Vector3d held = Eigen::Vector3d::Zero();
      for (int f = 0; f < frames; ++f)
        if (markers->valid(f, m) && markers->position(f, m).allFinite()) {
          held = markers->position(f, m);
          break;
        }
      std::vector<float> positions, visible;
      positions.reserve(static_cast<std::size_t>(frames) * 3);
      bool always_seen = true;
      for (int f = 0; f < frames; ++f) {
        const bool seen = markers->valid(f, m) && markers->position(f, m).allFinite();
        if (seen) held = markers->position(f, m);
        always_seen = always_seen && seen;
        for (int k = 0; k < 3; ++k) positions.push_back(static_cast<float>(held[k]));
        const float s = seen ? 1.0f : 0.0f;
        visible.insert(visible.end(), {s, s, s});
      }
      add_channel(node_index, "translation", positions, TINYGLTF_TYPE_VEC3, 3, "LINEAR");
      if (!always_seen) add_channel(node_index, "scale", visible, TINYGLTF_TYPE_VEC3, 3, "STEP");
    }
  }

  if (!animation.channels.empty()) model.animations.push_back(animation);
  tinygltf::Scene scene;
  scene.name = options.name;
  scene.nodes = scene_nodes;
  model.scenes.push_back(scene);
  model.defaultScene = 0;

  std::ostringstream out;
  tinygltf::TinyGLTF writer;
  if (!writer.WriteGltfSceneToStream(&model, out, false, true)) throw Error("glTF: the writer failed");
  return std::move(out).str();
}

void write_glb(const std::filesystem::path& path, const Skeleton& skeleton, const Motion& motion,
               const GltfWriteOptions& options, const MarkerTake* markers,
               const std::vector<std::filesystem::path>& inputs) {
  write_file_atomically(path, format_glb(skeleton, motion, options, markers), inputs);
}

}  // namespace kinrepair
