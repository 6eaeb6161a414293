// `untangle info FILE`: what untangle sees in a glTF file.
#include <cstdio>
#include <iomanip>
#include <iostream>
#include <sstream>

#include "commands.h"
#include "common.h"
#include "policy.h"
#include "untangle/collision/setup.h"
#include "untangle/io/gltf.h"

namespace untangle::cli {
namespace {

const char* interpolationName(Interpolation i) {
  return i == Interpolation::Step ? "STEP" : i == Interpolation::Linear ? "LINEAR" : "CUBICSPLINE";
}

void printLimbTree(const Character& c, const LimbTree& tree, const std::vector<std::string>& names,
                   const std::vector<int>& triangles, int limb, int depth) {
  std::cout << "  " << std::string(static_cast<size_t>(depth) * 2, ' ') << names[static_cast<size_t>(limb)] << " ("
            << triangles[static_cast<size_t>(limb)] << ")\n";
  for (int child : tree.limbChildren(limb)) printLimbTree(c, tree, names, triangles, child, depth + 1);
}

void printAnimations(const io::Asset& asset, const std::string& only) {
  std::cout << "animations (" << asset.animations.size() << "):\n";
  for (size_t a = 0; a < asset.animations.size(); ++a) {
    const Clip& clip = asset.animations[a];
    if (!only.empty() && clip.name != only && std::to_string(a) != only) continue;
    size_t keys = 0;
    std::map<std::string, int> modes, paths;
    for (const Track& t : clip.tracks) {
      keys = std::max(keys, t.times.size());
      ++modes[interpolationName(t.interpolation)];
      static const char* names[] = {"translation", "rotation", "scale", "weights"};
      ++paths[names[static_cast<int>(t.path)]];
    }
    std::cout << "  " << a << " " << (clip.name.empty() ? "(unnamed)" : "'" + clip.name + "'") << ": " << std::fixed
              << std::setprecision(4) << clip.startTime() << "-" << clip.endTime() << " s, " << clip.tracks.size()
              << " channels (";
    bool first = true;
    for (const auto& [p, n] : paths) std::cout << (first ? "" : ", ") << p << " " << n, first = false;
    std::cout << "), up to " << keys << " keys, ";
    first = true;
    for (const auto& [m, n] : modes) std::cout << (first ? "" : ", ") << m << (modes.size() > 1 ? " " + std::to_string(n) : ""), first = false;
    std::cout << "\n";
  }
}

// docs/COLLISION_POLICY.md rule 5 with the default options: every limb pair, checked or why not;
// with a policy file, the pairs it disables too, with its reason and evidence.
void printPairPolicy(const Character& c, const std::vector<std::string>& names, const std::string& policyPath,
                     const std::vector<PolicyPair>& policy) {
  const auto setup = setupWithPolicy(c, {}, policy);
  std::map<LimbPair, const PolicyPair*> byPair;
  for (const PolicyPair& p : policy) byPair.emplace(p.pair, &p);
  auto pairName = [&](int a, int b) { return names[static_cast<size_t>(a)] + " : " + names[static_cast<size_t>(b)]; };
  std::map<PairReason, std::vector<std::string>> byReason;
  std::map<PolicyReason, std::vector<std::string>> byPolicy;
  const auto limbs = setup->limbs();
  for (size_t i = 0; i < limbs.size(); ++i)
    for (size_t j = i + 1; j < limbs.size(); ++j) {
      const PairReason r = setup->reason(limbs[i], limbs[j]);
      const auto found = byPair.find({std::min(limbs[i], limbs[j]), std::max(limbs[i], limbs[j])});
      if (r == PairReason::Ignored && found != byPair.end()) {
        const PolicyPair& p = *found->second;
        char evidence[64] = "";
        if (p.fraction >= 0.0) std::snprintf(evidence, sizeof evidence, " (%.1f%% of %d poses)", 100.0 * p.fraction, p.samples);
        byPolicy[p.reason].push_back(pairName(limbs[i], limbs[j]) + evidence);
      } else {
        byReason[r].push_back(pairName(limbs[i], limbs[j]));
      }
    }
  std::cout << "pair policy (no skin offset; triangle pairs of one mesh sharing a welded vertex are never tested):\n";
  for (PairReason r : {PairReason::Checked, PairReason::Adjacent, PairReason::RestPose, PairReason::Ignored}) {
    const auto& list = byReason[r];
    std::cout << "  " << (r == PairReason::Checked ? "checked" : std::string("skipped, ") + pairReasonName(r)) << " (" << list.size() << ")"
              << (list.empty() ? "" : ":") << "\n";
    for (const std::string& p : list) std::cout << "    " << p << "\n";
  }
  if (policyPath.empty()) return;
  // Pairs the setup skips for rule 5a/5b anyway stay listed above under that reason.
  size_t count = 0;
  for (const auto& [r, list] : byPolicy) count += list.size();
  std::cout << "  skipped, disabled by the policy " << policyPath << " (" << count << ")" << (count ? ":" : "") << "\n";
  for (const auto& [r, list] : byPolicy) {
    std::cout << "    " << policyReasonName(r) << " (" << list.size() << "):\n";
    for (const std::string& p : list) std::cout << "      " << p << "\n";
  }
}

int run(const std::string& file, const std::string& animation, const InputArgs& args, const std::string& policyPath) {
  auto input = loadInput(file, animation, args);
  if (!input) return kBadInput;
  std::vector<PolicyPair> policy;
  if (!policyPath.empty()) {
    auto loaded = policyFor(policyPath, file, input->first.character, input->first.animations);
    if (!loaded) return fail(loaded.error());
    policy = std::move(*loaded);
  }
  const io::Asset* asset = &input->first;
  const Character& c = asset->character;
  const Skeleton& s = c.skeleton;
  const LimbTree tree = c.limbTree();
  const std::vector<int> triangles = c.trianglesPerNode();
  std::vector<std::string> names = c.limbNames();
  for (int i = 0; i < s.nodeCount(); ++i)
    if (names[static_cast<size_t>(i)].empty())
      names[static_cast<size_t>(i)] = s.node(i).name.empty() ? "#" + std::to_string(c.sourceIndex[static_cast<size_t>(i)]) : s.node(i).name;

  std::cout << printable(file) << "\n";
  std::cout << "nodes (" << s.nodeCount() << "), as nodes[index] name <- parent:\n";
  for (int i = 0; i < s.nodeCount(); ++i) {
    const int p = s.parent(i);
    std::cout << "  nodes[" << c.sourceIndex[static_cast<size_t>(i)] << "] " << names[static_cast<size_t>(i)];
    if (p >= 0) std::cout << " <- " << names[static_cast<size_t>(p)];
    if (!c.limits[static_cast<size_t>(i)].isFree()) std::cout << "  [" << c.limits[static_cast<size_t>(i)].dofCount() << " DOF]";
    std::cout << "\n";
  }
  std::cout << "meshes (" << c.meshes.size() << "):\n";
  for (const MeshInstance& m : c.meshes)
    std::cout << "  " << m.label << ": " << (m.skinned() ? "skinned, " + std::to_string(m.joints.size()) + " joints" : "rigid")
              << ", " << m.mesh.vertexCount() << " vertices, " << m.mesh.triangleCount() << " triangles"
              << (m.morphTargets.empty() ? "" : ", " + std::to_string(m.morphTargets.size()) + " morph targets") << "\n";
  std::cout << "limbs (" << tree.limbs().size() << ", " << c.triangleCount() << " triangles), as a tree with triangle counts:\n";
  for (int limb : tree.limbs())
    if (tree.limbParent(limb) < 0) printLimbTree(c, tree, names, triangles, limb, 0);
  std::cout << "members (" << tree.members().size() << "):\n";
  for (const auto& member : tree.members()) {
    std::cout << " ";
    for (size_t k = 0; k < member.size(); ++k) std::cout << (k ? " > " : " ") << names[static_cast<size_t>(member[k])];
    std::cout << "\n";
  }
  printAnimations(*asset, animation);
  printPairPolicy(c, names, policyPath, policy);
  return kOk;
}

}  // namespace

void addInfo(CLI::App& app, int& exitCode) {
  auto* cmd = app.add_subcommand("info", "Print the nodes, limbs, limb tree, members, animations and pair policy of a glTF file");
  struct Args {
    std::string file, animation, policy;
    InputArgs input;
  };
  auto args = std::make_shared<Args>();
  cmd->add_option("FILE", args->file, ".gltf or .glb file")->required();
  cmd->add_option("--animation", args->animation, "only this animation (name or index)");
  cmd->add_option("--policy", args->policy, "also show the pairs this policy file (`untangle policy`) disables, and why; `learn`: the policy learned from this file")
      ->check(kPath);
  addInputOptions(*cmd, args->input);
  cmd->callback([args, &exitCode] { exitCode = run(args->file, args->animation, args->input, args->policy); });
}

}  // namespace untangle::cli
