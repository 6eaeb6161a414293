// The collision backends, all on one CollisionSetup (same limbs, same pair policy,
// docs/COLLISION_POLICY.md):
//   mesh       a box tree per limb part (topology by Embree's SAH builder, boxes in double);
//              the two parts' trees walked against each other down to the exact triangle test,
//              stopping at the first contact. Exact, rigid or skinned: the boxes are conservative
//              (details atop mesh_backend.cpp)
//   reference  every triangle pair whose bounds overlap, exact test: exact without exception
//              (the oracle in tests)
//   capsule    one capsule per limb fitted to its vertices (fast, approximate)
// A backend is not thread-safe; use one per thread (they can share the setup).
#pragma once

#include <memory>
#include <span>
#include <string_view>

#include "untangle/collision/setup.h"

namespace untangle {

/// Exact (docs/COLLISION_POLICY.md rule 7): every triangle pair whose bounds overlap.
std::unique_ptr<CollisionBackend> makeReferenceBackend(std::shared_ptr<const CollisionSetup> setup);
/// Exact for rigid parts; for skinned parts up to contacts grazing within float precision (above).
std::unique_ptr<CollisionBackend> makeMeshBackend(std::shared_ptr<const CollisionSetup> setup);
/// Approximate: enclosing capsules, false positives expected.
std::unique_ptr<CollisionBackend> makeCapsuleBackend(std::shared_ptr<const CollisionSetup> setup);

/// One backend as the command line and the benchmarks offer it.
struct BackendInfo {
  std::string_view name;     ///< what --backend takes
  std::string_view summary;  ///< one line for help texts
  std::unique_ptr<CollisionBackend> (*make)(std::shared_ptr<const CollisionSetup> setup);
};
/// Every backend, the default (mesh) first. Adding a backend here adds it to every command.
std::span<const BackendInfo> backendRegistry();

/// By name (a backendRegistry() entry); null for an unknown name.
std::unique_ptr<CollisionBackend> makeBackend(std::string_view name, std::shared_ptr<const CollisionSetup> setup);

}  // namespace untangle
