// Mesh instances, skins and limb assignment (docs/COLLISION_POLICY.md rules 3 and 4).
#include <algorithm>
#include <cmath>
#include <cstdio>

#include "document.h"
#include "untangle/io/gltf.h"

namespace untangle::io {
namespace {

using tinygltf::Model;

constexpr int kTriangles = TINYGLTF_MODE_TRIANGLES, kStrip = TINYGLTF_MODE_TRIANGLE_STRIP, kFan = TINYGLTF_MODE_TRIANGLE_FAN;

// A TRIANGLE_STRIP's or TRIANGLE_FAN's indices as a list of triangles (glTF 2.0 §3.7.2.1): strip
// triangle i is (i, i+1, i+2), every other one wound back; fan triangle i is (0, i+1, i+2).
std::vector<uint32_t> listTriangles(const std::vector<uint32_t>& in, int mode) {
  std::vector<uint32_t> out;
  for (size_t i = 0; i + 2 < in.size(); ++i) {
    if (mode == kFan) out.insert(out.end(), {in[0], in[i + 1], in[i + 2]});
    else if (i % 2 == 0) out.insert(out.end(), {in[i], in[i + 1], in[i + 2]});
    else out.insert(out.end(), {in[i + 1], in[i], in[i + 2]});
  }
  return out;
}

struct Skin {
  std::vector<int> joints;  // glTF node indices
  std::vector<Mat4> inverseBind;
};

Result<std::vector<Skin>> readSkins(const Document& doc, const std::vector<bool>& inScene) {
  const Model& m = doc.model;
  std::vector<Skin> skins;
  std::vector<int> listedIn(m.nodes.size(), -1);  // the last skin listing each node
  for (size_t s = 0; s < m.skins.size(); ++s) {
    const std::string name = object("skins", static_cast<int>(s));
    Skin skin;
    skin.joints = m.skins[s].joints;
    for (int j : skin.joints) {
      if (j < 0 || static_cast<size_t>(j) >= m.nodes.size()) return doc.error(name, "joint " + std::to_string(j) + " does not exist");
      if (listedIn[static_cast<size_t>(j)] == static_cast<int>(s))
        return doc.error(name, "joint " + object("nodes", j) + " is listed twice (glTF requires unique joints)");
      listedIn[static_cast<size_t>(j)] = static_cast<int>(s);
      if (!inScene[static_cast<size_t>(j)]) return doc.error(name, "joint " + object("nodes", j) + " is not in the scene");
    }
    // Not used (untangle poses joints from the node tree), but a reference to nothing is a broken file.
    if (const int root = m.skins[s].skeleton; root != -1 && (root < 0 || static_cast<size_t>(root) >= m.nodes.size()))
      return doc.error(name, "skeleton " + std::to_string(root) + " does not exist");
    skin.inverseBind.assign(skin.joints.size(), Mat4(1.0));  // missing IBMs = identity
    if (const int ibm = m.skins[s].inverseBindMatrices; ibm >= 0) {
      auto data = readAccessor(doc, ibm, {{TINYGLTF_TYPE_MAT4}, {TINYGLTF_COMPONENT_TYPE_FLOAT}, true, "inverseBindMatrices", kMaxCoordinate});
      if (!data) return data.error();
      if (data->count() < skin.joints.size())
        return doc.error(name, "inverseBindMatrices has " + std::to_string(data->count()) + " matrices for " +
                                   std::to_string(skin.joints.size()) + " joints");
      for (size_t j = 0; j < skin.joints.size(); ++j) {
        Mat4& matrix = skin.inverseBind[j];
        for (int c = 0; c < 4; ++c)
          for (int r = 0; r < 4; ++r) matrix[c][r] = data->values[j * 16 + static_cast<size_t>(c * 4 + r)];
        // Skinning reads it as an affine map, as every player does; a projective last row would be
        // dropped without a word (the glTF validator's ACCESSOR_INVALID_IBM). Float noise passes.
        if (std::abs(matrix[0][3]) > 1e-6 || std::abs(matrix[1][3]) > 1e-6 || std::abs(matrix[2][3]) > 1e-6 || std::abs(matrix[3][3] - 1.0) > 1e-6)
          return doc.error(name, "inverseBindMatrices (" + object("accessors", ibm) + ") matrix " + std::to_string(j) +
                                     " is not affine (its last row must be 0, 0, 0, 1)");
      }
    }
    skins.push_back(std::move(skin));
  }
  return skins;
}

// One primitive's triangles appended to `inst` (vertex indices offset by the vertices before it).
struct PrimitiveReader {
  const Document& doc;
  const Skin* skin;
  int meshIndex;
  std::vector<std::vector<std::pair<uint16_t, float>>> influences;  // per vertex of the instance

  // `mode`: TRIANGLES, TRIANGLE_STRIP or TRIANGLE_FAN (the glTF modes with a surface).
  Status read(const tinygltf::Primitive& p, int primIndex, int mode, MeshInstance& inst) {
    const std::string name = object("meshes", meshIndex) + ".primitives[" + std::to_string(primIndex) + "]";
    const auto attr = [&](const std::string& key) {
      const auto it = p.attributes.find(key);
      return it == p.attributes.end() ? -1 : it->second;
    };
    if (attr("POSITION") < 0) return doc.error(name, "has no POSITION");
    if (auto s = checkQuantized(attr("POSITION")); !s) return s;
    auto pos = readAccessor(doc, attr("POSITION"), {{TINYGLTF_TYPE_VEC3}, positionTypes(false), true, "POSITION", kMaxCoordinate});
    if (!pos) return pos.error();
    const size_t base = inst.mesh.positions.size(), n = pos->count();
    for (size_t v = 0; v < n; ++v)
      inst.mesh.positions.emplace_back(static_cast<float>(pos->values[3 * v]), static_cast<float>(pos->values[3 * v + 1]),
                                       static_cast<float>(pos->values[3 * v + 2]));
    std::vector<uint32_t> indices;
    if (p.indices >= 0) {
      auto idx = readAccessor(doc, p.indices, {{TINYGLTF_TYPE_SCALAR},
                                               {TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE, TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT,
                                                TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT}, true, "indices"});
      if (!idx) return idx.error();
      for (double i : idx->values) {
        if (i >= static_cast<double>(n))
          return doc.error(object("accessors", p.indices), "index " + std::to_string(static_cast<uint64_t>(i)) +
                                                               " ≥ vertex count " + std::to_string(n) + " (" + name + ")");
        indices.push_back(static_cast<uint32_t>(i));
      }
    } else {
      indices.resize(n);
      for (size_t i = 0; i < n; ++i) indices[i] = static_cast<uint32_t>(i);
    }
    if (mode != kTriangles) indices = listTriangles(indices, mode);
    if (indices.size() % 3 != 0) return doc.error(name, "triangle index count " + std::to_string(indices.size()) + " is not a multiple of 3");
    for (uint32_t i : indices) inst.mesh.indices.push_back(static_cast<uint32_t>(base) + i);

    if (auto s = readMorphTargets(p, name, n, inst); !s) return s;
    influences.resize(base + n);
    if (!skin) return Ok{};
    if (attr("JOINTS_0") < 0 || attr("WEIGHTS_0") < 0) return doc.error(name, "is skinned but has no JOINTS_0/WEIGHTS_0");
    for (int set = 0; attr("JOINTS_" + std::to_string(set)) >= 0; ++set) {
      const int ja = attr("JOINTS_" + std::to_string(set)), wa = attr("WEIGHTS_" + std::to_string(set));
      if (wa < 0) return doc.error(name, "JOINTS_" + std::to_string(set) + " without WEIGHTS_" + std::to_string(set));
      auto joints = readAccessor(doc, ja, {{TINYGLTF_TYPE_VEC4}, {TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE, TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT}, true, "JOINTS"});
      if (!joints) return joints.error();
      auto weights = readAccessor(doc, wa, {{TINYGLTF_TYPE_VEC4}, {TINYGLTF_COMPONENT_TYPE_FLOAT, TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE, TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT}, true, "WEIGHTS"});
      if (!weights) return weights.error();
      if (joints->count() != n || weights->count() != n)
        return doc.error(name, "JOINTS/WEIGHTS count differs from POSITION count " + std::to_string(n));
      for (size_t v = 0; v < n; ++v)
        for (size_t k = 0; k < 4; ++k) {
          const double j = joints->values[4 * v + k], w = weights->values[4 * v + k];
          if (w < 0.0) return doc.error(object("accessors", wa), "negative weight at vertex " + std::to_string(v));
          if (w == 0.0) continue;
          if (j >= static_cast<double>(skin->joints.size()))
            return doc.error(object("accessors", ja), "JOINTS value " + std::to_string(static_cast<int>(j)) + " ≥ joint count " +
                                                          std::to_string(skin->joints.size()) + " (vertex " + std::to_string(v) + ")");
          influences[base + v].emplace_back(static_cast<uint16_t>(j), static_cast<float>(w));
        }
    }
    return Ok{};
  }

  Status readMorphTargets(const tinygltf::Primitive& p, const std::string& name, size_t n, MeshInstance& inst) {
    const size_t base = inst.mesh.positions.size() - n;
    if (primitivesSeen++ == 0) inst.morphTargets.assign(p.targets.size(), {});
    if (p.targets.size() != inst.morphTargets.size()) return doc.error(name, "morph target count differs from the mesh's first primitive");
    // Every target holds a delta per vertex, read or not: counted like values read (an empty
    // target costs as much as a full one).
    if (auto s = spend(doc, 3 * n * p.targets.size(), name, "morph targets"); !s) return s;
    for (size_t t = 0; t < p.targets.size(); ++t) {
      auto& deltas = inst.morphTargets[t];
      deltas.resize(base + n, glm::vec3(0.0f));
      const auto it = p.targets[t].find("POSITION");
      if (it == p.targets[t].end()) continue;
      auto d = readAccessor(doc, it->second, {{TINYGLTF_TYPE_VEC3}, positionTypes(true), true, "morph target POSITION", kMaxCoordinate});
      if (!d) return d.error();
      if (d->count() != n) return doc.error(object("accessors", it->second), "morph target count differs from POSITION count");
      for (size_t v = 0; v < n; ++v)
        deltas[base + v] = glm::vec3(static_cast<float>(d->values[3 * v]), static_cast<float>(d->values[3 * v + 1]),
                                     static_cast<float>(d->values[3 * v + 2]));
    }
    return Ok{};
  }
  int primitivesSeen = 0;

  Status checkQuantized(int accessor) const {
    const auto& used = doc.model.extensionsUsed;
    if (accessor < 0 || static_cast<size_t>(accessor) >= doc.model.accessors.size() ||
        doc.model.accessors[static_cast<size_t>(accessor)].componentType == TINYGLTF_COMPONENT_TYPE_FLOAT ||
        std::find(used.begin(), used.end(), "KHR_mesh_quantization") != used.end())
      return Ok{};
    return doc.error(object("accessors", accessor), "POSITION has integer componentType " +
                                                       std::to_string(doc.model.accessors[static_cast<size_t>(accessor)].componentType) +
                                                       " but KHR_mesh_quantization is not in extensionsUsed");
  }

  // Float only, unless KHR_mesh_quantization is used (its table of component types).
  std::vector<int> positionTypes(bool morphTarget) const {
    const auto& used = doc.model.extensionsUsed;
    if (std::find(used.begin(), used.end(), "KHR_mesh_quantization") == used.end()) return {TINYGLTF_COMPONENT_TYPE_FLOAT};
    if (morphTarget) return {TINYGLTF_COMPONENT_TYPE_FLOAT, TINYGLTF_COMPONENT_TYPE_BYTE, TINYGLTF_COMPONENT_TYPE_SHORT};
    return {TINYGLTF_COMPONENT_TYPE_FLOAT, TINYGLTF_COMPONENT_TYPE_BYTE, TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE,
            TINYGLTF_COMPONENT_TYPE_SHORT, TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT};
  }
};

// Normalized influences into the instance's flat arrays; warns once when sums are not 1.
Status storeInfluences(const Document& doc, const std::string& label, PrimitiveReader& reader, MeshInstance& inst,
                       std::vector<std::string>& warnings) {
  double lo = 1e300, hi = -1e300;
  inst.influenceStart.assign(1, 0);
  for (size_t v = 0; v < reader.influences.size(); ++v) {
    double sum = 0.0;
    for (const auto& [j, w] : reader.influences[v]) sum += w;
    if (sum <= 0.0) return doc.error(label, "vertex " + std::to_string(v) + " has no skin weight");
    lo = std::min(lo, sum);
    hi = std::max(hi, sum);
    for (const auto& [j, w] : reader.influences[v]) {
      inst.influenceJoint.push_back(j);
      inst.influenceWeight.push_back(static_cast<float>(w / sum));
    }
    inst.influenceStart.push_back(static_cast<uint32_t>(inst.influenceJoint.size()));
  }
  if (hi - lo > 0 && (std::abs(lo - 1.0) > 1e-3 || std::abs(hi - 1.0) > 1e-3)) {
    char line[160];
    std::snprintf(line, sizeof line, ": %s: skin weights sum to %.3f..%.3f per vertex; divided by their sum", label.c_str(), lo, hi);
    warnings.push_back(doc.file + line);
  }
  return Ok{};
}

// Drops triangles with a repeated index or exactly zero stored area (rule 3); returns how many.
int dropDegenerate(TriangleMesh& mesh) {
  const size_t before = mesh.indices.size();
  std::vector<uint32_t> kept;
  kept.reserve(mesh.indices.size());
  for (size_t t = 0; t + 2 < mesh.indices.size(); t += 3) {
    const uint32_t a = mesh.indices[t], b = mesh.indices[t + 1], c = mesh.indices[t + 2];
    if (a == b || b == c || a == c) continue;
    const glm::dvec3 pa(mesh.positions[a]), pb(mesh.positions[b]), pc(mesh.positions[c]);
    if (glm::cross(pb - pa, pc - pa) == glm::dvec3(0.0)) continue;
    kept.insert(kept.end(), {a, b, c});
  }
  mesh.indices = std::move(kept);
  return static_cast<int>((before - mesh.indices.size()) / 3);
}

}  // namespace

Status loadMeshes(const Document& doc, const std::vector<int>& toSkeleton, const std::vector<int>& parent,
                  const std::vector<bool>& inScene, Asset& asset) {
  const Model& m = doc.model;
  auto skins = readSkins(doc, inScene);
  if (!skins) return skins.error();
  std::vector<bool> isJoint(m.nodes.size(), false);
  for (const Skin& s : *skins)
    for (int j : s.joints) isJoint[static_cast<size_t>(j)] = true;

  Character& character = asset.character;
  for (int g : character.sourceIndex) {
    const tinygltf::Node& node = m.nodes[static_cast<size_t>(g)];
    if (!inScene[static_cast<size_t>(g)] || node.mesh < 0) continue;
    const std::string nodeName = object("nodes", g);
    if (static_cast<size_t>(node.mesh) >= m.meshes.size()) return doc.error(nodeName, "mesh " + std::to_string(node.mesh) + " does not exist");
    if (node.skin >= static_cast<int>(skins->size())) return doc.error(nodeName, "skin " + std::to_string(node.skin) + " does not exist");
    const Skin* skin = node.skin >= 0 ? &(*skins)[static_cast<size_t>(node.skin)] : nullptr;
    const tinygltf::Mesh& mesh = m.meshes[static_cast<size_t>(node.mesh)];

    MeshInstance inst;
    inst.node = toSkeleton[static_cast<size_t>(g)];
    inst.sourceMesh = node.mesh;
    inst.label = object("meshes", node.mesh) + (mesh.name.empty() ? "" : " (" + excerpt(mesh.name) + ")") + " on " + nodeName;
    for (double w : mesh.weights)
      if (!std::isfinite(w) || std::abs(w) > kMaxScale)
        return doc.error(object("meshes", node.mesh), "a morph weight is not finite or above the limit " + std::to_string(static_cast<int>(kMaxScale)));
    PrimitiveReader reader{doc, skin, node.mesh, {}};
    for (size_t p = 0; p < mesh.primitives.size(); ++p) {
      const int mode = mesh.primitives[p].mode < 0 ? kTriangles : mesh.primitives[p].mode;
      if (mode > kFan)
        return doc.error(object("meshes", node.mesh) + ".primitives[" + std::to_string(p) + "]", "mode " + std::to_string(mode) + " is not a glTF mode (0 to 6)");
      if (mode < kTriangles) {  // points and lines (modes 0 to 3) have no surface to collide
        asset.warnings.push_back(doc.file + ": " + object("meshes", node.mesh) + ".primitives[" + std::to_string(p) +
                                 "]: mode " + std::to_string(mode) + " (points or lines) has no triangles; skipped");
        continue;
      }
      if (auto s = reader.read(mesh.primitives[p], static_cast<int>(p), mode, inst); !s) return s;
    }
    const std::vector<double>& weights = node.weights.empty() ? mesh.weights : node.weights;
    inst.morphWeights.assign(inst.morphTargets.size(), 0.0);
    for (size_t t = 0; t < std::min(weights.size(), inst.morphWeights.size()); ++t) inst.morphWeights[t] = weights[t];

    inst.droppedTriangles = dropDegenerate(inst.mesh);
    if (skin) {
      // Each instance copies its skin's joints and matrices.
      if (auto s = spend(doc, 17 * skin->joints.size(), object("skins", node.skin), "joints and inverseBindMatrices"); !s) return s;
      for (int j : skin->joints) inst.joints.push_back(toSkeleton[static_cast<size_t>(j)]);
      inst.inverseBind = skin->inverseBind;
      if (auto s = storeInfluences(doc, inst.label, reader, inst, asset.warnings); !s) return s;
      assignSkinnedTriangles(inst);
    } else {
      // A childless, non-joint mesh node under a joint is that joint's limb ("mesh parented to a bone").
      int limb = g;
      const int p = parent[static_cast<size_t>(g)];
      if (node.children.empty() && !isJoint[static_cast<size_t>(g)] && p >= 0 && isJoint[static_cast<size_t>(p)]) limb = p;
      inst.triangleLimb.assign(static_cast<size_t>(inst.mesh.triangleCount()), toSkeleton[static_cast<size_t>(limb)]);
    }
    character.meshes.push_back(std::move(inst));
  }
  return Ok{};
}

}  // namespace untangle::io
