#include "untangle/core/pose.h"

#include <gtest/gtest.h>

#include "support.h"

namespace untangle {
namespace {

// A planar arm: shoulder at (0, 1, 0), upper arm 0.3 along +X, forearm 0.25 along +X, hand tip.
Skeleton arm() {
  std::vector<Node> nodes(4);
  nodes[0] = {"shoulder", -1, {{0, 1, 0}}, {}};
  nodes[1] = {"elbow", 0, {{0.3, 0, 0}}, {}};
  nodes[2] = {"wrist", 1, {{0.25, 0, 0}}, {}};
  nodes[3] = {"tip", 2, {}, Mat4(1.0)};
  nodes[3].matrix.value()[3] = Vec4(0.1, 0, 0, 1);  // fixed matrix node, 0.1 along X
  return Skeleton(std::move(nodes));
}

TEST(ForwardKinematics, RestPose) {
  const Skeleton s = arm();
  std::vector<Mat4> world(4);
  computeWorld(s, Pose::rest(s), world);
  test::expectNear(Vec3(world[1][3]), {0.3, 1, 0});
  test::expectNear(Vec3(world[3][3]), {0.65, 1, 0});
}

TEST(ForwardKinematics, KnownPoseByHand) {
  const Skeleton s = arm();
  Pose pose = Pose::rest(s);
  // Shoulder +90° about Z: +X → +Y. Elbow −90° about Z: the forearm turns back to +X in world.
  pose.rotations[0] = axisAngle({0, 0, 1}, kPi / 2);
  pose.rotations[1] = axisAngle({0, 0, 1}, -kPi / 2);
  std::vector<Mat4> world(4);
  computeWorld(s, pose, world);
  test::expectNear(Vec3(world[1][3]), {0, 1.3, 0});   // elbow straight above the shoulder
  test::expectNear(Vec3(world[2][3]), {0.25, 1.3, 0});  // wrist 0.25 to the right of the elbow
  test::expectNear(Vec3(world[3][3]), {0.35, 1.3, 0});
  // Scale on the elbow stretches what hangs below it, not the elbow itself.
  pose.scales[1] = Vec3(2.0);
  pose.translations[0] = Vec3(1, 1, 0);
  computeWorld(s, pose, world);
  test::expectNear(Vec3(world[1][3]), {1, 1.3, 0});
  test::expectNear(Vec3(world[2][3]), {1.5, 1.3, 0});
  test::expectNear(Vec3(world[3][3]), {1.7, 1.3, 0});
}

TEST(ForwardKinematics, UpdateFromOneJointMatchesFullRecompute) {
  const Skeleton s = arm();
  Pose pose = Pose::rest(s);
  std::vector<Mat4> world(4), full(4);
  computeWorld(s, pose, world);
  pose.rotations[1] = axisAngle(glm::normalize(Vec3(1, 2, 3)), 0.7);
  updateWorldFrom(s, pose, 1, world);
  computeWorld(s, pose, full);
  for (int i = 0; i < 4; ++i)
    for (int c = 0; c < 4; ++c)
      for (int r = 0; r < 4; ++r) EXPECT_NEAR(world[i][c][r], full[i][c][r], 1e-15);
}

TEST(ForwardKinematics, RootWorldPlacesTheFigure) {
  const Skeleton s = arm();
  std::vector<Mat4> world(4);
  Mat4 root(1.0);
  root[3] = Vec4(0, 0, 5, 1);
  computeWorld(s, Pose::rest(s), world, root);
  test::expectNear(Vec3(world[2][3]), {0.55, 1, 5});
}

}  // namespace
}  // namespace untangle
