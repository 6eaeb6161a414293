#include "untangle/collision/posed_meshes.h"

#include <cmath>

#include "untangle/core/posed_geometry.h"

namespace untangle {
namespace {

// σ = |det|^(1/3) when the linear part is a rotation times a uniform scale, else −1.
double similarityScale(const Mat4& m) {
  const Mat3 a(m);
  const Mat3 g = glm::transpose(a) * a;
  const double s2 = (g[0][0] + g[1][1] + g[2][2]) / 3.0;
  for (int c = 0; c < 3; ++c)
    for (int r = 0; r < 3; ++r)
      if (std::abs(g[c][r] - (c == r ? s2 : 0.0)) > 1e-12 * s2) return -1.0;
  return std::sqrt(s2);
}

}  // namespace

void offsetAlongNormals(const MeshInstance& mesh, std::span<const uint32_t> weld, std::span<Vec3> positions,
                        std::span<const double> distance) {
  const std::vector<Vec3> normals = vertexNormals(mesh.mesh.indices, weld, positions);
  for (size_t v = 0; v < positions.size(); ++v) {
    if (normals[v] == Vec3(0.0)) continue;  // a zero sum: no normal, the vertex stays
    positions[v] -= (distance.size() == 1 ? distance[0] : distance[v]) * normals[v];
  }
}

PosedMeshes::PosedMeshes(const CollisionSetup& setup, bool withSkin)
    : setup_(setup), skin_(withSkin ? setup.skin() : 0.0), state_(setup.character().meshes.size()) {}

void PosedMeshes::setPose(std::span<const Mat4> world, const Pose* pose) {
  const auto& meshes = setup_.character().meshes;
  for (size_t i = 0; i < meshes.size(); ++i) {
    const MeshInstance& m = meshes[i];
    State& s = state_[i];
    const std::vector<double>* w = &m.morphWeights;
    if (pose && m.node >= 0 && !pose->weights[static_cast<size_t>(m.node)].empty()) w = &pose->weights[static_cast<size_t>(m.node)];
    const bool weightsChanged = *w != s.weights;
    if (weightsChanged) s.weights = *w;
    bool moved = weightsChanged || s.bind;
    if (m.skinned()) {
      // A morph or mode change moves every vertex; else only those of the joints that moved.
      const bool all = moved || s.joints.size() != m.joints.size();
      s.joints.resize(m.joints.size());
      s.jointChangedAt.resize(m.joints.size(), 0);
      const long long next = s.version + 1;
      if (all) s.allChangedAt = next;
      for (size_t j = 0; j < m.joints.size(); ++j) {
        const Mat4 jm = skinningMatrix(m, world, j);
        const bool changed = jm != s.joints[j];
        if (changed) moved = true, s.joints[j] = jm;
        if (changed || all) s.jointChangedAt[j] = next;
      }
      if (moved) s.version = next;
    } else {
      const Mat4& mm = world[static_cast<size_t>(m.node)];
      if (mm != s.matrix) moved = true, s.matrix = mm, s.sigma = similarityScale(mm);
      if (weightsChanged) s.localValid = false;
    }
    s.bind = false;
    s.moved = moved;
    if (moved) s.worldValid = false;
  }
}

void PosedMeshes::setBindPose() {
  // Rest skinning matrices G_rest(joint) · IBM, for the per-vertex σ of rule 8.
  const Skeleton& skeleton = setup_.character().skeleton;
  std::vector<Mat4> rest(static_cast<size_t>(skeleton.nodeCount()));
  computeWorld(skeleton, Pose::rest(skeleton), rest);
  restJoints_.assign(state_.size(), {});
  for (size_t i = 0; i < state_.size(); ++i) skinningMatrices(setup_.character().meshes[i], rest, restJoints_[i]);
  for (State& s : state_) {
    s.bind = true;
    s.allChangedAt = ++s.version;
    s.moved = true;
    s.worldValid = false;
    s.localValid = false;
  }
}

void PosedMeshes::updateLocal(int instance, double sigma) {
  State& s = state_[static_cast<size_t>(instance)];
  // σ of a rotation matrix wobbles in the last bits from pose to pose; that does not move the offset.
  if (s.localValid && (skin_ == 0.0 || std::abs(s.localSigma - sigma) <= 1e-9 * sigma)) return;
  const MeshInstance& m = setup_.character().meshes[static_cast<size_t>(instance)];
  s.local.resize(m.mesh.positions.size());
  for (size_t v = 0; v < s.local.size(); ++v) s.local[v] = morphedPosition(m, s.weights, v);
  if (skin_ > 0.0) {
    const double d = skin_ / sigma;
    offsetAlongNormals(m, setup_.weld(instance), s.local, std::span(&d, 1));
  }
  s.localSigma = sigma;
  s.localValid = true;
  ++s.localVersion;
}

std::span<const Vec3> PosedMeshes::rigidLocal(int instance) {
  updateLocal(instance, state_[static_cast<size_t>(instance)].sigma);
  return state_[static_cast<size_t>(instance)].local;
}

Vec3 PosedMeshes::rigidVertex(int instance, uint32_t v) {
  State& s = state_[static_cast<size_t>(instance)];
  if (s.worldValid) return s.world[v];
  if (s.bind || s.sigma <= 0.0) return positions(instance)[v];
  updateLocal(instance, s.sigma);
  return transformPoint(s.matrix, s.local[v]);
}

void PosedMeshes::computeSkinned(int instance, std::span<const uint32_t> only) {
  State& s = state_[static_cast<size_t>(instance)];
  const MeshInstance& m = setup_.character().meshes[static_cast<size_t>(instance)];
  if (s.skinnedAt.size() != m.mesh.positions.size()) {  // computeBind may have sized `world` alone
    s.world.resize(m.mesh.positions.size());
    s.skinnedAt.assign(s.world.size(), -1);
  }
  // Without a skin offset a vertex depends on its own joints only: skin again just the vertices
  // asked for (all when `only` is empty) whose joints changed since they were skinned. The offset
  // needs the neighbours too: then every vertex.
  const bool all = skin_ > 0.0 || only.empty();
  const size_t count = all ? s.world.size() : only.size();
  for (size_t i = 0; i < count; ++i) {
    const size_t v = all ? i : only[i];
    const long long at = s.skinnedAt[v];
    bool stale = skin_ > 0.0 || at < s.allChangedAt;
    for (uint32_t k = m.influenceStart[v]; k < m.influenceStart[v + 1] && !stale; ++k) stale = s.jointChangedAt[m.influenceJoint[k]] > at;
    if (!stale) continue;
    s.world[v] = skinVertex(m, s.joints, v, morphedPosition(m, s.weights, v));
    s.skinnedAt[v] = s.version;
  }
  if (skin_ > 0.0) {
    const double d = skin_;
    offsetAlongNormals(m, setup_.weld(instance), s.world, std::span(&d, 1));
  }
}

void PosedMeshes::computeBind(int instance) {
  // Rule 5b, two purely skinned limbs: the meshes as stored, offset by D/σ with σ = |det M|^(1/3),
  // M the vertex's rest skinning matrix (σ = 1 when rest and bind pose agree up to a rotation).
  State& s = state_[static_cast<size_t>(instance)];
  const MeshInstance& m = setup_.character().meshes[static_cast<size_t>(instance)];
  s.world.resize(m.mesh.positions.size());
  for (size_t v = 0; v < s.world.size(); ++v) s.world[v] = Vec3(m.mesh.positions[v]);
  if (skin_ <= 0.0) return;
  std::vector<double> distance(s.world.size(), skin_);
  if (m.skinned()) {
    for (size_t v = 0; v < s.world.size(); ++v)
      distance[v] /= volumeScale(Mat3(blendedSkinningMatrix(m, restJoints_[static_cast<size_t>(instance)], v)));
  }
  offsetAlongNormals(m, setup_.weld(instance), s.world, distance);
}

std::span<const Vec3> PosedMeshes::positions(int instance, std::span<const uint32_t> vertices) {
  State& s = state_[static_cast<size_t>(instance)];
  if (s.worldValid || s.bind || skin_ > 0.0 || vertices.empty() || !setup_.character().meshes[static_cast<size_t>(instance)].skinned())
    return positions(instance);
  computeSkinned(instance, vertices);
  return s.world;
}

std::span<const Vec3> PosedMeshes::positions(int instance) {
  State& s = state_[static_cast<size_t>(instance)];
  if (s.worldValid) return s.world;
  const MeshInstance& m = setup_.character().meshes[static_cast<size_t>(instance)];
  if (s.bind) {
    computeBind(instance);
  } else if (m.skinned()) {
    computeSkinned(instance);
  } else if (s.sigma > 0.0) {
    // Rotation and uniform scale: the offset is the same in the node's frame at every pose.
    updateLocal(instance, s.sigma);
    s.world.resize(s.local.size());
    for (size_t v = 0; v < s.local.size(); ++v) s.world[v] = transformPoint(s.matrix, s.local[v]);
  } else {
    s.world.resize(m.mesh.positions.size());
    for (size_t v = 0; v < s.world.size(); ++v) s.world[v] = transformPoint(s.matrix, morphedPosition(m, s.weights, v));
    if (skin_ > 0.0) {
      const double d = (glm::determinant(Mat3(s.matrix)) < 0.0 ? -1.0 : 1.0) * skin_;  // mirrored: sum negated
      offsetAlongNormals(m, setup_.weld(instance), s.world, std::span(&d, 1));
    }
  }
  s.worldValid = true;
  return s.world;
}

}  // namespace untangle
