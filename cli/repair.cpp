// `untangle repair IN... -o OUT`: makes clips whose own keys collide free (core/repair.h), every
// clip asked for, on all cores, the rest of each file byte for byte as it was.
#include <chrono>
#include <iostream>
#include <sstream>

#include "batch.h"
#include "batch_output.h"
#include "commands.h"
#include "common.h"
#include "untangle/core/detect.h"
#include "untangle/core/repair.h"
#include "untangle/io/report.h"

namespace untangle::cli {
namespace {

struct RepairArgs {
  std::vector<std::string> inputs;
  std::string output, animation, report;
  double fps = 30.0;
  int substeps = 4;
  double maxTurn = 20.0;
  InputArgs input;
  CollisionArgs collision;
  BatchArgs batch;
};

// Where the repair is: "3 layers, 120 of 340 collisions left".
std::string repairProgressText(const RepairProgress& p) {
  const std::string layers = std::to_string(p.layers) + (p.layers == 1 ? " layer" : " layers");
  const std::string left = std::to_string(p.collisions) + " of " + std::to_string(p.collisionsBefore) + " collisions left";
  if (p.step == RepairProgress::Step::Repairing) return layers + ", " + left;
  if (p.step == RepairProgress::Step::Simplifying) return "simplifying " + layers;
  return left + ", looking at what it would take";
}

int run(const RepairArgs& args) {
  std::vector<std::string> extra;
  for (const auto& f : givenFiles(args.collision)) extra.push_back(f.string());
  auto outputs = planOutputs(args.inputs, args.output, args.report, extra);
  if (!outputs) return fail(outputs.error());
  BatchLoadOptions load;
  load.animation = args.animation;
  load.all = args.batch.all;
  load.noAnimation = "the file has no animation to repair";
  load.input = args.input;
  load.collision = args.collision;
  BatchOptions batch;
  batch.backend = args.collision.backend;
  batch.threads = args.batch.threads;
  batch.onLoaded = [&](std::span<const BatchInput> inputs) { return outputs->check(inputs); };
  // A repair's work is in its colliding periods, not its length: the clips that collide most
  // (counted at the frames, a quarter of the samples) start first, so that one long repair does
  // not start last and hold the batch's end.
  batch.estimate = [&](const BatchJob& job, BatchContext& context) {
    const Clip& clip = job.asset->animations[static_cast<size_t>(job.animation)];
    const auto times = checkTimes(context.input().path, &clip, args.fps, args.substeps);  // bounded, or the job reports why
    if (!times) return 0.0;
    std::vector<double> frames;
    for (size_t i = 0; i < times->size(); i += static_cast<size_t>(args.substeps)) frames.push_back((*times)[i]);
    const SampleDetection d = detectSamples(job.asset->character, &clip, frames, context.backend());
    return static_cast<double>(collisionCount(d.perSample)) + 1e-6 * static_cast<double>(frames.size());
  };
  RepairOptions options;
  options.fps = args.fps;
  options.substeps = args.substeps;
  options.planner.maxFreeTurn = radians(args.maxTurn);

  auto repairJob = [&](const BatchJob& job, BatchContext& context) {
    const auto started = std::chrono::steady_clock::now();
    const BatchInput& input = context.input();
    const Character& c = job.asset->character;
    const Clip& clip = job.asset->animations[static_cast<size_t>(job.animation)];
    if (auto times = checkTimes(input.path, &clip, args.fps, args.substeps); !times) return errorResult(times.error().message);
    CollisionBackend& backend = context.backend();
    RepairOptions mine = options;
    mine.progress = statusOf(context, repairProgressText);
    RepairResult result = repair(c, clip, backend, mine);
    if (!result.fault.empty()) return errorResult(input.path + ": animations[" + std::to_string(job.animation) + "]: " + result.fault);
    BatchResult r;
    r.samples = static_cast<long long>(result.times.size());
    r.before = collisionCount(result.before);
    r.after = collisionCount(result.after);
    r.changes = static_cast<long long>(result.windows.size());
    r.result = result.collisionFree() ? "free" : "collisions remain";
    r.exitCode = result.collisionFree() ? kOk : kProblem;
    if (!args.report.empty()) {
      const double ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - started).count();
      const io::RepairReportInfo info{input.path, outputs->perInput[job.file].string(),
                                      {std::string(backend.name()), args.fps, args.substeps, input.setup->skin(), args.collision.ignore, args.collision.policy}, ms};
      r.report = io::repairReport(c, clip, result, info);
    }
    const std::vector<std::string> names = c.limbNames();
    for (const RepairResult::Unfreed& u : result.unfreed) {
      std::ostringstream note;
      note << pairText(names, u.pair) << " at " << timeText(u.periodFrom) << "-" << timeText(u.periodTo) << " s: ";
      if (u.freedWithinDeg > 0.0 && u.freedWithinDeg <= args.maxTurn)
        note << "a pose within " << args.maxTurn << " degrees of the clip frees its frame at " << timeText(u.frameTime)
             << " s, but no layer over the period was kept (" << u.reason << ")";
      else if (u.freedWithinDeg > 0.0)
        note << "no free pose found within " << args.maxTurn << " degrees of the clip; one within " << u.freedWithinDeg
             << " frees its frame at " << timeText(u.frameTime) << " s (--max-turn " << u.freedWithinDeg << " may repair it)";
      else if (u.searchedDeg > 0.0)
        note << "no free pose found within " << u.searchedDeg << " degrees of the clip at its frame " << timeText(u.frameTime) << " s";
      else
        note << "not searched again (only the 8 longest periods are): " << u.reason;
      r.notes.push_back(note.str());
    }
    if (!result.windows.empty()) r.changed = std::move(result.clip);
    return r;
  };
  BatchRun run = runBatch(args.inputs, load, repairJob, batch);
  if (!run.refused.empty()) return fail(run.refused);
  auto files = writeOutputs(run, *outputs, "input");
  if (!files) return fail(files.error());
  printTable(std::cout, run.results, {.changes = "windows"});
  for (const BatchResult& r : run.results)
    for (const std::string& note : r.notes) std::cout << printable(r.file) << " " << r.clip << ": " << note << "\n";
  std::cout << "wrote " << *files << (*files == 1 ? " file" : " files")
            << (args.report.empty() ? std::string() : ", the report to " + printable(args.report))
            << (*files < args.inputs.size() ? " (a file with nothing repaired is not written)" : "") << "\n";
  return worstExitCode(run.results);
}

}  // namespace

void addRepair(CLI::App& app, int& exitCode) {
  auto* cmd = app.add_subcommand("repair", "Make clips whose own keys collide free: a smooth correction layered over each colliding period");
  auto args = std::make_shared<RepairArgs>();
  cmd->add_option("IN", args->inputs, ".gltf or .glb files")->required();
  cmd->add_option("-o,--output", args->output, "output file (same format as IN, every clip repaired in it); with several inputs, a folder")
      ->check(kPath)
      ->required();
  auto* animation = cmd->add_option("--animation", args->animation, "animation name or index (default: the first)");
  cmd->add_option("--fps", args->fps, "frame rate: keys added inside a window go on frames")->check(CLI::Range(0.001, 100000.0) & kFinite);
  cmd->add_option("--substeps", args->substeps, "detection samples per frame")->check(kWhole)->check(CLI::Range(1, 1000));
  cmd->add_option("--max-turn", args->maxTurn, "degrees a joint without limits may turn from the clip at a corrected frame")
      ->check(CLI::Range(0.1, 180.0) & kFinite);
  cmd->add_option("--report", args->report, "write the report (JSON, {\"runs\": [one per clip]}) to this file")->check(kPath);
  addInputOptions(*cmd, args->input);
  addCollisionOptions(*cmd, args->collision);
  addBatchOptions(*cmd, args->batch, animation);
  cmd->callback([args, &exitCode] { exitCode = run(*args); });
}

}  // namespace untangle::cli
