#include "untangle/core/character.h"

namespace untangle {

std::vector<bool> Character::limbFlags() const {
  std::vector<bool> flags(static_cast<size_t>(skeleton.nodeCount()), false);
  for (const RigidMesh& part : rigidMeshes)
    if (part.mesh.triangleCount() > 0) flags[static_cast<size_t>(part.node)] = true;
  return flags;
}

LimbTree Character::limbTree() const {
  return LimbTree(skeleton, limbFlags());
}

int Character::triangleCount() const {
  int n = 0;
  for (const RigidMesh& part : rigidMeshes) n += part.mesh.triangleCount();
  return n;
}

}  // namespace untangle
