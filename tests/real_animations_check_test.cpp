// Every animation of every real model, with and without a skin offset: the mesh backend reports
// exactly the reference backend's colliding pairs at every sample (30 fps).
#include <cstdio>

#include "support.h"
#include "untangle/collision/backends.h"
#include "untangle/core/detect.h"
#include "untangle/io/gltf.h"

namespace untangle {
namespace {

void checkFile(const char* file) {
  auto asset = io::load(test::sharedDir() / "models" / file);
  ASSERT_TRUE(asset.ok()) << asset.error().message;
  const Character& c = asset->character;
  for (const double skinRel : {-1.0, 0.01}) {
    CollisionOptions options;
    options.skinRel = skinRel;
    const auto setup = CollisionSetup::create(c, options);
    auto mesh = makeMeshBackend(setup), reference = makeReferenceBackend(setup);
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
    }
  }
}

TEST(RealAnimations, CesiumMan) { UNTANGLE_REQUIRE_SHARED(); checkFile("CesiumMan/CesiumMan.glb"); }
TEST(RealAnimations, RiggedFigure) { UNTANGLE_REQUIRE_SHARED(); checkFile("RiggedFigure/RiggedFigure.glb"); }
TEST(RealAnimations, RobotExpressive) { UNTANGLE_REQUIRE_SHARED(); checkFile("RobotExpressive/RobotExpressive.glb"); }
TEST(RealAnimations, Fox) { UNTANGLE_REQUIRE_SHARED(); checkFile("Fox/Fox.glb"); }
TEST(RealAnimations, RiggedSimple) { UNTANGLE_REQUIRE_SHARED(); checkFile("RiggedSimple/RiggedSimple.glb"); }
TEST(RealAnimations, SimpleSkin) { UNTANGLE_REQUIRE_SHARED(); checkFile("SimpleSkin/SimpleSkin.gltf"); }
TEST(RealAnimations, RecursiveSkeletons) { UNTANGLE_REQUIRE_SHARED(); checkFile("RecursiveSkeletons/RecursiveSkeletons.glb"); }

}  // namespace
}  // namespace untangle
