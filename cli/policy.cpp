// `untangle policy FILE [-o POLICY.json]`: learns which limb pairs are not worth checking on this
// character (collision/policy.h) and writes them as a policy file (io/policy_file.h).
#include "policy.h"

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <iostream>
#include <map>
#include <unordered_map>

#include <oneapi/tbb/task_arena.h>

#include "commands.h"
#include "common.h"
#include "untangle/io/files.h"

namespace untangle::cli {

io::Result<std::vector<PolicyPair>> loadPolicy(const std::string& path, const std::string& file, const Character& character) {
  auto policy = io::readPolicyFile(path);
  if (!policy) return policy.error();
  const std::vector<std::string> names = character.limbNames();
  std::unordered_map<std::string, int> byName;
  for (size_t i = 0; i < names.size(); ++i)
    if (!names[i].empty()) byName.emplace(names[i], static_cast<int>(i));
  std::vector<PolicyPair> pairs;
  for (size_t i = 0; i < policy->disabled.size(); ++i) {
    const io::PolicyFileEntry& e = policy->disabled[i];
    const std::string where = path + ": disabled[" + std::to_string(i) + "]: ";
    int node[2] = {-1, -1};
    for (int k = 0; k < 2; ++k) {
      const std::string& name = k == 0 ? e.a : e.b;
      const auto it = byName.find(name);
      if (it == byName.end())
        return io::Error{where + (k == 0 ? "a" : "b") + ": no limb '" + name + "' in " + file + " (see `untangle info " + file + "`)"};
      node[k] = it->second;
    }
    if (node[0] == node[1]) return io::Error{where + "a and b are the same limb '" + e.a + "'"};
    PolicyPair p;
    p.pair = {std::min(node[0], node[1]), std::max(node[0], node[1])};
    if (!parsePolicyReason(e.reason, p.reason)) return io::Error{where + "unknown reason '" + e.reason + "'"};  // io checked it
    p.fraction = e.fraction;
    p.samples = static_cast<int>(std::min<long long>(e.samples, INT32_MAX));
    pairs.push_back(p);
  }
  return pairs;
}

io::Result<std::vector<PolicyPair>> policyFor(const std::string& path, const std::string& file, const Character& character,
                                             std::span<const Clip> clips) {
  if (path != kLearnPolicy) return loadPolicy(path, file, character);
  return learnPolicy(CollisionSetup::create(character, {}), clips, PolicyOptions{}).disabled;
}

std::shared_ptr<const CollisionSetup> setupWithPolicy(const Character& character, CollisionOptions options,
                                                      std::span<const PolicyPair> policy) {
  std::vector<LimbPair> byDefault;
  for (const PolicyPair& p : policy)
    (p.reason == PolicyReason::Adjacent || p.reason == PolicyReason::RestPose ? byDefault : options.ignore).push_back(p.pair);
  auto setup = CollisionSetup::create(character, options);
  const size_t before = options.ignore.size();
  for (const LimbPair& p : byDefault)
    if (setup->checked(p.a, p.b)) options.ignore.push_back(p);
  return options.ignore.size() == before ? setup : CollisionSetup::create(character, options);
}

io::PolicyFile policyFile(const LearnedPolicy& policy, const std::string& file, const Character& character) {
  io::PolicyFile out;
  out.file = std::filesystem::path(file).filename().string();
  out.samples = policy.options.samples;
  out.seed = policy.options.seed;
  out.amplitude = policy.options.amplitude;
  out.threshold = policy.options.threshold;
  out.clips = policy.options.clips;
  out.keyPoses = policy.keyPoses;
  out.checkedByDefault = policy.checkedByDefault;
  const std::vector<std::string> names = character.limbNames();
  for (const PolicyPair& p : policy.disabled) {
    std::string a = names[static_cast<size_t>(p.pair.a)], b = names[static_cast<size_t>(p.pair.b)];
    if (b < a) std::swap(a, b);
    out.disabled.push_back({a, b, std::string(policyReasonName(p.reason)), p.fraction, p.samples});
  }
  std::sort(out.disabled.begin(), out.disabled.end(),
            [](const io::PolicyFileEntry& x, const io::PolicyFileEntry& y) { return std::tie(x.a, x.b) < std::tie(y.a, y.b); });
  return out;
}

namespace {

struct PolicyArgs {
  std::string file, output;
  PolicyOptions options;
  bool noClips = false;
  bool fractions = false;
  int threads = 0;
  InputArgs input;
};

std::string percent(int hits, int samples) {
  char s[32];
  std::snprintf(s, sizeof s, "%.1f%%", samples > 0 ? 100.0 * hits / samples : 0.0);
  return s;
}

int run(PolicyArgs& args) {
  auto input = loadInput(args.file, "", args.input);
  if (!input) return kBadInput;
  const io::Asset& asset = input->first;
  const std::vector<std::filesystem::path> inputs = io::sourceFiles(asset);
  if (!args.output.empty())
    if (auto s = io::checkOutputPath(args.output, inputs); !s) return fail(s.error());
  const Character& c = asset.character;
  args.options.clips = !args.noClips;
  const auto start = std::chrono::steady_clock::now();
  const auto setup = CollisionSetup::create(c, {});
  LearnedPolicy policy;
  tbb::task_arena(threadCount(args.threads)).execute([&] { policy = learnPolicy(setup, asset.animations, args.options); });
  const double ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start).count();

  const std::vector<std::string> names = c.limbNames();
  auto pairName = [&](const LimbPair& p) { return pairText(names, p); };
  std::map<PolicyReason, int> counts;
  for (const PolicyPair& p : policy.disabled) ++counts[p.reason];
  const int randomPoses = args.options.samples - policy.randomFaults;
  std::cout << printable(args.file) << ": " << setup->limbs().size() << " limbs, " << policy.checkedByDefault << " pairs checked by default; "
            << randomPoses << " random poses (amplitude " << args.options.amplitude << " rad, seed " << args.options.seed << ")";
  if (args.options.clips)
    std::cout << ", " << policy.keyPoses << " key poses in " << asset.animations.size() << " clips"
              << (policy.keyPoses < args.options.minKeyPoses ? " (fewer than " + std::to_string(args.options.minKeyPoses) + ": not used)" : "");
  std::printf(", %.0f ms\n", ms);
  std::cout << "disabled: adjacent " << counts[PolicyReason::Adjacent] << ", rest-pose " << counts[PolicyReason::RestPose] << ", always "
            << counts[PolicyReason::Always] << ", always-in-clips " << counts[PolicyReason::AlwaysInClips] << "; "
            << policy.checkedByDefault - counts[PolicyReason::Always] - counts[PolicyReason::AlwaysInClips] << " pairs checked with the policy\n";
  for (const PolicyPair& p : policy.disabled)
    if (p.reason == PolicyReason::Always || p.reason == PolicyReason::AlwaysInClips)
      std::cout << "  " << pairName(p.pair) << ": " << policyReasonName(p.reason) << ", "
                << percent(static_cast<int>(p.fraction * p.samples + 0.5), p.samples) << " of " << p.samples << "\n";
  if (policy.keptByCap > 0)
    std::cout << "  " << policy.keptByCap << " more pairs qualified but stay checked: at most a third of the default pairs is disabled by learning\n";

  // The evidence for the pairs that stay checked: the largest fractions (with --fractions, every
  // pair checked by default, the disabled ones included).
  std::vector<PairFrequency> kept;
  for (const PairFrequency& f : policy.frequencies)
    if (args.fractions || !std::binary_search(policy.disabled.begin(), policy.disabled.end(), PolicyPair{f.pair},
                                              [](const PolicyPair& x, const PolicyPair& y) { return x.pair < y.pair; }))
      kept.push_back(f);
  std::vector<PairFrequency> byRandom(kept), byKeys(kept);
  std::stable_sort(byRandom.begin(), byRandom.end(), [](const auto& x, const auto& y) { return x.randomHits > y.randomHits; });
  std::stable_sort(byKeys.begin(), byKeys.end(), [](const auto& x, const auto& y) { return x.keyHits > y.keyHits; });
  const size_t shown = args.fractions ? kept.size() : std::min<size_t>(5, kept.size());
  const char* label = args.fractions ? "every pair checked by default" : "most frequent pairs that stay checked";
  if (shown > 0) {
    std::cout << label << ", random poses:";
    for (size_t i = 0; i < shown; ++i) std::cout << (i ? ", " : " ") << pairName(byRandom[i].pair) << " " << percent(byRandom[i].randomHits, randomPoses);
    std::cout << "\n";
    if (policy.keyPoses > 0) {
      std::cout << label << ", clip key poses:";
      for (size_t i = 0; i < shown; ++i) std::cout << (i ? ", " : " ") << pairName(byKeys[i].pair) << " " << percent(byKeys[i].keyHits, policy.keyPoses);
      std::cout << "\n";
    }
  }
  if (!args.output.empty()) {
    if (auto s = io::writeTextFile(args.output, io::policyJson(policyFile(policy, args.file, c)), inputs); !s) return fail(s.error());
    std::cout << "wrote " << printable(args.output) << "\n";
  }
  return kOk;
}

}  // namespace

void addPolicy(CLI::App& app, int& exitCode) {
  auto* cmd = app.add_subcommand("policy",
                                 "Learn which limb pairs are not worth checking (adjacent, colliding at rest, colliding in nearly "
                                 "every random pose or clip key pose) and write them as a policy file for --policy");
  auto args = std::make_shared<PolicyArgs>();
  cmd->add_option("FILE", args->file, ".gltf or .glb file")->required();
  cmd->add_option("-o,--output", args->output, "write the policy (JSON) to this file")->check(kPath);
  cmd->add_option("--samples", args->options.samples, "random poses to draw")->check(kWhole)->check(CLI::Range(1, 1000000));
  cmd->add_option("--seed", args->options.seed, "seed of the random poses");
  cmd->add_option("--amplitude", args->options.amplitude, "radians a free joint turns from rest, at most, in a random pose")
      ->check(CLI::Range(0.0, 3.14159266) & kFinite);
  cmd->add_option("--threshold", args->options.threshold, "fraction of the poses at which a pair counts as always colliding")
      ->check(CLI::Range(0.5, 1.0) & kFinite);
  cmd->add_flag("--no-clips", args->noClips, "learn from random poses only, not from the key poses of the file's animations");
  cmd->add_flag("--fractions", args->fractions, "print every checked pair's fractions, not only the five largest");
  cmd->add_option("--threads", args->threads, "the poses run in parallel on this many threads (0: all cores; at most the cores)")
      ->check(kWhole)
      ->check(CLI::Range(0, 4096));
  addInputOptions(*cmd, args->input);
  cmd->callback([args, &exitCode] { exitCode = run(*args); });
}

}  // namespace untangle::cli
