// `untangle solve IN -o OUT`: adds the sub-keyframes that take the limbs around each other.
#include <chrono>
#include <cmath>
#include <cstdio>
#include <iostream>
#include <set>

#include <nlohmann/json.hpp>

#include "solve.h"

#include "commands.h"
#include "untangle/collision/backends.h"
#include "untangle/core/planner.h"
#include "untangle/render/sheet.h"
#include "untangle/io/files.h"

namespace untangle::cli {
namespace {

using json = nlohmann::ordered_json;


json collisionsJson(const PlanResult& r, const std::vector<std::vector<LimbPair>>& perSample, const std::vector<std::string>& names,
                    const LimbTree& tree, int substeps) {
  long long collisions = 0, colliding = 0;
  json samples = json::array();
  for (size_t s = 0; s < perSample.size(); ++s) {
    if (perSample[s].empty()) continue;
    ++colliding;
    collisions += static_cast<long long>(perSample[s].size());
    json pairs = json::array();
    for (const LimbPair& p : perSample[s]) {
      json members = json::array();
      for (size_t m = 0; m < tree.members().size(); ++m)
        if (LimbTree::positionInMember(tree.members()[m], p.a) >= 0 || LimbTree::positionInMember(tree.members()[m], p.b) >= 0)
          members.push_back(names[static_cast<size_t>(tree.members()[m].back())]);
      pairs.push_back({{"limbs", {names[static_cast<size_t>(p.a)], names[static_cast<size_t>(p.b)]}}, {"members", members}});
    }
    samples.push_back({{"sample", s}, {"frame", static_cast<double>(s) / substeps}, {"time", r.times[s]}, {"pairs", pairs}});
  }
  json periods = json::array();
  for (const IntersectionPeriod& p : intersectionPeriods(perSample))
    periods.push_back({{"limbs", {names[static_cast<size_t>(p.pair.a)], names[static_cast<size_t>(p.pair.b)]}},
                       {"from", r.times[static_cast<size_t>(p.first)]}, {"to", r.times[static_cast<size_t>(p.last)]}, {"samples", p.length()}});
  return {{"samples", perSample.size()}, {"colliding_samples", colliding}, {"collisions", collisions}, {"periods", periods}, {"colliding", samples}};
}

// Deviation of the solved motion from the plain interpolation, over every sample.
json qualityJson(const Character& c, const Clip& plain, const Clip& solved, const std::vector<double>& times, const LimbTree& tree) {
  double maxAngle = 0.0, sumAngle = 0.0, maxDisplacement = 0.0;
  long long count = 0;
  Pose a, b;
  std::vector<Mat4> wa(static_cast<size_t>(c.skeleton.nodeCount())), wb(wa.size());
  for (double t : times) {
    samplePose(plain, c.skeleton, t, a);
    samplePose(solved, c.skeleton, t, b);
    computeWorld(c.skeleton, a, wa);
    computeWorld(c.skeleton, b, wb);
    for (int limb : tree.limbs()) {
      const double angle = degrees(angleBetween(a.rotations[static_cast<size_t>(limb)], b.rotations[static_cast<size_t>(limb)]));
      maxAngle = std::max(maxAngle, angle);
      sumAngle += angle;
      ++count;
      maxDisplacement = std::max(maxDisplacement, glm::length(Vec3(wa[static_cast<size_t>(limb)][3]) - Vec3(wb[static_cast<size_t>(limb)][3])));
    }
  }
  return {{"max_joint_angle_change_deg", maxAngle}, {"mean_joint_angle_change_deg", count ? sumAngle / static_cast<double>(count) : 0.0},
          {"max_joint_displacement_m", maxDisplacement}};
}

long long countCollisions(const std::vector<std::vector<LimbPair>>& perSample) {
  long long n = 0;
  for (const auto& s : perSample) n += static_cast<long long>(s.size());
  return n;
}

void printSummary(const SolveArgs& args, const PlanResult& result, std::string_view backend, double totalMs, double planMs) {
  std::cout << args.input << ": " << result.times.size() << " samples (" << args.fps << " fps x " << args.substeps << "), backend "
            << backend << "\n";
  std::cout << "  collisions before: " << countCollisions(result.before) << "\n";
  std::cout << "  sub-keyframes: " << result.subkeyTimes.size();
  const double t0 = result.times.front();
  for (size_t i = 0; i < result.subkeyTimes.size(); ++i)
    std::cout << (i ? ", " : " at ") << "frame " << std::lround((result.subkeyTimes[i] - t0) * args.fps) << " (t=" << result.subkeyTimes[i] << ")";
  std::cout << "\n  collisions after: " << countCollisions(result.after) << "\n";
  if (!result.collisionFree()) {
    std::set<double> frames;
    for (size_t s = 0; s < result.after.size(); ++s)
      if (!result.after[s].empty()) frames.insert(result.times[s]);
    std::cout << "  still colliding from t=" << *frames.begin() << " to t=" << *frames.rbegin() << ": add a key there (see the report)\n";
  }
  std::printf("  time: %.1f ms (planning %.1f ms)\n  wrote %s\n", totalMs, planMs, args.output.c_str());
}

void setInterpolation(Clip& clip, const std::string& mode) {
  for (Track& t : clip.tracks) {
    if (t.path != TrackPath::Rotation || mode == "keep") continue;
    if (mode == "cubic") {
      makeCatmullRom(t);
    } else {
      t.interpolation = Interpolation::Linear;
      t.inTangents.clear();
      t.outTangents.clear();
    }
  }
}

int run(const SolveArgs& args) {
  auto input = loadInput(args.input, args.animation);
  if (!input) return kBadInput;
  auto& [asset, animation] = *input;
  if (animation < 0) {
    std::cerr << "untangle: " << args.input << ": animations: the file has no animation to solve\n";
    return kBadInput;
  }
  if (!args.limits.empty())
    if (auto s = io::applyLimitsFile(args.limits, asset.character); !s) {
      std::cerr << "untangle: " << s.error().message << "\n";
      return kBadInput;
    }
  return solveAsset(asset, animation, args);
}

}  // namespace

int solveAsset(const io::Asset& asset, int animation, const SolveArgs& args, SolveSummary* summary) {
  const auto started = std::chrono::steady_clock::now();
  const Character& c = asset.character;
  auto setup = makeSetup(args.input, c, args.collision);
  if (!setup) return kBadInput;
  auto backend = makeBackend(args.collision.backend, setup);
  Clip clip = asset.animations[static_cast<size_t>(animation)];
  setInterpolation(clip, args.interpolation);
  PlannerOptions options;
  options.fps = args.fps;
  options.substeps = args.substeps;
  options.maxSubkeys = args.maxSubkeys;
  const auto planStart = std::chrono::steady_clock::now();
  const PlanResult result = plan(c, clip, *backend, options);
  const double planMs = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - planStart).count();

  if (auto s = io::save(asset, animation, result.clip, args.output, {.inPlace = args.inPlace}); !s) {
    std::cerr << "untangle: " << s.error().message << "\n";
    return kBadInput;
  }
  const std::vector<std::string> names = limbNames(c);
  const LimbTree tree = c.limbTree();
  if (summary) *summary = {countCollisions(result.before), countCollisions(result.after), result.subkeyTimes.size(), planMs};
  const double totalMs = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - started).count();
  if (!args.quiet) printSummary(args, result, backend->name(), totalMs, planMs);

  if (!args.report.empty()) {
    json corrections = json::array();
    for (const Correction& k : result.corrections) {
      json fixed = json::array(), changed = json::array();
      for (int f : k.fixedLimbs) fixed.push_back(names[static_cast<size_t>(f)]);
      for (int j : k.changedJoints) changed.push_back(c.skeleton.node(j).name);
      corrections.push_back({{"time", k.time}, {"frame", k.frame},
                             {"period", {{"limbs", {names[static_cast<size_t>(k.pair.a)], names[static_cast<size_t>(k.pair.b)]}}, {"from", k.periodFrom}, {"to", k.periodTo}}},
                             {"member", k.member < 0 ? json() : json(names[static_cast<size_t>(tree.members()[static_cast<size_t>(k.member)].back())])},
                             {"starting_limb", k.startLimb < 0 ? json() : json(names[static_cast<size_t>(k.startLimb)])},
                             {"fixed_limbs", fixed}, {"candidates_tried", k.candidatesTried}, {"changed_joints", changed},
                             {"result", k.success ? "sub-keyframe" : "failed"}});
    }
    json subkeys = json::array();
    for (double t : result.subkeyTimes)
      subkeys.push_back({{"time", t}, {"frame", std::lround((t - result.times.front()) * args.fps)}});
    const json report = {
        {"input", args.input}, {"output", args.output},
        {"options", {{"animation", clip.name}, {"fps", args.fps}, {"substeps", args.substeps}, {"backend", backend->name()},
                     {"interpolation", args.interpolation}, {"skin", setup->skin()}, {"max_subkeys", args.maxSubkeys},
                     {"limits", args.limits.empty() ? "as the file gives (joints without limits: free within max_free_turn_deg)" : args.limits},
                     {"max_free_turn_deg", degrees(options.maxFreeTurn)}}},
        {"before", collisionsJson(result, result.before, names, tree, args.substeps)},
        {"corrections", corrections},
        {"subkeyframes", subkeys},
        {"after", collisionsJson(result, result.after, names, tree, args.substeps)},
        {"collision_free", result.collisionFree()},
        {"quality", qualityJson(c, clip, result.clip, result.times, tree)},
        {"timings", {{"plan_ms", planMs}, {"total_ms", totalMs}}}};
    if (auto s = io::writeTextFile(args.report, report.dump(2) + "\n"); !s) {
      std::cerr << "untangle: " << s.error().message << "\n";
      return kBadInput;
    }
  }
  if (!args.sheet.empty()) {
    const std::vector<double> keys = clip.keyTimes();
    const std::vector<SheetRow> rows = {{&clip, keys, {}}, {&result.clip, keys, result.subkeyTimes}};
    SheetOptions sheet;
    sheet.fps = args.fps;
    if (auto s = writePng(args.sheet, renderSheet(*setup, *backend, rows, sheet)); !s) {
      std::cerr << "untangle: " << s.error().message << "\n";
      return kBadInput;
    }
  }
  return result.collisionFree() ? kOk : kProblem;
}

void addSolve(CLI::App& app, int& exitCode) {
  auto* cmd = app.add_subcommand("solve", "Add sub-keyframes so that no limb passes through another; exit 1 when collisions remain");
  auto args = std::make_shared<SolveArgs>();
  cmd->add_option("IN", args->input, ".gltf or .glb file")->required();
  cmd->add_option("-o,--output", args->output, "output file (same format as IN)")->required();
  cmd->add_option("--animation", args->animation, "animation name or index (default: the first)");
  cmd->add_option("--fps", args->fps, "frame rate; sub-keyframes go on frames (default 30)")->check(CLI::Range(0.001, 100000.0));
  cmd->add_option("--substeps", args->substeps, "detection samples per frame (default 4)")->check(CLI::Range(1, 1000));
  cmd->add_option("--interpolation", args->interpolation, "keep the file's, or linear (slerp), or cubic (Catmull-Rom CUBICSPLINE)")
      ->check(CLI::IsMember({"keep", "linear", "cubic"}));
  cmd->add_option("--max-subkeys", args->maxSubkeys, "at most this many sub-keyframes (default 32)")->check(CLI::Range(0, 10000));
  cmd->add_option("--report", args->report, "write the report (JSON) to this file");
  cmd->add_option("--limits", args->limits, "joint limits JSON: {joint name: \"free\" | \"fixed\" | [{axis, min, max}...]}");
  cmd->add_flag("--in-place", args->inPlace, "allow OUT to be IN");
  cmd->add_option("--sheet", args->sheet, "also write a PNG contact sheet: plain interpolation above, solved below");
  addCollisionOptions(*cmd, args->collision);
  cmd->callback([args, &exitCode] { exitCode = run(*args); });
}

}  // namespace untangle::cli
