// `untangle check FILE`: which limbs pass through which, at which samples (docs/COLLISION_POLICY.md).
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <iostream>

#include <oneapi/tbb/task_arena.h>

#include "batch.h"
#include "commands.h"
#include "common.h"
#include "untangle/core/detect.h"
#include "untangle/io/files.h"
#include "untangle/io/report.h"

namespace untangle::cli {
namespace {

struct CheckArgs {
  std::vector<std::string> files;  ///< as given; one file and no --all runs `run`, else `runMany`
  BatchArgs batch;
  std::string file, animation, output;
  double fps = 30.0;
  int substeps = 1;
  double from = -INFINITY, to = INFINITY;
  InputArgs input;
  CollisionArgs collision;
};

int run(const CheckArgs& args) {
  auto input = loadInput(args.file, args.animation, args.input);
  if (!input) return kBadInput;
  const auto& [asset, animation] = *input;
  const std::vector<std::filesystem::path> inputs = withGivenFiles(io::sourceFiles(asset), args.collision);
  if (!args.output.empty())
    if (auto s = io::checkOutputPath(args.output, inputs); !s) return fail(s.error());
  const Character& c = asset.character;
  std::shared_ptr<const CollisionSetup> setup;  // on --threads: what `--policy learn` runs on
  tbb::task_arena(threadCount(args.batch.threads)).execute([&] { setup = makeSetup(args.file, c, asset.animations, args.collision); });
  if (!setup) return kBadInput;
  const Clip* clip = animation >= 0 ? &asset.animations[static_cast<size_t>(animation)] : nullptr;
  auto times = checkTimes(args.file, clip, args.fps, args.substeps, args.from, args.to);
  if (!times) return fail(times.error());

  std::cout << printable(args.file) << ": " << (clip ? "animation " + std::to_string(animation) + (clip->name.empty() ? "" : " '" + clip->name + "'") : std::string("rest pose"))
            << ", " << times->size() << " samples at " << args.fps << " fps x " << args.substeps << ", backend " << args.collision.backend
            << ", skin " << setup->skin() << " m, " << setup->checkedPairs().size() << " limb pairs checked\n";
  const SampleDetection detection = detectInParallel(c, clip, *times, args.collision.backend, setup, args.batch.threads);
  if (!detection.fault.empty()) return fail(args.file + ": " + (clip ? "animations[" + std::to_string(animation) + "]: " : "") + detection.fault);

  const std::vector<std::string> names = c.limbNames();
  auto pairName = [&](const LimbPair& p) { return pairText(names, p); };
  long long collisions = 0, colliding = 0;
  for (size_t s = 0; s < detection.perSample.size(); ++s) {
    const auto& pairs = detection.perSample[s];
    if (pairs.empty()) continue;
    ++colliding;
    collisions += static_cast<long long>(pairs.size());
    std::vector<std::string> list;
    for (const LimbPair& p : pairs) list.push_back(pairName(p));
    std::sort(list.begin(), list.end());
    std::cout << "t=" << timeText((*times)[s]) << " (sample " << s << "):";
    for (size_t k = 0; k < list.size(); ++k) std::cout << (k ? ", " : " ") << list[k];
    std::cout << "\n";
  }
  const auto periods = intersectionPeriods(detection.perSample);
  if (!periods.empty()) std::cout << "intersection periods:\n";
  for (const IntersectionPeriod& p : periods)
    std::cout << "  " << pairName(p.pair) << ": " << timeText((*times)[static_cast<size_t>(p.first)]) << "-"
              << timeText((*times)[static_cast<size_t>(p.last)]) << " s (" << p.length() << " samples)\n";
  if (!args.output.empty()) {
    const io::DetectionInfo info{args.collision.backend, args.fps, args.substeps, setup->skin(), args.collision.ignore, args.collision.policy};
    if (auto s = io::writeTextFile(args.output, io::checkReport(args.file, c, clip, info, *times, detection.perSample), inputs); !s)
      return fail(s.error());
  }
  std::cout << "samples=" << times->size() << " colliding_samples=" << colliding << " collisions=" << collisions << "\n";
  return collisions > 0 ? kProblem : kOk;
}

// Several files or --all: every clip in parallel, then the summary table on stdout (the per-sample
// lines of a single run would drown it; -o gives them all, as one JSON for the run).
int runMany(const CheckArgs& args) {
  // The report may not replace an input: the paths given are known now, the files they reference
  // once they have loaded.
  const std::vector<std::filesystem::path> given = withGivenFiles({args.files.begin(), args.files.end()}, args.collision);
  if (!args.output.empty())
    if (auto s = io::checkOutputPath(args.output, given); !s) return fail(s.error());
  BatchLoadOptions load;
  load.animation = args.animation;
  load.all = args.batch.all;
  load.restPoseWithoutAnimation = true;
  load.input = args.input;
  load.collision = args.collision;
  BatchOptions options;
  options.backend = args.collision.backend;
  options.threads = args.batch.threads;
  if (!args.output.empty())
    options.onLoaded = [&](std::span<const BatchInput> inputs) {
      return io::checkOutputPath(args.output, withGivenFiles(inputFiles(inputs), args.collision));
    };
  auto check = [&](const BatchJob& job, BatchContext& context) {
    const BatchInput& input = context.input();
    const Character& c = job.asset->character;
    const Clip* clip = job.animation >= 0 ? &job.asset->animations[static_cast<size_t>(job.animation)] : nullptr;
    auto times = checkTimes(input.path, clip, args.fps, args.substeps, args.from, args.to);
    if (!times) return errorResult(times.error().message);
    // The samples are independent: a long clip is split over the threads that are idle.
    const SampleDetection d = detectInParallel(c, clip, *times, context);
    if (!d.fault.empty()) return errorResult(input.path + ": " + (clip ? "animations[" + std::to_string(job.animation) + "]: " : "") + d.fault);
    const auto& perSample = d.perSample;
    BatchResult r;
    r.samples = static_cast<long long>(times->size());
    r.before = 0;
    for (const auto& pairs : perSample) r.before += static_cast<long long>(pairs.size());
    r.result = r.before > 0 ? "collides" : "free";
    r.exitCode = r.before > 0 ? kProblem : kOk;
    if (!args.output.empty()) {
      const io::DetectionInfo info{args.collision.backend, args.fps, args.substeps, input.setup->skin(), args.collision.ignore, args.collision.policy};
      r.report = io::checkReport(input.path, c, clip, info, *times, perSample);
    }
    return r;
  };
  const BatchRun run = runBatch(args.files, load, check, options);
  if (!run.refused.empty()) return fail(run.refused);
  if (!args.output.empty())
    if (auto s = io::writeTextFile(args.output, runsJson(run, "file"), withGivenFiles(inputFiles(run.inputs), args.collision)); !s)
      return fail(s.error());
  printTable(std::cout, run.results, {.samples = "samples", .before = "collisions", .after = nullptr, .changes = nullptr});
  return worstExitCode(run.results);
}

}  // namespace

void addCheck(CLI::App& app, int& exitCode) {
  auto* cmd = app.add_subcommand("check", "Report which limbs collide at which samples; exit 1 when any do");
  auto args = std::make_shared<CheckArgs>();
  cmd->add_option("FILE", args->files, ".gltf or .glb files (several, or --all: a summary table)")->required();
  auto* animation = cmd->add_option("--animation", args->animation, "animation name or index (default: the first)");
  cmd->add_option("--fps", args->fps, "frames per second")->check(CLI::Range(0.001, 100000.0) & kFinite);
  cmd->add_option("--substeps", args->substeps, "samples per frame")->check(kWhole)->check(CLI::Range(1, 1000));
  cmd->add_option("--from", args->from, "sample from this time (s) instead of the first key")->check(kFinite)->default_str("");
  cmd->add_option("--to", args->to, "sample up to this time (s) instead of the last key; --from t --to t checks t alone")
      ->check(kFinite)
      ->default_str("");
  cmd->add_option("-o,--output,--json", args->output,
                  "also write the report as JSON to this file (several clips: one file, {\"runs\": [a report per clip]})")
      ->check(kPath);
  addInputOptions(*cmd, args->input);
  addCollisionOptions(*cmd, args->collision);
  addBatchOptions(*cmd, args->batch, animation);
  cmd->callback([args, &exitCode] {
    if (args->files.size() == 1 && !args->batch.all) {
      args->file = args->files.front();
      exitCode = run(*args);
    } else {
      exitCode = runMany(*args);
    }
  });
}

}  // namespace untangle::cli
