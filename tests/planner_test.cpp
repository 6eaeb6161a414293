// The planner's steps (core/planner.h) with hand-derived expectations: section 4.1's member choice
// on the built-in humanoid, section 4.2's candidate end points, and, beyond the paper, joints
// without triangles as degrees of freedom on a real character (RobotExpressive's head hangs from
// its body through Hips, Abdomen, Torso and Neck, none with triangles; only the Neck carries the
// head alone, the others the arms too).
#include "learned_policy.h"
#include "support.h"
#include "untangle/core/text.h"
#include "untangle/collision/backends.h"
#include "untangle/collision/policy.h"
#include "untangle/core/detect.h"
#include "untangle/core/humanoid.h"
#include "untangle/core/humanoid_scenarios.h"
#include "untangle/core/motion_quality.h"
#include "untangle/core/planner.h"
#include "untangle/io/gltf.h"

#include <atomic>
#include <thread>

namespace untangle {
namespace {

int nodeNamed(const Character& c, const std::string& name) {
  const std::vector<std::string> names = c.limbNames();
  for (size_t i = 0; i < names.size(); ++i)
    if (names[i] == name) return static_cast<int>(i);
  return -1;
}

// A shared scenario's file and a mesh backend on its character (null when the file did not load).
// On the heap: the backend's set-up refers to the character.
struct SharedScenario {
  io::Asset asset;
  std::unique_ptr<CollisionBackend> mesh;
  const Character& c() const { return asset.character; }
  const Clip& clip() const { return asset.animations[0]; }
};
std::unique_ptr<SharedScenario> loadSharedScenario(const std::string& name) {
  auto asset = io::load(test::sharedDir() / "scenarios" / (name + ".glb"));
  if (!asset.ok()) {
    ADD_FAILURE() << asset.error().message;
    return nullptr;
  }
  auto s = std::make_unique<SharedScenario>();
  s->asset = std::move(*asset);
  s->mesh = makeMeshBackend(CollisionSetup::create(s->asset.character, {}));
  return s;
}

// Every limb's own joint fixed by its limits: only a joint without triangles can clear the head
// from the right shoulder in the Dance (they collide from 0.52 s to 1.91 s), and one does.
TEST(Planner, AJointWithoutTrianglesIsADegreeOfFreedomOfTheLimbBelow) {
  UNTANGLE_REQUIRE_SHARED();
  auto asset = io::load(test::sharedDir() / "models/RobotExpressive/RobotExpressive.glb");
  ASSERT_TRUE(asset.ok()) << asset.error().message;
  Character c = asset->character;
  const Clip& dance = asset->animations[0];
  ASSERT_EQ(dance.name, "Dance");
  const CollisionOptions options = test::learnedPolicyOptions(c, asset->animations);
  const std::vector<std::string> limbs = c.limbNames();
  for (size_t node = 0; node < limbs.size(); ++node)
    if (!limbs[node].empty()) c.limits[node] = JointLimits::fixed();
  auto mesh = makeMeshBackend(CollisionSetup::create(c, options));
  const int head = nodeNamed(c, "Head"), shoulder = nodeNamed(c, "Shoulder.R");
  ASSERT_GE(head, 0);
  ASSERT_GE(shoulder, 0);
  const LimbPair pair{std::min(head, shoulder), std::max(head, shoulder)};
  const double t = 1.0;
  const double times[] = {t};
  const auto before = detectSamples(c, &dance, times, *mesh).perSample[0];
  ASSERT_NE(std::find(before.begin(), before.end(), pair), before.end()) << "the Dance's head and right shoulder collide at 1 s";

  FrameCorrector corrector(c, *mesh, PlannerOptions{});
  Pose corrected, original;
  Correction correction;
  ASSERT_TRUE(corrector.correct(dance, t, pair, corrected, correction)) << correction.reason << " member " << correction.member << " start " << correction.startLimb << " tried " << correction.candidatesTried << " pairs " << before.size();
  samplePose(dance, c.skeleton, t, original);
  int changed = 0;
  for (size_t node = 0; node < limbs.size(); ++node) {
    if (angleBetween(corrected.rotations[node], original.rotations[node]) < 1e-9) continue;
    EXPECT_TRUE(limbs[node].empty()) << c.skeleton.node(static_cast<int>(node)).name << " has triangles and is fixed";
    ++changed;
  }
  EXPECT_GT(changed, 0);
}

// The Fox's Run (a baked clip whose keys collide) on the mesh backend with its learned policy, and
// the pairs colliding at each of its frames (30 fps).
class PlannerOnFoxRun : public ::testing::Test {
 protected:
  void SetUp() override {
    UNTANGLE_REQUIRE_SHARED();
    auto loaded = io::load(test::sharedDir() / "models/Fox/Fox.glb");
    ASSERT_TRUE(loaded.ok()) << loaded.error().message;
    asset = std::move(*loaded);
    ASSERT_EQ(run().name, "Run");
    mesh = makeMeshBackend(CollisionSetup::create(c(), test::learnedPolicyOptions(c(), asset.animations)));
    frames = sampleTimes(run().startTime(), run().endTime(), 30.0, 1);
    detected = detectSamples(c(), &run(), frames, *mesh).perSample;
  }
  const Character& c() const { return asset.character; }
  const Clip& run() const { return asset.animations[2]; }

  io::Asset asset;
  std::unique_ptr<CollisionBackend> mesh;
  std::vector<double> frames;
  std::vector<std::vector<LimbPair>> detected;
};

// The pairs colliding at `pose`.
// The built-in humanoid scenario of that name (a test failure when there is none).
HumanoidScenario humanoidScenario(const std::string& name) {
  for (const HumanoidScenario& s : humanoidScenarios())
    if (s.name == name) return s;
  ADD_FAILURE() << "no humanoid scenario " << name;
  return {};
}

std::vector<LimbPair> collidingAt(const Character& c, CollisionBackend& backend, const Pose& pose) {
  std::vector<Mat4> world(static_cast<size_t>(c.skeleton.nodeCount()));
  computeWorld(c.skeleton, pose, world);
  backend.setPose(world, pose);
  std::vector<LimbPair> out;
  backend.collidingPairs(out);
  return out;
}

// A baked pose where several pairs collide at once (the Fox's Run, legs gathered under the belly):
// with the other pairs tolerated, the search frees the one asked for and adds no other contact.
TEST_F(PlannerOnFoxRun, ATolerantCorrectionFreesThePairAndAddsNoOtherContact) {
  const auto most = std::max_element(detected.begin(), detected.end(), [](const auto& a, const auto& b) { return a.size() < b.size(); });
  ASSERT_GE(most->size(), 3u) << "a frame where several pairs collide";
  const double t = frames[static_cast<size_t>(most - detected.begin())];
  PlannerOptions o;
  o.maxFreeTurn = radians(20.0);
  o.coneRings = 4;
  FrameCorrector corrector(c(), *mesh, o);
  int freed = 0;
  for (const LimbPair& pair : *most) {
    std::vector<LimbPair> others = *most;
    std::erase(others, pair);
    Pose corrected;
    Correction correction;
    if (!corrector.correct(run(), t, pair, corrected, correction, {.tolerated = others, .asLayer = true})) continue;
    ++freed;
    const std::vector<LimbPair> now = collidingAt(c(), *mesh, corrected);
    EXPECT_EQ(std::find(now.begin(), now.end(), pair), now.end()) << "the pair asked for still collides at t=" << t;
    for (const LimbPair& p : now) EXPECT_NE(std::find(others.begin(), others.end(), p), others.end()) << "a new contact " << p.a << "-" << p.b;
  }
  std::printf("Fox Run at %.3f s: %zu pairs collide, %d freed one at a time within 20 degrees\n", t, most->size(), freed);
  EXPECT_GE(freed, 1);
}

// PlannerOptions::partialSteps on the Fox's Run, every frame and every colliding pair of two
// members, the whole pose to be freed within 20°: some pairs that neither member frees alone are
// freed by both together, and then the pose is free and no joint turned more than 20°.
TEST_F(PlannerOnFoxRun, PartialStepsFreeWithBothMembersWhatNeitherFreesAlone) {
  PlannerOptions alone;
  alone.maxFreeTurn = radians(20.0);
  alone.coneRings = 4;
  alone.maxCandidates = 2000;
  PlannerOptions together = alone;
  together.partialSteps = 1;
  FrameCorrector one(c(), *mesh, alone), both(c(), *mesh, together);
  int tried = 0, freedAlone = 0, onlyTogether = 0;
  for (size_t f = 0; f < frames.size(); ++f)
    for (const LimbPair& pair : detected[f]) {
      if (c().skeleton.isAncestorOrSelf(pair.a, pair.b) || c().skeleton.isAncestorOrSelf(pair.b, pair.a)) continue;
      ++tried;
      Pose corrected;
      Correction correction;
      if (one.correct(run(), frames[f], pair, corrected, correction, {})) {
        ++freedAlone;
        continue;
      }
      if (!both.correct(run(), frames[f], pair, corrected, correction, {})) continue;
      ++onlyTogether;
      const std::vector<LimbPair> now = collidingAt(c(), *mesh, corrected);
      EXPECT_TRUE(now.empty()) << "t=" << frames[f] << ": " << now.size() << " pairs still collide";
      Pose original;
      samplePose(run(), c().skeleton, frames[f], original);
      for (const auto& [node, turn] : turnsBetween(original, corrected))
        EXPECT_LE(degrees(angleBetween(turn, Quat(1, 0, 0, 0))), 20.0) << c().skeleton.node(node).name << " at t=" << frames[f];
    }
  std::printf("Fox Run, pairs of two members at its frames: %d, freed by one member %d, only by both together %d\n", tried, freedAlone,
              onlyTogether);
  EXPECT_GE(onlyTogether, 1);
}

// RobotExpressive's right arm hangs from its Body through Hips, Abdomen and Torso, none with
// triangles, that also carry the head and the left arm. Every other joint fixed by its limits:
// Move from the colliding forearm finds nothing, so the search widens to those joints, nearest
// first, and a turn of one of them frees the forearm from the thigh in the Sitting clip (baked;
// they collide from 0.30 s to 0.42 s) without a new contact for the limbs it carries.
TEST(Planner, MoveWidensToTheJointsWithoutTrianglesThatCarryOtherLimbsToo) {
  UNTANGLE_REQUIRE_SHARED();
  auto asset = io::load(test::sharedDir() / "models/RobotExpressive/RobotExpressive.glb");
  ASSERT_TRUE(asset.ok()) << asset.error().message;
  Character c = asset->character;
  const Clip* sitting = nullptr;
  for (const Clip& clip : asset->animations)
    if (clip.name == "Sitting") sitting = &clip;
  ASSERT_NE(sitting, nullptr);
  const int forearm = nodeNamed(c, "LowerArm.R"), thigh = nodeNamed(c, "UpperLeg.R"), body = nodeNamed(c, "Body"), head = nodeNamed(c, "Head");
  ASSERT_GE(std::min({forearm, thigh, body, head}), 0);
  const std::vector<bool> isLimb = c.limbFlags();
  std::vector<int> widened;  // the arm's joints below the Body that carry the head too: Torso, Abdomen, Hips
  for (int n = c.skeleton.parent(forearm); n != body; n = c.skeleton.parent(n))
    if (!isLimb[static_cast<size_t>(n)] && c.skeleton.isAncestorOrSelf(n, head)) widened.push_back(n);
  ASSERT_EQ(widened.size(), 3u);
  for (int n = 0; n < c.skeleton.nodeCount(); ++n)
    if (std::find(widened.begin(), widened.end(), n) == widened.end()) c.limits[static_cast<size_t>(n)] = JointLimits::fixed();
  auto mesh = makeMeshBackend(CollisionSetup::create(c, test::learnedPolicyOptions(c, asset->animations)));
  const LimbPair pair{std::min(forearm, thigh), std::max(forearm, thigh)};
  const double t = 0.36;
  Pose original;
  samplePose(*sitting, c.skeleton, t, original);
  const std::vector<LimbPair> before = collidingAt(c, *mesh, original);
  ASSERT_NE(std::find(before.begin(), before.end(), pair), before.end()) << "the forearm and the thigh collide at 0.36 s";

  FrameCorrector corrector(c, *mesh, PlannerOptions{});
  Pose corrected;
  Correction correction;
  ASSERT_TRUE(corrector.correct(*sitting, t, pair, corrected, correction)) << correction.reason << " tried " << correction.candidatesTried;
  const std::vector<std::pair<int, Quat>> turns = turnsBetween(original, corrected);
  ASSERT_FALSE(turns.empty());
  for (const auto& [node, turn] : turns)
    EXPECT_NE(std::find(widened.begin(), widened.end(), node), widened.end()) << c.skeleton.node(node).name << " is fixed";
  const std::vector<LimbPair> after = collidingAt(c, *mesh, corrected);
  EXPECT_EQ(std::find(after.begin(), after.end(), pair), after.end());
  for (const LimbPair& p : after) EXPECT_NE(std::find(before.begin(), before.end(), p), before.end()) << "a new contact " << p.a << "-" << p.b;
  std::printf("Sitting at %.2f s: freed by turning %s (%d positions tried)\n", t, c.skeleton.node(turns[0].first).name.c_str(),
              correction.candidatesTried);
  // The robot has two nodes named Torso (7, 10) and two named Head (12, 13): reports tell them
  // apart, and the Head limb keeps its limb name.
  const std::vector<std::string> joints = c.jointNames();
  EXPECT_EQ(joints[static_cast<size_t>(widened.front())], "Torso#10");
  EXPECT_EQ(joints[static_cast<size_t>(head)], "Head");
  for (int n = 0; n < c.skeleton.nodeCount(); ++n)
    if (n != head && c.skeleton.node(n).name == "Head") {
      EXPECT_EQ(joints[static_cast<size_t>(n)].rfind("Head#", 0), 0u) << joints[static_cast<size_t>(n)];
    }
  EXPECT_EQ(joints[static_cast<size_t>(widened.back())], "Hips");
}

// Section 4.2 with B at the origin, E = (1, 0, 0) moving from E0 = (1, -0.5, 0) to E1 = (1, 0.5, 0):
// the planes are y = const for y in {0 (through E), -0.5, -1/3, ..., 0.5} (7 spread from E0 to
// E1), 24 points on each circle of the unit sphere, so 8 × 24 points, each at |p| = 1 on one of
// those planes, sorted by distance to E; E lies on the great circle y = 0, so the nearest point is
// within half a step (7.5°) of it.
TEST(Planner, CandidateEndPointsLieOnTheSphereAndThePlanesNearestFirst) {
  PlannerOptions o;
  const Vec3 b(0, 0, 0), e(1, 0, 0), e0(1, -0.5, 0), e1(1, 0.5, 0);
  const std::vector<Vec3> points = candidateEndPoints(b, e, e0, e1, o);
  ASSERT_EQ(points.size(), 8u * 24u);
  const double planes[] = {-0.5, -1.0 / 3, -1.0 / 6, 0.0, 1.0 / 6, 1.0 / 3, 0.5};
  for (size_t i = 0; i < points.size(); ++i) {
    EXPECT_NEAR(glm::length(points[i] - b), 1.0, 1e-12);
    EXPECT_TRUE(std::any_of(std::begin(planes), std::end(planes), [&](double y) { return std::abs(points[i].y - y) < 1e-12; })) << points[i].y;
    if (i > 0) {
      EXPECT_LE(glm::length(points[i - 1] - e), glm::length(points[i] - e) + 1e-15);
    }
  }
  EXPECT_LE(glm::length(points[0] - e), 2.0 * std::sin(radians(7.5)) + 1e-12);
  // An end point that does not move: planes across BE, x = 1 down to x = -1, none of them outside
  // the sphere (the two through its poles give no circle).
  const std::vector<Vec3> still = candidateEndPoints(b, e, e, e, o);
  EXPECT_EQ(still.size(), 5u * 24u);
  for (const Vec3& p : still) EXPECT_NEAR(glm::length(p), 1.0, 1e-12);
  EXPECT_TRUE(candidateEndPoints(b, b, e0, e1, o).empty());
}

// DESIGN.md step 6's order of the candidates, by hand: a hinge about z limited to [-1, 1] rad at
// rest, now at 0.5 rad. Turns of 0.3 rad either way weigh (1 - cos 0.15) each (the turn: |q·q'| =
// cos of half the angle between them), times 1 + (0.2)^4 at 0.2 rad and 1 + (0.8)^4 at 0.8 rad
// (the discomfort: the fourth power of the distance from the middle of the range, in half ranges),
// so the one toward the middle comes first; a turn of 0.1 rad toward the limit (0.6 rad) still
// comes before both: the distance first. A free joint weighs by the turn alone.
TEST(Planner, CandidatesAreOrderedByTheTurnThenTheComfortWithinTheLimits) {
  const DofAxis hinge{Vec3(0, 0, 1), -1.0, 1.0};
  const JointLimits limits = JointLimits::dofs(std::span(&hinge, 1));
  const Quat rest(1, 0, 0, 0), now = axisAngle(Vec3(0, 0, 1), 0.5);
  auto at = [](double angle) { return axisAngle(Vec3(0, 0, 1), angle); };
  const double turn = 1.0 - std::cos(0.15);
  EXPECT_NEAR(candidateWeight(limits, rest, now, at(0.2)), turn * (1.0 + std::pow(0.2, 4)), 1e-12);
  EXPECT_NEAR(candidateWeight(limits, rest, now, at(0.8)), turn * (1.0 + std::pow(0.8, 4)), 1e-12);
  EXPECT_LT(candidateWeight(limits, rest, now, at(0.2)), candidateWeight(limits, rest, now, at(0.8)));
  EXPECT_NEAR(candidateWeight(limits, rest, now, at(0.6)), (1.0 - std::cos(0.05)) * (1.0 + std::pow(0.6, 4)), 1e-12);
  EXPECT_LT(candidateWeight(limits, rest, now, at(0.6)), candidateWeight(limits, rest, now, at(0.2)));
  EXPECT_NEAR(candidateWeight(JointLimits::free(), rest, now, at(0.8)), turn, 1e-12);
  EXPECT_NEAR(candidateWeight(limits, rest, now, now), 0.0, 1e-15);
}

// Section 4.1 on the humanoid's scenarios, the member, starting limb and fixed limbs as the paper
// derives them: two members move the one that moved most (the right arm: the head and the feet
// stay), from the colliding limb, fixing the limbs they share; within one member (the right forearm
// against the torso above it) the limbs up to the one nearer the root are fixed.
TEST(Planner, TheMemberThatMovedMostMovesFromTheCollidingLimbWithTheSharedLimbsFixed) {
  const Character humanoid = makeHumanoid(34);
  auto mesh = makeMeshBackend(CollisionSetup::create(humanoid, {}));
  FrameCorrector corrector(humanoid, *mesh, PlannerOptions{});
  auto node = [&](const char* name) { return nodeNamed(humanoid, name); };
  struct Expected {
    const char* scenario;
    double t;
    const char* a;
    const char* b;
    const char* start;
    std::vector<std::string> fixed;
  };
  const Expected cases[] = {
      {"hand-across-face", 0.7, "head", "right_hand", "right_hand", {"waist", "torso"}},
      {"belly-to-shoulder-blade", 0.5, "right_forearm", "torso", "right_forearm", {"waist", "torso"}},
      {"legs-cross", 0.5, "left_foot", "right_foot", "right_shin", {"waist"}},
  };
  for (const Expected& x : cases) {
    SCOPED_TRACE(x.scenario);
    const HumanoidScenario* scenario = nullptr;
    for (const HumanoidScenario& s : humanoidScenarios())
      if (s.name == x.scenario) scenario = &s;
    ASSERT_NE(scenario, nullptr);
    const Clip clip = scenarioClip(humanoid, *scenario);
    const LimbPair pair{std::min(node(x.a), node(x.b)), std::max(node(x.a), node(x.b))};
    Pose corrected;
    Correction correction;
    corrector.correct(clip, x.t, pair, corrected, correction);
    EXPECT_EQ(humanoid.skeleton.node(correction.startLimb).name, x.start);
    std::vector<std::string> fixed;
    for (int limb : correction.fixedLimbs) fixed.push_back(humanoid.skeleton.node(limb).name);
    EXPECT_EQ(fixed, x.fixed);
  }
}


// Beyond the paper, the simplification's retiming (Planner::retime): with the paper's search alone
// (no whole-span search) the haymaker is keyed three times, two of them (0.2 and 0.267 s) around the
// frame between them; the simplification merges those two into one key on that frame, and the
// motion stays free. Both merged corrections say where their key went.
TEST(Planner, TheSimplificationMergesTwoSubkeyframesIntoOne) {
  UNTANGLE_REQUIRE_SHARED();
  const auto scenario = loadSharedScenario("robot_haymaker");
  ASSERT_TRUE(scenario);
  PlannerOptions paperOnly;
  paperOnly.fps = 30.0;
  paperOnly.spanCandidates = 0;
  const PlanResult r = plan(scenario->c(), scenario->clip(), *scenario->mesh, paperOnly);
  EXPECT_TRUE(r.collisionFree());
  std::vector<const Correction*> merged;
  int found = 0;
  for (const Correction& k : r.corrections) {
    found += k.success;
    if (k.movedTo >= 0.0) merged.push_back(&k);
  }
  ASSERT_EQ(merged.size(), 2u) << "two sub-keyframes merged into one";
  const double to = merged[0]->movedTo;
  EXPECT_EQ(merged[1]->movedTo, to);
  EXPECT_TRUE(containsTime(r.subkeyTimes, to));
  EXPECT_GT(to, std::min(merged[0]->time, merged[1]->time));
  EXPECT_LT(to, std::max(merged[0]->time, merged[1]->time));
  EXPECT_EQ(static_cast<int>(r.subkeyTimes.size()), found - 1);
}

// Simplification step (4), Planner::polish: on the figure's arms-fold-swap (two sub-keyframes, the
// forearms folded past each other) the search over the sub-keyframes' poses lowers the motion's
// effort by a sixth or more (4,115 -> 2,532) without straying farther from the plain
// interpolation, the motion detected again is free, and the animator's keys are the same.
TEST(Planner, ThePolishLowersTheEffortAndKeepsTheMotionFree) {
  UNTANGLE_REQUIRE_SHARED();
  const auto scenario = loadSharedScenario("figure_arms_fold_swap");
  ASSERT_TRUE(scenario);
  const Clip& clip = scenario->clip();
  PlannerOptions unpolished;
  unpolished.fps = 30.0;
  unpolished.polishTries = 0;
  PlannerOptions polished = unpolished;
  polished.polishTries = PlannerOptions{}.polishTries;
  const PlanResult a = plan(scenario->c(), clip, *scenario->mesh, unpolished), b = plan(scenario->c(), clip, *scenario->mesh, polished);
  ASSERT_TRUE(a.collisionFree());
  // The written motion, detected again at every sample (not the planner's own record of it).
  const SampleDetection again = detectSamples(scenario->c(), &b.clip, b.times, *scenario->mesh);
  EXPECT_TRUE(again.fault.empty());
  EXPECT_EQ(collisionCount(again.perSample), 0);
  EXPECT_TRUE(b.collisionFree());
  const Skeleton& s = scenario->c().skeleton;
  const MotionFigures fa = motionFigures(s, a.clip, 30.0, 4, &clip), fb = motionFigures(s, b.clip, 30.0, 4, &clip);
  EXPECT_LT(fb.effort, fa.effort * 5.0 / 6.0) << fa.effort << " -> " << fb.effort;
  EXPECT_LE(fb.deviationMeanDeg, fa.deviationMeanDeg);
  for (const Track& track : clip.tracks) {  // the animator's keys
    const Track& out = b.clip.tracks[static_cast<size_t>(b.clip.findTrack(track.node, track.path))];
    for (size_t k = 0; k < track.times.size(); ++k) {
      const auto at = std::find(out.times.begin(), out.times.end(), track.times[k]);
      ASSERT_NE(at, out.times.end());
      const size_t i = static_cast<size_t>(at - out.times.begin()), w = track.values.size() / track.times.size();
      for (size_t c = 0; c < w; ++c) EXPECT_EQ(out.values[i * w + c], track.values[k * w + c]);
    }
  }
}

// The polish keeps the newest pose of its way that passes the checks between the samples and as
// players lerp it, looking back past the last 8 when those all fail: on the haymaker, 400 tries
// walk farther than the default 150, the last 8 poses of that way all fail those checks, and an
// older one is kept (looking at the last 8 only, the polish kept nothing: effort 10,067).
TEST(Planner, ThePolishLooksBackAlongItsWayForAPoseThatPassesItsChecks) {
  UNTANGLE_REQUIRE_SHARED();
  const auto scenario = loadSharedScenario("robot_haymaker");
  ASSERT_TRUE(scenario);
  const Clip& clip = scenario->clip();
  PlannerOptions o;
  o.fps = 30.0;
  const PlanResult usual = plan(scenario->c(), clip, *scenario->mesh, o);
  o.polishTries = 400;
  const PlanResult longer = plan(scenario->c(), clip, *scenario->mesh, o);
  ASSERT_TRUE(usual.collisionFree());
  EXPECT_TRUE(longer.collisionFree());
  const Skeleton& s = scenario->c().skeleton;
  const double a = motionFigures(s, usual.clip, 30.0, 4, &clip).effort, b = motionFigures(s, longer.clip, 30.0, 4, &clip).effort;
  EXPECT_LT(b, a) << "150 tries: " << a << ", 400 tries: " << b;
}

// The whole-span search looks a third or two thirds of the way between the keys too: with free
// joints held within 45° of the plain motion, the haymaker's fist cannot pass the head from the
// frame halfway, but from a frame a third of the way from a key it can, with one sub-keyframe
// (looking halfway and at the period's centre only, the paper's search added three, at 1.5× the
// effort).
TEST(Planner, TheWholeSpanSearchLooksAThirdOfTheWayWhenHalfwayIsTooFar) {
  UNTANGLE_REQUIRE_SHARED();
  const auto scenario = loadSharedScenario("robot_haymaker");
  ASSERT_TRUE(scenario);
  const Clip& clip = scenario->clip();
  const std::vector<double> keys = clip.keyTimes();
  ASSERT_EQ(keys.size(), 2u);
  PlannerOptions o;
  o.fps = 30.0;
  o.maxFreeTurn = radians(45.0);
  const PlanResult r = plan(scenario->c(), clip, *scenario->mesh, o);
  EXPECT_TRUE(r.collisionFree());
  ASSERT_EQ(r.subkeyTimes.size(), 1u);
  ASSERT_FALSE(r.corrections.empty());
  const Correction& found = r.corrections.front();  // where the search found it (the simplification may slide it)
  ASSERT_TRUE(found.success);
  const double third = (keys[1] - keys[0]) / 3.0;
  EXPECT_LE(std::min(std::abs(found.time - (keys[0] + third)), std::abs(found.time - (keys[1] - third))), 0.5 / o.fps)
      << "found at " << found.time << " s, keys at " << keys[0] << " and " << keys[1] << " s";
}

// Issue 10's third failure class: a collision right after a key leaves one frame in reach. The
// hand from in front of the belly to behind the back over two frames (no-frame-between's keys,
// the second a frame later): only the first frame after the key lies between them, and the
// sub-keyframe goes there; the motion is then free. So at 100 s, where a file's float times are
// 7.6 µs apart: the planner still knows the animator's keys there, none lands beside a key, and
// every key time is a float, as the file will hold it.
TEST(Planner, ASubkeyframeGoesOnTheOnlyFrameAfterAKey) {
  const Character humanoid = makeHumanoid(34);
  auto mesh = makeMeshBackend(CollisionSetup::create(humanoid, {}));
  HumanoidScenario scenario;
  for (const HumanoidScenario& s : humanoidScenarios())
    if (s.name == "no-frame-between") scenario = s;
  ASSERT_EQ(scenario.keys.size(), 2u);
  for (const double start : {0.0, 100.0}) {
    SCOPED_TRACE(start);
    scenario.keys[0].time = start;
    scenario.keys[1].time = start + 0.2;
    const Clip clip = scenarioClip(humanoid, scenario);
    PlannerOptions o;
    o.fps = scenario.fps;
    const PlanResult r = plan(humanoid, clip, *mesh, o);
    EXPECT_GT(collisionCount(r.before), 0);
    EXPECT_TRUE(r.collisionFree()) << collisionCount(r.after) << " collisions left";
    ASSERT_EQ(r.subkeyTimes.size(), 1u);
    EXPECT_NEAR(r.subkeyTimes[0], start + 0.1, 1e-9);
    for (const Track& track : r.clip.tracks)
      for (const double t : track.times) {
        EXPECT_EQ(t, static_cast<double>(static_cast<float>(t))) << "a key time the file cannot hold";
        EXPECT_TRUE(std::abs(t - (start + 0.1)) < 1e-5 || containsTime(clip.keyTimes(), t)) << "a key at " << t;
      }
  }
}

// A valid file may animate a scale through 0 (the upper arm's from 1 to −1): at 0 the forearm
// below it has no frame to turn in. The plan goes on without that joint's positions there (it
// used to stop on a pose of NaN), and the arm still goes round the hip.
TEST(Planner, AParentFrameScaledThroughZeroOffersNoPositionsAndThePlanGoesOn) {
  UNTANGLE_REQUIRE_SHARED();
  const auto scenario = loadSharedScenario("cesium_arm_behind_back");
  ASSERT_TRUE(scenario);
  const Character& c = scenario->c();
  Clip clip = scenario->clip();
  const int upperArm = nodeNamed(c, "Skeleton_arm_joint_R__2_");
  ASSERT_GE(upperArm, 0);
  clip.tracks.push_back({.node = upperArm, .path = TrackPath::Scale, .interpolation = Interpolation::Linear, .components = 3,
                         .times = {clip.startTime(), clip.endTime()}, .values = {1, 1, 1, -1, 1, 1}, .inTangents = {}, .outTangents = {}});
  PlannerOptions o;
  o.fps = 24.0;
  const PlanResult r = plan(c, clip, *scenario->mesh, o);
  EXPECT_TRUE(r.fault.empty()) << r.fault;
  EXPECT_GT(collisionCount(r.before), 0);
  EXPECT_TRUE(r.collisionFree()) << collisionCount(r.after) << " collisions left: " << r.unsolved;
}


// Node n's frame mirrored by S = diag(−1, 1, 1) with every world position kept: n's scale gets
// −x; each child's translation −x, its rotation conjugated by S (x, −y, −z, w) and its scale −x
// (then S·child's TRS = its old TRS); the inverse bind matrix of n times S. Tracks alike.
void mirrorFrame(Character& c, Clip& clip, int n) {
  auto mirrored = [&](int node, TrackPath path, std::span<double> v) {
    if (node == n && path == TrackPath::Scale) v[0] = -v[0];
    if (node == n || c.skeleton.parent(node) != n) return;
    if (path == TrackPath::Translation || path == TrackPath::Scale) v[0] = -v[0];
    if (path == TrackPath::Rotation) v[1] = -v[1], v[2] = -v[2];
  };
  std::vector<Node> nodes(c.skeleton.nodes().begin(), c.skeleton.nodes().end());
  for (int k = 0; k < c.skeleton.nodeCount(); ++k) {
    Transform& r = nodes[static_cast<size_t>(k)].rest;
    double t[3] = {r.translation.x, r.translation.y, r.translation.z}, q[4] = {r.rotation.x, r.rotation.y, r.rotation.z, r.rotation.w},
           sc[3] = {r.scale.x, r.scale.y, r.scale.z};
    mirrored(k, TrackPath::Translation, t), mirrored(k, TrackPath::Rotation, q), mirrored(k, TrackPath::Scale, sc);
    r = {Vec3(t[0], t[1], t[2]), Quat(q[3], q[0], q[1], q[2]), Vec3(sc[0], sc[1], sc[2])};
  }
  c.skeleton = Skeleton(std::move(nodes));
  for (Track& track : clip.tracks)
    for (std::vector<double>* values : {&track.values, &track.inTangents, &track.outTangents})
      for (size_t k = 0; k + static_cast<size_t>(track.components) <= values->size(); k += static_cast<size_t>(track.components))
        mirrored(track.node, track.path, std::span<double>(values->data() + k, static_cast<size_t>(track.components)));
  for (MeshInstance& m : c.meshes) {
    ASSERT_NE(m.node, n) << "a rigid mesh on the mirrored node";
    for (size_t j = 0; j < m.joints.size(); ++j)
      if (m.joints[j] == n)
        for (int col = 0; col < 4; ++col) m.inverseBind[j][col][0] = -m.inverseBind[j][col][0];
  }
}

// A mirrored parent frame (some exporters write a limb that mirrors another with a scale of −1)
// still offers positions to the joints below it: the world swing becomes the local turn Nᵀ·W·N,
// N the parent's improper axes. CesiumMan's right shoulder mirrored, every world position kept,
// and every joint fixed but those below it: the upper arm under the mirrored frame, and the
// forearm, which alone cannot clear the arm from the back. The plan is free (before, the upper
// arm had no positions and the plan stopped with the collisions).
TEST(Planner, JointsUnderAMirroredParentStillTurn) {
  UNTANGLE_REQUIRE_SHARED();
  const auto scenario = loadSharedScenario("cesium_arm_behind_back");
  ASSERT_TRUE(scenario);
  Character c = scenario->c();
  Clip clip = scenario->clip();
  const int shoulder = c.skeleton.parent(nodeNamed(c, "Skeleton_arm_joint_R__2_"));
  ASSERT_GE(shoulder, 0);
  mirrorFrame(c, clip, shoulder);
  std::vector<int> below;
  for (int n = 0; n < c.skeleton.nodeCount(); ++n)
    if (n != shoulder && c.skeleton.isAncestorOrSelf(shoulder, n))
      below.push_back(n);
    else
      c.limits[static_cast<size_t>(n)] = JointLimits::fixed();
  Pose pose;
  samplePose(clip, c.skeleton, 0.5, pose);
  std::vector<Mat4> world(static_cast<size_t>(c.skeleton.nodeCount()));
  computeWorld(c.skeleton, pose, world);
  ASSERT_LT(glm::determinant(Mat3(world[static_cast<size_t>(shoulder)])), 0.0);
  auto mesh = makeMeshBackend(CollisionSetup::create(c, {}));
  PlannerOptions o;
  o.fps = 24.0;
  const PlanResult r = plan(c, clip, *mesh, o);
  EXPECT_TRUE(r.fault.empty()) << r.fault;
  EXPECT_EQ(collisionCount(r.before), 148) << "the plain motion of the mirrored rig is the scenario's";
  EXPECT_TRUE(r.collisionFree()) << collisionCount(r.after) << " collisions left: " << r.unsolved;
  ASSERT_FALSE(r.subkeyTimes.empty());
  for (const Track& t : r.clip.tracks) {
    if (t.times.size() > clip.tracks[static_cast<size_t>(clip.findTrack(t.node, t.path))].times.size()) {
      EXPECT_NE(std::find(below.begin(), below.end(), t.node), below.end()) << c.skeleton.node(t.node).name << " is fixed";
    }
  }
}

// A plan that leaves collisions says why: the sub-keyframe limit (long-sequence needs 3, allowed
// 1), or the reason of the correction that found no frame (no-frame-between); a free plan says
// nothing.
TEST(Planner, APlanThatLeavesCollisionsSaysWhy) {
  const Character humanoid = makeHumanoid(34);
  auto mesh = makeMeshBackend(CollisionSetup::create(humanoid, {}));
  for (const HumanoidScenario& s : humanoidScenarios()) {
    if (s.name != "long-sequence" && s.name != "no-frame-between") continue;
    SCOPED_TRACE(s.name);
    PlannerOptions o;
    o.fps = s.fps;
    const Clip clip = scenarioClip(humanoid, s);
    const PlanResult free = plan(humanoid, clip, *mesh, o);
    if (s.name == "long-sequence") {
      EXPECT_TRUE(free.collisionFree());
      EXPECT_TRUE(free.unsolved.empty()) << free.unsolved;
      EXPECT_FALSE(free.subkeyLimitReached);
      o.maxSubkeys = 1;
    }
    const PlanResult r = plan(humanoid, clip, *mesh, o);
    ASSERT_FALSE(r.collisionFree());
    EXPECT_EQ(r.subkeyLimitReached, s.name == "long-sequence");
    EXPECT_NE(r.unsolved.find(s.name == "long-sequence" ? "the sub-keyframe limit (1) was reached" : "no frame"), std::string::npos)
        << r.unsolved;
  }
}
// The sub-keyframe limit grows with the clip: arm-behind-back's two keys swung back and forth 35
// times need a breakdown in each of the 34 swings, more than the 32 a short clip is allowed; the
// automatic limit (two per span) lets the plan finish, and a limit set by hand stays the limit.
TEST(Planner, TheSubkeyLimitGrowsWithTheClipsKeys) {
  const Character humanoid = makeHumanoid(34);
  auto mesh = makeMeshBackend(CollisionSetup::create(humanoid, {}));
  HumanoidScenario swings;
  for (const HumanoidScenario& s : humanoidScenarios())
    if (s.name == "arm-behind-back") swings = s;
  ASSERT_EQ(swings.keys.size(), 2u);
  const std::vector<ScenarioKey> two = swings.keys;
  const double span = two[1].time - two[0].time;
  swings.keys.clear();
  for (int k = 0; k < 35; ++k) {
    swings.keys.push_back(two[static_cast<size_t>(k % 2)]);
    swings.keys.back().time = k * span;
  }
  PlannerOptions o;
  o.fps = swings.fps;
  const Clip clip = scenarioClip(humanoid, swings);
  const PlanResult r = plan(humanoid, clip, *mesh, o);
  EXPECT_EQ(r.subkeyLimit, 68);
  EXPECT_GT(r.subkeyTimes.size(), 32u);
  EXPECT_TRUE(r.collisionFree()) << r.unsolved;
  o.maxSubkeys = 32;
  const PlanResult limited = plan(humanoid, clip, *mesh, o);
  EXPECT_EQ(limited.subkeyLimit, 32);
  EXPECT_TRUE(limited.subkeyLimitReached);
  EXPECT_FALSE(limited.collisionFree());
}
// PlannerOptions::progress sees the plan as it goes and changes nothing of it: the plain
// interpolation's collisions first, one report per sub-keyframe found (the last with none left),
// then the simplification, then each sub-keyframe's polish.
TEST(Planner, TheProgressCallbackFollowsThePlanAndChangesNothing) {
  const Character humanoid = makeHumanoid(34);
  auto mesh = makeMeshBackend(CollisionSetup::create(humanoid, {}));
  const HumanoidScenario s = humanoidScenario("long-sequence");
  const Clip clip = scenarioClip(humanoid, s);
  PlannerOptions o;
  o.fps = s.fps;
  const PlanResult quiet = plan(humanoid, clip, *mesh, o);
  std::vector<PlanProgress> seen;
  o.progress = [&](const PlanProgress& p) { seen.push_back(p); };
  const PlanResult r = plan(humanoid, clip, *mesh, o);
  ASSERT_TRUE(r.collisionFree());
  EXPECT_EQ(r.clip.tracks.size(), quiet.clip.tracks.size());
  for (size_t k = 0; k < r.clip.tracks.size() && k < quiet.clip.tracks.size(); ++k) {
    EXPECT_EQ(r.clip.tracks[k].times, quiet.clip.tracks[k].times);
    EXPECT_EQ(r.clip.tracks[k].values, quiet.clip.tracks[k].values);
  }
  ASSERT_GE(seen.size(), 3u);
  const long long before = collisionCount(r.before);
  EXPECT_EQ(seen[0].step, PlanProgress::Step::Correcting);
  EXPECT_EQ(seen[0].subkeys, 0);
  EXPECT_EQ(seen[0].collisions, before);
  size_t i = 1;
  for (; i < seen.size() && seen[i].step == PlanProgress::Step::Correcting; ++i) {
    EXPECT_EQ(seen[i].subkeys, static_cast<int>(i));
    EXPECT_EQ(seen[i].collisionsBefore, before);
  }
  ASSERT_GT(i, 1u);
  EXPECT_EQ(seen[i - 1].collisions, 0) << "the last correction leaves nothing";
  ASSERT_LT(i, seen.size());
  EXPECT_EQ(seen[i].step, PlanProgress::Step::Simplifying);
  EXPECT_EQ(seen[i].subkeys, seen[i - 1].subkeys);
  int polished = 0;
  for (++i; i < seen.size(); ++i) {
    EXPECT_EQ(seen[i].step, PlanProgress::Step::Polishing);
    EXPECT_EQ(seen[i].polished, polished++);
    EXPECT_EQ(seen[i].collisions, 0);
  }
  // Every sub-keyframe left after step (3) is polished; one whose every key is gone by then is
  // dropped only afterwards.
  EXPECT_GE(polished, static_cast<int>(r.subkeyTimes.size()));
  EXPECT_GT(polished, 0);
}

// Two threads, each with a mesh backend of its own, taking chunks in turn: PlannerOptions::parallel
// as a caller without oneTBB would give it.
ParallelChunks onTwoThreads(std::shared_ptr<const CollisionSetup> setup, std::atomic<int>& calls) {
  return [setup, &calls](size_t n, size_t grain, const std::function<void(size_t, size_t, CollisionBackend&)>& fn) {
    std::atomic<size_t> next{0};
    auto work = [&] {
      std::unique_ptr<CollisionBackend> backend;
      for (size_t first; (first = next.fetch_add(grain)) < n; ++calls) {
        if (!backend) backend = makeMeshBackend(setup);
        fn(first, std::min(n, first + grain), *backend);
      }
    };
    std::thread other(work);
    try {
      work();
    } catch (...) {
      other.join();
      throw;
    }
    other.join();
  };
}

// The same plan, to the bit: keys, sub-keyframes, collisions after, and each correction's search
// (the member it moved, the candidates it tried).
void expectSamePlan(const PlanResult& one, const PlanResult& two) {
  ASSERT_EQ(one.clip.tracks.size(), two.clip.tracks.size());
  for (size_t k = 0; k < one.clip.tracks.size(); ++k) {
    const Track &a = one.clip.tracks[k], &b = two.clip.tracks[k];
    EXPECT_EQ(a.node, b.node);
    EXPECT_EQ(a.times, b.times);
    EXPECT_EQ(a.values, b.values);
    EXPECT_EQ(a.inTangents, b.inTangents);
    EXPECT_EQ(a.outTangents, b.outTangents);
  }
  EXPECT_EQ(one.subkeyTimes, two.subkeyTimes);
  EXPECT_EQ(one.after, two.after);
  ASSERT_EQ(one.corrections.size(), two.corrections.size());
  for (size_t k = 0; k < one.corrections.size(); ++k) {
    const Correction &a = one.corrections[k], &b = two.corrections[k];
    EXPECT_EQ(a.time, b.time);
    EXPECT_EQ(a.success, b.success);
    EXPECT_EQ(a.member, b.member);
    EXPECT_EQ(a.startLimb, b.startLimb);
    EXPECT_EQ(a.candidatesTried, b.candidatesTried) << "correction " << k;
  }
}

// `clip` with every joint that carries a limb keyed at each of its key times (an untracked one at
// its rest rotation), as keying the whole character in Blender leaves it: the same motion.
Clip keyedOnEveryJoint(const Character& c, Clip clip) {
  const std::vector<double> keys = clip.keyTimes();
  const LimbTree tree = c.limbTree();
  const std::span<const int> limbs = tree.limbs();
  for (int node = 0; node < c.skeleton.nodeCount(); ++node) {
    if (clip.findTrack(node, TrackPath::Rotation) >= 0) continue;
    if (std::none_of(limbs.begin(), limbs.end(), [&](int l) { return c.skeleton.isAncestorOrSelf(node, l); })) continue;
    Track& t = clip.tracks.emplace_back();
    t.node = node;
    const Quat r = c.skeleton.node(node).rest.rotation;
    for (const double k : keys) {
      t.times.push_back(k);
      t.values.insert(t.values.end(), {r.x, r.y, r.z, r.w});
    }
  }
  return clip;
}

// Beyond the paper: between two key times at which every joint the planner may turn has a key,
// sub-keyframes change nothing outside, so plan() plans those stretches on their own, and at once
// when given threads. The same plan either way, for LINEAR and CUBICSPLINE keys, with the
// animator's keys as they were, and its collisions are those of the clip it returns, detected
// afresh: no stretch's keys reach into another. A clip with a joint that may turn and has no
// track is one stretch: a key on it turns that joint over the whole clip.
TEST(Planner, TheStretchesBetweenKeysOfEveryJointArePlannedOnTheirOwnAndAtOnce) {
  const Character humanoid = makeHumanoid(34);
  const auto setup = CollisionSetup::create(humanoid, {});
  auto mesh = makeMeshBackend(setup);
  std::atomic<int> calls{0};
  struct Case {
    std::string name;
    bool cubic = false;
    bool nearKey = false;  // a second key 0.5 µs after one at a stretch's end (one key time)
  };
  for (const Case& test : {Case{"lotus"}, {"lotus", true}, {"long-sequence"}, {"long-sequence", true}, {"long-sequence", false, true}}) {
    SCOPED_TRACE(test.name + (test.cubic ? " cubic" : "") + (test.nearKey ? " near key" : ""));
    const HumanoidScenario s = humanoidScenario(test.name);
    Clip clip = keyedOnEveryJoint(humanoid, scenarioClip(humanoid, s));
    if (test.cubic)
      for (Track& t : clip.tracks) makeCatmullRom(t);
    if (test.nearKey) {
      Track& t = clip.tracks[0];
      const std::vector<double> value(t.value(1).begin(), t.value(1).end());
      insertKey(t, t.times[1] + 5e-7, value);
    }
    PlannerOptions o;
    o.fps = s.fps;
    const PlanResult one = plan(humanoid, clip, *mesh, o);
    o.parallel = onTwoThreads(setup, calls);
    const PlanResult two = plan(humanoid, clip, *mesh, o);
    EXPECT_TRUE(one.collisionFree()) << one.unsolved;
    ASSERT_EQ(one.clip.tracks.size(), clip.tracks.size());
    expectSamePlan(one, two);
    EXPECT_EQ(detectSamples(humanoid, &one.clip, one.times, *mesh).perSample, one.after);
    for (const Track& t : clip.tracks) {  // the animator's keys, every one, as they were
      const Track& planned = one.clip.tracks[static_cast<size_t>(one.clip.findTrack(t.node, t.path))];
      EXPECT_TRUE(std::is_sorted(planned.times.begin(), planned.times.end()));
      for (int k = 0; k < t.keyCount(); ++k) {
        const auto at = std::find(planned.times.begin(), planned.times.end(), t.times[static_cast<size_t>(k)]);
        ASSERT_NE(at, planned.times.end()) << "key " << k << " of node " << t.node;
        const auto v = planned.value(static_cast<int>(at - planned.times.begin()));
        EXPECT_TRUE(std::equal(v.begin(), v.end(), t.value(k).begin()));
      }
    }
  }
  EXPECT_GT(calls.load(), 4) << "the stretches ran through `parallel`";

  // The clip's sub-keyframe limit is spent in time order: with one allowed, the first of the three
  // stretches gets it, the others stay as they were, and the plan says the limit stopped it.
  {
    const HumanoidScenario s = humanoidScenario("long-sequence");
    const Clip keyed = keyedOnEveryJoint(humanoid, scenarioClip(humanoid, s));
    PlannerOptions o;
    o.fps = s.fps;
    o.maxSubkeys = 1;
    const PlanResult one = plan(humanoid, keyed, *mesh, o);
    o.parallel = onTwoThreads(setup, calls);
    const PlanResult two = plan(humanoid, keyed, *mesh, o);
    ASSERT_EQ(one.subkeyTimes.size(), 1u);
    EXPECT_LT(one.subkeyTimes[0], 0.9);
    EXPECT_TRUE(one.subkeyLimitReached);
    EXPECT_EQ(one.unsolved, "the sub-keyframe limit (1) was reached");
    EXPECT_EQ(one.subkeyTimes, two.subkeyTimes);
    EXPECT_EQ(one.after, two.after);
    EXPECT_EQ(detectSamples(humanoid, &one.clip, one.times, *mesh).perSample, one.after);
  }

  // The plain long-sequence leaves the trunk untracked, and a correction may key such a joint over
  // the whole clip: one stretch, planned as the paper's loop plans a clip (`parallel` serves its
  // checks only, ChecksOnThreadsGiveTheSamePlan).
  const HumanoidScenario s = humanoidScenario("long-sequence");
  PlannerOptions o;
  o.fps = s.fps;
  const PlanResult alone = plan(humanoid, scenarioClip(humanoid, s), *mesh, o);
  std::vector<PlanProgress> steps;
  o.parallel = onTwoThreads(setup, calls);
  o.progress = [&](const PlanProgress& p) { steps.push_back(p); };
  const PlanResult r = plan(humanoid, scenarioClip(humanoid, s), *mesh, o);
  EXPECT_TRUE(r.collisionFree());
  expectSamePlan(alone, r);
  ASSERT_FALSE(steps.empty());
  for (size_t i = 1; i < steps.size(); ++i)  // one stretch: its progress alone, in order
    EXPECT_LE(static_cast<int>(steps[i - 1].step), static_cast<int>(steps[i].step));

  // With stretches that have nothing to plan (the lotus's first three), the progress reaches the polish.
  std::vector<PlanProgress> seen;
  const HumanoidScenario lotus = humanoidScenario("lotus");
  PlannerOptions watched;
  watched.fps = lotus.fps;
  watched.progress = [&](const PlanProgress& p) { seen.push_back(p); };
  ASSERT_TRUE(plan(humanoid, keyedOnEveryJoint(humanoid, scenarioClip(humanoid, lotus)), *mesh, watched).collisionFree());
  ASSERT_FALSE(seen.empty());
  EXPECT_EQ(seen.back().step, PlanProgress::Step::Polishing);
}

// Beyond the paper: given `parallel`, a plan checks on its threads what it would check one by
// one: a candidate pose's samples around its frame (aroundIsFree), the samples around an edited
// key (keepIfNoWorse), the detection after a sub-keyframe (redetect), and the polish's moves
// (scored at once, checked a few at once at the last colliding sample, the first that passes
// there at its other samples at once), in a clip that is one stretch too; the same plan as on
// one thread, with and without the polish.
// The correction search checks its candidate turns a few at once too (firstFreeTurn).
// Skinned characters whose polish turns several joints (robot_haymaker; a copy of a backend's
// clip that kept an earlier round's keys gave it another plan), CesiumMan, and the humanoid's
// lotus; and figure_arms_fold_swap, whose search checks a limb's children after the turn found for
// it on another thread (left unapplied on the planner's own backend, that gave it another plan).
TEST(Planner, ChecksOnThreadsGiveTheSamePlan) {
  UNTANGLE_REQUIRE_SHARED();
  const auto robot = loadSharedScenario("robot_haymaker"), cesium = loadSharedScenario("cesium_arm_behind_back"),
             figure = loadSharedScenario("figure_arms_fold_swap");
  ASSERT_TRUE(robot && cesium && figure);
  const Character humanoid = makeHumanoid(34);
  const HumanoidScenario lotus = humanoidScenario("lotus");
  const Clip lotusClip = scenarioClip(humanoid, lotus);
  struct Case {
    const Character& c;
    const Clip& clip;
    double fps;
  };
  for (const Case& test : {Case{robot->c(), robot->clip(), 30.0}, Case{cesium->c(), cesium->clip(), 30.0}, Case{figure->c(), figure->clip(), 30.0},
                           Case{humanoid, lotusClip, lotus.fps}}) {
    SCOPED_TRACE(test.clip.name);
    const auto setup = CollisionSetup::create(test.c, {});
    auto mesh = makeMeshBackend(setup);
    for (const int polishTries : {150, 0}) {
      SCOPED_TRACE("polishTries " + std::to_string(polishTries));
      PlannerOptions o;
      o.fps = test.fps;
      o.polishTries = polishTries;
      const PlanResult one = plan(test.c, test.clip, *mesh, o);
      ASSERT_TRUE(one.collisionFree()) << one.unsolved;
      std::atomic<int> calls{0};
      o.parallel = onTwoThreads(setup, calls);
      const PlanResult two = plan(test.c, test.clip, *mesh, o);
      expectSamePlan(one, two);
      EXPECT_GT(calls.load(), 0) << "the checks ran through `parallel`";
    }
  }
}

// Fig. 2's budgets (PlannerOptions::maxCandidates, spanCandidates) count each turn tried up to the first free one,
// as trying them one by one does, however many are checked at once (firstFreeTurn): each
// correction's count for budgets that run out at different points of a limb's turns, pinned to
// what the one-by-one search gave (recorded at commit 505e13e), and the same plan on two threads.
TEST(Planner, TheSearchBudgetCountsEachTurnUpToTheFirstFree) {
  const Character humanoid = makeHumanoid(34);
  const HumanoidScenario lotus = humanoidScenario("lotus");
  const Clip clip = scenarioClip(humanoid, lotus);
  const auto setup = CollisionSetup::create(humanoid, {});
  auto mesh = makeMeshBackend(setup);
  // The budget, then each correction's candidates tried with it.
  const std::vector<std::pair<int, std::vector<int>>> expected = {
      {1, {12, 8, 12, 8, 0}},    {2, {18, 12, 18, 12, 0}}, {3, {24, 18, 28, 16, 0}}, {5, {36, 26, 40, 12, 0}}, {8, {54, 39, 60, 18, 0}},
      {13, {84, 61, 66, 28, 0}}, {21, {88, 35, 5}},        {34, {33}},               {55, {33}}};
  for (const auto& [budget, tried] : expected) {
    SCOPED_TRACE("budget " + std::to_string(budget));
    PlannerOptions o;
    o.fps = lotus.fps;
    o.maxCandidates = o.spanCandidates = budget;
    const PlanResult one = plan(humanoid, clip, *mesh, o);
    std::vector<int> counts;
    for (const Correction& k : one.corrections) counts.push_back(k.candidatesTried);
    EXPECT_EQ(counts, tried);
    std::atomic<int> calls{0};
    o.parallel = onTwoThreads(setup, calls);
    expectSamePlan(one, plan(humanoid, clip, *mesh, o));
  }
}

// A clip whose own key collides cannot be freed by sub-keyframes (solve keeps the keys): the plan
// says so and points to repair, where "add a key there" would send the animator astray. The
// forearms-fold clip with its last key replaced by the colliding pose halfway.
TEST(Planner, AKeyThatCollidesItselfIsNamedWithRepairAsTheWay) {
  const Character humanoid = makeHumanoid(34);
  auto mesh = makeMeshBackend(CollisionSetup::create(humanoid, {}));
  const HumanoidScenario s = humanoidScenario("forearms-fold");
  Clip clip = scenarioClip(humanoid, s);
  const double end = clip.endTime(), middle = 0.5 * (clip.startTime() + end);
  Pose halfway;
  samplePose(clip, humanoid.skeleton, middle, halfway);
  ASSERT_FALSE(collidingAt(humanoid, *mesh, halfway).empty());
  for (Track& track : clip.tracks) {
    if (track.path != TrackPath::Rotation) continue;
    const Quat q = halfway.rotations[static_cast<size_t>(track.node)];
    const double v[4] = {q.x, q.y, q.z, q.w};
    std::copy(v, v + 4, track.values.end() - 4);
  }
  PlannerOptions o;
  o.fps = s.fps;
  const PlanResult r = plan(humanoid, clip, *mesh, o);
  ASSERT_FALSE(r.collisionFree());
  EXPECT_NE(r.unsolved.find("the key at t=" + formatNumber(end) + " s collides itself"), std::string::npos) << r.unsolved;
  EXPECT_NE(r.unsolved.find("untangle repair"), std::string::npos) << r.unsolved;
}

}  // namespace
}  // namespace untangle
