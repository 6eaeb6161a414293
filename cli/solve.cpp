// `untangle solve IN -o OUT`: adds the sub-keyframes that take the limbs around each other.
#include <chrono>
#include <cmath>
#include <cstdio>
#include <iostream>
#include <memory>
#include <set>

#include <unistd.h>

#include <oneapi/tbb/task_arena.h>

#include "solve.h"

#include "batch_output.h"
#include "commands.h"
#include "untangle/collision/backends.h"
#include "untangle/core/motion_quality.h"
#include "untangle/core/text.h"
#include "untangle/core/planner.h"
#include "untangle/io/files.h"
#include "untangle/io/report.h"
#include "untangle/render/sheet.h"

namespace untangle::cli {
namespace {

// The paths solve writes (OUT, and the report and the sheet when asked).
std::vector<std::filesystem::path> outputPaths(const SolveArgs& args) {
  std::vector<std::filesystem::path> paths = {args.output};
  for (const std::string* p : {&args.report, &args.sheet})
    if (!p->empty()) paths.emplace_back(*p);
  return paths;
}

// Where the plan is: "2 sub-keyframes, 40 of 121 collisions left".
std::string planProgressText(const PlanProgress& p) {
  const std::string keys = std::to_string(p.subkeys) + (p.subkeys == 1 ? " sub-keyframe" : " sub-keyframes");
  if (p.step == PlanProgress::Step::Correcting)
    return keys + ", " + std::to_string(p.collisions) + " of " + std::to_string(p.collisionsBefore) + " collisions left";
  if (p.step == PlanProgress::Step::Simplifying) return "simplifying " + keys;
  return "polishing sub-keyframe " + std::to_string(p.polished + 1) + " of " + std::to_string(p.subkeys);
}

// On a terminal, where the plan is, on one line of stderr at most ten times a second (a long clip
// plans for minutes); clear() takes the line away before the summary.
class PlanProgressLine {
 public:
  explicit PlanProgressLine(std::string clip) : clip_(std::move(clip)) {}
  void operator()(const PlanProgress& p) {
    const auto now = std::chrono::steady_clock::now();
    if (drawn_ && now - last_ < std::chrono::milliseconds(100)) return;
    last_ = now;
    drawn_ = true;
    // One row of the terminal, or the rows of every redraw pile up above the summary.
    const std::string line = fitColumns("solving " + clip_ + ": " + planProgressText(p), terminalColumns(2) - 1);
    std::fprintf(stderr, "\r\033[K%s", line.c_str());
    std::fflush(stderr);
  }
  void clear() {
    if (drawn_) std::fprintf(stderr, "\r\033[K");
    drawn_ = false;
  }

 private:
  std::string clip_;
  bool drawn_ = false;
  std::chrono::steady_clock::time_point last_;
};

}  // namespace

// A .gltf written to another folder reaches its input's external buffers and images through
// "../", which the loader reads only when asked: say so once, rather than leave a file that
// `untangle check` refuses without a reason the user can see.
void warnIfOutsideUris(const io::Asset& asset, const std::filesystem::path& out) {
  const std::vector<std::filesystem::path> sources = io::sourceFiles(asset);
  std::error_code ec;
  const std::filesystem::path folder = std::filesystem::absolute(out, ec).parent_path().lexically_normal();
  for (size_t i = 1; i < sources.size() && !ec; ++i) {
    const auto relative = std::filesystem::absolute(sources[i], ec).lexically_normal().lexically_relative(folder);
    if (!ec && !relative.empty() && *relative.begin() == "..") {
      std::cerr << "note: " << printable(out.string()) << " reads " << printable(relative.generic_string())
                << " outside its folder; untangle reads it back with --allow-outside-uris\n";
      return;
    }
  }
}

void printSummary(const SolveArgs& args, const Skeleton& skeleton, const Clip& clip, const PlanResult& result, std::string_view backend,
                  double totalMs, double planMs) {
  std::cout << printable(args.input) << ": " << result.times.size() << " samples (" << args.fps << " fps x " << args.substeps << "), backend "
            << backend << "\n";
  std::cout << "  collisions before: " << collisionCount(result.before) << "\n";
  std::cout << "  sub-keyframes: " << result.subkeyTimes.size();
  const double t0 = result.times.front();
  for (size_t i = 0; i < result.subkeyTimes.size(); ++i)
    std::cout << (i ? ", " : " at ") << "frame " << std::lround((result.subkeyTimes[i] - t0) * args.fps) << " (t=" << result.subkeyTimes[i] << ")";
  std::cout << "\n  collisions after: " << collisionCount(result.after) << "\n";
  const MotionFigures plain = motionFigures(skeleton, clip, args.fps, args.substeps);
  const MotionFigures solved = motionFigures(skeleton, result.clip, args.fps, args.substeps, &clip);
  std::printf("  motion: effort %.0f -> %.0f rad²/s³, peak acceleration %.0f -> %.0f rad/s², deviation from the plain interpolation max %.1f°, mean %.2f°\n",
              plain.effort, solved.effort, plain.peakAccel, solved.peakAccel, solved.deviationMaxDeg, solved.deviationMeanDeg);
  if (!result.collisionFree()) {
    std::set<double> frames;
    for (size_t s = 0; s < result.after.size(); ++s)
      if (!result.after[s].empty()) frames.insert(result.times[s]);
    std::cout << "  still colliding " << (frames.size() == 1 ? "at t=" + formatNumber(*frames.begin())
                                                            : "from t=" + formatNumber(*frames.begin()) + " to t=" + formatNumber(*frames.rbegin()))
              << ": " << result.unsolved
              << (result.subkeyLimitReached && result.subkeyLimit < 10000 ? " (--max-subkeys raises it)" : "") << " (see the report)\n";
  }
  std::printf("  time: %.1f ms (planning %.1f ms)\n  wrote", totalMs, planMs);
  for (const auto& p : outputPaths(args)) std::cout << " " << printable(p.string());
  std::cout << "\n";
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
  auto input = loadInput(args.input, args.animation, args.inputOptions);
  if (!input) return kBadInput;
  auto& [asset, animation] = *input;
  if (animation < 0) return fail(args.input + ": animations: the file has no animation to solve");
  if (!args.limits.empty())
    if (auto s = io::applyLimitsFile(args.limits, asset.character); !s) return fail(s.error());
  return solveAsset(asset, animation, args);
}

int solveAsset(const io::Asset& asset, int animation, const SolveArgs& args, SolveSummary* summary) {
  const auto started = std::chrono::steady_clock::now();
  // Every output path is checked before the work, and written together after it: a run that
  // fails writes nothing, and no output replaces an input or another output.
  std::vector<std::filesystem::path> reserved = io::sourceFiles(asset);
  if (args.inPlace) reserved.erase(reserved.begin());  // OUT may replace IN, nothing else may
  else if (io::sameFile(args.output, asset.path)) return fail(args.output + ": is the input file; choose another output or pass --in-place");
  if (!args.limits.empty()) reserved.emplace_back(args.limits);
  for (auto& f : givenFiles(args.collision)) reserved.push_back(std::move(f));
  if (auto s = io::checkOutputPaths(outputPaths(args), reserved); !s) return fail(s.error());
  const Character& c = asset.character;
  std::shared_ptr<const CollisionSetup> setup;  // on --threads: what `--policy learn` runs on
  tbb::task_arena(threadCount(args.batch.threads)).execute([&] { setup = makeSetup(args.input, c, asset.animations, args.collision); });
  if (!setup) return kBadInput;
  auto backend = makeBackend(args.collision.backend, setup);
  Clip clip = asset.animations[static_cast<size_t>(animation)];
  if (auto times = checkTimes(args.input, &clip, args.fps, args.substeps); !times) return fail(times.error());
  setInterpolation(clip, args.interpolation);
  PlannerOptions options;
  options.fps = args.fps;
  options.substeps = args.substeps;
  options.maxSubkeys = args.maxSubkeys;
  if (threadCount(args.batch.threads) > 1) options.parallel = parallelOn(args.collision.backend, setup, args.batch.threads);
  auto line = std::make_shared<PlanProgressLine>(clipLabel(&asset, animation));
  if (!args.quiet && ::isatty(2) == 1) options.progress = [line](const PlanProgress& p) { (*line)(p); };
  const auto planStart = std::chrono::steady_clock::now();
  const PlanResult result = plan(c, clip, *backend, options);
  options.parallel = nullptr;  // releases its threads' backends
  line->clear();
  const double planMs = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - planStart).count();
  if (!result.fault.empty()) return fail(args.input + ": animations[" + std::to_string(animation) + "]: " + result.fault);

  std::vector<io::OutputFile> files;
  auto solved = io::saveFile(asset, animation, result.clip, args.output, {.inPlace = args.inPlace});
  if (!solved) return fail(solved.error());
  files.push_back(std::move(*solved));
  const double totalMs = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - started).count();
  if (!args.report.empty()) {
    io::SolveReportInfo info{args.input, args.output, args.interpolation, args.limits,
                             {std::string(backend->name()), args.fps, args.substeps, setup->skin(), args.collision.ignore, args.collision.policy},
                             result.subkeyLimit, degrees(options.maxFreeTurn), planMs, totalMs};
    const std::string report = io::solveReport(c, clip, result, info);
    files.push_back({args.report, {report.begin(), report.end()}});
  }
  if (!args.sheet.empty()) {
    const std::vector<double> keys = clip.keyTimes();
    const std::vector<SheetRow> rows = {{&clip, keys, {}}, {&result.clip, keys, result.subkeyTimes}};
    SheetOptions sheet;
    sheet.fps = args.fps;
    auto png = encodePng(args.sheet, renderSheet(*setup, *backend, rows, sheet));
    if (!png) return fail(png.error());
    files.push_back(std::move(*png));
  }
  if (auto s = io::writeFiles(files, reserved); !s) return fail(s.error());
  if (summary) *summary = {collisionCount(result.before), collisionCount(result.after), result.subkeyTimes.size(), planMs};
  if (!args.quiet) printSummary(args, c.skeleton, clip, result, backend->name(), totalMs, planMs);
  std::cout.flush();
  warnIfOutsideUris(asset, args.output);
  return result.collisionFree() ? kOk : kProblem;
}

int solveBatch(const SolveArgs& args) {
  if (args.inPlace) return fail("--in-place takes one input and one clip; with several inputs or --all, -o names a folder");
  if (!args.sheet.empty()) return fail("--sheet takes one input and one clip; draw a solved clip with `untangle sheet`");
  std::vector<std::string> extra = {args.limits};
  for (const auto& f : givenFiles(args.collision)) extra.push_back(f.string());
  auto outputs = planOutputs(args.inputs, args.output, args.report, extra, true);
  if (!outputs) return fail(outputs.error());

  BatchLoadOptions load;
  load.animation = args.animation;
  load.all = args.batch.all;
  load.noAnimation = "the file has no animation to solve";
  load.input = args.inputOptions;
  load.collision = args.collision;
  if (!args.limits.empty()) load.prepare = [&](io::Asset& asset) { return io::applyLimitsFile(args.limits, asset.character); };
  BatchOptions batch;
  batch.backend = args.collision.backend;
  batch.threads = args.batch.threads;
  batch.onLoaded = [&](std::span<const BatchInput> inputs) { return outputs->check(inputs); };
  PlannerOptions options;
  options.fps = args.fps;
  options.substeps = args.substeps;
  options.maxSubkeys = args.maxSubkeys;
  auto solve = [&](const BatchJob& job, BatchContext& context) {
    const auto started = std::chrono::steady_clock::now();
    const BatchInput& input = context.input();
    const Character& c = job.asset->character;
    Clip clip = job.asset->animations[static_cast<size_t>(job.animation)];
    if (auto times = checkTimes(input.path, &clip, args.fps, args.substeps); !times) return errorResult(times.error().message);
    setInterpolation(clip, args.interpolation);
    CollisionBackend& backend = context.backend();
    PlannerOptions mine = options;
    mine.progress = statusOf(context, planProgressText);
    if (threadCount(args.batch.threads) > 1)
      mine.parallel = [&context](size_t n, size_t grain, const auto& fn) { context.parallelChunks(n, grain, fn); };
    const auto planStart = std::chrono::steady_clock::now();
    PlanResult result = plan(c, clip, backend, mine);
    const double planMs = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - planStart).count();
    if (!result.fault.empty()) return errorResult(input.path + ": animations[" + std::to_string(job.animation) + "]: " + result.fault);
    BatchResult r;
    r.samples = static_cast<long long>(result.times.size());
    r.before = collisionCount(result.before);
    r.after = collisionCount(result.after);
    r.changes = static_cast<long long>(result.subkeyTimes.size());
    r.result = result.collisionFree() ? "free" : "collisions remain";
    r.exitCode = result.collisionFree() ? kOk : kProblem;
    if (!args.report.empty()) {
      const double totalMs = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - started).count();
      io::SolveReportInfo info{input.path, outputs->perInput[job.file].string(), args.interpolation, args.limits,
                               {std::string(backend.name()), args.fps, args.substeps, input.setup->skin(), args.collision.ignore, args.collision.policy},
                               result.subkeyLimit, degrees(options.maxFreeTurn), planMs, totalMs};
      r.report = io::solveReport(c, clip, result, info);
    }
    r.changed = std::move(result.clip);
    return r;
  };
  BatchRun run = runBatch(args.inputs, load, solve, batch);
  if (!run.refused.empty()) return fail(run.refused);

  // One output per input, its solved clips saved together, written in input order. A clip that
  // failed stays as it was in its file's output; a file none of whose clips was planned is not written.
  auto files = writeOutputs(run, *outputs, "input");
  if (!files) return fail(files.error());
  for (size_t f = 0; f < run.inputs.size(); ++f)
    if (run.inputs[f].asset && std::filesystem::exists(outputs->perInput[f])) warnIfOutsideUris(*run.inputs[f].asset, outputs->perInput[f]);
  printTable(std::cout, run.results, {});
  std::cout << "wrote " << *files << (*files == 1 ? " file" : " files") << " into " << printable(args.output)
            << (args.report.empty() ? std::string() : ", the report to " + printable(args.report)) << "\n";
  return worstExitCode(run.results);
}

void addSolve(CLI::App& app, int& exitCode) {
  auto* cmd = app.add_subcommand("solve", "Add sub-keyframes so that no limb passes through another; exit 1 when collisions remain");
  auto args = std::make_shared<SolveArgs>();
  cmd->add_option("IN", args->inputs, ".gltf or .glb files (several, or --all: -o is a folder, a summary table)")->required();
  cmd->add_option("-o,--output", args->output, "output file (same format as IN); with several inputs or --all, a folder: DIR/<IN's name> each")
      ->check(kPath)
      ->required();
  auto* animation = cmd->add_option("--animation", args->animation, "animation name or index (default: the first)");
  cmd->add_option("--fps", args->fps, "frame rate; sub-keyframes go on frames")->check(CLI::Range(0.001, 100000.0) & kFinite);
  cmd->add_option("--substeps", args->substeps, "detection samples per frame")->check(kWhole)->check(CLI::Range(1, 1000));
  cmd->add_option("--interpolation", args->interpolation, "keep the file's, or linear (slerp), or cubic (Catmull-Rom CUBICSPLINE)")
      ->check(CLI::IsMember({"keep", "linear", "cubic"}));
  cmd->add_option("--max-subkeys", args->maxSubkeys, "at most this many sub-keyframes (0: two per span between the clip's keys, 32 to 10,000)")->check(kWhole)->check(CLI::Range(0, 10000));
  cmd->add_option("--report", args->report, "write the report (JSON) to this file (several clips: one file, {\"runs\": [a report per clip]})")
      ->check(kPath);
  cmd->add_option("--limits", args->limits, "joint limits JSON: {joint name: \"free\" | \"fixed\" | [{axis, min, max}...]}");
  cmd->add_flag("--in-place", args->inPlace, "allow OUT to be IN");
  cmd->add_option("--sheet", args->sheet, "also write a PNG contact sheet: plain interpolation above, solved below")->check(kPath);
  addInputOptions(*cmd, args->inputOptions);
  addCollisionOptions(*cmd, args->collision);
  addBatchOptions(*cmd, args->batch, animation);
  cmd->callback([args, &exitCode] {
    if (args->inputs.size() == 1 && !args->batch.all) {
      args->input = args->inputs.front();
      exitCode = run(*args);
    } else {
      exitCode = solveBatch(*args);
    }
  });
}

}  // namespace untangle::cli
