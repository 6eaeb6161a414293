// The mesh backend finds exactly the reference backend's colliding pairs on 2,000 random poses
// per model (fixed seeds); the capsule backend's disagreement is printed, not asserted, and so is
// how often the triangle test's orientation predicates needed their exact stage. Then grazing
// contact built by hand: exact for rigid and skinned parts alike (mesh_backend.cpp: the trees'
// boxes are conservative, the exact test decides; docs/COLLISION_POLICY.md rule 7).
#include <algorithm>
#include <cstdio>

#include <tbb/task_arena.h>

#include "support.h"
#include "untangle/collision/backends.h"
#include "untangle/collision/posed_meshes.h"
#include "untangle/collision/triangle_test.h"
#include "untangle/core/humanoid.h"
#include "untangle/core/posed_geometry.h"
#include "untangle/io/gltf.h"

namespace untangle {
namespace {

constexpr int kPoses = 2000;

void crossValidate(const Character& c, const char* label, uint64_t seed, double skin = 0.0, double amplitude = 1.0) {
  CollisionOptions options;
  options.skin = skin;
  const auto setup = CollisionSetup::create(c, options);
  auto mesh = makeMeshBackend(setup), reference = makeReferenceBackend(setup), capsule = makeCapsuleBackend(setup);
  // Asked about two limbs per pose only, as the planner asks: a skinned part is skinned only when
  // its bounds meet another's, so this one holds vertices of many earlier poses.
  auto probe = makeMeshBackend(setup);
  Random pick(seed ^ 0x70726f6265ull);
  Random random(seed);
  std::vector<Mat4> world(static_cast<size_t>(c.skeleton.nodeCount()));
  std::vector<LimbPair> m, r, k;
  long long colliding = 0, falsePositive = 0, falseNegative = 0, pairs = 0;
  const long long exactBefore = exactOrientationCount();
  for (int i = 0; i < kPoses; ++i) {
    const Pose pose = randomPose(c, random, amplitude);
    computeWorld(c.skeleton, pose, world);
    for (auto* b : {mesh.get(), reference.get(), capsule.get()}) b->setPose(world, pose);
    mesh->collidingPairs(m);
    reference->collidingPairs(r);
    capsule->collidingPairs(k);
    ASSERT_EQ(m, r) << label << ": pose " << i;
    probe->setPose(world, pose);
    for (int asked = 0; asked < 2; ++asked) {
      const int limb = setup->limbs()[pick.next() % setup->limbs().size()];
      const bool any = std::any_of(r.begin(), r.end(), [&](const LimbPair& p) { return p.a == limb || p.b == limb; });
      ASSERT_EQ(probe->collides(limb), any) << label << ": pose " << i << " limb " << limb << ", asked alone";
    }
    colliding += !r.empty();
    for (const LimbPair& p : setup->checkedPairs()) {
      const bool inR = std::binary_search(r.begin(), r.end(), p), inK = std::binary_search(k.begin(), k.end(), p);
      falsePositive += inK && !inR;
      falseNegative += !inK && inR;
      ++pairs;
    }
    // collides(limb) agrees with the pair list, and so does collidesExcept(limb, others) on each
    // backend: false with every limb it collides with excepted, true with one of them not.
    if (i % 50 == 0)
      for (int limb : setup->limbs()) {
        const bool any = std::any_of(r.begin(), r.end(), [&](const LimbPair& p) { return p.a == limb || p.b == limb; });
        ASSERT_EQ(mesh->collides(limb), any) << label << ": pose " << i << " limb " << limb;
        for (auto [backend, found] : {std::pair{mesh.get(), &m}, {reference.get(), &r}, {capsule.get(), &k}}) {
          std::vector<int> others;
          for (const LimbPair& p : *found)
            if (p.a == limb || p.b == limb) others.push_back(p.a == limb ? p.b : p.a);
          ASSERT_FALSE(backend->collidesExcept(limb, others)) << label << " " << backend->name() << ": pose " << i << " limb " << limb;
          if (others.empty()) continue;
          others.pop_back();
          ASSERT_TRUE(backend->collidesExcept(limb, others)) << label << " " << backend->name() << ": pose " << i << " limb " << limb;
        }
      }
    // overlap(a, b): mesh and reference count the same intersecting triangle pairs; on every
    // backend it is positive exactly when the pair collides.
    if (i % 50 == 0)
      for (const LimbPair& p : setup->checkedPairs()) {
        const double counted = reference->overlap(p.a, p.b);
        ASSERT_EQ(mesh->overlap(p.a, p.b), counted) << label << ": pose " << i << " pair " << p.a << "-" << p.b;
        ASSERT_EQ(counted > 0.0, std::binary_search(r.begin(), r.end(), p)) << label << ": pose " << i;
        ASSERT_EQ(capsule->overlap(p.a, p.b) > 0.0, std::binary_search(k.begin(), k.end(), p)) << label << ": pose " << i;
      }
  }
  std::printf("%s: %d poses, %lld colliding; mesh = reference on all; capsule vs reference over %lld pair tests: "
              "%.2f%% false positives, %.2f%% false negatives\n",
              label, kPoses, colliding, pairs, 100.0 * static_cast<double>(falsePositive) / static_cast<double>(pairs),
              100.0 * static_cast<double>(falseNegative) / static_cast<double>(pairs));
  std::printf("%s: %lld exact triangle tests (mesh and reference), %lld orientations decided by the exact stage\n", label,
              mesh->stats().exactTests + reference->stats().exactTests, exactOrientationCount() - exactBefore);
  EXPECT_GT(colliding, kPoses / 20) << "the poses should exercise collisions";
  EXPECT_LT(colliding, kPoses) << "and free poses";
}

TEST(CrossValidation, RigidHumanoid) { crossValidate(makeHumanoid(16), "humanoid rigid 4k", 11); }
TEST(CrossValidation, SkinnedHumanoid) { crossValidate(makeSkinnedHumanoid(16), "humanoid skinned 4k", 12); }
TEST(CrossValidation, RigidHumanoidWithSkinOffset) { crossValidate(makeHumanoid(16), "humanoid rigid 4k, skin 5 mm", 13, 0.005); }

// The skinned humanoid with its weights scaled so that they sum to 0.9 or 1.1 (the mesh backend
// widens the box of a part's joints' images by that), or with a quarter of the vertices of two or
// more influences given a last weight of -0.05, the sum kept at 1 (no such box then: the part's
// vertices are skinned for its bounds).
Character withWeights(Character c, double scale, bool negative) {
  for (MeshInstance& m : c.meshes)
    for (size_t v = 0; v + 1 < m.influenceStart.size(); ++v) {
      const uint32_t first = m.influenceStart[v], last = m.influenceStart[v + 1] - 1;
      for (uint32_t i = first; i <= last; ++i) m.influenceWeight[i] = static_cast<float>(m.influenceWeight[i] * scale);
      if (negative && last > first && v % 4 == 0) m.influenceWeight[first] += m.influenceWeight[last] + 0.05f, m.influenceWeight[last] = -0.05f;
    }
  return c;
}
TEST(CrossValidation, SkinnedHumanoidWeightsSummingTo0_9) { crossValidate(withWeights(makeSkinnedHumanoid(16), 0.9, false), "humanoid skinned 4k, weights × 0.9", 14); }
TEST(CrossValidation, SkinnedHumanoidWeightsSummingTo1_1) { crossValidate(withWeights(makeSkinnedHumanoid(16), 1.1, false), "humanoid skinned 4k, weights × 1.1", 15); }
TEST(CrossValidation, SkinnedHumanoidWithNegativeWeights) {
  const Character c = withWeights(makeSkinnedHumanoid(16), 1.0, true);
  long long negative = 0;
  for (const MeshInstance& m : c.meshes) negative += std::count_if(m.influenceWeight.begin(), m.influenceWeight.end(), [](float w) { return w < 0.0f; });
  EXPECT_GT(negative, 0) << "some weights should be negative";
  std::printf("%lld negative weights\n", negative);
  crossValidate(c, "humanoid skinned 4k, negative weights", 16);
}

// Posing after the bind pose (as setup.cpp's rest-pose rule does, then any pose): every vertex is
// skinned again, asked for all at once or a few at a time.
TEST(CrossValidation, PosedMeshesPoseAfterTheBindPose) {
  const Character c = makeSkinnedHumanoid(16);
  const auto setup = CollisionSetup::create(c, {});
  Random random(17);
  std::vector<Mat4> world(static_cast<size_t>(c.skeleton.nodeCount()));
  for (const bool some : {false, true}) {
    PosedMeshes posed(*setup);
    posed.setBindPose();
    (void)posed.positions(0);
    for (int i = 0; i < 3; ++i) {
      const Pose pose = randomPose(c, random, 1.0);
      computeWorld(c.skeleton, pose, world);
      posed.setPose(world, &pose);
      const std::vector<Vec3> expected = posedPositions(c.meshes[0], world);
      std::vector<uint32_t> vertices;
      for (uint32_t v = static_cast<uint32_t>(i); v < expected.size(); v += 3) vertices.push_back(v);
      const auto got = some ? posed.positions(0, vertices) : posed.positions(0);
      for (const uint32_t v : vertices) ASSERT_EQ(got[v], expected[v]) << (some ? "some" : "all") << ", pose " << i << ", vertex " << v;
    }
  }
}

void crossValidateFile(const char* file, uint64_t seed, double skin = 0.0, double amplitude = 1.0) {
  auto asset = io::load(test::sharedDir() / "models" / file);
  ASSERT_TRUE(asset.ok()) << asset.error().message;
  crossValidate(asset->character, file, seed, skin, amplitude);
}
TEST(CrossValidation, CesiumMan) {
  UNTANGLE_REQUIRE_SHARED();
  crossValidateFile("CesiumMan/CesiumMan.glb", 21);
}
TEST(CrossValidation, CesiumManWithSkinOffset) {
  UNTANGLE_REQUIRE_SHARED();
  crossValidateFile("CesiumMan/CesiumMan.glb", 22, 0.01);
}
TEST(CrossValidation, RobotExpressive) {
  UNTANGLE_REQUIRE_SHARED();
  crossValidateFile("RobotExpressive/RobotExpressive.glb", 23, 0.0, 0.3);  // its fingers touch at larger turns
}
TEST(CrossValidation, Fox) {
  UNTANGLE_REQUIRE_SHARED();
  crossValidateFile("Fox/Fox.glb", 24);
}

// The rest-pose test of rule 5b runs its limb pairs on several threads: the setup is the same on
// one thread as on two, pair by pair and in the order of its checked pairs. RecursiveSkeletons:
// 84 skins of one mesh: 154,000 limb pairs reach the triangle test at rest, 98,000 of them touch.
TEST(CrossValidation, TheRestPoseTestGivesOneSetupOnAnyNumberOfThreads) {
  UNTANGLE_REQUIRE_SHARED();
  auto asset = io::load(test::sharedDir() / "models/RecursiveSkeletons/RecursiveSkeletons.glb");
  ASSERT_TRUE(asset.ok()) << asset.error().message;
  std::shared_ptr<const CollisionSetup> one, two;
  tbb::task_arena(1).execute([&] { one = CollisionSetup::create(asset->character, {}); });
  tbb::task_arena(2).execute([&] { two = CollisionSetup::create(asset->character, {}); });
  EXPECT_EQ(one->checkedPairs().size(), two->checkedPairs().size());
  EXPECT_TRUE(std::equal(one->checkedPairs().begin(), one->checkedPairs().end(), two->checkedPairs().begin(), two->checkedPairs().end()));
  size_t atRest = 0;
  const auto limbs = one->limbs();
  for (size_t i = 0; i < limbs.size(); ++i)
    for (size_t j = i + 1; j < limbs.size(); ++j) {
      const PairReason r = one->reason(limbs[i], limbs[j]);
      atRest += r == PairReason::RestPose;
      ASSERT_EQ(r, two->reason(limbs[i], limbs[j])) << limbs[i] << ", " << limbs[j];
    }
  EXPECT_GT(atRest, 1000u);
  EXPECT_GT(one->checkedPairs().size(), 1000u);
}

// Grazing contact between two limbs, one triangle each, 2^-53 to 2^-52 (1e-16 m) from touching:
// limb `a` holds A = (0, 0, 0), (1, 0, 0), (0, 1, 0); limb `b` holds `stored` (apart from A at
// rest) and is moved down by 1 − offset, so that its lowest point ends at z = offset. Rigid: one
// instance per limb. Skinned: one instance skinned to both limbs (identity inverse binds).
Character twoTriangles(const std::array<glm::vec3, 3>& stored, bool skinned) {
  Character c;
  std::vector<Node> nodes(3);
  nodes[0].name = "root", nodes[1].name = "a", nodes[1].parent = 0, nodes[2].name = "b", nodes[2].parent = 0;
  c.skeleton = Skeleton(nodes);
  c.limits.assign(3, JointLimits::free());
  const std::array<glm::vec3, 3> a = {glm::vec3(0, 0, 0), glm::vec3(1, 0, 0), glm::vec3(0, 1, 0)};
  if (skinned) {
    MeshInstance m;
    m.node = 0;
    m.mesh.positions = {a[0], a[1], a[2], stored[0], stored[1], stored[2]};
    m.mesh.indices = {0, 1, 2, 3, 4, 5};
    m.joints = {1, 2};
    m.inverseBind.assign(2, Mat4(1.0));
    m.influenceStart = {0, 1, 2, 3, 4, 5, 6};
    m.influenceJoint = {0, 0, 0, 1, 1, 1};
    m.influenceWeight.assign(6, 1.0f);
    assignSkinnedTriangles(m);
    c.meshes.push_back(std::move(m));
  } else {
    for (int node : {1, 2}) {
      MeshInstance m;
      m.node = node;
      m.mesh.positions = node == 1 ? std::vector<glm::vec3>(a.begin(), a.end()) : std::vector<glm::vec3>(stored.begin(), stored.end());
      m.mesh.indices = {0, 1, 2};
      m.triangleLimb = {node};
      c.meshes.push_back(std::move(m));
    }
  }
  return c;
}

// Rigid parts (a tree in the node's frame) and skinned parts (a tree in world space): the mesh
// backend reports exactly what the reference does, and that is the exact answer — no float test
// chooses its candidates. Axis-aligned, the offsets are 2^-53 and 2^-52 and touching is exact; turned by a generic
// rotation (the root's), coordinates carry full mantissas, touching is no longer representable,
// and the offsets are ±1e-12: far above double's rounding, far below float's.
TEST(CrossValidation, GrazingContactAtTheLimitOfDouble) {
  struct Case {
    const char* name;
    std::array<glm::vec3, 3> stored;  // lowest point at z = 1
  };
  const Case cases[] = {
      {"apex over A's interior", {glm::vec3(0.25f, 0.25f, 1), glm::vec3(0.3f, 0.2f, 2), glm::vec3(0.2f, 0.3f, 2)}},
      {"edge across A's edges", {glm::vec3(0.5f, -1, 1), glm::vec3(0.5f, 1, 1), glm::vec3(0.5f, 0, 2)}},
  };
  const std::vector<double> alignedOffsets = {0x1p-53, 0.0, -0x1p-52}, turnedOffsets = {1e-12, -1e-12};
  for (const Case& k : cases)
    for (const bool skinned : {false, true})
      for (const bool turned : {false, true}) {
      const Character c = twoTriangles(k.stored, skinned);
      const auto setup = CollisionSetup::create(c, {});
      ASSERT_EQ(setup->checkedPairs().size(), 1u) << "a and b are checked (apart at rest)";
      auto mesh = makeMeshBackend(setup), reference = makeReferenceBackend(setup);
      for (const double offset : turned ? turnedOffsets : alignedOffsets) {
        SCOPED_TRACE(testing::Message() << k.name << (skinned ? ", skinned" : ", rigid") << (turned ? ", turned" : "") << ", offset "
                                        << offset);
        Pose pose = Pose::rest(c.skeleton);
        if (turned) pose.rotations[0] = glm::normalize(Quat(0.9, 0.3, -0.2, 0.25));
        pose.translations[2] = Vec3(0, 0, -(1.0 - offset));
        std::vector<Mat4> world(3);
        computeWorld(c.skeleton, pose, world);
        std::vector<LimbPair> m, r;
        for (auto* b : {mesh.get(), reference.get()}) b->setPose(world, pose);
        mesh->collidingPairs(m);
        reference->collidingPairs(r);
        EXPECT_EQ(r.size(), offset <= 0.0 ? 1u : 0u) << "the exact answer";
        EXPECT_EQ(m, r);
      }
      }
}

// Far from the origin, where float's precision is about 2^-24·170 m ≈ 1e-5 m: B's edge just below
// A's edges (as above), the pair turned and moved up to 100 m away. Crossings 1e-3 m and 1e-7 m
// deep are always found, rigid or skinned (a ray-cast narrow phase in float missed 99 of the 500
// skinned poses 1e-7 m deep).
TEST(CrossValidation, GrazingContactFarFromTheOriginIsFound) {
  const std::array<glm::vec3, 3> edgeAcross = {glm::vec3(0.5f, -1, 1), glm::vec3(0.5f, 1, 1), glm::vec3(0.5f, 0, 2)};
  for (const bool skinned : {false, true}) {
    const Character c = twoTriangles(edgeAcross, skinned);
    const auto setup = CollisionSetup::create(c, {});
    auto mesh = makeMeshBackend(setup), reference = makeReferenceBackend(setup);
    for (const double depth : {1e-3, 1e-7}) {
      Random random(31);
      int missed = 0;
      for (int i = 0; i < 500; ++i) {
        Pose pose = Pose::rest(c.skeleton);
        pose.rotations[0] = glm::normalize(Quat(random.uniform(-1, 1), random.uniform(-1, 1), random.uniform(-1, 1), random.uniform(-1, 1)));
        pose.translations[0] = Vec3(random.uniform(-100, 100), random.uniform(-100, 100), random.uniform(-100, 100));
        pose.translations[2] = Vec3(0, 0, -(1.0 + depth));
        std::vector<Mat4> world(3);
        computeWorld(c.skeleton, pose, world);
        std::vector<LimbPair> m, r;
        for (auto* b : {mesh.get(), reference.get()}) b->setPose(world, pose);
        mesh->collidingPairs(m);
        reference->collidingPairs(r);
        ASSERT_EQ(r.size(), 1u) << "pose " << i;
        ASSERT_LE(m.size(), r.size()) << "pose " << i;
        missed += m.empty();
      }
      EXPECT_EQ(missed, 0) << (skinned ? "skinned" : "rigid") << ", " << depth << " m deep";
      std::printf("%s, %g m deep, up to 100 m from the origin: the mesh backend missed %d of 500\n", skinned ? "skinned" : "rigid", depth,
                  missed);
    }
  }
}

}  // namespace
}  // namespace untangle
