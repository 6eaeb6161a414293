// `untangle solve` on every scenario of ../shared/scenarios: the written file, reloaded and checked
// with the reference backend at 4 substeps, has no collision; the animator's keys are unchanged
// bit for bit; sub-keyframes sit on frame times only; the same input gives the same bytes.
#include <cmath>
#include <cstdio>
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
    // Determinism: the same input and options give the same file, and the same report but for
    // its timings (and the output name it records).
    const std::string again = (dir / (name + "-again.glb")).string();
    const std::string againReport = (dir / (name + "-again.json")).string();
    ASSERT_EQ(test::untangle("solve '" + in + "' -o '" + again + "' --fps " + fps + " --report '" + againReport + "'").exitCode, 0);
    EXPECT_EQ(test::readBytes(out), test::readBytes(again));
    json first = report, second = json::parse(test::readText(againReport));
    for (json* r : {&first, &second}) r->erase("timings"), r->erase("output");
    EXPECT_EQ(first, second);
  }
}

// Not asserted, measured: how many solutions found with the capsule backend stay free when the
// mesh backend re-checks them (README: none; the enclosing capsules of skinned limbs overlap at
// the animator's own key poses, so the capsule planner finds no free frame).
TEST(SolveScenarios, CapsuleSolutionsRecheckedWithTheMeshBackend) {
  UNTANGLE_REQUIRE_SHARED();
  test::TempDir dir;
  const auto scenarios = test::sharedDir() / "scenarios";
  const json expected = json::parse(test::readText(scenarios / "expected.json"))["scenarios"];
  int free = 0, total = 0;
  for (const auto& [name, e] : expected.items()) {
    const std::string in = (scenarios / (name + ".glb")).string(), out = (dir / (name + ".glb")).string();
    const auto solved = test::untangle("solve '" + in + "' -o '" + out + "' --fps " + e["fps"].dump() + " --backend capsule");
    ASSERT_NE(solved.exitCode, 2) << solved.err;
    const auto check = test::untangle("check '" + out + "' --fps " + e["fps"].dump() + " --substeps 4");
    free += check.exitCode == 0;
    ++total;
  }
  std::printf("capsule-backend solutions free when re-checked with the mesh backend: %d of %d\n", free, total);
}

}  // namespace
}  // namespace untangle
