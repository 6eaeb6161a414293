#include "untangle/core/humanoid.h"

#include <algorithm>
#include <cassert>
#include <cmath>
#include <string>
#include <vector>

#include "untangle/core/pose.h"
#include "untangle/core/posed_geometry.h"

namespace untangle {
namespace {

// An ellipsoid limb in its node's frame: centre, semi-axes, and the axis (0 = X, 1 = Y, 2 = Z)
// that carries the poles, chosen along the limb's length so that triangles are not slivers.
struct Ellipsoid {
  Vec3 centre;
  Vec3 semiAxes;
  int poleAxis;
};

// A UV ellipsoid: `segments` around the pole axis, segments/2 latitude bands, one vertex at each
// pole. Closed, 2-manifold, counter-clockwise seen from outside; 2·s·(s/2 − 1) triangles.
TriangleMesh ellipsoidMesh(const Ellipsoid& e, int segments) {
  const int rings = segments / 2;
  // (u, v, p) is a right-handed frame with p along the poles.
  const int p = e.poleAxis, u = (p + 1) % 3, v = (p + 2) % 3;
  TriangleMesh mesh;
  auto add = [&](double cp, double cu, double cv) {
    Vec3 q(0.0);
    q[p] = cp;
    q[u] = cu;
    q[v] = cv;
    mesh.positions.emplace_back(e.centre + q * e.semiAxes);
  };
  add(1.0, 0.0, 0.0);  // north pole, vertex 0
  for (int i = 1; i < rings; ++i) {
    const double phi = kPi * i / rings;
    for (int j = 0; j < segments; ++j) {
      const double theta = 2.0 * kPi * j / segments;
      add(std::cos(phi), std::sin(phi) * std::cos(theta), std::sin(phi) * std::sin(theta));
    }
  }
  add(-1.0, 0.0, 0.0);  // south pole
  const auto ring = [&](int i, int j) { return static_cast<uint32_t>(1 + (i - 1) * segments + j % segments); };
  const uint32_t south = static_cast<uint32_t>(mesh.positions.size() - 1);
  auto tri = [&](uint32_t a, uint32_t b, uint32_t c) { mesh.indices.insert(mesh.indices.end(), {a, b, c}); };
  for (int j = 0; j < segments; ++j) {
    tri(0, ring(1, j), ring(1, j + 1));
    for (int i = 1; i + 1 < rings; ++i) {
      tri(ring(i, j), ring(i + 1, j), ring(i + 1, j + 1));
      tri(ring(i, j), ring(i + 1, j + 1), ring(i, j + 1));
    }
    tri(ring(rings - 1, j), south, ring(rings - 1, j + 1));
  }
  return mesh;
}

struct LimbSpec {
  std::string name;
  std::string parent;  // empty for the root
  Vec3 offset;         // rest translation from the parent joint (rest rotations are identity)
  Ellipsoid shape;
  std::vector<DofAxis> dofs;  // empty: fixed; `free` marks the root
  bool free = false;
};

DofAxis dof(Vec3 axis, double minDeg, double maxDeg) { return {axis, radians(minDeg), radians(maxDeg)}; }

// Mirror of a right-side limb onto the left (the plane x = 0): positions flip x; rotation axes are
// pseudovectors and flip y and z, so that the same ranges mean the same motions on both sides.
Vec3 mirrorPoint(Vec3 p) { return {-p.x, p.y, p.z}; }
Vec3 mirrorAxis(Vec3 a) { return {a.x, -a.y, -a.z}; }

std::vector<LimbSpec> limbSpecs() {
  const Vec3 X(1, 0, 0), Y(0, 1, 0), Z(0, 0, 1);
  std::vector<LimbSpec> trunk = {
      {"waist", "", {0, 1.00, 0}, {{0, 0.01, 0}, {0.15, 0.09, 0.10}, 0}, {}, true},
      // Spine: +X bends forward, Y twists, Z bends sideways.
      {"torso", "waist", {0, 0.10, 0}, {{0, 0.21, 0}, {0.15, 0.22, 0.10}, 1},
       {dof(X, -30, 80), dof(Y, -40, 40), dof(Z, -30, 30)}},
      {"head", "torso", {0, 0.42, 0}, {{0, 0.12, 0.01}, {0.085, 0.115, 0.10}, 1},
       {dof(X, -50, 60), dof(Y, -75, 75), dof(Z, -40, 40)}},
  };
  // Right side (towards −X). Arms: T at rest, palms down.
  std::vector<LimbSpec> right = {
      {"right_shoulder", "torso", {-0.05, 0.36, 0}, {{-0.08, 0, 0}, {0.085, 0.045, 0.05}, 0}, {}},
      // Shoulder: +Z lowers the arm (90° hangs it at the side), +Y swings it forward, X twists.
      {"right_upper_arm", "right_shoulder", {-0.16, 0, 0}, {{-0.135, 0, 0}, {0.15, 0.045, 0.045}, 0},
       {dof(Z, -90, 90), dof(Y, -60, 135), dof(X, -90, 90)}},
      // Elbow hinge: +Y folds the forearm forward.
      {"right_forearm", "right_upper_arm", {-0.27, 0, 0}, {{-0.12, 0, 0}, {0.135, 0.04, 0.045}, 0},
       {dof(Y, 0, 150)}},
      // Wrist: +Z flexes towards the palm, Y deviates.
      {"right_hand", "right_forearm", {-0.24, 0, 0}, {{-0.08, 0, 0}, {0.09, 0.022, 0.045}, 0},
       {dof(Z, -70, 80), dof(Y, -25, 35)}},
      {"right_hip", "waist", {-0.09, -0.06, 0}, {{0, 0, 0}, {0.075, 0.07, 0.085}, 1}, {}},
      // Hip: −X flexes the thigh forward, −Z abducts it outwards, Y twists.
      {"right_thigh", "right_hip", {-0.01, -0.05, 0}, {{0, -0.20, 0}, {0.07, 0.215, 0.075}, 1},
       {dof(-X, -30, 125), dof(-Z, -30, 60), dof(Y, -40, 45)}},
      // Knee hinge: +X folds the shin backwards.
      {"right_shin", "right_thigh", {0, -0.42, 0}, {{0, -0.19, -0.005}, {0.05, 0.205, 0.055}, 1},
       {dof(X, 0, 150)}},
      // Ankle: +X points the toes down, Z rolls the sole inwards or outwards.
      {"right_foot", "right_shin", {0, -0.39, 0}, {{0, -0.035, 0.06}, {0.045, 0.04, 0.125}, 2},
       {dof(X, -25, 45), dof(Z, -20, 20)}},
  };
  std::vector<LimbSpec> specs = trunk;
  auto appendSide = [&](bool left, size_t first, size_t last) {
    auto toLeft = [](const std::string& name) {
      return name.rfind("right_", 0) == 0 ? "left_" + name.substr(6) : name;
    };
    for (size_t i = first; i < last; ++i) {
      LimbSpec s = right[i];
      if (left) {
        s.name = toLeft(s.name);
        s.parent = toLeft(s.parent);
        s.offset = mirrorPoint(s.offset);
        s.shape.centre = mirrorPoint(s.shape.centre);
        for (DofAxis& d : s.dofs) d.axis = mirrorAxis(d.axis);
      }
      specs.push_back(s);
    }
  };
  appendSide(false, 0, 4);  // right arm
  appendSide(true, 0, 4);   // left arm
  appendSide(false, 4, 8);  // right leg
  appendSide(true, 4, 8);   // left leg
  return specs;
}

}  // namespace

Character makeHumanoid(int segments) {
  assert(segments >= 6);
  segments += segments % 2;
  Character character;
  character.name = "humanoid";
  std::vector<Node> nodes;
  for (const LimbSpec& spec : limbSpecs()) {
    Node node;
    node.name = spec.name;
    for (size_t i = 0; i < nodes.size(); ++i)
      if (nodes[i].name == spec.parent) node.parent = static_cast<int>(i);
    node.rest.translation = spec.offset;
    const int index = static_cast<int>(nodes.size());
    nodes.push_back(node);
    character.limits.push_back(spec.free ? JointLimits::free()
                               : spec.dofs.empty() ? JointLimits::fixed()
                                                   : JointLimits::dofs(spec.dofs));
    MeshInstance limb;
    limb.node = index;
    limb.label = spec.name;
    limb.mesh = ellipsoidMesh(spec.shape, segments);
    limb.triangleLimb.assign(static_cast<size_t>(limb.mesh.triangleCount()), index);
    character.meshes.push_back(std::move(limb));
  }
  character.skeleton = Skeleton(std::move(nodes));
  return character;
}

Character makeSkinnedHumanoid(int segments) {
  Character rigid = makeHumanoid(segments);
  const Skeleton& skeleton = rigid.skeleton;
  std::vector<Mat4> world(static_cast<size_t>(skeleton.nodeCount()));
  computeWorld(skeleton, Pose::rest(skeleton), world);
  constexpr double kBlend = 0.08;  // metres from a joint centre over which weights blend

  MeshInstance skin;
  skin.label = "humanoid_skin";
  for (int j = 0; j < skeleton.nodeCount(); ++j) {
    skin.joints.push_back(j);
    skin.inverseBind.push_back(glm::inverse(world[static_cast<size_t>(j)]));
  }
  skin.influenceStart.push_back(0);
  for (const MeshInstance& limb : rigid.meshes) {
    const int own = limb.node;
    const uint32_t base = static_cast<uint32_t>(skin.mesh.positions.size());
    // Joints this limb blends towards: its own joint (shared with the parent) and its children's.
    std::vector<std::pair<int, Vec3>> neighbours;  // (limb on the other side, joint centre)
    const int parent = skeleton.parent(own);
    if (parent >= 0 && rigid.limits[static_cast<size_t>(own)].dofCount() > 0)
      neighbours.emplace_back(parent, Vec3(world[static_cast<size_t>(own)][3]));
    for (int c = 0; c < skeleton.nodeCount(); ++c)
      if (skeleton.parent(c) == own && rigid.limits[static_cast<size_t>(c)].dofCount() > 0)
        neighbours.emplace_back(c, Vec3(world[static_cast<size_t>(c)][3]));
    for (const Vec3& p : posedPositions(limb, world)) {  // the rigid limb at rest: the bind pose
      skin.mesh.positions.emplace_back(p);
      double ownWeight = 1.0;
      for (const auto& [other, centre] : neighbours) {
        const double w = 0.5 * std::max(0.0, 1.0 - glm::length(p - centre) / kBlend);
        if (w <= 0.0) continue;
        skin.influenceJoint.push_back(static_cast<uint16_t>(other));
        skin.influenceWeight.push_back(static_cast<float>(w));
        ownWeight -= w;
      }
      skin.influenceJoint.push_back(static_cast<uint16_t>(own));
      skin.influenceWeight.push_back(static_cast<float>(ownWeight));
      skin.influenceStart.push_back(static_cast<uint32_t>(skin.influenceJoint.size()));
    }
    for (uint32_t i : limb.mesh.indices) skin.mesh.indices.push_back(base + i);
  }
  assignSkinnedTriangles(skin);
  Character character = std::move(rigid);
  character.name = "humanoid-skinned";
  character.meshes.assign(1, std::move(skin));
  return character;
}

int humanoidSegmentsFor(long long triangles) {
  int s = 6;
  while (19LL * (static_cast<long long>(s) * s - 2LL * s) < triangles) s += 2;
  return s;
}

}  // namespace untangle
