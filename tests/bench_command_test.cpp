// `untangle bench` through the real command line: a row per backend with the figures a user
// compares, the mesh backend agreeing with the reference on every pose, subdivision multiplying
// the triangles by four, the JSON report, the clip's own samples, and bad options refused.
#include <nlohmann/json.hpp>

#include "support.h"

namespace untangle {
namespace {

using json = nlohmann::json;
std::string q(const std::filesystem::path& p) { return "'" + p.string() + "'"; }
std::filesystem::path humanoid() { return test::sourceDir() / "models" / "humanoid.glb"; }

TEST(BenchCommand, EveryBackendTimedAndTheMeshAgreesWithTheReference) {
  test::TempDir dir;
  const test::RunResult r = test::untangle("bench " + q(humanoid()) + " --poses 8 --min-time 0 -o " + q(dir / "b.json"));
  ASSERT_EQ(r.exitCode, 0) << r.out << r.err;
  EXPECT_NE(r.out.find("8 random poses"), std::string::npos) << r.out;
  const json j = json::parse(test::readText(dir / "b.json"));
  EXPECT_EQ(j["poses"], 8);
  EXPECT_EQ(j["limbs"], 19);
  ASSERT_EQ(j["backends"].size(), 3u);
  for (const json& b : j["backends"]) {
    SCOPED_TRACE(b["backend"].get<std::string>());
    EXPECT_GT(b["query_us"].get<double>(), 0.0);
    EXPECT_GE(b["query_us"].get<double>(), b["update_us"].get<double>());
    EXPECT_GE(b["queries_timed"].get<long long>(), 8);
    if (b["backend"] != "capsule") {
      EXPECT_EQ(b["agrees_with_reference"], 8);
    }
  }
  EXPECT_EQ(j["backends"][0]["colliding_poses"], j["backends"][2]["colliding_poses"]);
  EXPECT_GT(j["peak_memory_mb"].get<double>(), 0.0);
  // The same seed, the same poses: the same answers.
  const test::RunResult again = test::untangle("bench " + q(humanoid()) + " --poses 8 --min-time 0 -o " + q(dir / "c.json"));
  ASSERT_EQ(again.exitCode, 0);
  EXPECT_EQ(json::parse(test::readText(dir / "c.json"))["backends"][0]["colliding_poses"], j["backends"][0]["colliding_poses"]);
}

TEST(BenchCommand, SubdivisionQuadruplesTheTrianglesAndAClipGivesItsSamples) {
  test::TempDir dir;
  const test::RunResult plain = test::untangle("bench " + q(humanoid()) + " --backend mesh --poses 2 --min-time 0 -o " + q(dir / "a.json"));
  const test::RunResult finer = test::untangle("bench " + q(humanoid()) + " --backend mesh --poses 2 --min-time 0 --subdivide 1 -o " + q(dir / "b.json"));
  ASSERT_EQ(plain.exitCode, 0) << plain.err;
  ASSERT_EQ(finer.exitCode, 0) << finer.err;
  const long long t0 = json::parse(test::readText(dir / "a.json"))["triangles"], t1 = json::parse(test::readText(dir / "b.json"))["triangles"];
  EXPECT_EQ(t1, 4 * t0);
  const json b = json::parse(test::readText(dir / "b.json"));
  EXPECT_TRUE(b["backends"][0]["agrees_with_reference"].is_null());  // no reference run
  const std::filesystem::path scenarios = test::sourceDir() / "models" / "humanoid-scenarios.glb";
  const test::RunResult clip = test::untangle("bench " + q(scenarios) + " --animation lotus --fps 10 --substeps 2 --backend mesh,reference --min-time 0 -o " + q(dir / "c.json"));
  ASSERT_EQ(clip.exitCode, 0) << clip.err;
  const json c = json::parse(test::readText(dir / "c.json"));
  EXPECT_NE(c["pose_source"].get<std::string>().find("animation 'lotus' at 10 fps x 2"), std::string::npos);
  const test::RunResult check = test::untangle("check " + q(scenarios) + " --animation lotus --fps 10 --substeps 2");
  EXPECT_NE(check.out.find("colliding_samples=" + std::to_string(c["backends"][0]["colliding_poses"].get<int>()) + " "), std::string::npos)
      << check.out;
}

TEST(BenchCommand, BadOptionsAreRefusedBeforeAnyWork) {
  test::TempDir dir;
  const test::RunResult unknown = test::untangle("bench " + q(humanoid()) + " --backend mesh,octree");
  EXPECT_EQ(unknown.exitCode, 2);
  EXPECT_NE(unknown.err.find("octree"), std::string::npos) << unknown.err;
  const test::RunResult huge = test::untangle("bench " + q(humanoid()) + " --subdivide 6");
  EXPECT_EQ(huge.exitCode, 2);
  EXPECT_NE(huge.err.find("--subdivide 6 would make"), std::string::npos) << huge.err;
  const test::RunResult missing = test::untangle("bench " + q(dir / "none.glb"));
  EXPECT_EQ(missing.exitCode, 2);
  const test::RunResult over = test::untangle("bench " + q(humanoid()) + " --poses 1 --min-time 0 -o " + q(humanoid()));
  EXPECT_EQ(over.exitCode, 2) << "the report replaced the input";
}

// Nor a buffer the input references (a .gltf's external .bin).
TEST(BenchCommand, TheFiguresNeverReplaceAFileTheInputReferences) {
  UNTANGLE_REQUIRE_SHARED();
  test::TempDir dir;
  std::filesystem::copy(test::sharedDir() / "models" / "SimpleSkin", dir / "skin", std::filesystem::copy_options::recursive);
  const std::filesystem::path bin = dir / "skin" / "skinGeometry.bin";
  const std::vector<uint8_t> original = test::readBytes(bin);
  const test::RunResult r = test::untangle("bench " + q(dir / "skin" / "SimpleSkin.gltf") + " --poses 1 --min-time 0 -o " + q(bin));
  EXPECT_EQ(r.exitCode, 2) << r.out << r.err;
  EXPECT_NE(r.err.find("skinGeometry.bin: is the same file as"), std::string::npos) << r.err;
  EXPECT_EQ(test::readBytes(bin), original);
}

}  // namespace
}  // namespace untangle
