// Every real model in ../shared/models loads with the counts of ../shared/models/INVENTORY.md.
#include <map>
#include <set>

#include "support.h"
#include "untangle/io/gltf.h"

namespace untangle {
namespace {

struct Expected {
  const char* file;
  int vertices, triangles;  // over the distinct glTF meshes, as stored
  int skinnedInstances, jointsPerSkin;
  std::vector<const char*> animations;  // names ("" for unnamed)
  int keysOfFirst;                      // keyframes per sampler of the first animation
  double start, end;                    // time range of the first animation
};

const std::vector<Expected>& inventory() {
  static const std::vector<Expected> models = {
      {"CesiumMan/CesiumMan.glb", 3273, 4672, 1, 19, {""}, 48, 0.04167, 2.0},
      {"RiggedFigure/RiggedFigure.glb", 370, 256, 1, 19, {""}, 2, 0.0, 1.25},
      {"RobotExpressive/RobotExpressive.glb", 7214, 3237, 2, 43,
       {"Dance", "Death", "Idle", "Jump", "No", "Punch", "Running", "Sitting", "Standing", "ThumbsUp", "Walking",
        "WalkJump", "Wave", "Yes"}, 81, 0.0, 3.333},
      {"Fox/Fox.glb", 1728, 576, 1, 24, {"Survey", "Walk", "Run"}, 83, 0.0, 3.417},
      {"RiggedSimple/RiggedSimple.glb", 160, 188, 1, 2, {""}, 50, 0.04167, 2.083},
      {"SimpleSkin/SimpleSkin.gltf", 10, 8, 1, 2, {""}, 12, 0.0, 5.5},
      {"RecursiveSkeletons/RecursiveSkeletons.glb", 40, 76, 84, 10, {"Track0"}, 3, 0.0, 2.0},
  };
  return models;
}

TEST(RealModels, CountsMatchTheInventory) {
  UNTANGLE_REQUIRE_SHARED();
  for (const Expected& e : inventory()) {
    SCOPED_TRACE(e.file);
    auto asset = io::load(test::sharedDir() / "models" / e.file);
    ASSERT_TRUE(asset.ok()) << asset.error().message;
    std::set<int> seen;
    int vertices = 0, triangles = 0, skinned = 0;
    for (const MeshInstance& m : asset->character.meshes) {
      if (m.skinned()) {
        ++skinned;
        EXPECT_EQ(static_cast<int>(m.joints.size()), e.jointsPerSkin);
      }
      if (!seen.insert(m.sourceMesh).second) continue;
      vertices += m.mesh.vertexCount();
      triangles += m.mesh.triangleCount() + m.droppedTriangles;
    }
    EXPECT_EQ(vertices, e.vertices);
    EXPECT_EQ(triangles, e.triangles);
    EXPECT_EQ(skinned, e.skinnedInstances);
    ASSERT_EQ(asset->animations.size(), e.animations.size());
    for (size_t a = 0; a < e.animations.size(); ++a) EXPECT_EQ(asset->animations[a].name, e.animations[a]);
    const Clip& first = asset->animations[0];
    size_t keys = 0;
    for (const Track& t : first.tracks) keys = std::max(keys, t.times.size());
    EXPECT_EQ(static_cast<int>(keys), e.keysOfFirst);
    EXPECT_NEAR(first.startTime(), e.start, 5e-4);
    EXPECT_NEAR(first.endTime(), e.end, 5e-4);
  }
}

TEST(RealModels, LimbsFollowThePolicyRules) {
  UNTANGLE_REQUIRE_SHARED();
  // CesiumMan: one skinned mesh split over its 19 joints; members to the head, hands and feet.
  auto cesium = io::load(test::sharedDir() / "models/CesiumMan/CesiumMan.glb");
  ASSERT_TRUE(cesium.ok());
  const LimbTree tree = cesium->character.limbTree();
  EXPECT_EQ(tree.limbs().size(), 19u);
  EXPECT_EQ(tree.members().size(), 5u);
  EXPECT_TRUE(cesium->warnings.empty());

  // RobotExpressive: rigid meshes parented to bones belong to the bone (rule 4): the Arm.L mesh
  // node's triangles go to the UpperArm.L joint; Foot.L's mesh node to the Foot.L bone, so only one
  // limb is called Foot.L. The hands' weights do not sum to 1: reported, then divided.
  auto robot = io::load(test::sharedDir() / "models/RobotExpressive/RobotExpressive.glb");
  ASSERT_TRUE(robot.ok());
  const Character& c = robot->character;
  const std::vector<int> triangles = c.trianglesPerNode();
  const int upperArm = c.skeleton.find("UpperArm.L");
  ASSERT_GE(upperArm, 0);
  EXPECT_EQ(triangles[static_cast<size_t>(upperArm)], 108);
  std::map<std::string, int> limbsByName;
  const LimbTree robotTree = c.limbTree();
  for (int limb : robotTree.limbs()) ++limbsByName[c.limbName(limb)];
  EXPECT_EQ(limbsByName["Foot.L"], 1);
  EXPECT_EQ(robot->warnings.size(), 2u);
  for (const MeshInstance& m : c.meshes) {
    if (!m.skinned()) continue;
    for (size_t v = 0; v + 1 < m.influenceStart.size(); ++v) {
      double sum = 0;
      for (uint32_t i = m.influenceStart[v]; i < m.influenceStart[v + 1]; ++i) sum += m.influenceWeight[i];
      ASSERT_NEAR(sum, 1.0, 1e-6);
    }
  }
  // SimpleSkin has no names: nodes are reported as #index.
  auto simple = io::load(test::sharedDir() / "models/SimpleSkin/SimpleSkin.gltf");
  ASSERT_TRUE(simple.ok()) << simple.error().message;
  const LimbTree simpleTree = simple->character.limbTree();
  for (int limb : simpleTree.limbs()) EXPECT_EQ(simple->character.limbName(limb)[0], '#');
}

TEST(RealModels, AnimationsByNameOrIndex) {
  UNTANGLE_REQUIRE_SHARED();
  auto fox = io::load(test::sharedDir() / "models/Fox/Fox.glb");
  ASSERT_TRUE(fox.ok());
  EXPECT_EQ(*fox->findAnimation("Walk"), 1);
  EXPECT_EQ(*fox->findAnimation("2"), 2);
  EXPECT_EQ(*fox->findAnimation(""), 0);
  const auto missing = fox->findAnimation("Dance");
  ASSERT_FALSE(missing.ok());
  EXPECT_NE(missing.error().message.find("0 'Survey', 1 'Walk', 2 'Run'"), std::string::npos) << missing.error().message;
  // CesiumMan's channels include translation and scale tracks; all are kept.
  auto cesium = io::load(test::sharedDir() / "models/CesiumMan/CesiumMan.glb");
  ASSERT_TRUE(cesium.ok()) << cesium.error().message;
  int translation = 0, scale = 0;
  for (const Track& t : cesium->animations[0].tracks) {
    translation += t.path == TrackPath::Translation;
    scale += t.path == TrackPath::Scale;
  }
  EXPECT_EQ(translation, 19);
  EXPECT_EQ(scale, 19);
}

TEST(RealModels, MorphWeightChannelsAreKept) {
  UNTANGLE_REQUIRE_SHARED();
  auto robot = io::load(test::sharedDir() / "models/RobotExpressive/RobotExpressive.glb");
  ASSERT_TRUE(robot.ok());
  // One weights channel per animation on the Head mesh and its 3 morph targets.
  int weightTracks = 0;
  for (const Clip& clip : robot->animations)
    for (const Track& t : clip.tracks)
      if (t.path == TrackPath::Weights) {
        ++weightTracks;
        EXPECT_EQ(t.components, 3);
        EXPECT_EQ(t.values.size(), t.times.size() * 3);
      }
  EXPECT_EQ(weightTracks, 14);
  int morphMeshes = 0;
  for (const MeshInstance& m : robot->character.meshes)
    if (!m.morphTargets.empty()) {
      ++morphMeshes;
      EXPECT_EQ(m.morphTargets.size(), 3u);
      EXPECT_EQ(m.morphTargets[0].size(), m.mesh.positions.size());
    }
  EXPECT_EQ(morphMeshes, 1);
}

}  // namespace
}  // namespace untangle
