// The shared posed-geometry math (core/posed_geometry.h, core/math.h) and the shared detection
// loop (core/detect.h), against expectations worked out by hand.
#include "untangle/core/posed_geometry.h"

#include <atomic>
#include <cmath>
#include <functional>
#include <limits>
#include <thread>

#include <gtest/gtest.h>

#include "support.h"

#include "untangle/collision/backends.h"
#include "untangle/collision/setup.h"
#include "untangle/core/detect.h"
#include "untangle/core/humanoid.h"
#include "untangle/core/planner.h"

namespace untangle {
namespace {

Mat4 translation(double x, double y, double z) {
  Mat4 m(1.0);
  m[3] = Vec4(x, y, z, 1.0);
  return m;
}

TEST(PosedGeometry, MorphedPositionAddsWeightedDeltasOfExistingTargets) {
  MeshInstance m;
  m.mesh.positions = {{1, 2, 3}};
  m.morphTargets = {{{1, 0, 0}}, {{0, 1, 0}}};
  const std::vector<double> weights = {0.5, 2.0, 7.0};  // the third has no target: ignored
  test::expectNear(morphedPosition(m, weights, 0), {1.5, 4.0, 3.0});
  test::expectNear(morphedPosition(m, {}, 0), {1, 2, 3});
}

// Two joints: node 0 at T(1, 0, 0)·Rz(90°) with inverse bind T(−1, 0, 0), node 1 at T(0, 2, 0)
// with identity; one vertex weighted 0.25 / 0.75.
MeshInstance twoJointSkin() {
  MeshInstance m;
  m.mesh.positions = {{2, 0, 0}};
  m.joints = {0, 1};
  m.inverseBind = {translation(-1, 0, 0), Mat4(1.0)};
  m.influenceStart = {0, 2};
  m.influenceJoint = {0, 1};
  m.influenceWeight = {0.25f, 0.75f};
  return m;
}
std::vector<Mat4> twoJointWorld() {
  return {translation(1, 0, 0) * Mat4(glm::mat3_cast(axisAngle(Vec3(0, 0, 1), kPi / 2))), translation(0, 2, 0)};
}

TEST(PosedGeometry, SkinningMatrixIsWorldTimesInverseBind) {
  const MeshInstance m = twoJointSkin();
  const std::vector<Mat4> world = twoJointWorld();
  // (2, 0, 0) → inverse bind (1, 0, 0) → Rz(90°) (0, 1, 0) → T (1, 1, 0).
  test::expectNear(transformPoint(skinningMatrix(m, world, 0), Vec3(2, 0, 0)), {1, 1, 0});
  std::vector<Mat4> all;
  skinningMatrices(m, world, all);
  ASSERT_EQ(all.size(), 2u);
  EXPECT_EQ(all[0], skinningMatrix(m, world, 0));
  EXPECT_EQ(all[1], translation(0, 2, 0));
}

TEST(PosedGeometry, SkinVertexBlendsTransformedPoints) {
  const MeshInstance m = twoJointSkin();
  std::vector<Mat4> skinning;
  skinningMatrices(m, twoJointWorld(), skinning);
  // 0.25 · (1, 1, 0) + 0.75 · (2, 2, 0) = (1.75, 1.75, 0).
  test::expectNear(skinVertex(m, skinning, 0, Vec3(2, 0, 0)), {1.75, 1.75, 0});
  test::expectNear(posedPositions(m, twoJointWorld())[0], {1.75, 1.75, 0});
}

TEST(PosedGeometry, BlendedSkinningMatrixIsTheWeightedSum) {
  MeshInstance m = twoJointSkin();
  m.inverseBind = {Mat4(1.0), Mat4(1.0)};
  const std::vector<Mat4> skinning = {translation(4, 0, 0), translation(0, 4, 0)};
  const Mat4 blended = blendedSkinningMatrix(m, skinning, 0);
  EXPECT_EQ(Mat3(blended), Mat3(1.0));
  test::expectNear(Vec3(blended[3]), {1, 3, 0});
}

TEST(PosedGeometry, RigidInstanceMovesWithItsNodeAfterMorphing) {
  MeshInstance m;
  m.node = 1;
  m.mesh.positions = {{1, 0, 0}, {0, 1, 0}};
  m.morphTargets = {{{0, 0, 1}, {0, 0, 0}}};
  const std::vector<Mat4> world = {Mat4(1.0), translation(0, 0, 5)};
  const std::vector<double> weights = {1.0};
  const auto posed = posedPositions(m, world, weights);
  test::expectNear(posed[0], {1, 0, 6});
  test::expectNear(posed[1], {0, 1, 5});
  test::expectNear(posedPositions(m, world)[0], {1, 0, 5});  // no weights: the stored position
}

TEST(PosedGeometry, VertexNormalsSumAreaWeightedFaceNormalsOverWeldGroups) {
  // Triangle A = (0, 1, 2) in the XY plane, cross = (0, 0, 1). Triangle B = (3, 4, 1) with
  // vertex 3 a duplicate of vertex 0 and 4 at (0, 0, 2): cross((0,0,2), (1,0,0)) = (0, 2, 0).
  // Vertex 5 is on no triangle.
  const std::vector<Vec3> p = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {0, 0, 0}, {0, 0, 2}, {5, 5, 5}};
  const std::vector<uint32_t> indices = {0, 1, 2, 3, 4, 1};
  const std::vector<uint32_t> weld = {0, 1, 2, 0, 4, 5};
  const auto n = vertexNormals(indices, weld, p);
  ASSERT_EQ(n.size(), 6u);
  const Vec3 both = Vec3(0, 2, 1) / std::sqrt(5.0);
  test::expectNear(n[0], both);  // A and B through the weld group {0, 3}
  test::expectNear(n[3], both);
  test::expectNear(n[1], both);  // on both triangles
  test::expectNear(n[2], {0, 0, 1});
  test::expectNear(n[4], {0, 1, 0});
  EXPECT_EQ(n[5], Vec3(0.0));  // no triangle: no normal
}

TEST(PosedGeometry, RotationOfIgnoresTranslationAndPerAxisScale) {
  const Quat r = axisAngle(glm::normalize(Vec3(1, 2, 3)), 0.8);
  Transform t;
  t.translation = {4, 5, 6};
  t.rotation = r;
  t.scale = {2, 3, 0.5};
  EXPECT_LT(angleBetween(rotationOf(t.matrix()), r), 1e-12);
  EXPECT_LT(angleBetween(rotationOf(Mat4(1.0)), Quat(1, 0, 0, 0)), 1e-15);
}

TEST(PosedGeometry, AnyPerpendicular) {
  test::expectNear(anyPerpendicular({0, 0, 1}), {0, 1, 0});   // Z × X
  test::expectNear(anyPerpendicular({0, 0, -3}), {0, -1, 0}); // not normalized input: still unit
  test::expectNear(anyPerpendicular({1, 0, 0}), {0, 0, 1});   // near ±X: X × Y
  const Vec3 a = glm::normalize(Vec3(0.3, -0.5, 0.8)), p = anyPerpendicular(a);
  EXPECT_NEAR(glm::dot(a, p), 0.0, 1e-15);
  EXPECT_NEAR(glm::length(p), 1.0, 1e-15);
  // swingBetween's half turn uses it: Z onto −Z about Y.
  test::expectNear(swingBetween({0, 0, 1}, {0, 0, -1}) * Vec3(0, 0, 1), {0, 0, -1});
  test::expectNear(swingBetween({0, 0, 1}, {0, 0, -1}) * Vec3(0, 1, 0), {0, 1, 0});
}

TEST(PosedGeometry, ProjectOntoAxesKeepsOnlyTheJointsDegreesOfFreedom) {
  // A hinge about Z: its frame is (Z, anyPerpendicular(Z) = Y, Z × Y = −X); the offset
  // Rz(0.5)·Ry(0.2) has angles (0.5, 0.2, 0), so the projection is Rz(0.5).
  const std::vector<DofAxis> hinge = {{Vec3(0, 0, 1), -2.0, 2.0}};
  const JointLimits h = JointLimits::dofs(hinge);
  const Quat offset = axisAngle(Vec3(0, 0, 1), 0.5) * axisAngle(Vec3(0, 1, 0), 0.2);
  EXPECT_LT(angleBetween(projectOntoAxes(h, offset), axisAngle(Vec3(0, 0, 1), 0.5)), 1e-12);
  // Two axes Z, X (third Z × X = Y): Rz(0.4)·Rx(0.3)·Ry(0.2) → Rz(0.4)·Rx(0.3).
  const std::vector<DofAxis> two = {{Vec3(0, 0, 1), -2.0, 2.0}, {Vec3(1, 0, 0), -2.0, 2.0}};
  const JointLimits t = JointLimits::dofs(two);
  const Quat zx = axisAngle(Vec3(0, 0, 1), 0.4) * axisAngle(Vec3(1, 0, 0), 0.3);
  EXPECT_LT(angleBetween(projectOntoAxes(t, zx * axisAngle(Vec3(0, 1, 0), 0.2)), zx), 1e-12);
  // Three axes: nothing to drop.
  const std::vector<DofAxis> three = {{Vec3(1, 0, 0), -2.0, 2.0}, {Vec3(0, 1, 0), -2.0, 2.0}, {Vec3(0, 0, 1), -2.0, 2.0}};
  const Quat any = axisAngle(glm::normalize(Vec3(1, 2, 3)), 0.7);
  EXPECT_LT(angleBetween(projectOntoAxes(JointLimits::dofs(three), any), any), 1e-12);
}

// ---- detectSamples ----

Clip oneTrack(int node, TrackPath path, std::vector<double> times, std::vector<double> values) {
  Track track;
  track.node = node;
  track.path = path;
  track.components = 3;
  track.times = std::move(times);
  track.values = std::move(values);
  Clip clip;
  clip.tracks.push_back(std::move(track));
  return clip;
}

struct Fixture {
  Character humanoid = makeHumanoid(16);
  std::shared_ptr<const CollisionSetup> setup = CollisionSetup::create(humanoid, CollisionOptions{});
  std::unique_ptr<CollisionBackend> mesh = makeMeshBackend(setup);
};

TEST(DetectSamples, RestPoseIsFree) {
  Fixture f;
  const std::vector<double> times = {0.0, 1.0};
  const SampleDetection d = detectSamples(f.humanoid, nullptr, times, *f.mesh);
  EXPECT_EQ(d.fault, "");
  ASSERT_EQ(d.perSample.size(), 2u);
  // Pairs that intersect at rest are not checked (the policy), so the rest pose has none.
  EXPECT_TRUE(d.perSample[0].empty());
  EXPECT_TRUE(d.perSample[1].empty());
}

TEST(DetectSamples, HandMovedIntoTheTorsoCollidesWithItOnly) {
  Fixture f;
  const Skeleton& s = f.humanoid.skeleton;
  const int hand = s.find("right_hand"), torso = s.find("torso");
  ASSERT_GE(hand, 0);
  ASSERT_GE(torso, 0);
  // At rest the right forearm's joint is at (−0.48, 1.46, 0) and the torso's ellipsoid (semi-axes
  // 0.15, 0.22, 0.10) is centred at (0, 1.31, 0). A local translation (0.48, −0.15, 0) puts the
  // hand's joint there; the hand (centre 0.08 towards −X, semi-axes 0.09, 0.022, 0.045) then
  // spans x ∈ [−0.17, 0.01] and crosses the torso's surface at x = −0.15, away from every other limb.
  const Clip clip = oneTrack(hand, TrackPath::Translation, {0.0, 1.0}, {-0.24, 0, 0, 0.48, -0.15, 0});
  const std::vector<double> times = {0.0, 1.0};
  std::vector<size_t> observed;
  const SampleDetection d = detectSamples(f.humanoid, &clip, times, *f.mesh, [&](size_t i, const Pose& pose, std::span<const Mat4> world) {
    observed.push_back(i);
    EXPECT_EQ(pose.nodeCount(), s.nodeCount());
    ASSERT_EQ(world.size(), static_cast<size_t>(s.nodeCount()));
    if (i == 1) test::expectNear(Vec3(world[static_cast<size_t>(hand)][3]), {0, 1.31, 0}, 1e-12);
  });
  EXPECT_EQ(d.fault, "");
  EXPECT_EQ(observed, (std::vector<size_t>{0, 1}));
  ASSERT_EQ(d.perSample.size(), 2u);
  EXPECT_TRUE(d.perSample[0].empty());
  EXPECT_EQ(d.perSample[1], (std::vector<LimbPair>{{torso, hand}}));
}

// An animated scale of 1e30 on the root: without the guard this pose reached Embree (and crashed).
Clip hugeRootScale(const Character& c) {
  return oneTrack(c.skeleton.find("waist"), TrackPath::Scale, {0.0, 1.0}, {1, 1, 1, 1e30, 1e30, 1e30});
}

TEST(DetectSamples, StopsBeforeAnOverflowingPoseAndSaysWhere) {
  Fixture f;
  const Clip clip = hugeRootScale(f.humanoid);
  const std::vector<double> times = {0.0, 1.0, 0.0};
  int observed = 0;
  const SampleDetection d = detectSamples(f.humanoid, &clip, times, *f.mesh, [&](size_t, const Pose&, std::span<const Mat4>) { ++observed; });
  // waist: T(0, 1, 0)·S(1e30), whose first entry is 1e30.
  EXPECT_EQ(d.fault, "the pose at t=1 s overflows: node 'waist' has a world-matrix entry of 1e+30 (allowed: finite, |x| <= 1e+12)");
  ASSERT_EQ(d.perSample.size(), 1u);  // only the sample before the faulty one
  EXPECT_TRUE(d.perSample[0].empty());
  EXPECT_EQ(observed, 1);
  EXPECT_EQ(f.mesh->stats().poses, 1);  // the faulty pose never reached the backend
}

TEST(DetectSamples, WorldFaultBoundsEveryEntry) {
  Character c;
  std::vector<Node> nodes(2);
  nodes[0].name = "root";
  nodes[1].parent = 0;  // unnamed: reported by index
  c.skeleton = Skeleton(std::move(nodes));
  std::vector<Mat4> world = {Mat4(1.0), translation(0, kMaxWorldEntry, -kMaxWorldEntry)};
  EXPECT_EQ(worldFault(c, world, 0.5), "");  // the bound itself is allowed
  world[1][3][2] = -1.5e12;
  EXPECT_EQ(worldFault(c, world, 0.5), "the pose at t=0.5 s overflows: node #1 has a world-matrix entry of -1.5e+12 (allowed: finite, |x| <= 1e+12)");
  c.sourceIndex = {4, 7};
  EXPECT_NE(worldFault(c, world, 0.5).find("node #7 "), std::string::npos);  // the file's index
  world[1] = Mat4(1.0);
  world[0][1][0] = std::numeric_limits<double>::quiet_NaN();
  EXPECT_NE(worldFault(c, world, 2.0).find("node 'root' has a world-matrix entry of nan"), std::string::npos);
  world[0][1][0] = std::numeric_limits<double>::infinity();
  EXPECT_NE(worldFault(c, world, 2.0).find("entry of inf"), std::string::npos);
}

TEST(DetectSamples, PlannerStopsWithTheFault) {
  Fixture f;
  const Clip clip = hugeRootScale(f.humanoid);
  PlannerOptions options;
  options.fps = 10.0;
  options.substeps = 1;
  const PlanResult r = plan(f.humanoid, clip, *f.mesh, options);
  // Sample 1 (t = 0.1) has scale 1 + 0.1 · (1e30 − 1) = 1e29.
  EXPECT_EQ(r.fault, "the pose at t=0.1 s overflows: node 'waist' has a world-matrix entry of 1e+29 (allowed: finite, |x| <= 1e+12)");
  EXPECT_EQ(r.times.size(), 11u);
  EXPECT_EQ(r.before.size(), 1u);
  EXPECT_TRUE(r.corrections.empty());
  EXPECT_TRUE(r.subkeyTimes.empty());
  EXPECT_FALSE(r.collisionFree());

  // On two threads (the first detection in chunks, each stopping at its first faulty pose, the
  // later chunk's too): the same fault, and nothing detected from it on.
  options.parallel = [&](size_t n, size_t grain, const std::function<void(size_t, size_t, CollisionBackend&)>& fn) {
    std::atomic<size_t> next{0};
    auto work = [&] {
      const auto backend = makeMeshBackend(f.setup);
      for (size_t first; (first = next.fetch_add(grain)) < n;) fn(first, std::min(n, first + grain), *backend);
    };
    std::thread other(work);
    work();
    other.join();
  };
  const PlanResult two = plan(f.humanoid, clip, *f.mesh, options);
  EXPECT_EQ(two.fault, r.fault);
  EXPECT_EQ(two.before, r.before);
  EXPECT_TRUE(two.corrections.empty());
}

}  // namespace
}  // namespace untangle
