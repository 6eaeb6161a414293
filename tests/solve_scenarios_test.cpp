// `untangle solve` on every scenario of ../shared/scenarios: the written file, reloaded and checked
// with the reference backend at 4 substeps, has no collision; the animator's keys are unchanged
// bit for bit; sub-keyframes sit on frame times only; the same input gives the same bytes.
#include <cmath>
#include <cstdio>
#include <set>

#include <nlohmann/json.hpp>

#include "support.h"
#include "untangle/core/motion_quality.h"
#include "untangle/io/gltf.h"

namespace untangle {
namespace {

using json = nlohmann::json;

TEST(SolveScenarios, EveryScenarioEndsFreeWithTheAnimatorsKeysKept) {
  UNTANGLE_REQUIRE_SHARED();
  test::TempDir dir;
  const auto scenarios = test::sharedDir() / "scenarios";
  const json expected = json::parse(test::readText(scenarios / "expected.json"))["scenarios"];
  ASSERT_EQ(expected.size(), 5u) << "README: the five shared scenarios";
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

// Issue 10's targets against the hand-made solutions (../shared/scenarios/solutions): over the
// five scenarios, untangle adds no more keys than the hand solutions do and its motion costs no more
// effort (motion_quality.h, as ../shared/tools/motion_quality.py measures it): 6 keys against 8 and
// 14.5k against 38.5k; on each, no more than 1.5x the hand solution's effort (at most 1.28x:
// figure_arms_fold_swap) and no larger mean deviation from the plain interpolation (since the
// simplification's pattern search over the sub-keyframes' poses, Planner::polish; before it
// cesium_arm_behind_back was 1.69x and 19.2 against 18.8 degrees, the lotus 1.50 against 1.04).
TEST(SolveScenarios, NoMoreKeysAndEffortThanTheHandSolutions) {
  UNTANGLE_REQUIRE_SHARED();
  test::TempDir dir;
  const auto scenarios = test::sharedDir() / "scenarios";
  const json expected = json::parse(test::readText(scenarios / "expected.json"))["scenarios"];
  int handKeys = 0, ourKeys = 0;
  double handEffort = 0.0, ourEffort = 0.0;
  for (const auto& [name, e] : expected.items()) {
    SCOPED_TRACE(name);
    const double fps = e["fps"].get<double>();
    const std::string in = (scenarios / (name + ".glb")).string(), out = (dir / (name + ".glb")).string();
    ASSERT_EQ(test::untangle("solve '" + in + "' -o '" + out + "' --fps " + e["fps"].dump()).exitCode, 0);
    auto plain = io::load(in), ours = io::load(out), hand = io::load(scenarios / "solutions" / (name + "_solution.glb"));
    ASSERT_TRUE(plain.ok() && ours.ok() && hand.ok());
    auto figures = [&](const io::Asset& a) { return motionFigures(a.character.skeleton, a.animations[0], fps, 4, &plain->animations[0]); };
    const MotionFigures p = figures(*plain), o = figures(*ours), h = figures(*hand);
    std::printf("%s: keys added %d (hand %d), effort %.0f (hand %.0f), mean deviation %.3f (hand %.3f)\n", name.c_str(), o.keys - p.keys,
                h.keys - p.keys, o.effort, h.effort, o.deviationMeanDeg, h.deviationMeanDeg);
    ourKeys += o.keys - p.keys, handKeys += h.keys - p.keys;
    ourEffort += o.effort, handEffort += h.effort;
    EXPECT_LE(o.effort, 1.5 * h.effort);
    EXPECT_LE(o.deviationMeanDeg, h.deviationMeanDeg);
  }
  EXPECT_EQ(handKeys, 8) << "../shared/scenarios/solutions/README.md";
  EXPECT_LE(ourKeys, handKeys);
  EXPECT_LE(ourEffort, handEffort);
}

// The README's figures, asserted: capsules fitted to each limb's surface (the median distance of
// its vertices from the capsule's core) with the rest-pose rule on their own shapes see
// 0.79-1.77x the mesh backend's collisions on the shared scenarios (issue 11's target: at most 2x;
// 0.57-2.01x measured from the axis line alone; before that, 11-44x, enclosing capsules
// overlapping at every joint), and of the five
// solutions found with the capsule backend, 4 are free when the mesh backend re-checks them at 4
// substeps (issue 11's target: at least 4 of 5; before: 0). A change fails here and must be carried
// to the README.
TEST(SolveScenarios, CapsuleSolutionsRecheckedWithTheMeshBackend) {
  UNTANGLE_REQUIRE_SHARED();
  test::TempDir dir;
  const auto scenarios = test::sharedDir() / "scenarios";
  const json expected = json::parse(test::readText(scenarios / "expected.json"))["scenarios"];
  auto collisions = [](const test::RunResult& r) {
    const size_t at = r.out.rfind(" collisions=");
    return at == std::string::npos ? -1LL : std::stoll(r.out.substr(at + 12));
  };
  int free = 0, total = 0;
  for (const auto& [name, e] : expected.items()) {
    SCOPED_TRACE(name);
    const std::string in = (scenarios / (name + ".glb")).string(), out = (dir / (name + ".glb")).string();
    const std::string at = " --fps " + e["fps"].dump() + " --substeps 4";
    const long long mesh = collisions(test::untangle("check '" + in + "'" + at)), capsule = collisions(test::untangle("check '" + in + "'" + at + " --backend capsule"));
    ASSERT_GT(mesh, 0);
    std::printf("%s: capsule %lld collisions, mesh %lld (%.2fx)\n", name.c_str(), capsule, mesh, static_cast<double>(capsule) / static_cast<double>(mesh));
    EXPECT_GE(static_cast<double>(capsule), 0.75 * static_cast<double>(mesh)) << "README: at least 0.79x";
    EXPECT_LE(static_cast<double>(capsule), 1.8 * static_cast<double>(mesh)) << "README: at most 1.77x";
    const auto solved = test::untangle("solve '" + in + "' -o '" + out + "' --fps " + e["fps"].dump() + " --backend capsule");
    ASSERT_TRUE(solved.exitCode == 0 || solved.exitCode == 1) << solved.out << solved.err;
    ASSERT_TRUE(std::filesystem::is_regular_file(out)) << "solve writes its output even when collisions remain";
    const auto check = test::untangle("check '" + out + "'" + at);
    ASSERT_TRUE(check.exitCode == 0 || check.exitCode == 1) << check.out << check.err;  // 2 would be an error, not a count
    free += check.exitCode == 0;
    ++total;
  }
  std::printf("capsule-backend solutions free when re-checked with the mesh backend: %d of %d\n", free, total);
  EXPECT_EQ(total, 5) << "README: the five shared scenarios";
  EXPECT_GE(free, 4) << "README: 4 of those five solutions are free when re-checked with the mesh backend";
}

// On a terminal, solve shows where the plan is on one line of stderr (a long clip plans for
// minutes) and takes it away before the summary; piped, as here, it prints nothing of it; the
// written file is the same either way. `script` gives the command a terminal.
TEST(SolveScenarios, OnATerminalSolveShowsWhereThePlanIs) {
  UNTANGLE_REQUIRE_SHARED();
  if (!test::haveScript()) GTEST_SKIP() << "script (util-linux) is not installed";
  test::TempDir dir;
  const std::string in = (test::sharedDir() / "scenarios/robot_haymaker.glb").string();
  const auto piped = test::untangle("solve '" + in + "' -o '" + (dir / "piped.glb").string() + "'");
  ASSERT_EQ(piped.exitCode, 0) << piped.err;
  EXPECT_EQ(piped.err.find("solving"), std::string::npos) << piped.err;
  const std::string cli = "'" + test::cliPath().string() + "' ";
  std::string typescript;
  ASSERT_EQ(test::onTerminal(cli + "solve '" + in + "' -o '" + (dir / "terminal.glb").string() + "'", 80, typescript), 0);
  EXPECT_NE(typescript.find("\r\033[Ksolving robot_haymaker: 0 sub-keyframes, 121 of 121 collisions left"), std::string::npos) << typescript;
  EXPECT_NE(typescript.find("\r\033[K" + in + ": "), std::string::npos) << "the line is cleared before the summary";
  EXPECT_EQ(test::readBytes(dir / "piped.glb"), test::readBytes(dir / "terminal.glb"));
  // A batch (a folder out) shows the same after the file and clip in its progress bar.
  std::filesystem::create_directory(dir / "batch");
  std::string bar;
  ASSERT_EQ(test::onTerminal(cli + "solve '" + in + "' --all -o '" + (dir / "batch").string() + "'", 120, bar), 0);
  EXPECT_NE(bar.find("] 0/1 robot_haymaker.glb robot_haymaker: 0 sub-keyframes, 121 of 121 collisions left"), std::string::npos) << bar;

  // On a narrow terminal, with a long clip name of two-byte characters and of wide (two-column)
  // ones, every redraw still fits one row (else the rows of each redraw pile up above the summary),
  // cut between characters.
  auto parts = test::splitGlb(test::readBytes(in));
  json j = json::parse(parts.json);
  std::string name;
  for (int k = 0; k < 20; ++k) name += "\xE6\x97\xA5";  // 日, two columns
  for (int k = 0; k < 40; ++k) name += "\xC3\xA9";  // é
  j["animations"][0]["name"] = name;
  test::writeBytes(dir / "long-name.glb", test::joinGlb(j.dump(), parts.bin));
  std::string shown;
  ASSERT_EQ(test::onTerminal(cli + "solve '" + (dir / "long-name.glb").string() + "' -o '" + (dir / "long-name-out.glb").string() + "' > /dev/null", 30, shown), 0);
  size_t lines = 0;
  for (size_t at = shown.find("\r\033[K"); at != std::string::npos; at = shown.find("\r\033[K", at + 1)) {
    const size_t begin = at + 4, end = std::min(shown.find('\r', begin), shown.size());
    const std::string line = shown.substr(begin, end - begin);
    if (line.rfind("solving ", 0) != 0) continue;
    ++lines;
    size_t columns = 0;
    for (const unsigned char c : line) columns += c == 0xE6 ? 2 : (c & 0xC0) != 0x80;
    EXPECT_LE(columns, 29u) << line;
    EXPECT_NE(static_cast<unsigned char>(line.back()) & 0xE0, 0xC0u) << "a character cut in half: " << line;
  }
  EXPECT_GT(lines, 0u) << shown;
}

}  // namespace
}  // namespace untangle
