// The humanoid's scenarios through `untangle demo`: every key pose free, the plain interpolation
// colliding, the solved files free at every sample with 4 substeps (re-checked with the reference
// backend on the reloaded file), the animator's keys kept, sub-keyframes on frames; the one that
// has no frame to use ends with exit 1 and a report that says where.
#include <nlohmann/json.hpp>

#include "support.h"
#include "untangle/core/humanoid.h"
#include "untangle/core/humanoid_scenarios.h"
#include "untangle/io/gltf.h"

namespace untangle {
namespace {

using json = nlohmann::json;

TEST(HumanoidScenarios, DemoSolvesThemAndReportsTheOneThatNeedsAKey) {
  test::TempDir dir;
  const auto demo = test::untangle("demo --out '" + dir.path().string() + "'");
  ASSERT_EQ(demo.exitCode, 0) << demo.out << demo.err;
  const std::string scenes = (dir / "humanoid-scenarios.glb").string();
  auto plain = io::load(scenes);
  ASSERT_TRUE(plain.ok());
  ASSERT_GE(humanoidScenarios().size(), 5u);
  for (size_t i = 0; i < humanoidScenarios().size(); ++i) {
    const HumanoidScenario& s = humanoidScenarios()[i];
    SCOPED_TRACE(s.name);
    const std::string fps = std::to_string(s.fps);
    for (const ScenarioKey& key : s.keys) {
      const std::string t = std::to_string(key.time);
      const auto r = test::untangle("check '" + scenes + "' --animation " + s.name + " --from " + t + " --to " + t);
      EXPECT_EQ(r.exitCode, 0) << "key at " << t << ":\n" << r.out;
    }
    EXPECT_EQ(test::untangle("check '" + scenes + "' --animation " + s.name + " --fps " + fps + " --substeps 4").exitCode, 1)
        << "the plain interpolation should collide";
    const std::string solved = (dir / (s.name + ".glb")).string();
    const auto after = test::untangle("check '" + solved + "' --animation " + s.name + " --fps " + fps + " --substeps 4 --backend reference");
    const json report = json::parse(test::readText(dir / (s.name + ".json")));
    if (s.solvable) {
      EXPECT_EQ(after.exitCode, 0) << after.out;
      EXPECT_TRUE(report["collision_free"].get<bool>());
    } else {
      EXPECT_EQ(after.exitCode, 1);
      EXPECT_FALSE(report["collision_free"].get<bool>());
      EXPECT_FALSE(report["after"]["periods"].empty());  // where the key is needed
      EXPECT_FALSE(report["after"]["colliding"][0]["pairs"][0]["members"].empty());
    }
    auto written = io::load(solved);
    ASSERT_TRUE(written.ok());
    test::expectKeysKept(plain->animations[i], written->animations[i], plain->animations[i].startTime(), s.fps);
  }
}

}  // namespace
}  // namespace untangle
