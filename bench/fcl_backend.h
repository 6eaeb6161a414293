// The FCL peer for the detection benchmark (built only when libfcl-dev is present): one
// fcl::BVHModel per limb part (in the node's frame for rigid parts, refitted in world space for
// skinned ones), the same checked pairs, and the same triangle-pair rule (pairs of one mesh
// sharing a welded vertex are ignored, using FCL's contact primitive ids).
#pragma once

#include <memory>

#include "untangle/collision/setup.h"

namespace untangle::bench {

enum class FclVolume { Obbrss, Aabb };

std::unique_ptr<CollisionBackend> makeFclBackend(std::shared_ptr<const CollisionSetup> setup, FclVolume volume);

}  // namespace untangle::bench
