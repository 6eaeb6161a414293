// A Character built in code (the humanoid) written as a new glTF file.
#include "document.h"
#include "limits_extras.h"
#include "untangle/core/posed_geometry.h"
#include "untangle/io/gltf.h"
#include "writer.h"

namespace untangle::io {
namespace {

using json = nlohmann::ordered_json;

// NORMAL: the smooth vertex normals of the stored positions (core's vertexNormals, the ones the
// skin offset uses), +Y where a vertex has none.
std::vector<float> normalsOf(const TriangleMesh& mesh) {
  const std::vector<Vec3> positions(mesh.positions.begin(), mesh.positions.end());
  const std::vector<Vec3> normals = vertexNormals(mesh.indices, weldByPosition(mesh.positions), positions);
  std::vector<float> out;
  out.reserve(normals.size() * 3);
  for (const Vec3& normal : normals) {
    const Vec3 n = normal == Vec3(0.0) ? Vec3(0, 1, 0) : normal;
    out.insert(out.end(), {static_cast<float>(n.x), static_cast<float>(n.y), static_cast<float>(n.z)});
  }
  return out;
}

json primitiveOf(DocumentBuilder& builder, const MeshInstance& inst) {
  const TriangleMesh& mesh = inst.mesh;
  const size_t n = mesh.positions.size();
  std::vector<float> positions;
  positions.reserve(n * 3);
  for (const glm::vec3& p : mesh.positions) positions.insert(positions.end(), {p.x, p.y, p.z});
  json attributes;
  attributes["POSITION"] = builder.addFloats(positions, n, "VEC3", true, TINYGLTF_TARGET_ARRAY_BUFFER);
  attributes["NORMAL"] = builder.addFloats(normalsOf(mesh), n, "VEC3", false, TINYGLTF_TARGET_ARRAY_BUFFER);
  if (inst.skinned()) {
    // Influences in sets of four: JOINTS_k (unsigned short) and WEIGHTS_k (float).
    uint32_t most = 0;
    for (size_t v = 0; v < n; ++v) most = std::max(most, inst.influenceStart[v + 1] - inst.influenceStart[v]);
    for (uint32_t set = 0; set * 4 < most; ++set) {
      std::vector<double> joints(n * 4, 0.0), weights(n * 4, 0.0);
      for (size_t v = 0; v < n; ++v)
        for (uint32_t k = 0; k < 4; ++k) {
          const uint32_t i = inst.influenceStart[v] + set * 4 + k;
          if (i >= inst.influenceStart[v + 1]) break;
          joints[v * 4 + k] = inst.influenceJoint[i];
          weights[v * 4 + k] = inst.influenceWeight[i];
        }
      const std::string k = std::to_string(set);
      attributes["JOINTS_" + k] = builder.addAccessor(encode(joints, TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT, false),
                                                      TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT, false, n, "VEC4", {}, {}, TINYGLTF_TARGET_ARRAY_BUFFER);
      attributes["WEIGHTS_" + k] = builder.addAccessor(encode(weights, TINYGLTF_COMPONENT_TYPE_FLOAT, false),
                                                       TINYGLTF_COMPONENT_TYPE_FLOAT, false, n, "VEC4", {}, {}, TINYGLTF_TARGET_ARRAY_BUFFER);
    }
  }
  const bool wide = n > 65535;
  const std::vector<double> idx(mesh.indices.begin(), mesh.indices.end());
  const int type = wide ? TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT : TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT;
  json primitive = {{"attributes", attributes},
                    {"indices", builder.addAccessor(encode(idx, type, false), type, false, idx.size(), "SCALAR", {}, {},
                                                    TINYGLTF_TARGET_ELEMENT_ARRAY_BUFFER)}};
  for (const auto& deltas : inst.morphTargets) {
    std::vector<float> d;
    for (const glm::vec3& p : deltas) d.insert(d.end(), {p.x, p.y, p.z});
    primitive["targets"].push_back({{"POSITION", builder.addFloats(d, n, "VEC3", true)}});
  }
  return primitive;
}

json nodeOf(const Node& node, const JointLimits& limits) {
  json j = {{"name", node.name}};
  if (node.matrix) {
    std::vector<double> m;
    for (int c = 0; c < 4; ++c)
      for (int r = 0; r < 4; ++r) m.push_back((*node.matrix)[c][r]);
    j["matrix"] = m;
  } else {
    const Transform& t = node.rest;
    if (t.translation != Vec3(0.0)) j["translation"] = {t.translation.x, t.translation.y, t.translation.z};
    if (t.rotation != Quat(1, 0, 0, 0)) j["rotation"] = {t.rotation.x, t.rotation.y, t.rotation.z, t.rotation.w};
    if (t.scale != Vec3(1.0)) j["scale"] = {t.scale.x, t.scale.y, t.scale.z};
  }
  if (!limits.isFree()) j["extras"]["untangle"]["joint"] = limitsToJson(limits);
  return j;
}

json animationOf(DocumentBuilder& builder, const Clip& clip, const std::vector<int>& gltfNode) {
  json a = {{"name", clip.name}, {"samplers", json::array()}, {"channels", json::array()}};
  static const char* paths[] = {"translation", "rotation", "scale", "weights"};
  static const char* modes[] = {"STEP", "LINEAR", "CUBICSPLINE"};
  for (const Track& t : clip.tracks) {
    std::vector<float> times(t.times.begin(), t.times.end());
    std::vector<double> values;
    const size_t c = static_cast<size_t>(t.components);
    for (size_t k = 0; k < t.times.size(); ++k) {
      auto slice = [&](const std::vector<double>& v) { values.insert(values.end(), v.begin() + static_cast<std::ptrdiff_t>(k * c), v.begin() + static_cast<std::ptrdiff_t>((k + 1) * c)); };
      if (t.interpolation == Interpolation::CubicSpline) slice(t.inTangents);
      slice(t.values);
      if (t.interpolation == Interpolation::CubicSpline) slice(t.outTangents);
    }
    const char* type = t.path == TrackPath::Rotation ? "VEC4" : t.path == TrackPath::Weights ? "SCALAR" : "VEC3";
    const size_t count = t.path == TrackPath::Weights ? values.size() : values.size() / c;
    const int input = builder.addFloats(times, times.size(), "SCALAR", true);
    const int output = builder.addAccessor(encode(values, TINYGLTF_COMPONENT_TYPE_FLOAT, false), TINYGLTF_COMPONENT_TYPE_FLOAT, false, count, type);
    a["samplers"].push_back({{"input", input}, {"interpolation", modes[static_cast<int>(t.interpolation)]}, {"output", output}});
    a["channels"].push_back({{"sampler", a["samplers"].size() - 1},
                             {"target", {{"node", gltfNode[static_cast<size_t>(t.node)]}, {"path", paths[static_cast<int>(t.path)]}}}});
  }
  return a;
}

}  // namespace

Status write(const Character& character, std::span<const Clip> clips, const std::filesystem::path& out) {
  if (lowerExtension(out) != ".glb" && lowerExtension(out) != ".gltf")
    return Error{out.string() + ": the output must end in .glb or .gltf"};
  const bool binary = lowerExtension(out) == ".glb";
  json j = {{"asset", {{"version", "2.0"}, {"generator", "untangle"}}}, {"scene", 0}, {"scenes", json::array()},
            {"nodes", json::array()}, {"meshes", json::array()}, {"buffers", json::array({json::object()})}};
  std::vector<uint8_t> bin;
  DocumentBuilder builder(j, bin, 0);
  const Skeleton& s = character.skeleton;
  std::vector<int> gltfNode(static_cast<size_t>(s.nodeCount()));
  for (int i = 0; i < s.nodeCount(); ++i) {
    gltfNode[static_cast<size_t>(i)] = i;
    j["nodes"].push_back(nodeOf(s.node(i), character.limits[static_cast<size_t>(i)]));
    if (s.parent(i) >= 0) j["nodes"][static_cast<size_t>(s.parent(i))]["children"].push_back(i);
  }
  json roots = json::array();
  for (int i = 0; i < s.nodeCount(); ++i)
    if (s.parent(i) < 0) roots.push_back(i);
  for (const MeshInstance& inst : character.meshes) {
    json mesh = {{"name", inst.label}, {"primitives", json::array({primitiveOf(builder, inst)})}};
    if (!inst.morphWeights.empty()) mesh["weights"] = inst.morphWeights;
    j["meshes"].push_back(mesh);
    const size_t meshIndex = j["meshes"].size() - 1;
    if (!inst.skinned()) {
      json& node = j["nodes"][static_cast<size_t>(inst.node)];
      if (node.contains("mesh")) return Error{out.string() + ": " + inst.label + ": two rigid meshes on one node"};
      node["mesh"] = meshIndex;
      continue;
    }
    std::vector<float> ibm;
    for (const Mat4& m : inst.inverseBind)
      for (int c = 0; c < 4; ++c)
        for (int r = 0; r < 4; ++r) ibm.push_back(static_cast<float>(m[c][r]));
    json skin = {{"joints", inst.joints}, {"inverseBindMatrices", builder.addFloats(ibm, inst.inverseBind.size(), "MAT4", false)}};
    j["skins"].push_back(skin);
    // Skinned meshes hang from a root node of their own (its transform is ignored by skinning).
    j["nodes"].push_back({{"name", inst.label}, {"mesh", meshIndex}, {"skin", j["skins"].size() - 1}});
    roots.push_back(j["nodes"].size() - 1);
  }
  j["scenes"].push_back({{"name", character.name}, {"nodes", roots}});
  for (const Clip& clip : clips) j["animations"].push_back(animationOf(builder, clip, gltfNode));
  builder.finish();
  if (!binary) {
    j["buffers"][0]["uri"] = dataUri(bin);
    bin.clear();
  }
  return writeAtomically(out, serialize(j, bin, binary));
}

}  // namespace untangle::io
