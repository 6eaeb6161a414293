// The mesh backend's incremental updates and its use from several threads.
#include <latch>
#include <thread>

#include <oneapi/tbb/global_control.h>
#include <oneapi/tbb/info.h>

#include "support.h"
#include "untangle/collision/backends.h"
#include "untangle/core/humanoid.h"
#include "untangle/core/random.h"

namespace untangle {
namespace {

struct Posed {
  Pose pose;
  std::vector<Mat4> world;
};

Posed posed(const Character& c, const std::vector<std::pair<const char*, std::array<double, 3>>>& joints) {
  Posed p{Pose::rest(c.skeleton), std::vector<Mat4>(static_cast<size_t>(c.skeleton.nodeCount()))};
  for (const auto& [name, degreesXyz] : joints) {
    const int i = c.skeleton.find(name);
    p.pose.rotations[static_cast<size_t>(i)] =
        c.limits[static_cast<size_t>(i)].rotation({radians(degreesXyz[0]), radians(degreesXyz[1]), radians(degreesXyz[2])});
  }
  computeWorld(c.skeleton, p.pose, p.world);
  return p;
}

TEST(MeshBackend, RigidLimbsAreNeverRebuiltAfterTheFirstQuery) {
  const Character c = makeHumanoid(16);
  auto mesh = makeMeshBackend(CollisionSetup::create(c, {}));
  std::vector<LimbPair> pairs;
  Posed p = posed(c, {});
  mesh->setPose(p.world, p.pose);
  mesh->collidingPairs(pairs);
  const long long built = mesh->stats().bvhUpdates;
  EXPECT_EQ(built, 19);  // one BVH per limb, in its own frame
  p = posed(c, {{"right_upper_arm", {80, 40, 0}}, {"right_forearm", {120, 0, 0}}});
  mesh->setPose(p.world, p.pose);
  mesh->collidingPairs(pairs);
  EXPECT_EQ(mesh->stats().bvhUpdates, built);
}

TEST(MeshBackend, TurningOneJointRefitsOnlyThePartsItMoves) {
  const Character c = makeSkinnedHumanoid(16);
  const auto setup = CollisionSetup::create(c, {});
  auto mesh = makeMeshBackend(setup), reference = makeReferenceBackend(setup);
  std::vector<LimbPair> a, b;
  Posed p = posed(c, {{"right_upper_arm", {85, 0, 0}}, {"right_forearm", {100, 0, 0}}});
  mesh->setPose(p.world, p.pose);
  mesh->collidingPairs(a);
  const long long before = mesh->stats().bvhUpdates;
  EXPECT_EQ(before, 19);
  // The right hand turns: only the hand and the forearm (blended at the wrist) depend on it. A
  // query refits them only for a pair whose boxes overlap; update() brings every stale tree up to
  // date: exactly those two.
  p = posed(c, {{"right_upper_arm", {85, 0, 0}}, {"right_forearm", {100, 0, 0}}, {"right_hand", {60, 20, 0}}});
  mesh->setPose(p.world, p.pose);
  reference->setPose(p.world, p.pose);
  mesh->collidingPairs(a);
  reference->collidingPairs(b);
  EXPECT_EQ(a, b);
  EXPECT_LE(mesh->stats().bvhUpdates - before, 2);
  mesh->update();
  EXPECT_EQ(mesh->stats().bvhUpdates - before, 2);
}

// One joint turning at a time, as the planner and repair turn them, with a skin offset: a vertex
// then also moves with its normal, which the neighbouring limb's triangles shape, so a limb whose
// own joints did not move can still change (the backend then refits every part of a moved
// instance). The mesh backend's pairs stay the reference's. (On this model the joints blended at
// each seam already cover that case; a mesh weighted to one joint per vertex at a seam would not.)
TEST(MeshBackend, OneJointAtATimeWithASkinOffsetMatchesTheReference) {
  const Character c = makeSkinnedHumanoid(16);
  CollisionOptions options;
  options.skin = 0.02;
  const auto setup = CollisionSetup::create(c, options);
  auto mesh = makeMeshBackend(setup), reference = makeReferenceBackend(setup);
  Random random(7);
  Pose pose = Pose::rest(c.skeleton);
  std::vector<Mat4> world(static_cast<size_t>(c.skeleton.nodeCount()));
  std::vector<LimbPair> a, b;
  int colliding = 0;
  for (int i = 0; i < 500; ++i) {
    const int n = 1 + static_cast<int>(random.uniform() * (c.skeleton.nodeCount() - 1));
    pose.rotations[static_cast<size_t>(n)] = c.limits[static_cast<size_t>(n)].random(random);
    computeWorld(c.skeleton, pose, world);
    mesh->setPose(world, pose);
    reference->setPose(world, pose);
    mesh->collidingPairs(a);
    reference->collidingPairs(b);
    ASSERT_EQ(a, b) << "step " << i << ", joint " << n;
    colliding += !a.empty();
  }
  EXPECT_GT(colliding, 0) << "some steps collide, so the comparison has something to see";
}

TEST(MeshBackend, OneBackendPerThreadOnASharedSetup) {
  const Character c = makeSkinnedHumanoid(12);
  const auto setup = CollisionSetup::create(c, {});
  auto run = [&](uint64_t seed, std::vector<std::vector<LimbPair>>& out) {
    auto mesh = makeMeshBackend(setup);
    Random random(seed);
    Pose pose = Pose::rest(c.skeleton);
    std::vector<Mat4> world(static_cast<size_t>(c.skeleton.nodeCount()));
    for (int i = 0; i < 200; ++i) {
      for (int n = 1; n < c.skeleton.nodeCount(); ++n)
        pose.rotations[static_cast<size_t>(n)] = c.limits[static_cast<size_t>(n)].random(random);
      computeWorld(c.skeleton, pose, world);
      mesh->setPose(world, pose);
      out.emplace_back();
      mesh->collidingPairs(out.back());
    }
  };
  std::vector<std::vector<LimbPair>> sequential1, sequential2, parallel1, parallel2;
  run(1, sequential1);
  run(2, sequential2);
  std::thread t1([&] { run(1, parallel1); }), t2([&] { run(2, parallel2); });
  t1.join();
  t2.join();
  EXPECT_EQ(parallel1, sequential1);
  EXPECT_EQ(parallel2, sequential2);
}

// The trees of rigid parts at their stored geometry are built once per setup and shared by its
// backends while one of them lives: a second backend builds none, two threads starting together
// build each tree once between them, and every answer stays that of backends with trees of their own.
TEST(MeshBackend, RigidTreesAreBuiltOncePerSetupAndShared) {
  const Character c = makeHumanoid(16);
  auto poses = [&](uint64_t seed) {
    Random random(seed);
    std::vector<Posed> out;
    for (int i = 0; i < 60; ++i) {
      Posed p{Pose::rest(c.skeleton), std::vector<Mat4>(static_cast<size_t>(c.skeleton.nodeCount()))};
      for (int n = 1; n < c.skeleton.nodeCount(); ++n) p.pose.rotations[static_cast<size_t>(n)] = c.limits[static_cast<size_t>(n)].random(random);
      computeWorld(c.skeleton, p.pose, p.world);
      out.push_back(std::move(p));
    }
    return out;
  };
  auto run = [](CollisionBackend& backend, const std::vector<Posed>& ps) {
    std::vector<std::vector<LimbPair>> out;
    for (const Posed& p : ps) {
      backend.setPose(p.world, p.pose);
      backend.collidingPairs(out.emplace_back());
    }
    return out;
  };
  const std::vector<Posed> poses1 = poses(1), poses2 = poses(2);
  // Answers of a reference backend, on a setup of their own.
  auto reference = makeReferenceBackend(CollisionSetup::create(c, {}));
  const auto expected1 = run(*reference, poses1), expected2 = run(*reference, poses2);
  ASSERT_GT(std::count_if(expected1.begin(), expected1.end(), [](const auto& p) { return !p.empty(); }), 5);

  const auto setup = CollisionSetup::create(c, {});
  auto first = makeMeshBackend(setup), second = makeMeshBackend(setup);
  EXPECT_EQ(run(*first, poses1), expected1);
  EXPECT_EQ(first->stats().bvhUpdates, 19);
  EXPECT_EQ(run(*second, poses2), expected2);
  EXPECT_EQ(second->stats().bvhUpdates, 0);
  // The setup keeps no trees alive: once its backends are gone, the next one builds them again.
  first.reset();
  second.reset();
  auto third = makeMeshBackend(setup);
  EXPECT_EQ(run(*third, poses1), expected1);
  EXPECT_EQ(third->stats().bvhUpdates, 19);

  const auto together = CollisionSetup::create(c, {});
  auto a = makeMeshBackend(together), b = makeMeshBackend(together);
  std::vector<std::vector<LimbPair>> gotA, gotB;
  std::latch start(2);
  std::thread ta([&] { start.arrive_and_wait(), gotA = run(*a, poses1); }), tb([&] { start.arrive_and_wait(), gotB = run(*b, poses2); });
  ta.join();
  tb.join();
  EXPECT_EQ(gotA, expected1);
  EXPECT_EQ(gotB, expected2);
  EXPECT_EQ(a->stats().bvhUpdates + b->stats().bvhUpdates, 19);

  // With a skin offset the node-frame geometry depends on the backend's pose: no sharing.
  CollisionOptions offset;
  offset.skin = 0.01;
  const auto skinned = CollisionSetup::create(c, offset);
  auto x = makeMeshBackend(skinned), y = makeMeshBackend(skinned);
  run(*x, {poses1.front()});
  run(*y, {poses1.front()});
  EXPECT_EQ(x->stats().bvhUpdates, 19);
  EXPECT_EQ(y->stats().bvhUpdates, 19);
}

// A live mesh backend leaves oneTBB all its threads. Embree caps the whole process at the largest
// thread count of its devices alive: a device asking for one thread made every parallel loop of the
// caller (a batch's clips, a policy's poses) run on one thread for as long as a backend lived.
TEST(MeshBackend, LeavesTheProcessAllItsThreads) {
  if (tbb::info::default_concurrency() < 2) GTEST_SKIP() << "one core: no cap to see";
  const Character c = makeHumanoid(16);
  auto mesh = makeMeshBackend(CollisionSetup::create(c, {}));
  const Posed p = posed(c, {{"right_upper_arm", {80, 40, 0}}, {"right_forearm", {120, 0, 0}}});
  mesh->setPose(p.world, p.pose);
  std::vector<LimbPair> pairs;
  mesh->collidingPairs(pairs);
  ASSERT_EQ(mesh->stats().bvhUpdates, 19);
  EXPECT_EQ(tbb::global_control::active_value(tbb::global_control::max_allowed_parallelism),
            static_cast<size_t>(tbb::info::default_concurrency()));
}

}  // namespace
}  // namespace untangle
