// Batch throughput (cli/batch.h): clips per second of the real `untangle` command on 1 and 2
// threads, wall time of the whole process (loading every file once, every clip, the table, the
// outputs). See bench/README.md "Batch".
//   check/shared-models    check FILES --all --substeps 4 over every model of ../shared/models
//   check/shared-characters   the same without RecursiveSkeletons (a skinning stress test, not a
//                             character: 84 skins on one mesh, 1.5 s of collision setup on one thread)
//   solve/humanoid-scenarios  solve models/humanoid-scenarios.glb --all -o DIR (8 clips)
//   repair/shared-characters  repair CesiumMan, Fox and RobotExpressive --all --policy learn -o DIR
//                             (18 clips, 13 colliding)
#include <benchmark/benchmark.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <string>
#include <vector>

#include <sys/resource.h>
#include <unistd.h>

namespace {

namespace fs = std::filesystem;

std::string q(const fs::path& p) { return "'" + p.string() + "'"; }

// Runs the command line; its stdout (the summary table) in `out`; the exit status.
int runCommand(const std::string& command, std::string& out) {
  out.clear();
  FILE* pipe = ::popen((command + " 2>/dev/null").c_str(), "r");
  if (!pipe) return -1;
  char buffer[4096];
  size_t n;
  while ((n = std::fread(buffer, 1, sizeof buffer, pipe)) > 0) out.append(buffer, n);
  return ::pclose(pipe);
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

void batch(benchmark::State& state, const std::string& arguments) {
  const std::string command = q(UNTANGLE_CLI) + " " + arguments + " --threads " + std::to_string(state.range(0));
  std::string out;
  double clips = 0.0, others = 0.0, wall = 0.0;
  for (auto _ : state) {
    const double busy0 = machineBusySeconds(), child0 = childrenSeconds();
    const auto t0 = std::chrono::steady_clock::now();
    const int status = runCommand(command, out);
    wall += std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    others += std::max(0.0, (machineBusySeconds() - busy0) - (childrenSeconds() - child0));
    if (status == -1 || !WIFEXITED(status) || WEXITSTATUS(status) == 2) {
      state.SkipWithError(("failed: " + command).c_str());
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
void speedup(benchmark::State& state, const std::string& arguments) {
  const std::string command = q(UNTANGLE_CLI) + " " + arguments + " --threads ";
  std::vector<double> ratios, bounds, shares, one, two;
  std::string out;
  for (auto _ : state) {
    double ms[3] = {};  // 1 thread, 2 threads, two 1-thread copies
    for (int k = 0; k < 3; ++k) {
      const int run = static_cast<int>((ratios.size() + static_cast<size_t>(k)) % 3);
      const auto t0 = std::chrono::steady_clock::now();
      // The copies' worse exit status (a bare `wait` would give 0 whatever they did).
      const std::string one1 = command + "1 >/dev/null 2>&1";
      const std::string both = one1 + " & p=$!; " + one1 + "; b=$?; wait $p; a=$?; [ $a -gt $b ] && exit $a; exit $b";
      const int status = run == 2 ? std::system(both.c_str()) : runCommand(command + std::to_string(run + 1), out);
      ms[run] = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
      if (status == -1 || !WIFEXITED(status) || WEXITSTATUS(status) == 2) {
        state.SkipWithError(("failed: " + arguments).c_str());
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
void registerRow(const std::string& name, const std::string& arguments, int pairs) {
  benchmark::RegisterBenchmark(name.c_str(), batch, arguments)->Arg(1)->Arg(2)->ArgName("threads")->UseRealTime()->Unit(benchmark::kMillisecond);
  benchmark::RegisterBenchmark((name + "/speedup").c_str(), speedup, arguments)->Iterations(pairs)->UseRealTime()->Unit(benchmark::kMillisecond);
}

void registerAll() {
  const fs::path models = fs::path(UNTANGLE_SHARED_DIR) / "models";
  std::string files, characters;
  if (fs::is_directory(models)) {
    std::vector<fs::path> found;
    for (const auto& dir : fs::directory_iterator(models))
      if (dir.is_directory())
        for (const auto& f : fs::directory_iterator(dir.path()))
          if (f.path().extension() == ".glb" || f.path().extension() == ".gltf") found.push_back(f.path());
    std::sort(found.begin(), found.end());
    for (const fs::path& f : found) {
      files += " " + q(f);
      if (f.stem() != "RecursiveSkeletons") characters += " " + q(f);
    }
  }
  for (const auto& [name, list] : {std::pair{"batch/check/shared-models", files}, std::pair{"batch/check/shared-characters", characters}})
    if (!list.empty()) registerRow(name, "check" + list + " --all --substeps 4", 10);
  // One long clip: its samples spread over the threads (cli/batch.h, detectInParallel).
  if (const fs::path robot = models / "RobotExpressive/RobotExpressive.glb"; fs::is_regular_file(robot))
    registerRow("batch/check/one-clip", "check " + q(robot) + " --animation Dance --substeps 32", 20);
  static const fs::path out = fs::temp_directory_path() / ("untangle-batch-bench-" + std::to_string(::getpid()));
  fs::create_directories(out);
  std::string baked;
  for (const char* name : {"CesiumMan/CesiumMan.glb", "Fox/Fox.glb", "RobotExpressive/RobotExpressive.glb"})
    if (fs::is_regular_file(models / name)) baked += " " + q(models / name);
  if (!baked.empty()) registerRow("batch/repair/shared-characters", "repair" + baked + " --all --policy learn -o " + q(out), 8);
  registerRow("batch/solve/humanoid-scenarios", "solve " + q(fs::path(UNTANGLE_SOURCE_DIR) / "models" / "humanoid-scenarios.glb") + " --all -o " + q(out), 30);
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
