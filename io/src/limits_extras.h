// Internal: joint limits as JSON, in a node's `extras.untangle.joint` (written by io::write for
// the humanoid) and in `--limits` files: "free", "fixed", or a list of 1–3 axes
// [{"axis": [x, y, z], "min": degrees, "max": degrees}, …] in the joint's rest frame.
#pragma once

#include <nlohmann/json.hpp>

#include "document.h"
#include "untangle/core/joint_limits.h"

namespace untangle::io {

/// `where` prefixes messages (e.g. "file.glb: nodes[3].extras.untangle.joint").
Result<JointLimits> limitsFromJson(const nlohmann::ordered_json& j, const std::string& where);
nlohmann::ordered_json limitsToJson(const JointLimits& limits);
/// The limits stored in nodes[node].extras.untangle.joint, free when there are none.
Result<JointLimits> limitsFromExtras(const Document& doc, int node);

}  // namespace untangle::io
