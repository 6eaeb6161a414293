// The collision backends, all on one CollisionSetup (same limbs, same pair policy):
//   mesh       Embree BVH per limb, ray queries along triangle edges, exact confirmation
//   reference  every triangle pair whose bounds overlap, exact test (the oracle in tests)
//   capsule    one capsule per limb fitted to its vertices (fast, approximate)
// A backend is not thread-safe; use one per thread (they can share the setup).
#pragma once

#include <memory>
#include <string_view>

#include "untangle/collision/setup.h"

namespace untangle {

std::unique_ptr<CollisionBackend> makeReferenceBackend(std::shared_ptr<const CollisionSetup> setup);
std::unique_ptr<CollisionBackend> makeMeshBackend(std::shared_ptr<const CollisionSetup> setup);
std::unique_ptr<CollisionBackend> makeCapsuleBackend(std::shared_ptr<const CollisionSetup> setup);

/// By name ("mesh", "capsule", "reference"); null for an unknown name.
std::unique_ptr<CollisionBackend> makeBackend(std::string_view name, std::shared_ptr<const CollisionSetup> setup);

}  // namespace untangle
