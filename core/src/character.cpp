#include "untangle/core/character.h"

#include <algorithm>
#include <map>

namespace untangle {

void assignSkinnedTriangles(MeshInstance& inst) {
  std::vector<double> sum(inst.joints.size());
  inst.triangleLimb.clear();
  for (size_t t = 0; t + 2 < inst.mesh.indices.size(); t += 3) {
    std::fill(sum.begin(), sum.end(), 0.0);
    for (size_t k = 0; k < 3; ++k) {
      const uint32_t v = inst.mesh.indices[t + k];
      for (uint32_t i = inst.influenceStart[v]; i < inst.influenceStart[v + 1]; ++i)
        sum[inst.influenceJoint[i]] += inst.influenceWeight[i];
    }
    // max_element returns the first maximum: ties go to the lower joint index.
    const auto best = static_cast<size_t>(std::max_element(sum.begin(), sum.end()) - sum.begin());
    inst.triangleLimb.push_back(inst.joints[best]);
  }
}

std::vector<int> Character::trianglesPerNode() const {
  std::vector<int> count(static_cast<size_t>(skeleton.nodeCount()), 0);
  for (const MeshInstance& instance : meshes)
    for (int limb : instance.triangleLimb) ++count[static_cast<size_t>(limb)];
  return count;
}

std::vector<bool> Character::limbFlags() const {
  const std::vector<int> count = trianglesPerNode();
  std::vector<bool> flags(count.size());
  for (size_t i = 0; i < count.size(); ++i) flags[i] = count[i] > 0;
  return flags;
}

LimbTree Character::limbTree() const { return LimbTree(skeleton, limbFlags()); }

int Character::triangleCount() const {
  int n = 0;
  for (const MeshInstance& instance : meshes) n += instance.mesh.triangleCount();
  return n;
}

namespace {
// limbName(node), given the limbs' flags and how many limbs bear each node name.
std::string limbNameGiven(const Character& c, int node, const std::vector<bool>& flags, const std::map<std::string, int>& limbsNamed) {
  const int index = c.fileIndex(node);
  const std::string& nodeName = c.skeleton.node(node).name;
  const std::string suffix = "#" + std::to_string(index);
  if (nodeName.empty()) return suffix;
  const auto named = limbsNamed.find(nodeName);
  const int others = (named == limbsNamed.end() ? 0 : named->second) - (flags[static_cast<size_t>(node)] ? 1 : 0);
  return others > 0 ? nodeName + suffix : nodeName;
}

std::map<std::string, int> limbsByName(const Character& c, const std::vector<bool>& flags) {
  std::map<std::string, int> count;
  for (int node = 0; node < c.skeleton.nodeCount(); ++node)
    if (flags[static_cast<size_t>(node)]) ++count[c.skeleton.node(node).name];
  return count;
}
}  // namespace

std::vector<std::string> Character::limbNames() const {
  const std::vector<bool> flags = limbFlags();
  const std::map<std::string, int> named = limbsByName(*this, flags);
  std::vector<std::string> names(static_cast<size_t>(skeleton.nodeCount()));
  for (int node = 0; node < skeleton.nodeCount(); ++node)
    if (flags[static_cast<size_t>(node)]) names[static_cast<size_t>(node)] = limbNameGiven(*this, node, flags, named);
  return names;
}

std::vector<std::string> Character::jointNames() const {
  const std::vector<bool> every(static_cast<size_t>(skeleton.nodeCount()), true);
  const std::map<std::string, int> named = limbsByName(*this, every);
  std::vector<std::string> names = limbNames();  // a limb keeps the name it is reported by
  for (int node = 0; node < skeleton.nodeCount(); ++node)
    if (names[static_cast<size_t>(node)].empty()) names[static_cast<size_t>(node)] = limbNameGiven(*this, node, every, named);
  return names;
}

std::string Character::limbName(int node) const {
  const std::vector<bool> flags = limbFlags();
  return limbNameGiven(*this, node, flags, limbsByName(*this, flags));
}

Pose randomPose(const Character& c, Random& random, double freeAmplitude) {
  Pose pose = Pose::rest(c.skeleton);
  for (int i = 0; i < c.skeleton.nodeCount(); ++i) {
    if (c.skeleton.parent(i) < 0) continue;
    const JointLimits& limits = c.limits[static_cast<size_t>(i)];
    Quat offset;
    if (limits.isFree()) {
      const Vec3 axis(random.uniform(-1, 1), random.uniform(-1, 1), random.uniform(-1, 1));
      offset = axisAngle(glm::normalize(axis + Vec3(1e-9)), random.uniform(0.0, freeAmplitude));
    } else {
      offset = limits.random(random);
    }
    pose.rotations[static_cast<size_t>(i)] = c.skeleton.node(i).rest.rotation * offset;
  }
  return pose;
}

}  // namespace untangle
