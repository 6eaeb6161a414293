// The paper's humanoid (section 4.3: "a humanoid composed of 19 limbs and 15 joints"), built in
// code: 1.75 m tall, facing +Z with Y up and its left towards +X (the glTF convention), arms out
// in a T at rest.
//
// Limbs (one node each; a node's rotation turns the limb it carries):
//   waist ─ torso ─ head
//     │       ├─ right_shoulder ─ right_upper_arm ─ right_forearm ─ right_hand   (same on the left)
//     ├─ right_hip ─ right_thigh ─ right_shin ─ right_foot                        (same on the left)
// Joints (15): waist (the root's free orientation), torso (spine), head (neck), upper arms
// (shoulders, 3 DOF), forearms (elbows, hinges), hands (wrists, 2 DOF), thighs (hips, 3 DOF),
// shins (knees, hinges), feet (ankles, 2 DOF). The shoulders (clavicles) and hips (pelvis sides)
// are fixed to their parents. 5 members: waist to each hand, each foot and the head.
#pragma once

#include "untangle/core/character.h"

namespace untangle {

/// `segments` (≥ 6) is the number of segments around each limb's ellipsoid; each limb has
/// segments/2 rings, so the figure has 19 · (s² − 2s) triangles for even s: 2,280 at 12,
/// about 20k at 34, 200k at 104, 2M at 326.
Character makeHumanoid(int segments = 34);

/// The same figure as one skinned mesh: the 19 ellipsoids in their rest (bind) pose, each vertex
/// weighted to its own limb and, within 8 cm of a joint, blended linearly towards the limb on the
/// other side of that joint (at most half-half at the joint's centre). Inverse bind matrices are
/// the inverses of the rest world transforms. The instance's `node` is −1 (no node carries it).
Character makeSkinnedHumanoid(int segments = 34);

/// The smallest even segment count giving at least `triangles` triangles.
int humanoidSegmentsFor(long long triangles);

}  // namespace untangle
