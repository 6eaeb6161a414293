// The batch runner (batch.h): loads once per file, one backend per thread, results by job index.
#include "batch.h"

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cstdio>
#include <iostream>
#include <mutex>
#include <queue>

#include <unistd.h>

#include <nlohmann/json.hpp>
#include <oneapi/tbb/blocked_range.h>
#include <oneapi/tbb/enumerable_thread_specific.h>
#include <oneapi/tbb/parallel_for.h>
#include <oneapi/tbb/task_arena.h>
#include <oneapi/tbb/task_group.h>

#include "commands.h"
#include "untangle/collision/backends.h"

namespace untangle::cli {
namespace {

// A clip on the progress bar: its file without the folder (the row is short), and its name.
std::string barLabel(const std::string& file, const std::string& clip) {
  return printable(std::filesystem::path(file).filename().string()) + " " + clip;
}

// Progress on stderr: a redrawn bar on a terminal, else one line per finished job. Load warnings
// go through it too, so that they never cut a bar in half.
class Progress {
 public:
  Progress(size_t files, bool enabled) : loadsLeft_(files), enabled_(enabled), terminal_(::isatty(2) == 1) {}
  ~Progress() {
    if (enabled_ && terminal_ && drawn_) std::fprintf(stderr, "\r\033[K");
  }
  // A file has loaded, with `jobs` clips to run.
  void loaded(size_t jobs) {
    std::lock_guard lock(mutex_);
    total_ += jobs;
    --loadsLeft_;
    if (enabled_ && terminal_) draw("");
  }
  void warn(const std::vector<std::string>& warnings) {
    if (warnings.empty()) return;
    std::lock_guard lock(mutex_);
    if (enabled_ && terminal_ && drawn_) std::fprintf(stderr, "\r\033[K");
    for (const std::string& w : warnings) std::fprintf(stderr, "warning: %s\n", printable(w).c_str());
    if (enabled_ && terminal_ && drawn_) draw(last_);
    std::fflush(stderr);
  }
  // A job's status (BatchContext::status), throttled unless it starts a new step: many jobs may
  // report at once, and a step's first status may stand for the whole step.
  void status(const std::string& text, bool newStep) {
    if (!enabled_ || !terminal_) return;
    std::lock_guard lock(mutex_);
    const auto now = std::chrono::steady_clock::now();
    if (!newStep && now - lastStatus_ < std::chrono::milliseconds(100)) return;
    lastStatus_ = now;
    draw(text);
    std::fflush(stderr);
  }
  void finished(const BatchResult& r) {
    if (!enabled_) return;
    std::lock_guard lock(mutex_);
    ++done_;
    if (terminal_) {
      last_ = barLabel(r.file, r.clip);
      draw(last_);
    } else {
      std::fprintf(stderr, "[%zu/%zu%s] %s %s: %s\n", done_, total_, loadsLeft_ ? "+" : "", printable(r.file).c_str(), r.clip.c_str(),
                   r.exitCode == kBadInput ? "error" : printable(r.result).c_str());
    }
    std::fflush(stderr);
  }

 private:
  void draw(const std::string& last) {
    constexpr size_t kWidth = 20;
    const size_t filled = total_ ? std::min(kWidth, done_ * kWidth / total_) : 0;
    const std::string bar = "[" + std::string(filled, '#') + std::string(kWidth - filled, '.') + "] " + std::to_string(done_) + "/" +
                            std::to_string(total_) + (loadsLeft_ ? "+" : "") + " ";
    // One row of the terminal: the label keeps its end (the clip and its status, not the folder).
    const size_t columns = terminalColumns(2) - 1;
    const std::string line = bar.size() < columns ? bar + fitColumns(last, columns - bar.size(), true) : fitColumns(bar, columns);
    std::fprintf(stderr, "\r\033[K%s", line.c_str());
    drawn_ = true;
  }
  std::mutex mutex_;
  size_t done_ = 0, total_ = 0, loadsLeft_;
  bool drawn_ = false;
  std::string last_;
  std::chrono::steady_clock::time_point lastStatus_;
  const bool enabled_, terminal_;
};

// A thread's backends: the files it worked on last (a file's clips mostly run together).
struct ThreadBackends {
  static constexpr size_t kKeep = 4;
  std::vector<std::pair<size_t, std::shared_ptr<CollisionBackend>>> recent;  // most recent last

  std::shared_ptr<CollisionBackend> get(size_t file, const std::string& name, const std::shared_ptr<const CollisionSetup>& setup) {
    auto it = std::find_if(recent.begin(), recent.end(), [&](const auto& r) { return r.first == file; });
    if (it == recent.end()) {
      if (recent.size() == kKeep) recent.erase(recent.begin());
      recent.emplace_back(file, std::shared_ptr<CollisionBackend>(makeBackend(name, setup)));
    } else {
      std::rotate(it, it + 1, recent.end());
    }
    return recent.back().second;
  }
};
using Backends = tbb::enumerable_thread_specific<ThreadBackends>;

class Context final : public BatchContext {
 public:
  // `label` (barLabel) heads the job's status on `progress` (none: statuses are dropped).
  Context(Backends& backends, const BatchInput& input, size_t file, const std::string& name, Progress* progress = nullptr,
          std::string label = {})
      : backends_(backends), input_(input), file_(file), name_(name), progress_(progress), label_(std::move(label)) {}
  const BatchInput& input() const override { return input_; }
  CollisionBackend& backend() override {
    if (!held_) held_ = backends_.local().get(file_, name_, input_.setup);
    return *held_;
  }
  void parallelChunks(size_t n, size_t grain, const std::function<void(size_t, size_t, CollisionBackend&)>& fn) override {
    // Isolated: while this thread waits for the chunks others took, it runs only this job's
    // chunks, never another job (which would delay this one and reuse this thread's backends).
    tbb::this_task_arena::isolate([&] {
      tbb::parallel_for(tbb::blocked_range<size_t>(0, n, std::max<size_t>(grain, 1)), [&](const tbb::blocked_range<size_t>& r) {
        const std::shared_ptr<CollisionBackend> b = backends_.local().get(file_, name_, input_.setup);
        fn(r.begin(), r.end(), *b);
      });
    });
  }
  void status(const std::string& text, bool newStep) override {
    if (progress_) progress_->status(label_ + ": " + text, newStep);
  }

 private:
  Backends& backends_;
  const BatchInput& input_;
  size_t file_;
  const std::string& name_;
  Progress* progress_;
  std::string label_;
  std::shared_ptr<CollisionBackend> held_;
};

std::string countText(long long n) { return n < 0 ? "-" : std::to_string(n); }

// Loads paths[i] into `in` and picks its clips.
void loadOne(const std::string& path, const BatchLoadOptions& options, BatchInput& in) {
  in.path = path;
  auto asset = io::load(in.path, {.allowOutsideUris = options.input.allowOutsideUris});
  if (!asset) {
    in.error = asset.error().message;
    return;
  }
  in.asset = std::make_unique<io::Asset>(std::move(*asset));
  if (options.prepare)
    if (auto s = options.prepare(*in.asset); !s) {
      in.error = s.error().message;
      return;
    }
  if (options.all) {
    for (size_t a = 0; a < in.asset->animations.size(); ++a) in.animations.push_back(static_cast<int>(a));
  } else {
    auto index = in.asset->findAnimation(options.animation);
    if (!index) {
      in.error = index.error().message;
      return;
    }
    if (*index >= 0) in.animations.push_back(*index);
  }
  if (in.animations.empty()) {
    if (!options.restPoseWithoutAnimation) {
      in.error = in.path + ": animations: " + options.noAnimation;
      return;
    }
    in.animations.push_back(-1);
  }
  // makeSetup prints its own error (naming the file) on stderr.
  in.setup = makeSetup(in.path, in.asset->character, in.asset->animations, options.collision);
  if (!in.setup) {
    in.error = in.path + ": the collision options do not apply to this file (see the message above)";
    in.animations.clear();
  }
}

// The jobs of one loaded input (one standing for its error when it failed).
std::vector<BatchJob> jobsOf(const BatchInput& in, size_t file, double samplesPerSecond) {
  if (!in.error.empty()) return {{0, file, nullptr, -1, 0.0}};
  std::vector<BatchJob> jobs;
  const double triangles = std::max(1, in.asset->character.triangleCount());
  for (int a : in.animations) {
    const Clip* clip = a >= 0 ? &in.asset->animations[static_cast<size_t>(a)] : nullptr;
    const double seconds = clip && !clip->tracks.empty() ? clip->endTime() - clip->startTime() : 0.0;
    jobs.push_back({0, file, in.asset.get(), a, (seconds * samplesPerSecond + 1.0) * triangles});
  }
  return jobs;
}

}  // namespace

void addBatchOptions(CLI::App& cmd, BatchArgs& args, CLI::Option* animation) {
  auto* all = cmd.add_flag("--all", args.all, "every animation of each file (default: --animation A, or the first)");
  if (animation) all->excludes(animation);
  cmd.add_option("--threads", args.threads, "clips, and the samples of a clip, run in parallel on this many threads (0: all cores; at most the cores)")
      ->check(kWhole)
      ->check(CLI::Range(0, 4096));
}

BatchResult errorResult(const std::string& message) {
  BatchResult r;
  r.result = "error: " + message;
  r.exitCode = kBadInput;
  return r;
}

BatchRun runBatch(std::span<const std::string> paths, const BatchLoadOptions& load, const BatchFunction& perJob,
                  const BatchOptions& options) {
  // The cost only orders jobs: samples per second of clip time taken as 30 fps × 4 substeps.
  constexpr double kSamplesPerSecond = 120.0;
  const int threads = threadCount(options.threads);
  BatchRun run;
  run.inputs.resize(paths.size());
  std::vector<std::vector<BatchJob>> jobs(paths.size());       // per file
  std::vector<std::vector<BatchResult>> results(paths.size());  // per file, like jobs
  Progress progress(paths.size(), options.progress);
  Backends backends;
  std::atomic<bool> stop{false};

  // The work ready to run: loads first (in input order), then estimates (options.estimate), then
  // clips, the most work first. Each task the group runs takes the best item ready at that moment,
  // so the order adapts as files load.
  enum class Kind { Run, Estimate, Load };  // ascending priority
  struct Item {
    Kind kind;
    double cost;
    size_t file, slot;
    bool operator<(const Item& o) const {  // priority_queue: the greatest first
      if (kind != o.kind) return kind < o.kind;
      if (kind == Kind::Run && cost != o.cost) return cost < o.cost;
      return std::tie(file, slot) > std::tie(o.file, o.slot);
    }
  };
  std::mutex mutex;
  std::priority_queue<Item> ready;
  size_t loadsLeft = paths.size();
  for (size_t f = 0; f < paths.size(); ++f) ready.push({Kind::Load, 0.0, f, 0});

  // Every load and job runs isolated: where it waits inside (Embree's BVH builds use oneTBB,
  // parallelChunks), its thread runs only work of its own, never another job, which would start
  // that job inside this one (on the same thread's backends) and hold this one up.
  tbb::task_arena arena(threads);
  arena.execute([&] {
    tbb::task_group group;
    std::function<void()> take;
    take = [&] {
      Item item;
      {
        std::lock_guard lock(mutex);
        item = ready.top();
        ready.pop();
      }
      if (item.kind == Kind::Load) {
        BatchInput& in = run.inputs[item.file];
        try {
          tbb::this_task_arena::isolate([&] { loadOne(paths[item.file], load, in); });
        } catch (const std::exception& e) {  // e.g. out of memory: this file's error, not the run's end
          in.error = paths[item.file] + ": cannot load: " + e.what();
          in.animations.clear();
        }
        if (in.asset) progress.warn(in.asset->warnings);
        std::vector<BatchJob> mine = jobsOf(in, item.file, kSamplesPerSecond);
        results[item.file].resize(mine.size());
        bool last;
        {
          std::lock_guard lock(mutex);
          jobs[item.file] = mine;
          for (size_t s = 0; s < mine.size(); ++s)
            ready.push({options.estimate && mine[s].asset ? Kind::Estimate : Kind::Run, mine[s].cost, item.file, s});
          last = --loadsLeft == 0;
        }
        progress.loaded(mine.size());
        if (last && options.onLoaded)
          if (auto s = options.onLoaded(run.inputs); !s) {
            run.refused = s.error().message;
            stop = true;
          }
        for (size_t s = 0; s < mine.size(); ++s) group.run(take);
        return;
      }
      const BatchJob& job = jobs[item.file][item.slot];
      const BatchInput& input = run.inputs[item.file];
      if (item.kind == Kind::Estimate) {
        double cost = item.cost;
        if (!stop) {
          Context context(backends, input, job.file, options.backend);
          try {
            tbb::this_task_arena::isolate([&] { cost = options.estimate(job, context); });
          } catch (const std::exception&) {  // the job itself will meet it and report it
          }
        }
        {
          std::lock_guard lock(mutex);
          ready.push({Kind::Run, cost, item.file, item.slot});
        }
        group.run(take);
        return;
      }
      if (stop) return;
      BatchResult& r = results[item.file][item.slot];
      const auto started = std::chrono::steady_clock::now();
      if (!job.asset) {
        r = errorResult(input.error);
      } else {
        Context context(backends, input, job.file, options.backend, &progress, barLabel(input.path, clipLabel(job.asset, job.animation)));
        try {
          tbb::this_task_arena::isolate([&] { r = perJob(job, context); });
        } catch (const std::exception& e) {
          r = errorResult(input.path + ": internal error: " + e.what());
        }
      }
      r.file = input.path;
      r.clip = clipLabel(job.asset, job.animation);
      r.ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - started).count();
      progress.finished(r);
    };
    for (size_t f = 0; f < paths.size(); ++f) group.run(take);
    group.wait();
  });
  for (size_t f = 0; f < paths.size(); ++f)
    for (size_t s = 0; s < jobs[f].size(); ++s) {
      run.jobs.push_back(jobs[f][s]);
      run.jobs.back().index = run.results.size();
      run.results.push_back(std::move(results[f][s]));
    }
  return run;
}

SampleDetection detectInParallel(const Character& character, const Clip* clip, std::span<const double> times, BatchContext& context) {
  return detectSamples(character, clip, times, [&](size_t n, size_t grain, const auto& fn) { context.parallelChunks(n, grain, fn); }, 4);
}

SampleDetection detectInParallel(const Character& character, const Clip* clip, std::span<const double> times, const std::string& backend,
                                 const std::shared_ptr<const CollisionSetup>& setup, int threads) {
  // Runs of consecutive samples keep each backend's incremental updates (a limb that did not move
  // is not refitted): each thread takes its runs in order. Runs of 1/64 of a
  // thread's share let the threads finish together (eighths left one thread 8 % longer on a dance
  // whose first half collides more).
  const size_t grain = std::max<size_t>(4, times.size() / (64 * static_cast<size_t>(threadCount(threads))) + 1);
  return detectSamples(character, clip, times, parallelOn(backend, setup, threads), grain);
}

ParallelChunks parallelOn(const std::string& backend, const std::shared_ptr<const CollisionSetup>& setup, int threads) {
  struct Threads {
    tbb::task_arena arena;
    tbb::enumerable_thread_specific<std::unique_ptr<CollisionBackend>> backends;
  };
  auto state = std::make_shared<Threads>(Threads{tbb::task_arena(threadCount(threads)), {}});
  return [state, backend, setup](size_t n, size_t grain, const std::function<void(size_t, size_t, CollisionBackend&)>& fn) {
    state->arena.execute([&] {  // isolated as BatchContext::parallelChunks is
      tbb::this_task_arena::isolate([&] {
        tbb::parallel_for(tbb::blocked_range<size_t>(0, n, std::max<size_t>(grain, 1)), [&](const tbb::blocked_range<size_t>& r) {
          auto& mine = state->backends.local();
          if (!mine) mine = makeBackend(backend, setup);
          fn(r.begin(), r.end(), *mine);
        });
      });
    });
  };
}

std::vector<std::filesystem::path> inputFiles(std::span<const BatchInput> inputs) {
  std::vector<std::filesystem::path> files;
  for (const BatchInput& in : inputs) {
    if (!in.asset) {
      files.emplace_back(in.path);
      continue;
    }
    for (auto& f : io::sourceFiles(*in.asset)) files.push_back(std::move(f));
  }
  return files;
}

std::string clipLabel(const io::Asset* asset, int animation) {
  if (!asset) return "-";
  if (animation < 0) return "rest pose";
  const std::string& name = asset->animations[static_cast<size_t>(animation)].name;
  return name.empty() ? "#" + std::to_string(animation) : name;
}

void printTable(std::ostream& out, std::span<const BatchResult> results, const TableColumns& columns) {
  struct Column {
    std::string header;
    bool left;
    std::vector<std::string> cells;
  };
  std::vector<Column> table = {{"file", true, {}}, {"clip", true, {}}};
  for (const BatchResult& r : results) {
    table[0].cells.push_back(printable(r.file));
    table[1].cells.push_back(r.clip);
  }
  auto counts = [&](const char* header, long long BatchResult::*field) {
    if (!header) return;
    Column c{header, false, {}};
    for (const BatchResult& r : results) c.cells.push_back(countText(r.*field));
    table.push_back(std::move(c));
  };
  counts(columns.samples, &BatchResult::samples);
  counts(columns.before, &BatchResult::before);
  counts(columns.after, &BatchResult::after);
  counts(columns.changes, &BatchResult::changes);
  Column ms{"ms", false, {}};
  for (const BatchResult& r : results) {
    char s[32];
    std::snprintf(s, sizeof s, "%.1f", r.ms);
    ms.cells.emplace_back(s);
  }
  table.push_back(std::move(ms));
  std::vector<size_t> widths;
  for (const Column& c : table) {
    size_t w = displayWidth(c.header);
    for (const std::string& s : c.cells) w = std::max(w, displayWidth(s));
    widths.push_back(w);
  }
  auto cell = [&](size_t c, const std::string& s) {
    const std::string pad(widths[c] - std::min(widths[c], displayWidth(s)), ' ');
    out << (c ? "  " : "") << (table[c].left ? s + pad : pad + s);
  };
  for (size_t c = 0; c < table.size(); ++c) cell(c, table[c].header);
  out << "  result\n";
  for (size_t r = 0; r < results.size(); ++r) {
    for (size_t c = 0; c < table.size(); ++c) cell(c, table[c].cells[r]);
    out << "  " << printable(results[r].result) << "\n";
  }
  size_t ok = 0, problem = 0, bad = 0;
  std::vector<std::string> files;
  for (const BatchResult& r : results) {
    (r.exitCode == kOk ? ok : r.exitCode == kProblem ? problem : bad) += 1;
    if (std::find(files.begin(), files.end(), r.file) == files.end()) files.push_back(r.file);
  }
  out << results.size() << (results.size() == 1 ? " clip" : " clips") << " in " << files.size()
      << (files.size() == 1 ? " file" : " files") << ": " << ok << " free, " << problem << " with collisions, " << bad << " failed\n";
}

int worstExitCode(std::span<const BatchResult> results) {
  int worst = kOk;
  for (const BatchResult& r : results) worst = std::max(worst, r.exitCode);
  return worst;
}

std::string runsJson(const BatchRun& run, const char* fileKey) {
  using json = nlohmann::ordered_json;
  json runs = json::array();
  for (size_t i = 0; i < run.results.size(); ++i) {
    const BatchResult& r = run.results[i];
    if (!r.report.empty()) {
      runs.push_back(json::parse(r.report));
      continue;
    }
    const BatchJob& job = run.jobs[i];
    const json animation = job.asset && job.animation >= 0 ? json(job.asset->animations[static_cast<size_t>(job.animation)].name) : json();
    const size_t skip = r.result.rfind("error: ", 0) == 0 ? 7 : 0;
    runs.push_back({{fileKey, r.file}, {"animation", animation}, {"error", r.result.substr(skip)}});
  }
  return json{{"runs", runs}}.dump(2, ' ', false, json::error_handler_t::replace) + "\n";
}

}  // namespace untangle::cli
