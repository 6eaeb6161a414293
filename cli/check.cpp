// `untangle check FILE`: which limbs pass through which, at which samples (COLLISION_POLICY.md).
#include <algorithm>
#include <cstdio>
#include <iostream>

#include <nlohmann/json.hpp>

#include "commands.h"
#include "common.h"
#include "untangle/collision/backends.h"
#include "untangle/io/files.h"

namespace untangle::cli {
namespace {

struct CheckArgs {
  std::string file, animation, json;
  double fps = 30.0;
  int substeps = 1;
  double from = -1e300, to = 1e300;
  CollisionArgs collision;
};

std::string timeText(double t) {
  char s[32];
  std::snprintf(s, sizeof s, "%.4f", t);
  return s;
}

int run(const CheckArgs& args) {
  auto input = loadInput(args.file, args.animation);
  if (!input) return kBadInput;
  const auto& [asset, animation] = *input;
  const Character& c = asset.character;
  auto setup = makeSetup(args.file, c, args.collision);
  if (!setup) return kBadInput;
  auto backend = makeBackend(args.collision.backend, setup);
  const Clip* clip = animation >= 0 ? &asset.animations[static_cast<size_t>(animation)] : nullptr;
  std::vector<double> times = checkTimes(clip, args.fps, args.substeps);
  if (args.from > -1e300 || args.to < 1e300) {  // the grid restarts at --from and ends exactly at --to
    // Key times are stored as float: a time within 1 µs of the range counts as its end.
    const double from = std::clamp(args.from, times.front(), times.back()), to = std::clamp(args.to, times.front(), times.back());
    if (args.from > args.to || args.from > times.back() + 1e-6 || args.to < times.front() - 1e-6) {
      std::cerr << "untangle: " << args.file << ": --from " << args.from << " --to " << args.to << " lies outside the animation ("
                << times.front() << " to " << times.back() << " s)\n";
      return kBadInput;
    }
    times = sampleTimes(from, to, args.fps, args.substeps);
  }
  const std::vector<std::string> names = limbNames(c);
  // A pair reads "A x B" with the names in alphabetical order (as the scenarios' checker prints them).
  auto ordered = [&](const LimbPair& p) {
    const std::string& a = names[static_cast<size_t>(p.a)];
    const std::string& b = names[static_cast<size_t>(p.b)];
    return a <= b ? std::pair{a, b} : std::pair{b, a};
  };
  auto pairName = [&](const LimbPair& p) { const auto [a, b] = ordered(p); return a + " x " + b; };

  std::cout << args.file << ": " << (clip ? "animation " + std::to_string(animation) + (clip->name.empty() ? "" : " '" + clip->name + "'") : std::string("rest pose"))
            << ", " << times.size() << " samples at " << args.fps << " fps x " << args.substeps << ", backend " << backend->name()
            << ", skin " << setup->skin() << " m, " << setup->checkedPairs().size() << " limb pairs checked\n";
  Pose pose = Pose::rest(c.skeleton);
  std::vector<Mat4> world(static_cast<size_t>(c.skeleton.nodeCount()));
  std::vector<std::vector<LimbPair>> perSample(times.size());
  long long collisions = 0, colliding = 0;
  nlohmann::ordered_json samples = nlohmann::ordered_json::array();
  for (size_t s = 0; s < times.size(); ++s) {
    if (clip) samplePose(*clip, c.skeleton, times[s], pose);
    computeWorld(c.skeleton, pose, world);
    backend->setPose(world, pose);
    backend->collidingPairs(perSample[s]);
    if (perSample[s].empty()) continue;
    ++colliding;
    collisions += static_cast<long long>(perSample[s].size());
    std::cout << "t=" << timeText(times[s]) << " (sample " << s << "):";
    std::vector<std::pair<std::string, std::string>> list;
    for (const LimbPair& p : perSample[s]) list.push_back(ordered(p));
    std::sort(list.begin(), list.end());
    nlohmann::ordered_json pairs = nlohmann::ordered_json::array();
    for (size_t k = 0; k < list.size(); ++k) {
      std::cout << (k ? ", " : " ") << list[k].first << " x " << list[k].second;
      pairs.push_back({list[k].first, list[k].second});
    }
    std::cout << "\n";
    samples.push_back({{"sample", s}, {"time", times[s]}, {"pairs", pairs}});
  }
  const auto periods = intersectionPeriods(perSample);
  nlohmann::ordered_json periodJson = nlohmann::ordered_json::array();
  if (!periods.empty()) std::cout << "intersection periods:\n";
  for (const IntersectionPeriod& p : periods) {
    std::cout << "  " << pairName(p.pair) << ": " << timeText(times[static_cast<size_t>(p.first)]) << "-"
              << timeText(times[static_cast<size_t>(p.last)]) << " s (" << p.length() << " samples)\n";
    const auto [a, b] = ordered(p.pair);
    periodJson.push_back({{"pair", {a, b}},
                          {"from", times[static_cast<size_t>(p.first)]}, {"to", times[static_cast<size_t>(p.last)]},
                          {"samples", p.length()}});
  }
  if (!args.json.empty()) {
    const nlohmann::ordered_json report = {
        {"file", args.file}, {"animation", clip ? nlohmann::ordered_json(clip->name) : nlohmann::ordered_json()},
        {"fps", args.fps}, {"substeps", args.substeps}, {"backend", backend->name()}, {"skin", setup->skin()},
        {"samples", times.size()}, {"colliding_samples", colliding}, {"collisions", collisions},
        {"colliding", samples}, {"periods", periodJson}};
    if (auto s = io::writeTextFile(args.json, report.dump(2) + "\n"); !s) {
      std::cerr << "untangle: " << s.error().message << "\n";
      return kBadInput;
    }
  }
  std::cout << "samples=" << times.size() << " colliding_samples=" << colliding << " collisions=" << collisions << "\n";
  return collisions > 0 ? kProblem : kOk;
}

}  // namespace

void addCheck(CLI::App& app, int& exitCode) {
  auto* cmd = app.add_subcommand("check", "Report which limbs collide at which samples; exit 1 when any do");
  auto args = std::make_shared<CheckArgs>();
  cmd->add_option("FILE", args->file, ".gltf or .glb file")->required();
  cmd->add_option("--animation", args->animation, "animation name or index (default: the first)");
  cmd->add_option("--fps", args->fps, "frames per second (default 30)")->check(CLI::Range(0.001, 100000.0));
  cmd->add_option("--substeps", args->substeps, "samples per frame (default 1)")->check(CLI::Range(1, 1000));
  cmd->add_option("--from", args->from, "sample from this time (s) instead of the first key");
  cmd->add_option("--to", args->to, "sample up to this time (s) instead of the last key; --from t --to t checks t alone");
  cmd->add_option("--json", args->json, "also write the report as JSON to this file");
  addCollisionOptions(*cmd, args->collision);
  cmd->callback([args, &exitCode] { exitCode = run(*args); });
}

}  // namespace untangle::cli
