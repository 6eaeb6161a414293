#include "untangle/core/posed_geometry.h"

namespace untangle {

Vec3 morphedPosition(const MeshInstance& m, std::span<const double> weights, size_t v) {
  Vec3 p(m.mesh.positions[v]);
  for (size_t t = 0; t < weights.size() && t < m.morphTargets.size(); ++t)
    if (weights[t] != 0.0) p += weights[t] * Vec3(m.morphTargets[t][v]);
  return p;
}

void skinningMatrices(const MeshInstance& mesh, std::span<const Mat4> world, std::vector<Mat4>& out) {
  out.resize(mesh.joints.size());
  for (size_t j = 0; j < mesh.joints.size(); ++j) out[j] = skinningMatrix(mesh, world, j);
}

Vec3 skinVertex(const MeshInstance& m, std::span<const Mat4> skinning, size_t v, const Vec3& p) {
  const Vec4 p4(p, 1.0);
  Vec3 q(0.0);
  for (uint32_t i = m.influenceStart[v]; i < m.influenceStart[v + 1]; ++i)
    q += static_cast<double>(m.influenceWeight[i]) * Vec3(skinning[m.influenceJoint[i]] * p4);
  return q;
}

Mat4 blendedSkinningMatrix(const MeshInstance& m, std::span<const Mat4> skinning, size_t v) {
  Mat4 sum(0.0);
  for (uint32_t i = m.influenceStart[v]; i < m.influenceStart[v + 1]; ++i)
    sum += static_cast<double>(m.influenceWeight[i]) * skinning[m.influenceJoint[i]];
  return sum;
}

std::vector<Vec3> posedPositions(const MeshInstance& m, std::span<const Mat4> world, std::span<const double> morphWeights) {
  std::vector<Vec3> out(m.mesh.positions.size());
  if (m.skinned()) {
    std::vector<Mat4> skinning;
    skinningMatrices(m, world, skinning);
    for (size_t v = 0; v < out.size(); ++v) out[v] = skinVertex(m, skinning, v, morphedPosition(m, morphWeights, v));
  } else {
    const Mat4& node = world[static_cast<size_t>(m.node)];
    for (size_t v = 0; v < out.size(); ++v) out[v] = transformPoint(node, morphedPosition(m, morphWeights, v));
  }
  return out;
}

std::vector<Vec3> vertexNormals(std::span<const uint32_t> idx, std::span<const uint32_t> weld, std::span<const Vec3> positions) {
  std::vector<Vec3> sum(positions.size(), Vec3(0.0));
  for (size_t t = 0; t + 2 < idx.size(); t += 3) {
    const Vec3 n = glm::cross(positions[idx[t + 1]] - positions[idx[t]], positions[idx[t + 2]] - positions[idx[t]]);
    for (size_t k = 0; k < 3; ++k) sum[weld[idx[t + k]]] += n;
  }
  std::vector<Vec3> out(positions.size(), Vec3(0.0));
  for (size_t v = 0; v < positions.size(); ++v) {
    const Vec3& s = sum[weld[v]];
    const double len = glm::length(s);
    if (len != 0.0) out[v] = s / len;
  }
  return out;
}

Quat projectOntoAxes(const JointLimits& limits, const Quat& offset) {
  std::array<double, 3> angles = limits.angles(offset);
  for (int k = limits.dofCount(); k < 3; ++k) angles[static_cast<size_t>(k)] = 0.0;
  return limits.rotation(angles);
}

}  // namespace untangle
