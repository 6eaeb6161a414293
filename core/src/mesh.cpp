#include "untangle/core/mesh.h"

#include <algorithm>
#include <cassert>
#include <cstring>
#include <unordered_map>

namespace untangle {
namespace {

struct PositionHash {
  size_t operator()(const glm::vec3& p) const {
    // +0.0f for −0.0f so that the two compare and hash alike.
    auto bits = [](float f) {
      f += 0.0f;
      uint32_t u;
      static_assert(sizeof u == sizeof f);
      std::memcpy(&u, &f, sizeof u);
      return static_cast<size_t>(u);
    };
    return bits(p.x) * 73856093u ^ bits(p.y) * 19349663u ^ bits(p.z) * 83492791u;
  }
};

}  // namespace

std::vector<uint32_t> weldByPosition(std::span<const glm::vec3> positions) {
  std::unordered_map<glm::vec3, uint32_t, PositionHash> first;
  first.reserve(positions.size());
  std::vector<uint32_t> weld(positions.size());
  for (size_t i = 0; i < positions.size(); ++i)
    weld[i] = first.try_emplace(positions[i], static_cast<uint32_t>(i)).first->second;
  return weld;
}

EdgeReport analyzeEdges(const TriangleMesh& mesh) {
  const std::vector<uint32_t> weld = weldByPosition(mesh.positions);
  // Directed edge (a, b) → count; an oriented closed manifold has every (a, b) once and (b, a) once.
  std::unordered_map<uint64_t, int> directed;
  auto key = [](uint32_t a, uint32_t b) { return (uint64_t{a} << 32) | b; };
  for (size_t t = 0; t + 2 < mesh.indices.size(); t += 3) {
    for (int e = 0; e < 3; ++e) {
      const uint32_t a = weld[mesh.indices[t + static_cast<size_t>(e)]];
      const uint32_t b = weld[mesh.indices[t + static_cast<size_t>((e + 1) % 3)]];
      if (a != b) ++directed[key(a, b)];
    }
  }
  EdgeReport report;
  for (const auto& [k, count] : directed) {
    const uint32_t a = static_cast<uint32_t>(k >> 32), b = static_cast<uint32_t>(k);
    const auto reverse = directed.find(key(b, a));
    const int back = reverse == directed.end() ? 0 : reverse->second;
    if (a > b && back > 0) continue;  // the undirected edge is counted from its (min, max) side
    ++report.edges;
    const int uses = count + back;
    if (uses == 1) ++report.boundary;
    if (uses > 2) ++report.nonManifold;
    if (uses == 2 && back != 1) ++report.misoriented;
  }
  return report;
}

double signedVolume(const TriangleMesh& mesh) {
  double six = 0.0;
  for (size_t t = 0; t + 2 < mesh.indices.size(); t += 3) {
    const glm::dvec3 a(mesh.positions[mesh.indices[t]]), b(mesh.positions[mesh.indices[t + 1]]),
        c(mesh.positions[mesh.indices[t + 2]]);
    six += glm::dot(a, glm::cross(b, c));
  }
  return six / 6.0;
}

}  // namespace untangle
