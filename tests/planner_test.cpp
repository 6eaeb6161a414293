// The planner's search (core/planner.h) beyond the paper's fixed limbs, on a real character:
// RobotExpressive's head hangs from its body through four joints without triangles (Hips, Abdomen,
// Torso, Neck), and those joints are degrees of freedom of the limb below them.
#include "support.h"
#include "untangle/collision/backends.h"
#include "untangle/collision/policy.h"
#include "untangle/core/detect.h"
#include "untangle/core/planner.h"
#include "untangle/io/gltf.h"

namespace untangle {
namespace {

int nodeNamed(const Character& c, const std::string& name) {
  const std::vector<std::string> names = c.limbNames();
  for (size_t i = 0; i < names.size(); ++i)
    if (names[i] == name) return static_cast<int>(i);
  return -1;
}

// Every limb's own joint fixed by its limits: only joints without triangles can clear the head
// from the right shoulder in the Dance (they collide from 0.52 s to 1.91 s), and they do.
TEST(Planner, AJointWithoutTrianglesIsADegreeOfFreedomOfTheLimbBelow) {
  UNTANGLE_REQUIRE_SHARED();
  auto asset = io::load(test::sharedDir() / "models/RobotExpressive/RobotExpressive.glb");
  ASSERT_TRUE(asset.ok()) << asset.error().message;
  Character c = asset->character;
  const Clip& dance = asset->animations[0];
  ASSERT_EQ(dance.name, "Dance");
  const LearnedPolicy policy = learnPolicy(CollisionSetup::create(c, {}), asset->animations);
  CollisionOptions options;
  for (const PolicyPair& p : policy.disabled)
    if (p.reason == PolicyReason::Always || p.reason == PolicyReason::AlwaysInClips) options.ignore.push_back(p.pair);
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

}  // namespace
}  // namespace untangle
