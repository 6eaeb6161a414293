// `untangle solve` on every scenario of ../shared/scenarios: the written file, reloaded and checked
// with the reference backend at 4 substeps, has no collision; the animator's keys are unchanged
// bit for bit; sub-keyframes sit on frame times only; the same input gives the same bytes.
#include <cmath>
#include <set>

#include <nlohmann/json.hpp>

#include "support.h"
#include "untangle/io/gltf.h"

namespace untangle {
namespace {

using json = nlohmann::json;

TEST(SolveScenarios, EveryScenarioEndsFreeWithTheAnimatorsKeysKept) {
  UNTANGLE_REQUIRE_SHARED();
  test::TempDir dir;
  const auto scenarios = test::sharedDir() / "scenarios";
  const json expected = json::parse(test::readText(scenarios / "expected.json"))["scenarios"];
  for (const auto& [name, e] : expected.items()) {
    SCOPED_TRACE(name);
    const std::string in = (scenarios / (name + ".glb")).string(), out = (dir / (name + ".glb")).string();
    const std::string fps = e["fps"].dump();
    const auto solved = test::untangle("solve '" + in + "' -o '" + out + "' --fps " + fps + " --report '" + (dir / (name + ".json")).string() + "'");
    ASSERT_EQ(solved.exitCode, 0) << solved.out << solved.err;
    const auto check = test::untangle("check '" + out + "' --fps " + fps + " --substeps 4 --backend reference");
    EXPECT_EQ(check.exitCode, 0) << check.out;
    EXPECT_NE(check.out.find(" colliding_samples=0 collisions=0\n"), std::string::npos) << check.out;
    auto before = io::load(in), after = io::load(out);
    ASSERT_TRUE(before.ok() && after.ok());
    test::expectKeysKept(before->animations[0], after->animations[0], before->animations[0].startTime(), e["fps"].get<double>());
    const json report = json::parse(test::readText(dir / (name + ".json")));
    EXPECT_TRUE(report["collision_free"].get<bool>());
    EXPECT_GT(report["before"]["collisions"].get<int>(), 0);
    EXPECT_EQ(report["after"]["collisions"].get<int>(), 0);
    EXPECT_FALSE(report["subkeyframes"].empty());
    // Determinism: the same input and options give the same file.
    const std::string again = (dir / (name + "-again.glb")).string();
    ASSERT_EQ(test::untangle("solve '" + in + "' -o '" + again + "' --fps " + fps).exitCode, 0);
    EXPECT_EQ(test::readBytes(out), test::readBytes(again));
  }
}

}  // namespace
}  // namespace untangle
