// `untangle bench FILE`: detection on your own character, per backend — µs per query, what the
// pose update costs of it, agreement with the reference backend, memory — so that benchmarking
// detection on a detailed mesh is a feature of the tool, not only of bench/ (which measures the
// project's own models the same way: bench/detection_bench.cpp).
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <iostream>

#include <nlohmann/json.hpp>

#include "commands.h"
#include "common.h"
#include "untangle/collision/backends.h"
#include "untangle/collision/subdivide.h"
#include "untangle/core/random.h"
#include "untangle/core/text.h"
#include "untangle/io/files.h"

namespace untangle::cli {
namespace {

/// Loop subdivision beyond this many triangles is refused before it allocates (OpenMesh holds
/// a few hundred bytes per triangle while it subdivides).
constexpr double kMaxTriangles = 8e6;
/// Poses × nodes held at most (a pose takes 100 bytes or more per node): 10,000,000, about 1 GB.
constexpr double kMaxPoseNodes = 1e7;

struct BenchArgs {
  std::string file, animation, output;
  std::vector<std::string> backends = {"mesh", "capsule", "reference"};
  int subdivide = 0;
  int poses = 32;
  unsigned seed = 1;
  double amplitude = 0.5;
  double fps = 30.0;
  int substeps = 4;
  double minTime = 1.0;
  InputArgs input;
  CollisionArgs collision;
};

using Clock = std::chrono::steady_clock;
double microseconds(Clock::duration d) { return std::chrono::duration<double, std::micro>(d).count(); }

// This process's resident memory now, and its high-water mark, in MB (Linux: /proc/self/status).
double statusMb(const char* field) {
  std::ifstream status("/proc/self/status");
  std::string line;
  while (std::getline(status, line))
    if (line.rfind(field, 0) == 0) return std::stod(line.substr(std::string(field).size())) / 1024.0;
  return 0.0;
}

struct Poses {
  std::vector<Pose> local;
  std::string source;  // how they were made, for the header
};

// The clip's samples at fps × substeps (--animation), or `count` random poses.
io::Result<Poses> makePoses(const BenchArgs& args, const io::Asset& asset, int animation) {
  const Character& c = asset.character;
  Poses p;
  auto tooMany = [&](size_t poses) {
    return io::Error{args.file + ": " + std::to_string(poses) + " poses of " + std::to_string(c.skeleton.nodeCount()) +
                     " nodes each are more than bench holds (" + formatNumber(kMaxPoseNodes) + " pose nodes; lower --poses or --fps)"};
  };
  if (!args.animation.empty()) {
    const Clip& clip = asset.animations[static_cast<size_t>(animation)];
    auto times = checkTimes(args.file, &clip, args.fps, args.substeps);
    if (!times) return times.error();
    if (static_cast<double>(times->size()) * c.skeleton.nodeCount() > kMaxPoseNodes) return tooMany(times->size());
    for (double t : *times) samplePose(clip, c.skeleton, t, p.local.emplace_back());
    p.source = std::to_string(times->size()) + " samples of animation '" + clip.name + "' at " + formatNumber(args.fps) + " fps x " +
               std::to_string(args.substeps);
  } else {
    if (static_cast<double>(args.poses) * c.skeleton.nodeCount() > kMaxPoseNodes) return tooMany(static_cast<size_t>(args.poses));
    Random random(args.seed);
    for (int i = 0; i < args.poses; ++i) p.local.push_back(randomPose(c, random, args.amplitude));
    p.source = std::to_string(args.poses) + " random poses (seed " + std::to_string(args.seed) + ", free joints within " +
               formatNumber(args.amplitude) + " rad of rest)";
  }
  return p;
}

struct Row {
  std::string backend;
  double buildMs = 0, queryUs = 0, updateUs = 0, memoryMb = 0;
  long long queries = 0;
  int agrees = -1;  // poses whose colliding pairs equal the reference's; −1: no reference run
  int colliding = 0;
  CollisionStats stats;
  std::vector<std::vector<LimbPair>> answers;
};

// One backend: built and run once over every pose (its answers), then timed over the poses again
// and again for at least minTime: a query is setPose + collidingPairs, its update part setPose +
// update() (skinning and refits), timed on their own; the world transforms are computed outside.
Row measure(const std::string& name, const Character& c, const std::shared_ptr<const CollisionSetup>& setup, const Poses& poses,
            double minTime) {
  Row row;
  row.backend = name;
  std::vector<Mat4> world(static_cast<size_t>(c.skeleton.nodeCount()));
  const double rssBefore = statusMb("VmRSS:");
  const auto started = Clock::now();
  auto b = makeBackend(name, setup);
  row.answers.resize(poses.local.size());
  for (size_t i = 0; i < poses.local.size(); ++i) {
    computeWorld(c.skeleton, poses.local[i], world);
    b->setPose(world, poses.local[i]);
    b->collidingPairs(row.answers[i]);
    row.colliding += !row.answers[i].empty();
    if (i == 0) row.buildMs = microseconds(Clock::now() - started) / 1000.0;
  }
  b->resetStats();
  std::vector<LimbPair> pairs;
  Clock::duration updating{}, total{};
  do {
    for (size_t i = 0; i < poses.local.size(); ++i) {
      computeWorld(c.skeleton, poses.local[i], world);
      const auto t0 = Clock::now();
      b->setPose(world, poses.local[i]);
      b->update();
      const auto t1 = Clock::now();
      b->collidingPairs(pairs);
      const auto t2 = Clock::now();
      updating += t1 - t0;
      total += t2 - t0;
      ++row.queries;
    }
  } while (std::chrono::duration<double>(total).count() < minTime);
  row.queryUs = microseconds(total) / static_cast<double>(row.queries);
  row.updateUs = microseconds(updating) / static_cast<double>(row.queries);
  row.stats = b->stats();
  row.memoryMb = statusMb("VmRSS:") - rssBefore;
  return row;
}

void printTable(const std::vector<Row>& rows, size_t poses) {
  std::printf("%-10s %10s %12s %12s %10s %10s %12s %12s\n", "backend", "build ms", "query us", "update us", "agrees", "colliding",
              "exact/query", "memory MB");
  for (const Row& r : rows) {
    const std::string agrees = r.agrees < 0 ? "-" : std::to_string(r.agrees) + "/" + std::to_string(poses);
    const double q = static_cast<double>(std::max<long long>(r.queries, 1));
    std::printf("%-10s %10.1f %12.1f %12.1f %10s %10d %12.1f %12.1f\n", r.backend.c_str(), r.buildMs, r.queryUs, r.updateUs,
                agrees.c_str(), r.colliding, static_cast<double>(r.stats.exactTests) / q, r.memoryMb);
  }
}

std::string reportJson(const BenchArgs& args, const Character& c, const CollisionSetup& setup, const Poses& poses, const std::vector<Row>& rows,
                       double peakMb) {
  nlohmann::ordered_json j;
  j["input"] = args.file;
  j["subdivide"] = args.subdivide;
  j["triangles"] = c.triangleCount();
  j["limbs"] = setup.limbs().size();
  j["poses"] = poses.local.size();
  j["pose_source"] = poses.source;
  j["peak_memory_mb"] = peakMb;
  for (const Row& r : rows) {
    nlohmann::ordered_json b;
    b["backend"] = r.backend;
    b["build_ms"] = r.buildMs;
    b["query_us"] = r.queryUs;
    b["update_us"] = r.updateUs;
    b["queries_timed"] = r.queries;
    b["agrees_with_reference"] = r.agrees < 0 ? nlohmann::ordered_json() : nlohmann::ordered_json(r.agrees);
    b["colliding_poses"] = r.colliding;
    const double q = static_cast<double>(std::max<long long>(r.queries, 1));
    b["per_query"] = {{"bounds_overlaps", static_cast<double>(r.stats.boundsOverlaps) / q},
                      {"node_pairs", static_cast<double>(r.stats.nodePairs) / q},
                      {"exact_tests", static_cast<double>(r.stats.exactTests) / q}};
    b["memory_mb"] = r.memoryMb;
    j["backends"].push_back(b);
  }
  return j.dump(2) + "\n";
}

int run(const BenchArgs& args) {
  auto loaded = loadInput(args.file, args.animation, args.input);
  if (!loaded) return kBadInput;
  auto& [asset, animation] = *loaded;
  // The figures may replace neither the input nor a file it references (its .bin) nor the policy.
  const std::vector<std::filesystem::path> inputs = withGivenFiles(io::sourceFiles(asset), args.collision);
  if (!args.output.empty())
    if (auto s = io::checkOutputPath(args.output, inputs); !s) return fail(s.error());
  Character& c = asset.character;
  const double triangles = static_cast<double>(c.triangleCount()) * std::pow(4.0, args.subdivide);
  if (triangles > kMaxTriangles)
    return fail(args.file + ": --subdivide " + std::to_string(args.subdivide) + " would make " + formatNumber(triangles) +
                " triangles (at most " + formatNumber(kMaxTriangles) + ")");
  if (args.subdivide > 0)
    for (MeshInstance& mesh : c.meshes) mesh = loopSubdivide(mesh, args.subdivide);
  const auto setup = makeSetup(args.file, c, asset.animations, args.collision);
  if (!setup) return kBadInput;
  auto poses = makePoses(args, asset, animation);
  if (!poses) return fail(poses.error());
  std::cout << printable(args.file) << ": " << c.triangleCount() << " triangles"
            << (args.subdivide > 0 ? " (Loop-subdivided " + std::to_string(args.subdivide) + (args.subdivide > 1 ? " times)" : " time)") : "")
            << ", " << setup->limbs().size() << " limbs; " << poses->source << "\n";
  std::vector<Row> rows;
  for (const std::string& name : args.backends) rows.push_back(measure(name, c, setup, *poses, args.minTime));
  if (const auto ref = std::find_if(rows.begin(), rows.end(), [](const Row& r) { return r.backend == "reference"; }); ref != rows.end())
    for (Row& r : rows) {
      r.agrees = 0;
      for (size_t i = 0; i < r.answers.size(); ++i) r.agrees += r.answers[i] == ref->answers[i];
    }
  printTable(rows, poses->local.size());
  const double peakMb = statusMb("VmHWM:");
  std::printf("peak memory %.1f MB\n", peakMb);
  if (!args.output.empty())
    if (auto s = io::writeTextFile(args.output, reportJson(args, c, *setup, *poses, rows, peakMb), inputs); !s)
      return fail(s.error());
  const bool disagree = std::any_of(rows.begin(), rows.end(), [&](const Row& r) { return r.agrees >= 0 && r.backend != "capsule" && r.agrees < static_cast<int>(r.answers.size()); });
  return disagree ? kProblem : kOk;
}

}  // namespace

void addBench(CLI::App& app, int& exitCode) {
  auto* cmd = app.add_subcommand(
      "bench", "Time collision detection on your own character: microseconds per query for each backend, the pose update's share, "
               "agreement with the reference backend, memory. Exit code 1 when an exact backend (not capsule) disagrees with the reference");
  auto args = std::make_shared<BenchArgs>();
  cmd->add_option("FILE", args->file, ".gltf or .glb file")->required();
  cmd->add_option("--backend", args->backends, backendHelp() + "\n(a comma-separated list; the exact reference is slow on big meshes)")
      ->delimiter(',')
      ->check(CLI::IsMember(backendNames()));
  cmd->add_option("--animation", args->animation, "time the samples of this animation (name or index) instead of random poses");
  cmd->add_option("--poses", args->poses, "random poses to time (without --animation)")->check(kWhole)->check(CLI::Range(1, 100000));
  cmd->add_option("--seed", args->seed, "seed of the random poses");
  cmd->add_option("--amplitude", args->amplitude, "radians a free joint turns from rest, at most, in a random pose")
      ->check(CLI::Range(0.0, 3.14159265) & kFinite);
  cmd->add_option("--fps", args->fps, "with --animation: frame rate of the samples")->check(CLI::Range(0.001, 100000.0) & kFinite);
  cmd->add_option("--substeps", args->substeps, "with --animation: samples per frame")->check(kWhole)->check(CLI::Range(1, 1000));
  cmd->add_option("--subdivide", args->subdivide, "Loop-subdivide every mesh this many times first (4x the triangles each time)")
      ->check(kWhole)->check(CLI::Range(0, 6));
  cmd->add_option("--min-time", args->minTime, "seconds each backend is timed, at least (every pose at least once)")
      ->check(CLI::Range(0.0, 3600.0) & kFinite);
  cmd->add_option("-o,--output", args->output, "write the figures as JSON to this file")->check(kPath);
  addInputOptions(*cmd, args->input);
  addCollisionOptions(*cmd, args->collision, false);
  cmd->callback([args, &exitCode] { exitCode = run(*args); });
}

}  // namespace untangle::cli
