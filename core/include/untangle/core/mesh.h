// Triangle meshes as flat arrays (positions as glTF stores them, float; indices as triangles).
#pragma once

#include <cstdint>
#include <span>
#include <vector>

#include <glm/glm.hpp>

namespace untangle {

struct TriangleMesh {
  std::vector<glm::vec3> positions;
  std::vector<uint32_t> indices;  ///< 3 per triangle, each < positions.size()

  int triangleCount() const { return static_cast<int>(indices.size() / 3); }
  int vertexCount() const { return static_cast<int>(positions.size()); }
};

/// For each vertex, the smallest index of a vertex at exactly the same position (−0 = +0).
/// Meshes often split vertices along UV or normal seams; welding restores the surface topology.
std::vector<uint32_t> weldByPosition(std::span<const glm::vec3> positions);

/// Edge statistics after welding: an edge used by one triangle is a boundary edge, by three or
/// more non-manifold; `misoriented` counts edges whose two triangles run the same way along it.
struct EdgeReport {
  int edges = 0;
  int boundary = 0;
  int nonManifold = 0;
  int misoriented = 0;
  /// Closed, 2-manifold and consistently oriented.
  bool closedAndOriented() const { return boundary == 0 && nonManifold == 0 && misoriented == 0; }
};
EdgeReport analyzeEdges(const TriangleMesh& mesh);

/// Signed volume (divergence theorem) in double: positive when a closed mesh's triangles are
/// ordered counter-clockwise seen from outside (outward normals, the glTF convention).
double signedVolume(const TriangleMesh& mesh);

}  // namespace untangle
