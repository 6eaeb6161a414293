// glTF → Character and Clips (COLLISION_POLICY.md rules 1–4).
#include <algorithm>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <map>
#include <numeric>
#include <set>

#include "document.h"
#include "limits_extras.h"
#include "untangle/core/text.h"
#include "untangle/io/gltf.h"

namespace untangle::io {
namespace {

using tinygltf::Model;

// Node graph: parent per glTF node, checked for indices, two parents and cycles.
Result<std::vector<int>> parentsOf(const Document& doc) {
  const Model& m = doc.model;
  const int n = static_cast<int>(m.nodes.size());
  std::vector<int> parent(static_cast<size_t>(n), -1);
  for (int i = 0; i < n; ++i) {
    for (int c : m.nodes[static_cast<size_t>(i)].children) {
      if (c < 0 || c >= n) return doc.error(object("nodes", i), "child " + std::to_string(c) + " does not exist");
      if (c == i) return doc.error(object("nodes", i), "is its own child");
      int& p = parent[static_cast<size_t>(c)];
      if (p >= 0)
        return doc.error(object("nodes", c), "has two parents (" + object("nodes", p) + " and " + object("nodes", i) + ")");
      p = i;
    }
  }
  // A node from which walking up never reaches a root lies on a cycle. Each node is walked over
  // once (0: not seen, 1: on the current walk, 2: reaches a root), so deep hierarchies stay linear.
  std::vector<char> state(static_cast<size_t>(n), 0);
  std::vector<int> walk;
  for (int i = 0; i < n; ++i) {
    walk.clear();
    int k = i;
    for (; k >= 0 && state[static_cast<size_t>(k)] == 0; k = parent[static_cast<size_t>(k)]) {
      state[static_cast<size_t>(k)] = 1;
      walk.push_back(k);
    }
    if (k >= 0 && state[static_cast<size_t>(k)] == 1) return doc.error(object("nodes", k), "is part of a cycle in the node hierarchy");
    for (int w : walk) state[static_cast<size_t>(w)] = 2;
  }
  return parent;
}

// Skeleton order: depth-first from the roots in file order, so parents precede children.
std::vector<int> topologicalOrder(const Model& m, const std::vector<int>& parent) {
  std::vector<int> order;
  order.reserve(parent.size());
  std::vector<int> stack;
  for (int root = static_cast<int>(parent.size()) - 1; root >= 0; --root)
    if (parent[static_cast<size_t>(root)] < 0) stack.push_back(root);
  while (!stack.empty()) {
    const int i = stack.back();
    stack.pop_back();
    order.push_back(i);
    const auto& children = m.nodes[static_cast<size_t>(i)].children;
    for (auto it = children.rbegin(); it != children.rend(); ++it) stack.push_back(*it);
  }
  return order;
}

bool allFinite(const std::vector<double>& v) {
  return std::all_of(v.begin(), v.end(), [](double x) { return std::isfinite(x); });
}

double largest(const double* v, size_t n) {
  double m = 0.0;
  for (size_t i = 0; i < n; ++i) m = std::max(m, std::abs(v[i]));
  return m;
}


// The node's JSON (tinygltf drops a "translation" of 2 numbers or of strings without a word, and
// ignores translation, rotation and scale beside a matrix).
Status checkNodeJson(const Document& doc, const nlohmann::ordered_json& node, const std::string& name) {
  if (!node.is_object()) return doc.error(name, "is not an object");
  for (const auto& [key, size] : {std::pair{"translation", 3}, {"rotation", 4}, {"scale", 3}, {"matrix", 16}}) {
    const auto it = node.find(key);
    if (it == node.end()) continue;
    if (!it->is_array() || it->size() != static_cast<size_t>(size) ||
        !std::all_of(it->begin(), it->end(), [](const auto& x) { return x.is_number(); }))
      return doc.error(name, std::string(key) + " must be " + std::to_string(size) + " numbers");
  }
  if (node.contains("matrix") && (node.contains("translation") || node.contains("rotation") || node.contains("scale")))
    return doc.error(name, "has both a matrix and translation/rotation/scale (glTF allows one or the other)");
  // tinygltf keeps a negative index as "none"; out-of-range ones are found where they are used,
  // except cameras, which untangle never reads.
  for (const auto& [key, count] : {std::pair{"mesh", doc.model.meshes.size()}, {"skin", doc.model.skins.size()},
                                   {"camera", doc.model.cameras.size()}}) {
    const auto it = node.find(key);
    if (it != node.end() && (!it->is_number_integer() || it->get<int64_t>() < 0 || static_cast<size_t>(it->get<int64_t>()) >= count))
      return doc.error(name, std::string(key) + " " + excerpt(it->dump()) + " does not exist");
  }
  return Ok{};
}

Result<Node> nodeOf(const Document& doc, const nlohmann::ordered_json& json, int index, int parent,
                    std::vector<std::string>& warnings) {
  const tinygltf::Node& g = doc.model.nodes[static_cast<size_t>(index)];
  Node node;
  const std::string name = object("nodes", index);
  node.name = printableName(doc, g.name, name, warnings);
  node.parent = parent;
  if (auto s = checkNodeJson(doc, json, name); !s) return s.error();
  if (!allFinite(g.matrix) || !allFinite(g.translation) || !allFinite(g.rotation) || !allFinite(g.scale))
    return doc.error(name, "transform is not finite");
  // Magnitudes that would overflow float once composed and applied to vertices (kMaxCoordinate,
  // kMaxScale in document.h): no real character comes near them.
  const auto tooLarge = [&](const char* what, double value, double limit) {
    return doc.error(name, std::string(what) + " of magnitude " + formatNumber(value) + " is above the limit " + formatNumber(limit) +
                               " (posing would overflow)");
  };
  if (g.matrix.size() == 16) {
    Mat4 m;
    for (int c = 0; c < 4; ++c)
      for (int r = 0; r < 4; ++r) m[c][r] = g.matrix[static_cast<size_t>(c * 4 + r)];
    for (int c = 0; c < 3; ++c)
      for (int r = 0; r < 3; ++r)
        if (std::abs(m[c][r]) > kMaxScale) return tooLarge("a matrix entry", std::abs(m[c][r]), kMaxScale);
    for (int r = 0; r < 3; ++r)
      if (std::abs(m[3][r]) > kMaxCoordinate) return tooLarge("matrix translation", std::abs(m[3][r]), kMaxCoordinate);
    if (m[0][3] != 0.0 || m[1][3] != 0.0 || m[2][3] != 0.0 || m[3][3] != 1.0)
      return doc.error(name, "matrix is not affine (its last row must be 0, 0, 0, 1)");
    node.matrix = m;
  }
  if (g.translation.size() == 3) {
    if (largest(g.translation.data(), 3) > kMaxCoordinate) return tooLarge("translation", largest(g.translation.data(), 3), kMaxCoordinate);
    node.rest.translation = Vec3(g.translation[0], g.translation[1], g.translation[2]);
  }
  if (g.scale.size() == 3) {
    if (largest(g.scale.data(), 3) > kMaxScale) return tooLarge("scale", largest(g.scale.data(), 3), kMaxScale);
    node.rest.scale = Vec3(g.scale[0], g.scale[1], g.scale[2]);
  }
  if (g.rotation.size() == 4) {
    const Quat q = quatFromXyzw(g.rotation[0], g.rotation[1], g.rotation[2], g.rotation[3]);
    const double length = glm::length(q);
    if (length < 1e-6) return doc.error(name, "rotation is not a unit quaternion");
    if (std::abs(length - 1.0) > kUnitQuaternionSlack)
      warnings.push_back(doc.file + ": " + name + ": rotation has length " + formatNumber(length) + ", not 1; normalized");
    node.rest.rotation = glm::normalize(q);
  }
  for (double w : g.weights)
    if (std::abs(w) > kMaxScale) return tooLarge("a morph weight", std::abs(w), kMaxScale);
  return node;
}

// Scenes name existing root nodes, once each; the default scene exists.
Status checkScenes(const Document& doc, const std::vector<int>& parent) {
  const Model& m = doc.model;
  const auto& j = doc.json;
  if (const auto it = j.find("scene"); it != j.end())
    if (!it->is_number_integer() || it->get<int64_t>() < 0 || static_cast<size_t>(it->get<int64_t>()) >= m.scenes.size())
      return doc.error("scene", excerpt(it->dump()) + " is not one of the " + std::to_string(m.scenes.size()) + " scenes");
  for (size_t s = 0; s < m.scenes.size(); ++s) {
    const std::string name = object("scenes", static_cast<int>(s));
    std::set<int> seen;
    for (int n : m.scenes[s].nodes) {
      if (n < 0 || static_cast<size_t>(n) >= parent.size()) return doc.error(name, "node " + std::to_string(n) + " does not exist");
      if (!seen.insert(n).second) return doc.error(name, object("nodes", n) + " is listed twice");
      if (const int p = parent[static_cast<size_t>(n)]; p >= 0)
        return doc.error(name, object("nodes", n) + " is not a root node (it is a child of " + object("nodes", p) + ")");
    }
  }
  return Ok{};
}

// The rest pose's world transforms stay within the limits too (a chain of large scales would
// overflow where no single node does).
Status checkRestWorld(const Document& doc, const Skeleton& skeleton, const std::vector<int>& sourceIndex) {
  std::vector<Mat4> world(static_cast<size_t>(skeleton.nodeCount()));
  for (int i = 0; i < skeleton.nodeCount(); ++i) {
    const Node& node = skeleton.node(i);
    Mat4& w = world[static_cast<size_t>(i)];
    w = node.parent < 0 ? node.restLocal() : world[static_cast<size_t>(node.parent)] * node.restLocal();
    double linear = 0.0, move = 0.0;
    for (int c = 0; c < 3; ++c)
      for (int r = 0; r < 3; ++r) linear = std::max(linear, std::abs(w[c][r]));
    for (int r = 0; r < 3; ++r) move = std::max(move, std::abs(w[3][r]));
    if (linear > kMaxScale || move > kMaxCoordinate)
      return doc.error(object("nodes", sourceIndex[static_cast<size_t>(i)]),
                       "its world transform at rest scales by " + formatNumber(linear) + " and moves by " + formatNumber(move) +
                           ", above the limits " + formatNumber(kMaxScale) + " and " + formatNumber(kMaxCoordinate) + " (posing would overflow)");
  }
  return Ok{};
}

// Nodes whose meshes count (rule 2): reachable from the default scene, else from the roots of all
// scenes, else every parentless node.
std::vector<bool> sceneNodes(const Model& m, const std::vector<int>& parent) {
  std::vector<int> roots;
  if (m.defaultScene >= 0 && static_cast<size_t>(m.defaultScene) < m.scenes.size()) {
    roots = m.scenes[static_cast<size_t>(m.defaultScene)].nodes;
  } else if (!m.scenes.empty()) {
    for (const auto& scene : m.scenes) roots.insert(roots.end(), scene.nodes.begin(), scene.nodes.end());
  } else {
    for (size_t i = 0; i < parent.size(); ++i)
      if (parent[i] < 0) roots.push_back(static_cast<int>(i));
  }
  std::vector<bool> in(parent.size(), false);
  std::vector<int> stack;
  for (int r : roots)
    if (r >= 0 && static_cast<size_t>(r) < parent.size()) stack.push_back(r);
  while (!stack.empty()) {
    const int i = stack.back();
    stack.pop_back();
    if (in[static_cast<size_t>(i)]) continue;
    in[static_cast<size_t>(i)] = true;
    for (int c : m.nodes[static_cast<size_t>(i)].children) stack.push_back(c);
  }
  return in;
}

}  // namespace

// Defined in load_mesh.cpp and load_animation.cpp.
Status loadMeshes(const Document& doc, const std::vector<int>& toSkeleton, const std::vector<int>& parent,
                  const std::vector<bool>& inScene, Asset& asset);
Status loadAnimations(const Document& doc, const std::vector<int>& toSkeleton, Asset& asset);

Result<Asset> load(const std::filesystem::path& path, const LoadOptions& options) {
  auto bytes = readFile(path);
  if (!bytes) return bytes.error();
  return loadMemory(std::move(*bytes), path, options);
}

Result<Asset> loadMemory(std::vector<uint8_t> bytes, const std::filesystem::path& path, const LoadOptions& options) {
  auto doc = readDocument(std::move(bytes), path, options);
  if (!doc) return doc.error();
  const Document& d = **doc;
  auto parent = parentsOf(d);
  if (!parent) return parent.error();
  if (auto s = checkScenes(d, *parent); !s) return s.error();

  Asset asset;
  asset.path = path;
  asset.document = *doc;
  asset.warnings = d.warnings;
  const auto nodesJson = d.json.find("nodes");
  static const nlohmann::ordered_json kNoNode;
  const std::vector<int> order = topologicalOrder(d.model, *parent);
  std::vector<int> toSkeleton(order.size(), -1);
  for (size_t i = 0; i < order.size(); ++i) toSkeleton[static_cast<size_t>(order[i])] = static_cast<int>(i);
  std::vector<Node> nodes;
  nodes.reserve(order.size());
  for (int g : order) {
    const int p = (*parent)[static_cast<size_t>(g)];
    const auto& json = nodesJson != d.json.end() && nodesJson->is_array() && static_cast<size_t>(g) < nodesJson->size()
                           ? (*nodesJson)[static_cast<size_t>(g)] : kNoNode;
    auto node = nodeOf(d, json, g, p < 0 ? -1 : toSkeleton[static_cast<size_t>(p)], asset.warnings);
    if (!node) return node.error();
    nodes.push_back(std::move(*node));
  }
  Character& character = asset.character;
  character.name = path.stem().string();
  character.skeleton = Skeleton(std::move(nodes));
  character.sourceIndex = order;
  if (auto s = checkRestWorld(d, character.skeleton, order); !s) return s.error();
  character.limits.assign(order.size(), JointLimits::free());
  for (size_t i = 0; i < order.size(); ++i) {
    auto limits = limitsFromExtras(d, order[i]);
    if (!limits) return limits.error();
    character.limits[i] = *limits;
  }
  if (auto s = loadMeshes(d, toSkeleton, *parent, sceneNodes(d.model, *parent), asset); !s) return s.error();
  const std::vector<bool> limbs = character.limbFlags();
  if (const auto n = std::count(limbs.begin(), limbs.end(), true); n > kMaxLimbs)
    return d.error("nodes", std::to_string(n) + " limbs (nodes that own triangles), more than the " + std::to_string(kMaxLimbs) +
                                " one character may have (the limb-pair table grows with their square)");
  if (auto s = loadAnimations(d, toSkeleton, asset); !s) return s.error();
  return asset;
}

Result<int> Asset::findAnimation(std::string_view nameOrIndex) const {
  if (nameOrIndex.empty()) return animations.empty() ? -1 : 0;
  for (size_t i = 0; i < animations.size(); ++i)
    if (animations[i].name == nameOrIndex) return static_cast<int>(i);
  // A decimal index: digits only; one too large for size_t is no animation, like any other.
  size_t i = 0;
  const char* end = nameOrIndex.data() + nameOrIndex.size();
  const auto [at, ec] = std::from_chars(nameOrIndex.data(), end, i);
  if (ec == std::errc() && at == end && i < animations.size()) return static_cast<int>(i);
  std::string choices;
  for (size_t k = 0; k < animations.size(); ++k) {
    if (k == 16) {
      choices += ", … (" + std::to_string(animations.size()) + " in all)";
      break;
    }
    choices += (k ? ", " : "") + std::to_string(k) + (animations[k].name.empty() ? " (unnamed)" : " " + quote(animations[k].name));
  }
  const std::string count = std::to_string(animations.size()) + (animations.size() == 1 ? " animation: " : " animations: ");
  return Error{path.string() + ": animations: no animation " + quote(nameOrIndex) + " (the file has " +
               (animations.empty() ? std::string("none") : count + choices) + ")"};
}

}  // namespace untangle::io
