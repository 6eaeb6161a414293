// Repair (core/repair.h) on the published clips of ../shared/models, with each model's learned
// pair policy: every clip's collisions go down, the clips listed below end free at every sample
// with 4 substeps (re-checked with the reference backend), the change stays small and smooth, keys
// outside the windows stay bit for bit, and the result is deterministic.
#include <map>

#include <nlohmann/json.hpp>

#include "learned_policy.h"
#include "support.h"
#include "untangle/collision/backends.h"
#include "untangle/collision/policy.h"
#include "untangle/core/detect.h"
#include "untangle/core/motion_quality.h"
#include "untangle/core/repair.h"
#include "untangle/io/gltf.h"

namespace untangle {
namespace {

// Whether t lies in one of r's windows (on a looping clip a window may reach past an end and
// continue at the other).
bool inAnyWindow(const RepairResult& r, double t) {
  auto inside = [&](const RepairWindow& w, double at) { return at > w.from - 1e-6 && at < w.to + 1e-6; };
  return std::any_of(r.windows.begin(), r.windows.end(), [&](const RepairWindow& w) {
    return inside(w, t) || (w.loop > 0.0 && (inside(w, t + w.loop) || inside(w, t - w.loop)));
  });
}

// Keys of `after` outside every window are those of `before`, bit for bit, and none was added there.
void expectKeysOutsideWindowsKept(const Clip& before, const RepairResult& r) {
  for (const Track& after : r.clip.tracks) {
    const int index = before.findTrack(after.node, after.path);
    if (index < 0) continue;
    const Track& original = before.tracks[static_cast<size_t>(index)];
    for (size_t k = 0; k < after.times.size(); ++k) {
      const double t = after.times[k];
      if (inAnyWindow(r, t)) continue;
      const auto at = std::find(original.times.begin(), original.times.end(), t);
      ASSERT_NE(at, original.times.end()) << "a key added outside the windows at t=" << t;
      const size_t j = static_cast<size_t>(at - original.times.begin());
      for (size_t c = 0; c < static_cast<size_t>(after.components); ++c)
        ASSERT_EQ(after.values[k * static_cast<size_t>(after.components) + c], original.values[j * static_cast<size_t>(original.components) + c]);
    }
  }
}

// The largest angle (radians) between a rotation track's first and last pose.
double seam(const Character& c, const Clip& clip) {
  Pose first, last;
  samplePose(clip, c.skeleton, clip.startTime(), first);
  samplePose(clip, c.skeleton, clip.endTime(), last);
  double worst = 0.0;
  for (const Track& t : clip.tracks)
    if (t.path == TrackPath::Rotation)
      worst = std::max(worst, angleBetween(first.rotations[static_cast<size_t>(t.node)], last.rotations[static_cast<size_t>(t.node)]));
  return worst;
}

Pose samplePoseAt(const Character& c, const Clip& clip, double t) {
  Pose p;
  samplePose(clip, c.skeleton, t, p);
  return p;
}

// A clip that loops (every rotation the same at its ends: a walk cycle) still loops when repaired.
void expectLoopKept(const Character& c, const Clip& before, const Clip& after) {
  if (seam(c, before) > 1e-5) return;
  EXPECT_LE(seam(c, after), 1e-5) << "the repair broke the loop (degrees: " << degrees(seam(c, after)) << ")";
}

// `freeAfter`: the clips (by index) that end free within issue 13's targets (mean deviation <= 2°,
// max <= 20°); `freeOverMean`: free and within 20°, but above the 2° mean; every other colliding
// clip must improve, to at most `atMost` collisions where it lists the clip.
void repairModel(const char* file, const std::vector<int>& freeAfter, const std::vector<int>& freeOverMean = {},
                 const std::map<int, long long>& atMost = {}) {
  auto asset = io::load(test::sharedDir() / "models" / file);
  ASSERT_TRUE(asset.ok()) << asset.error().message;
  const Character& c = asset->character;
  const CollisionOptions options = test::learnedPolicyOptions(c, asset->animations);
  const auto setup = CollisionSetup::create(c, options);
  auto mesh = makeMeshBackend(setup), reference = makeReferenceBackend(setup);
  for (size_t k = 0; k < asset->animations.size(); ++k) {
    const Clip& clip = asset->animations[k];
    SCOPED_TRACE(std::string(file) + " animation " + std::to_string(k) + " '" + clip.name + "'");
    const RepairResult r = repair(c, clip, *mesh, RepairOptions{});
    ASSERT_EQ(r.fault, "");
    const long long before = collisionCount(r.before), after = collisionCount(r.after);
    auto listed = [&](const std::vector<int>& clips) { return std::find(clips.begin(), clips.end(), static_cast<int>(k)) != clips.end(); };
    const bool expectFree = listed(freeAfter) || listed(freeOverMean);
    const MotionFigures f0 = motionFigures(c.skeleton, clip, 30, 4), f1 = motionFigures(c.skeleton, r.clip, 30, 4, &clip);
    std::printf("%s %zu '%s': %lld -> %lld collisions, %zu windows, deviation max %.1f mean %.2f deg, peak accel %.0f -> %.0f\n", file, k,
                clip.name.c_str(), before, after, r.windows.size(), f1.deviationMaxDeg, f1.deviationMeanDeg, f0.peakAccel, f1.peakAccel);
    if (before == 0) {
      EXPECT_TRUE(r.windows.empty());
      continue;
    }
    if (expectFree) {
      EXPECT_EQ(after, 0);
      EXPECT_EQ(collisionCount(detectSamples(c, &r.clip, r.times, *reference).perSample), 0) << "the reference backend disagrees";
      if (!listed(freeOverMean)) {
        EXPECT_LE(f1.deviationMeanDeg, 2.0);
      }
      EXPECT_TRUE(r.unfreed.empty());
    } else {
      EXPECT_LT(after, before);
      if (const auto bound = atMost.find(static_cast<int>(k)); bound != atMost.end()) {
        EXPECT_LE(after, bound->second);
      }
      // What is left is diagnosed, and the diagnosis holds: at the period's middle frame, the
      // bound it names is the smallest of its list whose search frees the pair there (the one
      // before it does not), and the pose found turns no joint further than it.
      EXPECT_FALSE(r.unfreed.empty());
      for (const RepairResult::Unfreed& u : r.unfreed) {
        EXPECT_GE(u.frameTime, u.periodFrom - 1.0 / 30);
        EXPECT_LE(u.frameTime, u.periodTo + 1.0 / 30);
        if (u.freedWithinDeg == 0.0) continue;
        auto search = [&](double deg, Pose& pose) {
          PlannerOptions p = RepairOptions{}.planner;
          p.maxFreeTurn = radians(deg);
          p.coneRings = RepairOptions{}.coneRings;
          FrameCorrector corrector(c, *mesh, p);
          Correction correction;
          return corrector.correct(r.clip, u.frameTime, u.pair, pose, correction, {.turnReference = &clip, .tolerated = {}, .asLayer = true});
        };
        const std::vector<double> bounds = {20.0, 25.0, 30.0, 45.0, 60.0, 90.0};
        const auto at = std::find(bounds.begin(), bounds.end(), u.freedWithinDeg);
        ASSERT_NE(at, bounds.end()) << u.freedWithinDeg;
        Pose pose, nearer;
        ASSERT_TRUE(search(u.freedWithinDeg, pose));
        if (at != bounds.begin()) {
          EXPECT_FALSE(search(*(at - 1) - 0.001, nearer)) << "a smaller bound frees it too";
        }
        std::vector<Mat4> world(static_cast<size_t>(c.skeleton.nodeCount()));
        computeWorld(c.skeleton, pose, world);
        mesh->setPose(world, pose);
        std::vector<LimbPair> now;
        mesh->collidingPairs(now);
        EXPECT_EQ(std::find(now.begin(), now.end(), u.pair), now.end()) << "the pose found still collides";
        for (const auto& [node, turn] : turnsBetween(samplePoseAt(c, clip, u.frameTime), pose))
          EXPECT_LE(degrees(angleBetween(Quat(1, 0, 0, 0), turn)), u.freedWithinDeg + 1e-6) << c.skeleton.node(node).name;
      }
    }
    EXPECT_LE(f1.deviationMaxDeg, 20.0);  // the searches stay 0.001° inside, for the float-stored keys
    EXPECT_LE(f1.peakAccel, 1.5 * f0.peakAccel) << "the repair added jitter";
    expectKeysOutsideWindowsKept(clip, r);
    expectLoopKept(c, clip, r.clip);
    if (k == 0) {  // deterministic
      const RepairResult again = repair(c, clip, *mesh, RepairOptions{});
      ASSERT_EQ(again.clip.tracks.size(), r.clip.tracks.size());
      for (size_t i = 0; i < r.clip.tracks.size(); ++i) EXPECT_EQ(again.clip.tracks[i].values, r.clip.tracks[i].values);
    }
  }
}

TEST(Repair, CesiumManWalk) { UNTANGLE_REQUIRE_SHARED(); repairModel("CesiumMan/CesiumMan.glb", {0}); }
TEST(Repair, RobotExpressive) { UNTANGLE_REQUIRE_SHARED(); repairModel("RobotExpressive/RobotExpressive.glb", {0, 3, 5, 6, 7, 8, 9, 10, 11}); }
// Walk: free, mean deviation 1.1°. Run: 617 -> 14 (measured), mean deviation 2.15°: at 0.93-1.0 s
// the left hind leg's long triangle from the hip to the hock (its hip corner skinned 57 % to the
// hip) cuts the belly's triangles within 3 units of that corner. A random local search over all
// 22 joints, each within 20° of the clip, leaves those 4 triangle pairs in every one of 12 starts
// (3 at 20.5°, 2 at 21°, none from 22°): no repair within 20° frees it; 25° frees the frame.
TEST(Repair, Fox) { UNTANGLE_REQUIRE_SHARED(); repairModel("Fox/Fox.glb", {0, 1}, {}, {{2, 25}}); }

// Step 5 (the simplification): on the clips with the most layers, it keeps the clip free, leaves
// no more windows and no larger mean deviation than the layers as first made, and has something
// to remove on at least one of them (a test that could not fail otherwise).
TEST(Repair, TheSimplificationChangesLessAndStaysFree) {
  UNTANGLE_REQUIRE_SHARED();
  bool removedSome = false;
  for (const auto& [file, animation] : {std::pair{"RobotExpressive/RobotExpressive.glb", "Dance"}, {"Fox/Fox.glb", "Walk"}, {"RobotExpressive/RobotExpressive.glb", "Running"}}) {
    SCOPED_TRACE(std::string(file) + " " + animation);
    auto asset = io::load(test::sharedDir() / "models" / file);
    ASSERT_TRUE(asset.ok()) << asset.error().message;
    const Character& c = asset->character;
    auto mesh = makeMeshBackend(CollisionSetup::create(c, test::learnedPolicyOptions(c, asset->animations)));
    const Clip& clip = *std::find_if(asset->animations.begin(), asset->animations.end(), [&](const Clip& k) { return k.name == animation; });
    RepairOptions plain;
    plain.simplify = false;
    const RepairResult made = repair(c, clip, *mesh, plain), simplified = repair(c, clip, *mesh, RepairOptions{});
    ASSERT_TRUE(made.collisionFree());
    EXPECT_TRUE(simplified.collisionFree());
    EXPECT_LE(simplified.windows.size(), made.windows.size());
    const double before = motionFigures(c.skeleton, made.clip, 30, 4, &clip).deviationMeanDeg;
    const double after = motionFigures(c.skeleton, simplified.clip, 30, 4, &clip).deviationMeanDeg;
    EXPECT_LE(after, before + 1e-9);
    std::printf("%s %s: %zu -> %zu windows, mean deviation %.3f -> %.3f deg\n", file, animation, made.windows.size(), simplified.windows.size(), before, after);
    removedSome = removedSome || after < before - 1e-6;
    expectKeysOutsideWindowsKept(clip, simplified);
  }
  EXPECT_TRUE(removedSome);
}

// The Fox, a mesh backend on it under its learned policy, and its Walk (the setup refers to the
// character: all live on the heap, together). Null, with a failure, when the file is not that.
struct Fox {
  io::Asset asset;
  std::unique_ptr<CollisionBackend> mesh;
  const Clip* walk = nullptr;
};
std::unique_ptr<Fox> loadFox() {
  auto loaded = io::load(test::sharedDir() / "models/Fox/Fox.glb");
  EXPECT_TRUE(loaded.ok()) << (loaded.ok() ? "" : loaded.error().message);
  if (!loaded.ok() || loaded->animations.size() < 2 || loaded->animations[1].name != "Walk") {
    ADD_FAILURE() << "Fox.glb: no animation 1 called Walk";
    return nullptr;
  }
  auto fox = std::make_unique<Fox>(Fox{std::move(*loaded), nullptr, nullptr});
  const Character& c = fox->asset.character;
  fox->mesh = makeMeshBackend(CollisionSetup::create(c, test::learnedPolicyOptions(c, fox->asset.animations)));
  fox->walk = &fox->asset.animations[1];
  return fox;
}

// The diagnosis of what a repair leaves is bounded: with no layer allowed, every period of the
// Fox's Walk stays, each is listed (the longest first), and only the eight longest are searched
// again; a searched one names a bound or says none up to 90° frees it.
TEST(Repair, TheDiagnosisSearchesTheEightLongestPeriods) {
  UNTANGLE_REQUIRE_SHARED();
  const auto fox = loadFox();
  ASSERT_TRUE(fox);
  const Character& c = fox->asset.character;
  const Clip& walk = *fox->walk;
  RepairOptions none;
  none.maxCorrections = 0;
  const RepairResult r = repair(c, walk, *fox->mesh, none);
  const auto periods = intersectionPeriods(r.after);
  ASSERT_GT(periods.size(), 8u);
  ASSERT_EQ(r.unfreed.size(), periods.size());
  for (size_t i = 0; i < r.unfreed.size(); ++i) {
    const RepairResult::Unfreed& u = r.unfreed[i];
    if (i > 0) {
      EXPECT_LE(u.periodTo - u.periodFrom, r.unfreed[i - 1].periodTo - r.unfreed[i - 1].periodFrom + 1e-9);
    }
    if (i < 8) {
      EXPECT_GT(u.searchedDeg, 0.0);
      EXPECT_TRUE(u.freedWithinDeg > 0.0 || u.searchedDeg == 90.0);
    } else {
      EXPECT_EQ(u.searchedDeg, 0.0);
      EXPECT_EQ(u.freedWithinDeg, 0.0);
    }
  }
}

// RepairOptions::progress sees the repair as it goes and changes nothing of it: the clip's own
// collisions first, with no layer; a report before each period taken, the layers never fewer than
// the period before, the collisions never more; then the simplification. A repair that leaves
// collisions (one period taken in each of its two passes) ends with the diagnosis.
TEST(Repair, TheProgressCallbackFollowsTheRepairAndChangesNothing) {
  UNTANGLE_REQUIRE_SHARED();
  const auto fox = loadFox();
  ASSERT_TRUE(fox);
  const Character& c = fox->asset.character;
  const Clip& walk = *fox->walk;
  RepairOptions o;
  const RepairResult quiet = repair(c, walk, *fox->mesh, o);
  std::vector<RepairProgress> seen;
  o.progress = [&](const RepairProgress& p) { seen.push_back(p); };
  const RepairResult r = repair(c, walk, *fox->mesh, o);
  ASSERT_TRUE(r.collisionFree());
  EXPECT_EQ(r.after, quiet.after);
  EXPECT_EQ(r.windows.size(), quiet.windows.size());
  ASSERT_EQ(r.clip.tracks.size(), quiet.clip.tracks.size());
  for (size_t k = 0; k < r.clip.tracks.size(); ++k) {
    EXPECT_EQ(r.clip.tracks[k].times, quiet.clip.tracks[k].times);
    EXPECT_EQ(r.clip.tracks[k].values, quiet.clip.tracks[k].values);
  }
  const long long before = collisionCount(r.before);
  ASSERT_GE(seen.size(), 3u);
  EXPECT_EQ(seen[0].step, RepairProgress::Step::Repairing);
  EXPECT_EQ(seen[0].layers, 0);
  EXPECT_EQ(seen[0].collisions, before);
  size_t i = 1;
  for (; i < seen.size() && seen[i].step == RepairProgress::Step::Repairing; ++i) {
    EXPECT_GE(seen[i].layers, seen[i - 1].layers);
    EXPECT_LE(seen[i].collisions, seen[i - 1].collisions);
  }
  ASSERT_GT(i, 1u);
  ASSERT_LT(i, seen.size());
  EXPECT_EQ(seen[i].step, RepairProgress::Step::Simplifying);
  for (const RepairProgress& p : seen) {
    EXPECT_EQ(p.collisionsBefore, before);
    EXPECT_NE(p.step, RepairProgress::Step::Diagnosing) << "the walk ends free: nothing to diagnose";
  }

  seen.clear();
  o.maxCorrections = 1;
  const RepairResult left = repair(c, walk, *fox->mesh, o);
  ASSERT_FALSE(left.collisionFree());
  ASSERT_FALSE(seen.empty());
  EXPECT_EQ(seen.back().step, RepairProgress::Step::Diagnosing);
  EXPECT_EQ(seen.back().collisions, collisionCount(left.after));
}

// On a terminal the progress bar shows where the running repair is, after the file and clip; piped,
// stderr has no such line, and the output is the same either way.
TEST(Repair, OnATerminalTheBarShowsWhereTheRepairIs) {
  UNTANGLE_REQUIRE_SHARED();
  if (!test::haveScript()) GTEST_SKIP() << "script (util-linux) is not installed";
  test::TempDir dir;
  const std::string in = (test::sharedDir() / "models/Fox/Fox.glb").string();
  const std::string repairWalk = "repair '" + in + "' --animation Walk --policy learn -o ";
  const auto piped = test::untangle(repairWalk + "'" + (dir / "piped.glb").string() + "'");
  ASSERT_EQ(piped.exitCode, 0) << piped.err;
  EXPECT_EQ(piped.err.find("collisions left"), std::string::npos) << piped.err;
  std::string typescript;
  ASSERT_EQ(test::onTerminal("'" + test::cliPath().string() + "' " + repairWalk + "'" + (dir / "terminal.glb").string() + "'", 100, typescript), 0);
  EXPECT_NE(typescript.find("] 0/1 Fox.glb Walk: 0 layers, 214 of 214 collisions left"), std::string::npos) << typescript;
  EXPECT_NE(typescript.find("\r\033[Kfile "), std::string::npos) << "the bar is cleared before the table";
  EXPECT_EQ(test::readBytes(dir / "piped.glb"), test::readBytes(dir / "terminal.glb"));
}

// Through the command line, what a repair leaves is said with what it would take: the Fox's Run
// keeps its collisions at 0.93-1.0 s within 20° (TEST Repair.Fox), and the command names the
// pair, the period and the larger --max-turn within which its frame is freed, exits 1, and the
// report lists it as `unfreed`.
TEST(Repair, TheCommandSaysWhatAPeriodItLeavesWouldNeed) {
  UNTANGLE_REQUIRE_SHARED();
  test::TempDir dir;
  const std::string in = (test::sharedDir() / "models/Fox/Fox.glb").string(), out = (dir / "fox.glb").string();
  const std::string report = (dir / "fox.json").string();
  const test::RunResult r = test::untangle("repair '" + in + "' --animation Run --policy learn -o '" + out + "' --report '" + report + "'");
  ASSERT_EQ(r.exitCode, 1) << r.out << r.err;
  EXPECT_NE(r.out.find("Run: b_LeftLeg02_016 x b_Spine01_02 at "), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("no free pose found within 20 degrees of the clip; one within 25 frees its frame at 0.9667 s"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("(--max-turn 25 may repair it)"), std::string::npos) << r.out;
  const auto unfreed = nlohmann::json::parse(test::readText(report))["runs"][0]["unfreed"];
  ASSERT_EQ(unfreed.size(), 1u) << unfreed.dump();
  EXPECT_EQ(unfreed[0]["freed_within_deg"].get<double>(), 25.0);
}

// Through the command line: the other clips of the file stay as they were, byte for byte in the
// written document, and the output loads and checks free.
TEST(Repair, TheCommandKeepsEveryOtherClip) {
  UNTANGLE_REQUIRE_SHARED();
  test::TempDir dir;
  const std::string in = (test::sharedDir() / "models/RobotExpressive/RobotExpressive.glb").string();
  const std::string policy = (dir / "robot.policy.json").string(), out = (dir / "robot.glb").string();
  ASSERT_EQ(test::untangle("policy '" + in + "' -o '" + policy + "'").exitCode, 0);
  const test::RunResult r = test::untangle("repair '" + in + "' --animation Sitting --policy '" + policy + "' -o '" + out + "'");
  ASSERT_EQ(r.exitCode, 0) << r.out << r.err;
  EXPECT_NE(r.out.find("Sitting"), std::string::npos) << r.out;
  auto before = io::load(in), after = io::load(out);
  ASSERT_TRUE(before.ok() && after.ok());
  ASSERT_EQ(after->animations.size(), before->animations.size());
  const auto jsonBefore = test::splitGlb(test::readBytes(in)).json, jsonAfter = test::splitGlb(test::readBytes(out)).json;
  for (size_t a = 0; a < before->animations.size(); ++a) {
    if (before->animations[a].name == "Sitting") continue;
    const Clip &x = before->animations[a], &y = after->animations[a];
    ASSERT_EQ(x.tracks.size(), y.tracks.size());
    for (size_t t = 0; t < x.tracks.size(); ++t) {
      EXPECT_EQ(x.tracks[t].times, y.tracks[t].times) << x.name;
      EXPECT_EQ(x.tracks[t].values, y.tracks[t].values) << x.name;
    }
  }
  EXPECT_EQ(test::untangle("check '" + out + "' --animation Sitting --substeps 4 --policy '" + policy + "'").exitCode, 0);
}

// A CUBICSPLINE clip (RobotExpressive's Punch with Catmull-Rom tangents): the keys a layer adds at
// its window's edges split the curve as it is, so outside the windows the motion plays as before
// (to 0.1°: rotation keys are unit quaternions, so a split key is the curve's normalized point and
// the two new segments differ from the old one to second order in how far the cubic strays from
// unit length — 0.065° at the worst edge here, at 50 fps between keys 1/24 s apart).
TEST(Repair, ACubicClipPlaysAsBeforeOutsideTheWindows) {
  UNTANGLE_REQUIRE_SHARED();
  auto asset = io::load(test::sharedDir() / "models/RobotExpressive/RobotExpressive.glb");
  ASSERT_TRUE(asset.ok()) << asset.error().message;
  const Character& c = asset->character;
  Clip punch = asset->animations[5];
  ASSERT_EQ(punch.name, "Punch");
  for (Track& track : punch.tracks)
    if (track.path == TrackPath::Rotation) makeCatmullRom(track);
  const CollisionOptions options = test::learnedPolicyOptions(c, asset->animations);
  auto mesh = makeMeshBackend(CollisionSetup::create(c, options));
  RepairOptions o;
  o.fps = 50;  // windows whose edges fall between the clip's own keys
  const RepairResult r = repair(c, punch, *mesh, o);
  ASSERT_FALSE(r.windows.empty());
  Pose before, after;
  double worst = 0.0;
  for (double t = punch.startTime(); t <= punch.endTime(); t += 0.002) {
    if (inAnyWindow(r, t)) continue;
    samplePose(punch, c.skeleton, t, before);
    samplePose(r.clip, c.skeleton, t, after);
    for (size_t n = 0; n < before.rotations.size(); ++n) worst = std::max(worst, degrees(angleBetween(before.rotations[n], after.rotations[n])));
  }
  EXPECT_LT(worst, 0.1);
}

// `--policy learn` is the policy `untangle policy` writes, learned in memory: the same repair, byte
// for byte, and the report says which policy was used.
TEST(Repair, LearnIsThePolicyFileLearnedInMemory) {
  UNTANGLE_REQUIRE_SHARED();
  test::TempDir dir;
  const std::string in = (test::sharedDir() / "models/RobotExpressive/RobotExpressive.glb").string();
  const std::string policy = (dir / "robot.policy.json").string();
  ASSERT_EQ(test::untangle("policy '" + in + "' -o '" + policy + "'").exitCode, 0);
  const std::string fromFile = (dir / "file.glb").string(), learned = (dir / "learned.glb").string(), report = (dir / "r.json").string();
  ASSERT_EQ(test::untangle("repair '" + in + "' --animation Jump --policy '" + policy + "' -o '" + fromFile + "'").exitCode, 0);
  const test::RunResult r = test::untangle("repair '" + in + "' --animation Jump --policy learn -o '" + learned + "' --report '" + report + "'");
  ASSERT_EQ(r.exitCode, 0) << r.out << r.err;
  EXPECT_EQ(test::readBytes(fromFile), test::readBytes(learned));
  EXPECT_NE(test::readText(report).find("\"policy\": \"learn\""), std::string::npos);
}

// Clips with few keys (the humanoid's scenarios: two to nine keys, smooth between them): a layer
// there is the sharpest thing in the motion, so its ease grows until the peak angular
// acceleration stays within 1.5x the clip's own; on two-key clips (no acceleration at all) the
// layer is eased over maxEase. Every clip ends free, keys outside the windows kept.
TEST(Repair, SmoothClipsKeepTheirPeakAcceleration) {
  auto asset = io::load(test::sourceDir() / "models/humanoid-scenarios.glb");
  ASSERT_TRUE(asset.ok()) << asset.error().message;
  const Character& c = asset->character;
  auto mesh = makeMeshBackend(CollisionSetup::create(c, {}));
  const RepairOptions options;
  for (const Clip& clip : asset->animations) {
    SCOPED_TRACE(clip.name);
    const RepairResult r = repair(c, clip, *mesh, options);
    EXPECT_TRUE(r.collisionFree());
    ASSERT_FALSE(r.windows.empty());
    const MotionFigures f0 = motionFigures(c.skeleton, clip, options.fps, options.substeps), f1 = motionFigures(c.skeleton, r.clip, options.fps, options.substeps);
    if (f0.peakAccel > 1.0) {
      EXPECT_LE(f1.peakAccel, 1.5 * f0.peakAccel);
    } else {
      for (const RepairWindow& w : r.windows) EXPECT_DOUBLE_EQ(w.ease, options.maxEase);
    }
    expectKeysOutsideWindowsKept(clip, r);
  }
}

// A loop stays a loop at frame rates whose eases are long against the cycle (at 8 fps a window of
// the Fox's 0.71 s walk would reach around to itself; before, its ends then parted by 21°).
TEST(Repair, ALoopStaysALoopAtLowFrameRates) {
  UNTANGLE_REQUIRE_SHARED();
  const auto fox = loadFox();
  ASSERT_TRUE(fox);
  const Character& c = fox->asset.character;
  const Clip& walk = *fox->walk;
  ASSERT_LE(seam(c, walk), 1e-5) << "the Fox's walk is a loop";
  for (const double fps : {7.0, 8.0, 9.0}) {
    SCOPED_TRACE(fps);
    RepairOptions o;
    o.fps = fps;
    const RepairResult r = repair(c, walk, *fox->mesh, o);
    ASSERT_EQ(r.fault, "");
    EXPECT_LT(collisionCount(r.after), collisionCount(r.before));
    expectLoopKept(c, walk, r.clip);
    expectKeysOutsideWindowsKept(walk, r);
  }
}

}  // namespace
}  // namespace untangle
