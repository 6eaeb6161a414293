// glTF → Character and Clips (COLLISION_POLICY.md rules 1–4).
#include <algorithm>
#include <cmath>
#include <cstring>
#include <map>
#include <numeric>

#include "document.h"
#include "limits_extras.h"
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
  // A node from which walking up never reaches a root lies on a cycle.
  for (int i = 0; i < n; ++i) {
    int steps = 0;
    for (int k = i; k >= 0; k = parent[static_cast<size_t>(k)])
      if (++steps > n) return doc.error(object("nodes", i), "is part of a cycle in the node hierarchy");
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

Result<Node> nodeOf(const Document& doc, int index, int parent) {
  const tinygltf::Node& g = doc.model.nodes[static_cast<size_t>(index)];
  Node node;
  node.name = g.name;
  node.parent = parent;
  const std::string name = object("nodes", index);
  if (!allFinite(g.matrix) || !allFinite(g.translation) || !allFinite(g.rotation) || !allFinite(g.scale))
    return doc.error(name, "transform is not finite");
  if (g.matrix.size() == 16) {
    Mat4 m;
    for (int c = 0; c < 4; ++c)
      for (int r = 0; r < 4; ++r) m[c][r] = g.matrix[static_cast<size_t>(c * 4 + r)];
    node.matrix = m;
  }
  if (g.translation.size() == 3) node.rest.translation = Vec3(g.translation[0], g.translation[1], g.translation[2]);
  if (g.scale.size() == 3) node.rest.scale = Vec3(g.scale[0], g.scale[1], g.scale[2]);
  if (g.rotation.size() == 4) {
    const Quat q = quatFromXyzw(g.rotation[0], g.rotation[1], g.rotation[2], g.rotation[3]);
    if (glm::length(q) < 1e-6) return doc.error(name, "rotation is not a unit quaternion");
    node.rest.rotation = glm::normalize(q);
  }
  return node;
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

Result<Asset> load(const std::filesystem::path& path) {
  auto bytes = readFile(path);
  if (!bytes) return bytes.error();
  return loadMemory(std::move(*bytes), path);
}

Result<Asset> loadMemory(std::vector<uint8_t> bytes, const std::filesystem::path& path) {
  auto doc = readDocument(std::move(bytes), path);
  if (!doc) return doc.error();
  const Document& d = **doc;
  auto parent = parentsOf(d);
  if (!parent) return parent.error();

  Asset asset;
  asset.path = path;
  asset.document = *doc;
  const std::vector<int> order = topologicalOrder(d.model, *parent);
  std::vector<int> toSkeleton(order.size(), -1);
  for (size_t i = 0; i < order.size(); ++i) toSkeleton[static_cast<size_t>(order[i])] = static_cast<int>(i);
  std::vector<Node> nodes;
  nodes.reserve(order.size());
  for (int g : order) {
    const int p = (*parent)[static_cast<size_t>(g)];
    auto node = nodeOf(d, g, p < 0 ? -1 : toSkeleton[static_cast<size_t>(p)]);
    if (!node) return node.error();
    nodes.push_back(std::move(*node));
  }
  Character& character = asset.character;
  character.name = path.stem().string();
  character.skeleton = Skeleton(std::move(nodes));
  character.sourceIndex = order;
  character.limits.assign(order.size(), JointLimits::free());
  for (size_t i = 0; i < order.size(); ++i) {
    auto limits = limitsFromExtras(d, order[i]);
    if (!limits) return limits.error();
    character.limits[i] = *limits;
  }
  if (auto s = loadMeshes(d, toSkeleton, *parent, sceneNodes(d.model, *parent), asset); !s) return s.error();
  if (auto s = loadAnimations(d, toSkeleton, asset); !s) return s.error();
  return asset;
}

Result<int> Asset::findAnimation(std::string_view nameOrIndex) const {
  if (nameOrIndex.empty()) return animations.empty() ? -1 : 0;
  for (size_t i = 0; i < animations.size(); ++i)
    if (animations[i].name == nameOrIndex) return static_cast<int>(i);
  const std::string s(nameOrIndex);
  if (!s.empty() && std::all_of(s.begin(), s.end(), [](char c) { return std::isdigit(static_cast<unsigned char>(c)); })) {
    const size_t i = std::stoul(s);
    if (i < animations.size()) return static_cast<int>(i);
  }
  std::string choices;
  for (size_t i = 0; i < animations.size(); ++i)
    choices += (i ? ", " : "") + std::to_string(i) + (animations[i].name.empty() ? "" : " '" + animations[i].name + "'");
  return Error{path.string() + ": animations: no animation '" + s + "' (the file has " +
               (animations.empty() ? std::string("none") : choices) + ")"};
}

}  // namespace untangle::io
