#include "untangle/core/humanoid_scenarios.h"

#include <algorithm>
#include <cmath>
#include <set>

#include "untangle/core/posed_geometry.h"

namespace untangle {
namespace {


// The bone direction of `node` in its own frame: towards its first child's joint, or along its
// rest geometry's far end for a leaf (the humanoid's hands, feet and head point along the parent
// bone at rest).
Vec3 boneDirection(const Skeleton& s, int node) {
  for (int c = node + 1; c < s.nodeCount(); ++c)
    if (s.parent(c) == node && glm::length(s.node(c).rest.translation) > 1e-9) return glm::normalize(s.node(c).rest.translation);
  return glm::normalize(s.node(node).rest.translation);
}

Pose keyPose(const Character& h, const ScenarioKey& key) {
  const Skeleton& s = h.skeleton;
  Pose pose = Pose::rest(s);
  std::vector<Mat4> world(static_cast<size_t>(s.nodeCount()));
  for (int node = 0; node < s.nodeCount(); ++node) {
    const auto it = std::find_if(key.bones.begin(), key.bones.end(), [&](const BoneAim& b) { return b.joint == s.node(node).name; });
    if (it == key.bones.end()) continue;
    computeWorld(s, pose, world);
    const int parent = s.parent(node);
    const Quat parentRotation = parent < 0 ? Quat(1, 0, 0, 0) : rotationOf(world[static_cast<size_t>(parent)]);
    const Vec3 target = glm::conjugate(parentRotation) * glm::normalize(it->direction);  // in the parent's frame
    const Vec3 bone = s.node(node).rest.rotation * boneDirection(s, node);
    Quat local = axisAngle(target, radians(it->twist)) * swingBetween(bone, target) * s.node(node).rest.rotation;
    // A hinge child aimed in the same key: twist this bone so that the hinge's axis is
    // perpendicular to both bones, which makes the child's direction reachable.
    for (int child = node + 1; child < s.nodeCount(); ++child) {
      if (s.parent(child) != node || h.limits[static_cast<size_t>(child)].dofCount() != 1) continue;
      const auto aim = std::find_if(key.bones.begin(), key.bones.end(), [&](const BoneAim& b) { return b.joint == s.node(child).name; });
      if (aim == key.bones.end()) continue;
      const Vec3 childTarget = glm::conjugate(parentRotation) * glm::normalize(aim->direction);  // parent's frame
      const Vec3 wanted = glm::cross(target, childTarget);
      if (glm::length(wanted) < 1e-6) continue;
      const Vec3 axis = local * (s.node(child).rest.rotation * h.limits[static_cast<size_t>(child)].axes()[0].axis);
      const Vec3 a = glm::normalize(axis - glm::dot(axis, target) * target), w = glm::normalize(wanted);
      local = glm::normalize(axisAngle(target, std::atan2(glm::dot(glm::cross(a, w), target), glm::dot(a, w))) * local);
    }
    const JointLimits& limits = h.limits[static_cast<size_t>(node)];
    if (!limits.isFree()) {  // onto the joint's axes: the nearest reachable direction
      local = s.node(node).rest.rotation * projectOntoAxes(limits, glm::conjugate(s.node(node).rest.rotation) * local);
    }
    pose.rotations[static_cast<size_t>(node)] = glm::normalize(local);
  }
  return pose;
}

}  // namespace

const std::vector<HumanoidScenario>& humanoidScenarios() {
  // Directions: +X the figure's left, −X its right, +Y up, +Z forward.
  static const std::vector<HumanoidScenario> scenarios = {
      {"arm-behind-back",
       "the paper's example (keys at frames 0 and 9): right hand from in front of the belly to behind the back; "
       "plain interpolation drives the right forearm and hand through the trunk",
       10.0,
       {{0.0, {{"right_upper_arm", {-0.35, -1.0, 0.45}}, {"right_forearm", {0.9, 0.1, 0.45}}}},
        {0.9, {{"right_upper_arm", {-0.35, -1.0, -0.45}}, {"right_forearm", {0.9, 0.1, -0.45}}}}}},
      {"forearms-fold",
       "arms folded across the chest, left forearm in front of the right, refolded right in front of left; the "
       "forearms pass through each other",
       10.0,
       {{0.0, {{"right_upper_arm", {-0.3, -1.0, 0.45}}, {"right_forearm", {1.0, 0.25, 0.22}},
               {"left_upper_arm", {0.3, -1.0, 0.95}}, {"left_forearm", {-1.0, 0.25, 0.6}}}},
        {1.0, {{"right_upper_arm", {-0.3, -1.0, 0.95}}, {"right_forearm", {1.0, 0.25, 0.6}},
               {"left_upper_arm", {0.3, -1.0, 0.45}}, {"left_forearm", {-1.0, 0.25, 0.22}}}}}},
      {"legs-cross",
       "standing with the left leg crossed in front of the right, then the right in front of the left; the legs "
       "pass through each other",
       10.0,
       {{0.0, {{"left_thigh", {-0.2, -1.0, 0.3}}, {"right_thigh", {0.02, -1.0, -0.15}}}},
        {1.0, {{"left_thigh", {-0.02, -1.0, -0.15}}, {"right_thigh", {0.2, -1.0, 0.3}}}}}},
      {"lotus",
       "the paper's yoga example: kneeling to a cross-legged seat in 5 keys over 17 frames, the pelvis tilted "
       "back once seated; in the last segment the left foot and shin go through the right shin",
       8.0,
       {{0.0, {{"left_thigh", {0, -1, 0.02}}, {"right_thigh", {0, -1, 0.02}}, {"left_shin", {0, -0.05, -1}}, {"right_shin", {0, -0.05, -1}}},
         {0, -0.41, 0}},
        {0.5, {{"left_thigh", {0, -0.45, 0.9}}, {"right_thigh", {0, -0.45, 0.9}}, {"left_shin", {0, -0.1, -1}}, {"right_shin", {0, -0.1, -1}}},
         {0, -0.64, -0.37}},
        {0.875, {{"waist", {0, 0.85, -0.55}}, {"torso", {0, 1, 0.15}}, {"left_thigh", {0.08, 0.35, 0.95}}, {"right_thigh", {-0.08, 0.35, 0.95}},
                 {"left_shin", {0, -0.6, 0.8}}, {"right_shin", {0, -0.6, 0.8}}},
         {0, -0.86, 0}},
        {1.25, {{"waist", {0, 0.85, -0.55}}, {"torso", {0, 1, 0.15}}, {"left_thigh", {0.4, 0.45, 0.8}}, {"right_thigh", {-0.55, 0.0, 0.85}},
                {"left_shin", {0, -0.9, -0.4}}, {"right_shin", {0.9, 0.05, -0.4}}},
         {0, -0.86, 0}},
        {2.0, {{"waist", {0, 0.85, -0.55}}, {"torso", {0, 1, 0.15}}, {"left_thigh", {0.55, 0.3, 0.8}}, {"right_thigh", {-0.55, 0.0, 0.85}},
               {"left_shin", {-0.9, 0.05, -0.4}}, {"right_shin", {0.9, 0.05, -0.4}}},
         {0, -0.86, 0}}}},
      {"hand-across-face",
       "right hand from behind the right ear to beside the left ear; plain interpolation sweeps the forearm and "
       "hand through the head",
       10.0,
       {{0.0, {{"right_upper_arm", {-0.857, 0.087, -0.66}}, {"right_forearm", {0.724, 0.526, 0.527}}}},
        {1.0, {{"right_upper_arm", {0.538, 0.296, 1.539}}, {"right_forearm", {0.474, 0.225, -0.324}}}}}},
      {"belly-to-shoulder-blade",
       "right hand from in front of the belly behind the back up to the left shoulder blade (the left arm down); "
       "plain interpolation drives the right forearm and hand through the trunk",
       10.0,
       {{0.0, {{"right_upper_arm", {-0.35, -1.0, 0.45}}, {"right_forearm", {0.9, 0.1, 0.45}}, {"left_upper_arm", {0.25, -1.0, -0.05}}}},
        {1.0, {{"right_upper_arm", {-0.394, -0.833, -0.827}}, {"right_forearm", {1.033, 0.33, 0.105}}, {"left_upper_arm", {0.25, -1.0, -0.05}}}}}},
      {"long-sequence",
       "the right hand goes behind the back and returns, then the legs cross: three separate collision periods",
       10.0,
       {{0.0, {{"right_upper_arm", {-0.35, -1.0, 0.45}}, {"right_forearm", {0.9, 0.1, 0.45}}}},
        {0.9, {{"right_upper_arm", {-0.35, -1.0, -0.45}}, {"right_forearm", {0.9, 0.1, -0.45}}}},
        {1.8, {{"right_upper_arm", {-0.35, -1.0, 0.45}}, {"right_forearm", {0.9, 0.1, 0.45}},
               {"left_thigh", {-0.2, -1.0, 0.3}}, {"right_thigh", {0.02, -1.0, -0.15}}}},
        {2.8, {{"right_upper_arm", {-0.35, -1.0, 0.45}}, {"right_forearm", {0.9, 0.1, 0.45}},
               {"left_thigh", {-0.02, -1.0, -0.15}}, {"right_thigh", {0.2, -1.0, 0.3}}}}}},
      {"no-frame-between",
       "the hand goes from in front of the belly to behind the back in one frame: there is no frame between the "
       "keys to put a sub-keyframe on, so the animator must add a key (exit 1, the report says where)",
       10.0,
       {{0.0, {{"right_upper_arm", {-0.35, -1.0, 0.45}}, {"right_forearm", {0.9, 0.1, 0.45}}}},
        {0.1, {{"right_upper_arm", {-0.35, -1.0, -0.45}}, {"right_forearm", {0.9, 0.1, -0.45}}}}},
       false},
  };
  return scenarios;
}

Clip scenarioClip(const Character& humanoid, const HumanoidScenario& scenario) {
  const Skeleton& s = humanoid.skeleton;
  std::vector<Pose> poses;
  for (const ScenarioKey& key : scenario.keys) poses.push_back(keyPose(humanoid, key));
  std::set<std::string> posed;
  for (const ScenarioKey& key : scenario.keys)
    for (const BoneAim& b : key.bones) posed.insert(b.joint);
  Clip clip;
  clip.name = scenario.name;
  for (int node = 0; node < s.nodeCount(); ++node) {
    if (!posed.count(s.node(node).name)) continue;
    Track track;
    track.node = node;
    Quat previous(1, 0, 0, 0);
    for (size_t k = 0; k < scenario.keys.size(); ++k) {
      Quat q = poses[k].rotations[static_cast<size_t>(node)];
      if (glm::dot(q, previous) < 0.0) q = -q;  // consecutive keys on one hemisphere: the short way
      previous = q;
      track.times.push_back(static_cast<float>(scenario.keys[k].time));
      track.values.insert(track.values.end(), {static_cast<float>(q.x), static_cast<float>(q.y), static_cast<float>(q.z), static_cast<float>(q.w)});
    }
    clip.tracks.push_back(std::move(track));
  }
  if (std::any_of(scenario.keys.begin(), scenario.keys.end(), [](const ScenarioKey& k) { return k.rootOffset != Vec3(0.0); })) {
    Track root;
    root.node = 0;
    root.path = TrackPath::Translation;
    root.components = 3;
    for (const ScenarioKey& key : scenario.keys) {
      const Vec3 t = s.node(0).rest.translation + key.rootOffset;
      root.times.push_back(static_cast<float>(key.time));
      root.values.insert(root.values.end(), {static_cast<float>(t.x), static_cast<float>(t.y), static_cast<float>(t.z)});
    }
    clip.tracks.push_back(std::move(root));
  }
  return clip;
}

}  // namespace untangle
