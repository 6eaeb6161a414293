// models/humanoid.glb and models/humanoid-skinned.glb: what `untangle humanoid` writes, committed.
#include "support.h"
#include "untangle/core/humanoid.h"
#include "untangle/core/pose.h"
#include "untangle/io/gltf.h"

namespace untangle {
namespace {

namespace fs = std::filesystem;

TEST(HumanoidFiles, CommittedFilesAreWhatTheCommandWrites) {
  test::TempDir dir;
  for (const auto& [name, flags] : {std::pair{"humanoid.glb", ""}, std::pair{"humanoid-skinned.glb", "--skinned"},
                                    std::pair{"humanoid-scenarios.glb", "--scenarios"}}) {
    const fs::path out = dir / name;
    const auto r = test::untangle(std::string("humanoid --resolution 34 ") + flags + " -o '" + out.string() + "'");
    ASSERT_EQ(r.exitCode, 0) << r.err;
    EXPECT_EQ(test::readBytes(out), test::readBytes(test::sourceDir() / "models" / name))
        << name << " is stale: regenerate it with `make models`";
  }
}

TEST(HumanoidFiles, RigidFileLoadsAsThePapersHumanoid) {
  auto asset = io::load(test::sourceDir() / "models/humanoid.glb");
  ASSERT_TRUE(asset.ok()) << asset.error().message;
  const Character built = makeHumanoid(34);
  const Character& c = asset->character;
  EXPECT_EQ(c.limbTree().limbs().size(), 19u);
  EXPECT_EQ(c.limbTree().members().size(), 5u);
  EXPECT_EQ(c.triangleCount(), built.triangleCount());
  // Joint limits come back from the nodes' extras.
  Random random(3);
  for (int i = 0; i < c.skeleton.nodeCount(); ++i) {
    const JointLimits& a = c.limits[static_cast<size_t>(i)];
    const JointLimits& b = built.limits[static_cast<size_t>(i)];
    ASSERT_EQ(a.dofCount(), b.dofCount()) << c.skeleton.node(i).name;
    EXPECT_EQ(a.isFree(), b.isFree());
    for (int k = 0; k < 50; ++k) {
      const Quat q = JointLimits::free().random(random);
      EXPECT_EQ(a.contains(q, 1e-9), b.contains(q, 1e-9)) << c.skeleton.node(i).name;
    }
  }
}

TEST(HumanoidFiles, SkinnedFileMatchesTheRigidFigureAtRest) {
  auto rigid = io::load(test::sourceDir() / "models/humanoid.glb");
  auto skinned = io::load(test::sourceDir() / "models/humanoid-skinned.glb");
  ASSERT_TRUE(rigid.ok() && skinned.ok());
  EXPECT_TRUE(skinned->warnings.empty());
  const Character& s = skinned->character;
  ASSERT_EQ(s.meshes.size(), 1u);
  EXPECT_TRUE(s.meshes[0].skinned());
  EXPECT_EQ(s.limbTree().limbs().size(), 19u);
  // Each limb keeps most of its own triangles (the blend zones are small).
  const std::vector<int> perNode = s.trianglesPerNode();
  const LimbTree tree = s.limbTree();
  for (int limb : tree.limbs()) EXPECT_GT(perNode[static_cast<size_t>(limb)], 600) << s.limbName(limb);
  // Bind pose = rest pose: skinning at rest reproduces the stored positions.
  std::vector<Mat4> world(static_cast<size_t>(s.skeleton.nodeCount()));
  computeWorld(s.skeleton, Pose::rest(s.skeleton), world);
  const MeshInstance& m = s.meshes[0];
  for (size_t v = 0; v < m.mesh.positions.size(); v += 97) {
    Vec3 p(0.0);
    for (uint32_t i = m.influenceStart[v]; i < m.influenceStart[v + 1]; ++i)
      p += static_cast<double>(m.influenceWeight[i]) *
           transformPoint(world[static_cast<size_t>(m.joints[m.influenceJoint[i]])] * m.inverseBind[m.influenceJoint[i]], Vec3(m.mesh.positions[v]));
    EXPECT_NEAR(glm::length(p - Vec3(m.mesh.positions[v])), 0.0, 1e-5);
  }
}

}  // namespace
}  // namespace untangle
