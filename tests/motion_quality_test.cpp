// core/motion_quality.h measures motion as ../shared/tools/motion_quality.py does: on the shared
// scenarios and their hand solutions, and on baked clips, the figures agree within 1 %.
#include <cmath>
#include <cstdio>

#include <nlohmann/json.hpp>

#include "support.h"
#include "untangle/core/motion_quality.h"
#include "untangle/io/gltf.h"

namespace untangle {
namespace {

namespace fs = std::filesystem;

struct ToolFigures {
  int keys = -1;
  double accel = 0, peak = 0, devMax = 0, devMean = 0;
};

// The tool's last line for `file` (and `plain`), or nothing when it cannot run here.
std::optional<ToolFigures> tool(const fs::path& file, double fps, const fs::path& plain = {}) {
  std::string command = "/usr/bin/python3 '" + (test::sharedDir() / "tools" / "motion_quality.py").string() + "' '" + file.string() +
                        "' --fps " + std::to_string(fps);
  if (!plain.empty()) command += " --plain '" + plain.string() + "'";
  const test::RunResult r = test::run(command);
  ToolFigures f;
  const size_t at = r.out.rfind("keys=");
  if (r.exitCode != 0 || at == std::string::npos) return std::nullopt;
  std::sscanf(r.out.c_str() + at, "keys=%d accel=%lf peak_accel=%lf deviation_max=%lf deviation_mean=%lf", &f.keys, &f.accel, &f.peak,
              &f.devMax, &f.devMean);
  return f;
}

void expectWithin1Percent(double ours, double theirs, const char* what) {
  EXPECT_NEAR(ours, theirs, 0.01 * std::abs(theirs) + 0.005) << what;  // the tool prints 4 significant digits
}

void compare(const fs::path& file, double fps, const fs::path& plain = {}) {
  SCOPED_TRACE(file.string());
  const auto expected = tool(file, fps, plain);
  if (!expected) GTEST_SKIP() << "motion_quality.py does not run here (it needs /usr/bin/python3 with python3-numpy)";
  auto asset = io::load(file);
  ASSERT_TRUE(asset.ok()) << asset.error().message;
  std::optional<io::Asset> reference;
  if (!plain.empty()) {
    auto loaded = io::load(plain);
    ASSERT_TRUE(loaded.ok()) << loaded.error().message;
    reference = std::move(*loaded);
  }
  const MotionFigures f = motionFigures(asset->character.skeleton, asset->animations[0], fps, 4,
                                        reference ? &reference->animations[0] : nullptr);
  EXPECT_EQ(f.keys, expected->keys);
  expectWithin1Percent(f.effort, expected->accel, "effort");
  expectWithin1Percent(f.peakAccel, expected->peak, "peak acceleration");
  if (!plain.empty()) {
    expectWithin1Percent(f.deviationMaxDeg, expected->devMax, "deviation max");
    expectWithin1Percent(f.deviationMeanDeg, expected->devMean, "deviation mean");
  }
}

TEST(MotionQuality, HandSolutionsAgainstTheirScenarios) {
  UNTANGLE_REQUIRE_SHARED();
  const fs::path dir = test::sharedDir() / "scenarios";
  for (const auto& [name, fps] : std::vector<std::pair<std::string, double>>{
           {"cesium_arm_behind_back", 24}, {"cesium_lotus", 8}, {"figure_arms_fold_swap", 30}, {"robot_haymaker", 30}, {"figure_ankle_cross", 24}})
    compare(dir / "solutions" / (name + "_solution.glb"), fps, dir / (name + ".glb"));
}

TEST(MotionQuality, BakedClips) {
  UNTANGLE_REQUIRE_SHARED();
  compare(test::sharedDir() / "models" / "CesiumMan" / "CesiumMan.glb", 30);
  compare(test::sharedDir() / "models" / "Fox" / "Fox.glb", 30);
}

// `solve --report` gives the figures of the solution the tool gives (and its summary a line of
// them), on every shared scenario; and against the hand solutions (issue 10): every scenario
// solved and the total effort within the hand solutions' total (38.5k; per scenario, and the keys,
// are not yet: bench/README.md).
TEST(MotionQuality, SolveReportsTheToolsFigures) {
  UNTANGLE_REQUIRE_SHARED();
  test::TempDir dir;
  double effort = 0.0, handEffort = 0.0;
  const fs::path scenarios = test::sharedDir() / "scenarios";
  for (const auto& [name, fps] : std::vector<std::pair<std::string, double>>{
           {"cesium_arm_behind_back", 24}, {"cesium_lotus", 8}, {"figure_arms_fold_swap", 30}, {"robot_haymaker", 30}, {"figure_ankle_cross", 24}}) {
    SCOPED_TRACE(name);
    const fs::path in = scenarios / (name + ".glb"), out = dir / (name + ".glb"), report = dir / (name + ".json");
    const test::RunResult r = test::untangle("solve '" + in.string() + "' -o '" + out.string() + "' --fps " + std::to_string(fps) +
                                             " --report '" + report.string() + "'");
    ASSERT_EQ(r.exitCode, 0) << r.out << r.err;
    EXPECT_NE(r.out.find("  motion: effort "), std::string::npos) << r.out;
    const auto expected = tool(out, fps, in);
    if (!expected) GTEST_SKIP() << "motion_quality.py does not run here (it needs /usr/bin/python3 with python3-numpy)";
    const nlohmann::json motion = nlohmann::json::parse(test::readText(report))["motion"];
    EXPECT_EQ(motion["after"]["keys"].get<int>(), expected->keys);
    expectWithin1Percent(motion["after"]["effort"].get<double>(), expected->accel, "effort");
    expectWithin1Percent(motion["after"]["peak_accel"].get<double>(), expected->peak, "peak acceleration");
    expectWithin1Percent(motion["deviation_max_deg"].get<double>(), expected->devMax, "deviation max");
    expectWithin1Percent(motion["deviation_mean_deg"].get<double>(), expected->devMean, "deviation mean");
    EXPECT_TRUE(nlohmann::json::parse(test::readText(report))["collision_free"].get<bool>());
    const auto hand = tool(scenarios / "solutions" / (name + "_solution.glb"), fps, in);
    ASSERT_TRUE(hand.has_value());
    std::printf("%s: %zu sub-keys, effort %.0f (hand %.0f), mean deviation %.2f (hand %.2f)\n", name.c_str(),
                motion["subkeys"].get<size_t>(), expected->accel, hand->accel, expected->devMean, hand->devMean);
    effort += expected->accel;
    handEffort += hand->accel;
  }
  EXPECT_LE(effort, handEffort);
}

}  // namespace
}  // namespace untangle
