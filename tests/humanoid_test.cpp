#include "untangle/core/humanoid.h"

#include <set>

#include <gtest/gtest.h>

#include "untangle/core/pose.h"

namespace untangle {
namespace {

TEST(Humanoid, NineteenLimbsFifteenJointsFiveMembers) {
  const Character h = makeHumanoid(12);
  EXPECT_EQ(h.skeleton.nodeCount(), 19);
  const LimbTree tree = h.limbTree();
  EXPECT_EQ(tree.limbs().size(), 19u);
  int joints = 0;
  for (const JointLimits& limits : h.limits) joints += limits.dofCount() > 0 ? 1 : 0;
  EXPECT_EQ(joints, 15);
  ASSERT_EQ(tree.members().size(), 5u);
  auto name = [&](int node) { return h.skeleton.node(node).name; };
  std::set<std::string> leaves;
  for (const auto& member : tree.members()) {
    EXPECT_EQ(name(member.front()), "waist");
    leaves.insert(name(member.back()));
  }
  EXPECT_EQ(leaves, (std::set<std::string>{"head", "left_hand", "right_hand", "left_foot", "right_foot"}));
  // The trunk (waist, torso) is shared by the head and both arm members.
  int throughTorso = 0;
  for (const auto& member : tree.members())
    throughTorso += LimbTree::positionInMember(member, h.skeleton.find("torso")) == 1 ? 1 : 0;
  EXPECT_EQ(throughTorso, 3);
}

TEST(Humanoid, LimbTreeReadsLikeABody) {
  const Character h = makeHumanoid(12);
  auto parentName = [&](const char* limb) {
    const int p = h.skeleton.parent(h.skeleton.find(limb));
    return p < 0 ? std::string("-") : h.skeleton.node(p).name;
  };
  EXPECT_EQ(parentName("waist"), "-");
  EXPECT_EQ(parentName("right_forearm"), "right_upper_arm");
  EXPECT_EQ(parentName("left_upper_arm"), "left_shoulder");
  EXPECT_EQ(parentName("left_shoulder"), "torso");
  EXPECT_EQ(parentName("right_hip"), "waist");
  EXPECT_EQ(parentName("right_thigh"), "right_hip");
  EXPECT_EQ(parentName("left_foot"), "left_shin");
  // Elbows and knees are hinges, shoulders and hips 3 DOF, clavicles and pelvis sides fixed.
  auto dofs = [&](const char* limb) { return h.limits[static_cast<size_t>(h.skeleton.find(limb))].dofCount(); };
  EXPECT_EQ(dofs("right_forearm"), 1);
  EXPECT_EQ(dofs("left_shin"), 1);
  EXPECT_EQ(dofs("right_upper_arm"), 3);
  EXPECT_EQ(dofs("left_thigh"), 3);
  EXPECT_EQ(dofs("right_hand"), 2);
  EXPECT_EQ(dofs("right_shoulder"), 0);
  EXPECT_EQ(dofs("left_hip"), 0);
  EXPECT_TRUE(h.limits[0].isFree());
}

TEST(Humanoid, ElbowsAndKneesDoNotBendBackwards) {
  const Character h = makeHumanoid(12);
  std::vector<Mat4> world(19);
  for (const char* side : {"right", "left"}) {
    const int forearm = h.skeleton.find(std::string(side) + "_forearm");
    const int hand = h.skeleton.find(std::string(side) + "_hand");
    const JointLimits& elbow = h.limits[static_cast<size_t>(forearm)];
    // Fully bent within limits, the hand comes forward (+Z) of the elbow, on both sides.
    Pose pose = Pose::rest(h.skeleton);
    pose.rotations[static_cast<size_t>(forearm)] = elbow.rotation({elbow.axes()[0].max, 0, 0});
    computeWorld(h.skeleton, pose, world);
    EXPECT_GT(world[static_cast<size_t>(hand)][3].z, world[static_cast<size_t>(forearm)][3].z + 0.1) << side;
    const int shin = h.skeleton.find(std::string(side) + "_shin");
    const int foot = h.skeleton.find(std::string(side) + "_foot");
    const JointLimits& knee = h.limits[static_cast<size_t>(shin)];
    pose = Pose::rest(h.skeleton);
    pose.rotations[static_cast<size_t>(shin)] = knee.rotation({radians(90), 0, 0});
    computeWorld(h.skeleton, pose, world);
    EXPECT_LT(world[static_cast<size_t>(foot)][3].z, world[static_cast<size_t>(shin)][3].z - 0.3) << side;
  }
}

TEST(Humanoid, AboutOnePointSevenFiveMetresTall) {
  const Character h = makeHumanoid(24);
  std::vector<Mat4> world(19);
  computeWorld(h.skeleton, Pose::rest(h.skeleton), world);
  double lo = 1e9, hi = -1e9;
  for (const MeshInstance& part : h.meshes)
    for (const glm::vec3& p : part.mesh.positions) {
      const double y = transformPoint(world[static_cast<size_t>(part.node)], Vec3(p)).y;
      lo = std::min(lo, y);
      hi = std::max(hi, y);
    }
  EXPECT_NEAR(hi - lo, 1.75, 0.02);
  EXPECT_NEAR(lo, 0.0, 0.01);  // standing on the ground
}

TEST(Humanoid, MeshesAreClosedAndOutwardOriented) {
  for (int segments : {6, 12, 34}) {
    const Character h = makeHumanoid(segments);
    for (const MeshInstance& part : h.meshes) {
      const EdgeReport edges = analyzeEdges(part.mesh);
      EXPECT_TRUE(edges.closedAndOriented()) << h.skeleton.node(part.node).name << " at " << segments;
      EXPECT_GT(signedVolume(part.mesh), 0.0) << h.skeleton.node(part.node).name;
      // Euler characteristic of a sphere: V − E + F = 2.
      EXPECT_EQ(part.mesh.vertexCount() - edges.edges + part.mesh.triangleCount(), 2);
    }
  }
}

TEST(Humanoid, ResolutionSpansTwoThousandToTwoMillionTriangles) {
  EXPECT_EQ(makeHumanoid(12).triangleCount(), 19 * (144 - 24));
  EXPECT_EQ(makeHumanoid(34).triangleCount(), 19 * (34 * 34 - 68));
  const int low = humanoidSegmentsFor(2'000), high = humanoidSegmentsFor(2'000'000);
  EXPECT_EQ(low, 12);
  EXPECT_EQ(high, 326);
  EXPECT_GE(19LL * (high * high - 2 * high), 2'000'000);
}

TEST(Humanoid, SameInputSameMesh) {
  const Character a = makeHumanoid(20), b = makeHumanoid(20);
  for (size_t i = 0; i < a.meshes.size(); ++i) {
    EXPECT_EQ(a.meshes[i].mesh.positions, b.meshes[i].mesh.positions);
    EXPECT_EQ(a.meshes[i].mesh.indices, b.meshes[i].mesh.indices);
  }
}

}  // namespace
}  // namespace untangle
