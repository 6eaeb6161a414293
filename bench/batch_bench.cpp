// Batch throughput (cli/batch.h): clips per second of the real `untangle` command on 1 and 2
// threads, wall time of the whole process (loading every file once, every clip, the table, the
// outputs). See bench/README.md "Batch".
//   check/shared-models    check FILES --all --substeps 4 over every model of ../shared/models
//   check/shared-characters   the same without RecursiveSkeletons (a skinning stress test, not a
//                             character: 84 skins on one mesh, 1.5 s of collision setup on one thread)
//   solve/shared-scenarios    solve FILES -o DIR over the scenarios of ../shared/scenarios (5 files
//                             of other people's characters, a clip each)
//   solve/one-clip            solve cesium_lotus.glb -o OUT (one clip: its plan's checks on the threads)
//   solve/humanoid-scenarios  solve models/humanoid-scenarios.glb --all -o DIR (8 clips)
//   repair/shared-characters  repair CesiumMan, Fox and RobotExpressive --all --policy learn -o DIR
//                             (18 clips, 13 colliding)
#include <benchmark/benchmark.h>

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <string>
#include <vector>

#include <fcntl.h>
#include <spawn.h>
#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

namespace {

namespace fs = std::filesystem;

using Args = std::vector<std::string>;

// Starts `untangle ARGS` itself, not through a shell (whose own start, 1–2 ms here, would count
// as the command's serial time), its stderr to /dev/null and its stdout to `out` (or /dev/null).
pid_t start(const Args& args, int* out) {
  std::vector<char*> argv = {const_cast<char*>(UNTANGLE_CLI)};
  for (const std::string& a : args) argv.push_back(const_cast<char*>(a.c_str()));
  argv.push_back(nullptr);
  int pipe[2] = {-1, -1};
  if (out && ::pipe2(pipe, O_CLOEXEC) != 0) return -1;
  posix_spawn_file_actions_t actions;
  ::posix_spawn_file_actions_init(&actions);
  ::posix_spawn_file_actions_addopen(&actions, 2, "/dev/null", O_WRONLY, 0);
  if (out) ::posix_spawn_file_actions_adddup2(&actions, pipe[1], 1);
  else ::posix_spawn_file_actions_addopen(&actions, 1, "/dev/null", O_WRONLY, 0);
  pid_t pid = -1;
  if (::posix_spawn(&pid, UNTANGLE_CLI, &actions, nullptr, argv.data(), environ) != 0) pid = -1;
  ::posix_spawn_file_actions_destroy(&actions);
  if (out) {
    ::close(pipe[1]);
    *out = pipe[0];
  }
  return pid;
}

// The exit code of a started command (2 for one that did not start or ended on a signal: a failure).
int finish(pid_t pid) {
  int status = 0;
  if (pid < 0 || ::waitpid(pid, &status, 0) != pid || !WIFEXITED(status)) return 2;
  return WEXITSTATUS(status);
}

// Runs `untangle ARGS`; its stdout (the summary table) in `out`; its exit code.
int runCommand(const Args& args, std::string& out) {
  out.clear();
  int fd = -1;
  const pid_t pid = start(args, &fd);
  if (pid < 0) return 2;
  char buffer[4096];
  for (ssize_t n; (n = ::read(fd, buffer, sizeof buffer)) != 0;)
    if (n > 0) out.append(buffer, static_cast<size_t>(n));
    else if (errno != EINTR) break;
  ::close(fd);
  return finish(pid);
}

// Two copies of `untangle ARGS` side by side; the worse exit code.
int runSideBySide(const Args& args) {
  const pid_t a = start(args, nullptr), b = start(args, nullptr);
  return std::max(finish(a), finish(b));
}

Args with(Args args, std::initializer_list<std::string> more) {
  args.insert(args.end(), more);
  return args;
}

// The clip count from the table's totals line ("N clips in M files: ...").
double clipsOf(const std::string& out) {
  for (size_t at = 0; at < out.size();) {
    const size_t end = std::min(out.find('\n', at), out.size());
    const std::string line = out.substr(at, end - at);
    if (line.find(" clips in ") != std::string::npos || line.find(" clip in ") != std::string::npos) return std::atof(line.c_str());
    at = end + 1;
  }
  return 0.0;
}

// CPU seconds every process of the machine has used so far (/proc/stat: all but idle and iowait).
double machineBusySeconds() {
  FILE* f = std::fopen("/proc/stat", "r");
  if (!f) return 0.0;
  unsigned long long v[8] = {};
  const int n = std::fscanf(f, "cpu %llu %llu %llu %llu %llu %llu %llu %llu", &v[0], &v[1], &v[2], &v[3], &v[4], &v[5], &v[6], &v[7]);
  std::fclose(f);
  if (n < 8) return 0.0;
  return static_cast<double>(v[0] + v[1] + v[2] + v[5] + v[6] + v[7]) / static_cast<double>(::sysconf(_SC_CLK_TCK));
}
// CPU seconds used by this process's waited-for children.
double childrenSeconds() {
  rusage u{};
  ::getrusage(RUSAGE_CHILDREN, &u);
  return static_cast<double>(u.ru_utime.tv_sec + u.ru_stime.tv_sec) + 1e-6 * static_cast<double>(u.ru_utime.tv_usec + u.ru_stime.tv_usec);
}

void batch(benchmark::State& state, const Args& arguments) {
  const Args command = with(arguments, {"--threads", std::to_string(state.range(0))});
  std::string out;
  double clips = 0.0, others = 0.0, wall = 0.0;
  for (auto _ : state) {
    const double busy0 = machineBusySeconds(), child0 = childrenSeconds();
    const auto t0 = std::chrono::steady_clock::now();
    const int status = runCommand(command, out);
    wall += std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    others += std::max(0.0, (machineBusySeconds() - busy0) - (childrenSeconds() - child0));
    if (status == 2) {
      state.SkipWithError("the command failed (exit code 2)");
      return;
    }
    clips = clipsOf(out);
  }
  state.counters["clips"] = clips;
  // What else ran meanwhile: other processes' CPU time as a share of the machine's (all cores) over
  // the run. A fair measurement of the speed-up has this near 0.
  state.counters["others_pct"] = wall > 0.0 ? 100.0 * others / (wall * static_cast<double>(::sysconf(_SC_NPROCESSORS_ONLN))) : 0.0;
  state.counters["clips_per_s"] = benchmark::Counter(clips * static_cast<double>(state.iterations()), benchmark::Counter::kIsRate);
}

// The speed-up, paired: each iteration runs the command on 1 thread, on 2, and as two 1-thread
// copies side by side, in an order that turns with the iteration, so that the machine's drift
// falls on all three (its speed here wanders by up to a third within minutes, and unpaired medians
// of the two thread counts swing with it). The copies side by side measure what two busy cores
// give here on the same work done twice: bound = 2·T1/T_side, the speed-up of a program whose two
// threads lose nothing to each other. The counters are the medians of the iterations' speed-ups,
// bounds and speed-up/bound, and of either thread count's wall time.
void speedup(benchmark::State& state, const Args& arguments) {
  const Args oneThread = with(arguments, {"--threads", "1"}), twoThreads = with(arguments, {"--threads", "2"});
  std::vector<double> ratios, bounds, shares, one, two;
  std::string out;
  for (auto _ : state) {
    double ms[3] = {};  // 1 thread, 2 threads, two 1-thread copies
    for (int k = 0; k < 3; ++k) {
      const int run = static_cast<int>((ratios.size() + static_cast<size_t>(k)) % 3);
      const auto t0 = std::chrono::steady_clock::now();
      const int status = run == 2 ? runSideBySide(oneThread) : runCommand(run == 0 ? oneThread : twoThreads, out);
      ms[run] = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
      if (status == 2) {
        state.SkipWithError("the command failed (exit code 2)");
        return;
      }
    }
    one.push_back(ms[0]);
    two.push_back(ms[1]);
    ratios.push_back(ms[0] / ms[1]);
    bounds.push_back(2.0 * ms[0] / ms[2]);
    shares.push_back(ratios.back() / bounds.back());
  }
  auto median = [](std::vector<double> v) {
    std::sort(v.begin(), v.end());
    return v.empty() ? 0.0 : v.size() % 2 ? v[v.size() / 2] : 0.5 * (v[v.size() / 2 - 1] + v[v.size() / 2]);
  };
  state.counters["speedup"] = median(ratios);
  state.counters["bound"] = median(bounds);
  state.counters["of_bound"] = median(shares);
  state.counters["threads1_ms"] = median(one);
  state.counters["threads2_ms"] = median(two);
}

// A batch row: its throughput on 1 and on 2 threads, and its paired speed-up (`pairs` iterations).
void registerRow(const std::string& name, const Args& arguments, int pairs) {
  benchmark::RegisterBenchmark(name.c_str(), batch, arguments)->Arg(1)->Arg(2)->ArgName("threads")->UseRealTime()->Unit(benchmark::kMillisecond);
  benchmark::RegisterBenchmark((name + "/speedup").c_str(), speedup, arguments)->Iterations(pairs)->UseRealTime()->Unit(benchmark::kMillisecond);
}

// The .glb and .gltf files in `folder`, or in its subfolders with `nested`, sorted.
std::vector<std::string> filesIn(const fs::path& folder, bool nested) {
  std::vector<std::string> found;
  if (!fs::is_directory(folder)) return found;
  auto add = [&](const fs::path& f) {
    if (f.extension() == ".glb" || f.extension() == ".gltf") found.push_back(f.string());
  };
  for (const auto& entry : fs::directory_iterator(folder))
    if (!nested) add(entry.path());
    else if (entry.is_directory())
      for (const auto& f : fs::directory_iterator(entry.path())) add(f.path());
  std::sort(found.begin(), found.end());
  return found;
}

void registerAll() {
  const fs::path shared(UNTANGLE_SHARED_DIR), models = shared / "models";
  Args files = {"check"}, characters = {"check"};
  for (const std::string& f : filesIn(models, true)) {
    files.push_back(f);
    if (fs::path(f).stem() != "RecursiveSkeletons") characters.push_back(f);
  }
  if (files.size() > 1) {
    registerRow("batch/check/shared-models", with(files, {"--all", "--substeps", "4"}), 10);
    registerRow("batch/check/shared-characters", with(characters, {"--all", "--substeps", "4"}), 10);
  }
  // One long clip: its samples spread over the threads (cli/batch.h, detectInParallel).
  if (const fs::path robot = models / "RobotExpressive/RobotExpressive.glb"; fs::is_regular_file(robot))
    registerRow("batch/check/one-clip", {"check", robot.string(), "--animation", "Dance", "--substeps", "32"}, 20);
  static const fs::path out = fs::temp_directory_path() / ("untangle-batch-bench-" + std::to_string(::getpid()));
  fs::create_directories(out);
  Args baked = {"repair"};
  for (const char* name : {"CesiumMan/CesiumMan.glb", "Fox/Fox.glb", "RobotExpressive/RobotExpressive.glb"})
    if (fs::is_regular_file(models / name)) baked.push_back((models / name).string());
  if (baked.size() > 1) registerRow("batch/repair/shared-characters", with(baked, {"--all", "--policy", "learn", "-o", out.string()}), 8);
  Args scenarios = {"solve"};
  for (const std::string& f : filesIn(shared / "scenarios", false)) scenarios.push_back(f);
  if (scenarios.size() > 1) registerRow("batch/solve/shared-scenarios", with(scenarios, {"-o", out.string()}), 10);
  // One clip: a plan's checks over many samples spread over the threads (core/src/planner.cpp, onThreads).
  if (const fs::path lotus = shared / "scenarios" / "cesium_lotus.glb"; fs::is_regular_file(lotus))
    registerRow("batch/solve/one-clip", {"solve", lotus.string(), "-o", (out / "one-clip.glb").string()}, 10);
  registerRow("batch/solve/humanoid-scenarios", {"solve", (fs::path(UNTANGLE_SOURCE_DIR) / "models" / "humanoid-scenarios.glb").string(), "--all", "-o", out.string()}, 30);
}

}  // namespace

int main(int argc, char** argv) {
  registerAll();
  benchmark::Initialize(&argc, argv);
  if (benchmark::ReportUnrecognizedArguments(argc, argv)) return 1;
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  std::error_code ec;
  fs::remove_all(fs::temp_directory_path() / ("untangle-batch-bench-" + std::to_string(::getpid())), ec);
  return 0;
}
