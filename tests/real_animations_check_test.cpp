// Every animation of every real model, with and without a skin offset: the mesh backend reports
// exactly the reference backend's colliding pairs at every sample (30 fps), and each clip has the
// collision count measured for it (so the clips known to collide do collide: RobotExpressive in 9
// of its 14 clips, the Fox in 3 of 3, CesiumMan's walk without a skin offset).
#include <cstdio>

#include "support.h"
#include "untangle/collision/backends.h"
#include "untangle/core/detect.h"
#include "untangle/io/gltf.h"

namespace untangle {
namespace {

// `expected[v][k]`: collisions of animation k without a skin offset (v = 0) and at 1 % (v = 1).
void checkFile(const char* file, const std::vector<std::vector<long long>>& expected) {
  auto asset = io::load(test::sharedDir() / "models" / file);
  ASSERT_TRUE(asset.ok()) << asset.error().message;
  const Character& c = asset->character;
  for (size_t v = 0; v < 2; ++v) {
    const double skinRel = v == 0 ? -1.0 : 0.01;
    CollisionOptions options;
    options.skinRel = skinRel;
    const auto setup = CollisionSetup::create(c, options);
    auto mesh = makeMeshBackend(setup), reference = makeReferenceBackend(setup);
    ASSERT_EQ(expected[v].size(), asset->animations.size()) << file;
    for (size_t k = 0; k < asset->animations.size(); ++k) {
      const Clip& clip = asset->animations[k];
      long long collisions = 0;
      const auto times = sampleTimes(clip.startTime(), clip.endTime(), 30.0);
      const SampleDetection a = detectSamples(c, &clip, times, *mesh), b = detectSamples(c, &clip, times, *reference);
      ASSERT_EQ(a.fault, "") << file << " animation " << k;
      ASSERT_EQ(b.fault, "") << file << " animation " << k;
      ASSERT_EQ(a.perSample.size(), times.size());
      for (size_t i = 0; i < times.size(); ++i) {
        ASSERT_EQ(a.perSample[i], b.perSample[i]) << file << " animation " << k << " t=" << times[i] << " skin-rel " << skinRel;
        collisions += static_cast<long long>(a.perSample[i].size());
      }
      std::printf("%s animation %zu '%s', skin %.4f m: samples=%zu collisions=%lld\n", file, k, clip.name.c_str(), setup->skin(),
                  times.size(), collisions);
      EXPECT_EQ(collisions, expected[v][k]) << file << " animation " << k << " '" << clip.name << "' skin-rel " << skinRel;
    }
  }
}

TEST(RealAnimations, CesiumMan) { UNTANGLE_REQUIRE_SHARED(); checkFile("CesiumMan/CesiumMan.glb", {{170}, {0}}); }
TEST(RealAnimations, RiggedFigure) { UNTANGLE_REQUIRE_SHARED(); checkFile("RiggedFigure/RiggedFigure.glb", {{0}, {2}}); }
TEST(RealAnimations, RobotExpressive) {
  UNTANGLE_REQUIRE_SHARED();
  // Dance, Death, Idle, Jump, No, Punch, Running, Sitting, Standing, ThumbsUp, Walking, WalkJump, Wave, Yes
  checkFile("RobotExpressive/RobotExpressive.glb", {{124, 0, 0, 1, 0, 5, 27, 5, 3, 24, 11, 36, 0, 0},
                                                    {45, 0, 0, 0, 0, 4, 13, 0, 0, 0, 2, 18, 0, 0}});
}
TEST(RealAnimations, Fox) { UNTANGLE_REQUIRE_SHARED(); checkFile("Fox/Fox.glb", {{10, 61, 160}, {13, 45, 105}}); }
TEST(RealAnimations, RiggedSimple) { UNTANGLE_REQUIRE_SHARED(); checkFile("RiggedSimple/RiggedSimple.glb", {{0}, {0}}); }
TEST(RealAnimations, SimpleSkin) { UNTANGLE_REQUIRE_SHARED(); checkFile("SimpleSkin/SimpleSkin.gltf", {{0}, {0}}); }
TEST(RealAnimations, RecursiveSkeletons) {
  UNTANGLE_REQUIRE_SHARED();
  checkFile("RecursiveSkeletons/RecursiveSkeletons.glb", {{4536}, {40}});
}

}  // namespace
}  // namespace untangle
