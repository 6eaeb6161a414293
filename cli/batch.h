// Many files and clips in one run: the piece `check`, `solve` and `repair` share when they are
// given several files or --all.
//
//   BatchRun run = runBatch(paths, loadOptions, perJob, options);
//   if (!run.refused.empty()) return fail(run.refused);
//   ... write what run.results hold, in job order ...
//   printTable(std::cout, run.results, columns);
//   return worstExitCode(run.results);
//
// runBatch loads every file once, picks its clips (--all, --animation A or the first) and builds
// one CollisionSetup per file, then calls perJob(job, context) once per clip. Everything runs on
// `threads` threads (oneTBB): a file's clips start as soon as that file has loaded (loads first,
// then estimates when options.estimate is set, then the clip with the most work among those ready), so one slow file does not hold the others
// up. context.backend() is the calling thread's own collision backend for the job's file (backends
// are not thread-safe; a thread keeps a few, built on first use and reused for later clips of the
// same file); context.parallelChunks() lets a job split work it can divide (check's samples)
// over the threads that are idle. A file that fails to load is one result carrying its error; the
// others run. Progress goes to stderr: a redrawn bar on a terminal, one line per finished clip
// otherwise ("[3/40] FILE CLIP: collides"; the total ends in "+" while files are still loading).
//
// Results come back in input order, then clip order, whatever thread ran which job and in which
// order they finished, so that tables, reports and files do not depend on the thread count.
//
// perJob runs concurrently with itself: it may read job.asset and context.input() (shared,
// const), use context.backend(), and return what it made in its result (result.report,
// result.clip); it must not write shared state. Writing files is for after runBatch, in result
// order. An exception thrown by perJob becomes that job's error result.
//
// For a `repair` command: runBatch with the repair options (--policy reaches makeSetup through
// CollisionArgs), and in perJob repair job.animation of *job.asset with context.backend(), filling
// before, after, changes (the windows), result/exitCode, report and clip; then, for each input,
// save every repaired clip of it in one io::saveFile(asset, std::span<const io::ClipChange>, out)
// as solveBatch does (cli/solve.cpp), and printTable with a TableColumns whose `changes` is
// "windows" (set members by name: designated initializers that leave members out warn with -Wextra).
// Output paths: check those that depend only on the paths given before runBatch, and those
// against the files the inputs reference (io::sourceFiles) in options.onLoaded.
#pragma once

#include <functional>
#include <iosfwd>
#include <memory>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>

#include "common.h"
#include "untangle/collision/setup.h"
#include "untangle/core/clip.h"
#include "untangle/core/collision.h"
#include "untangle/core/detect.h"
#include "untangle/io/gltf.h"

namespace untangle::cli {

/// The options every batch command takes: --all and --threads.
struct BatchArgs {
  bool all = false;  ///< every animation of each file (instead of --animation A or the first)
  int threads = 0;   ///< worker threads; 0: all cores
};
/// Adds --all (excluding `animation`, the command's --animation option, when given) and --threads.
void addBatchOptions(CLI::App& cmd, BatchArgs& args, CLI::Option* animation = nullptr);

/// One input file of a batch, loaded once and shared (read-only) by all its jobs.
struct BatchInput {
  std::string path;                             ///< as given on the command line
  std::unique_ptr<io::Asset> asset;             ///< null when the file did not load
  std::shared_ptr<const CollisionSetup> setup;  ///< null when loading or the setup failed
  std::vector<int> animations;                  ///< clips to run (indices into asset->animations; −1: the rest pose)
  std::string error;                            ///< why this file cannot run (then no animations)
};

struct BatchLoadOptions {
  std::string animation;  ///< --animation; ignored with `all`
  bool all = false;
  /// A file without animations runs once at the rest pose (check) instead of being an error (solve).
  bool restPoseWithoutAnimation = false;
  /// The error's end for a file without animation (when that is an error).
  std::string noAnimation = "the file has no animation";
  InputArgs input;
  CollisionArgs collision;
  /// Runs on each loaded asset before its setup is built (solve applies --limits here); an error
  /// becomes the file's error.
  std::function<io::Status(io::Asset&)> prepare;
};

/// One clip of one file.
struct BatchJob {
  size_t index = 0;                  ///< position in BatchRun::jobs (set when runBatch returns; 0 in perJob)
  size_t file = 0;                   ///< index into the inputs (the paths given)
  const io::Asset* asset = nullptr;  ///< null for the job that stands for a file that failed
  int animation = -1;                ///< index into asset->animations; −1: the rest pose
  double cost = 0.0;                 ///< estimated work (samples × triangles), for scheduling only
};

/// What one job gives: a row of the summary table, its exit code, and what it made. Counts of −1
/// print as "-".
struct BatchResult {
  std::string file, clip;  ///< filled in by the runner
  long long samples = -1;
  long long before = -1;   ///< collisions (check) or collisions before (solve, repair)
  long long after = -1;    ///< collisions after
  long long changes = -1;  ///< sub-keyframes added (solve) or windows repaired (repair)
  double ms = 0.0;         ///< wall time of the job (filled in by the runner)
  std::string result;      ///< "free", "collides", "collisions remain", or "error: MESSAGE"
  int exitCode = 0;        ///< kOk, kProblem or kBadInput
  std::string report;      ///< the job's JSON report (an object's text), when asked for
  std::optional<Clip> changed;  ///< the new clip, for commands that write one
  std::vector<std::string> notes;  ///< lines about the clip a command prints after the table
};

/// A result for a job that failed: result "error: MESSAGE", exit code 2.
BatchResult errorResult(const std::string& message);

/// What perJob gets besides the job.
class BatchContext {
 public:
  virtual ~BatchContext() = default;
  virtual const BatchInput& input() const = 0;
  /// This thread's backend for the job's file (built on first use, reused for later clips of
  /// the same file on this thread). Valid until perJob returns.
  virtual CollisionBackend& backend() = 0;
  /// Calls fn(first, last, backend) over chunks of at least `grain` items (but the last) that
  /// cover [0, n) exactly once, on this thread and any idle one, each with the backend of the
  /// thread that runs it (for this job's file); returns when all are done. fn must write only to
  /// its own [first, last) slots. A ParallelChunks (PlannerOptions::parallel).
  virtual void parallelChunks(size_t n, size_t grain, const std::function<void(size_t first, size_t last, CollisionBackend& backend)>& fn) = 0;
  /// Where the job is ("3 layers, 120 of 340 collisions left"): on a terminal the progress bar
  /// shows it after the clip's name, at most ten times a second unless `newStep` (the first status
  /// of a step, which may stand for the whole step), until a job ends. Thread-safe.
  virtual void status(const std::string& text, bool newStep) = 0;
};

/// A progress callback (PlannerOptions::progress, RepairOptions::progress) that shows text(p) as
/// the job's status on `context`, the first status of each step as a new step.
template <class P>
std::function<void(const P&)> statusOf(BatchContext& context, std::string (*text)(const P&)) {
  return [&context, text, step = std::optional<decltype(P::step)>()](const P& p) mutable {
    context.status(text(p), step != p.step);
    step = p.step;
  };
}

using BatchFunction = std::function<BatchResult(const BatchJob& job, BatchContext& context)>;

struct BatchOptions {
  std::string backend = "mesh";  ///< a backendRegistry() name
  int threads = 0;               ///< 0: all cores
  bool progress = true;          ///< progress on stderr (a bar when it is a terminal)
  /// Called once every file has loaded (some clips may already run), e.g. to check output paths
  /// against every input's files; an error stops the run: no further job starts and
  /// BatchRun::refused holds the message.
  std::function<io::Status(std::span<const BatchInput> inputs)> onLoaded;
  /// When set, a job's work for ordering the jobs (the most first), in place of samples ×
  /// triangles, which orders badly where the work depends on the clip's own motion (repair: on
  /// how much of it collides). Each runs as a task of its own after its file has loaded and before
  /// its job may start, with the thread's backend; an exception leaves samples × triangles.
  std::function<double(const BatchJob& job, BatchContext& context)> estimate;
};

struct BatchRun {
  std::vector<BatchInput> inputs;     ///< one per path given, in that order
  std::vector<BatchJob> jobs;         ///< every clip: input order, then clip order
  std::vector<BatchResult> results;   ///< indexed like jobs
  std::string refused;                ///< set when onLoaded refused the run (results incomplete)
};

/// Loads `paths` and runs perJob for every clip (see above).
BatchRun runBatch(std::span<const std::string> paths, const BatchLoadOptions& load, const BatchFunction& perJob,
                  const BatchOptions& options);

/// Every path the inputs were read from (io::sourceFiles of each loaded asset, the path itself for
/// a file that did not load): no output of the run may replace one of them.
std::vector<std::filesystem::path> inputFiles(std::span<const BatchInput> inputs);

/// detectSamples (core/detect.h) over `times`, split into runs of consecutive samples over
/// `threads` threads (0: all cores), one `backend` (a backendRegistry() name) per thread on
/// `setup`: the same result, byte for byte, as one backend over every sample in order (a fault
/// ends perSample at the first faulty sample).
SampleDetection detectInParallel(const Character& character, const Clip* clip, std::span<const double> times, const std::string& backend,
                                 const std::shared_ptr<const CollisionSetup>& setup, int threads);
/// The same inside a batch job: over the threads that are idle (context.parallelChunks).
SampleDetection detectInParallel(const Character& character, const Clip* clip, std::span<const double> times, BatchContext& context);

/// Chunks over `threads` threads (0: all cores), each thread with a `backend` of its own on
/// `setup`, made on its first chunk and kept while the function lives: plan()'s
/// PlannerOptions::parallel outside a batch.
ParallelChunks parallelOn(const std::string& backend, const std::shared_ptr<const CollisionSetup>& setup, int threads);

/// The name of a clip in tables and progress lines: its name, `#i` when unnamed, or "rest pose".
std::string clipLabel(const io::Asset* asset, int animation);

/// Which columns the table shows and their headers (nullptr: not shown).
struct TableColumns {
  const char* samples = "samples";
  const char* before = "before";
  const char* after = "after";
  const char* changes = "sub-keys";
};

/// The summary table: a header, one row per result (file, clip, the chosen counts, ms, result),
/// then "N clips in M files: A free, B with collisions, C failed". Columns are separated by at
/// least two spaces.
void printTable(std::ostream& out, std::span<const BatchResult> results, const TableColumns& columns);

/// The worst exit code of the results: 2 over 1 over 0 (0 for none).
int worstExitCode(std::span<const BatchResult> results);

/// One JSON document for the run: {"runs": [one object per job, in job order]}: the job's report,
/// or for a job without one {fileKey: file, "animation": clip name or null, "error": message}.
std::string runsJson(const BatchRun& run, const char* fileKey);

}  // namespace untangle::cli
