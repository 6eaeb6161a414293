// One full self-collision query per pose (every checked limb pair) for each backend, on the
// humanoid from 2k to 2M triangles, CesiumMan and CesiumMan Loop-subdivided 1–3 times; and the
// per-pose update cost (skinning + BVH refit) of skinned characters. See bench/README.md.
#include <benchmark/benchmark.h>

#include <fstream>
#include <functional>
#include <map>
#include <memory>
#include <string>

#include "untangle/collision/backends.h"
#include "untangle/collision/subdivide.h"
#include "untangle/core/humanoid.h"
#include "untangle/io/gltf.h"
#ifdef UNTANGLE_WITH_FCL
#include "fcl_backend.h"
#endif

namespace untangle {
namespace {

constexpr int kPoses = 32;

struct Model {
  Character character;
  std::shared_ptr<const CollisionSetup> setup;
  std::vector<Pose> poses;
  std::vector<std::vector<Mat4>> worlds;
  std::vector<std::vector<LimbPair>> answers;  // the mesh backend's, for agreement
};

Character cesium(int subdivisions) {
  auto asset = io::load(std::string(UNTANGLE_SHARED_DIR) + "/models/CesiumMan/CesiumMan.glb");
  if (!asset) {
    std::fprintf(stderr, "%s\n", asset.error().message.c_str());
    std::exit(2);
  }
  Character c = std::move(asset->character);
  if (subdivisions > 0) c.meshes[0] = loopSubdivide(c.meshes[0], subdivisions);
  return c;
}

const std::map<std::string, std::function<Character()>>& catalogue() {
  static const std::map<std::string, std::function<Character()>> models = {
      {"humanoid-2k", [] { return makeHumanoid(12); }},
      {"humanoid-20k", [] { return makeHumanoid(34); }},
      {"humanoid-200k", [] { return makeHumanoid(104); }},
      {"humanoid-2M", [] { return makeHumanoid(326); }},
      {"humanoid-skinned-100k", [] { return makeSkinnedHumanoid(74); }},
      {"cesium", [] { return cesium(0); }},
      {"cesium-loop1", [] { return cesium(1); }},
      {"cesium-loop2", [] { return cesium(2); }},
      {"cesium-loop3", [] { return cesium(3); }},
  };
  return models;
}

Model& model(const std::string& name) {
  static std::map<std::string, std::unique_ptr<Model>> cache;
  auto& slot = cache[name];
  if (slot) return *slot;
  slot = std::make_unique<Model>();
  Model& m = *slot;
  m.character = catalogue().at(name)();
  m.setup = CollisionSetup::create(m.character, {});
  Random random(99);
  for (int i = 0; i < kPoses; ++i) {
    m.poses.push_back(randomPose(m.character, random, 0.5));
    m.worlds.emplace_back(static_cast<size_t>(m.character.skeleton.nodeCount()));
    computeWorld(m.character.skeleton, m.poses.back(), m.worlds.back());
  }
  auto mesh = makeMeshBackend(m.setup);
  for (int i = 0; i < kPoses; ++i) {
    mesh->setPose(m.worlds[static_cast<size_t>(i)], m.poses[static_cast<size_t>(i)]);
    m.answers.emplace_back();
    mesh->collidingPairs(m.answers.back());
  }
  return m;
}

std::unique_ptr<CollisionBackend> backend(const std::string& name, std::shared_ptr<const CollisionSetup> setup) {
#ifdef UNTANGLE_WITH_FCL
  if (name == "fcl-obbrss") return bench::makeFclBackend(std::move(setup), bench::FclVolume::Obbrss);
  if (name == "fcl-aabb") return bench::makeFclBackend(std::move(setup), bench::FclVolume::Aabb);
#endif
  return makeBackend(name, std::move(setup));
}

double peakRssMb() {
  std::ifstream status("/proc/self/status");
  std::string line;
  while (std::getline(status, line))
    if (line.rfind("VmHWM:", 0) == 0) return std::stod(line.substr(6)) / 1024.0;
  return 0.0;
}

void query(benchmark::State& state, const std::string& modelName, const std::string& backendName) {
  Model& m = model(modelName);
  auto b = backend(backendName, m.setup);
  std::vector<LimbPair> pairs;
  int agree = 1, colliding = 0;
  for (int i = 0; i < kPoses; ++i) {  // warm-up: builds the BVHs, and the answers to compare
    b->setPose(m.worlds[static_cast<size_t>(i)], m.poses[static_cast<size_t>(i)]);
    b->collidingPairs(pairs);
    agree &= pairs == m.answers[static_cast<size_t>(i)];
    colliding += !pairs.empty();
  }
  b->resetStats();
  int i = 0;
  for (auto _ : state) {
    b->setPose(m.worlds[static_cast<size_t>(i)], m.poses[static_cast<size_t>(i)]);
    b->collidingPairs(pairs);
    benchmark::DoNotOptimize(pairs.data());
    i = (i + 1) % kPoses;
  }
  const double queries = static_cast<double>(state.iterations());
  state.counters["overlaps/q"] = static_cast<double>(b->stats().boundsOverlaps) / queries;
  state.counters["nodes/q"] = static_cast<double>(b->stats().nodePairs) / queries;
  state.counters["exact/q"] = static_cast<double>(b->stats().exactTests) / queries;
  state.counters["triangles"] = m.character.triangleCount();
  state.counters["colliding_poses"] = colliding;
  state.counters["agrees_with_mesh"] = agree;
  state.counters["peak_rss_MB"] = peakRssMb();
}

// Skinning every vertex and refitting every limb BVH for a new pose (mesh backend).
void update(benchmark::State& state, const std::string& modelName) {
  Model& m = model(modelName);
  auto b = makeMeshBackend(m.setup);
  int i = 0;
  for (auto _ : state) {
    b->setPose(m.worlds[static_cast<size_t>(i)], m.poses[static_cast<size_t>(i)]);
    b->update();
    i = (i + 1) % kPoses;
  }
  state.counters["triangles"] = m.character.triangleCount();
}

void registerAll() {
  std::vector<std::string> backends = {"mesh", "capsule"};
#ifdef UNTANGLE_WITH_FCL
  backends.push_back("fcl-obbrss");
  backends.push_back("fcl-aabb");
#endif
  for (const auto& [name, make] : catalogue()) {
    const bool small = name == "humanoid-2k" || name == "humanoid-20k" || name == "cesium" || name == "cesium-loop1";
    for (const std::string& b : backends) {
      if (b == "fcl-aabb" && !small) continue;  // seconds per query beyond 20k triangles
      benchmark::RegisterBenchmark(("query/" + name + "/" + b).c_str(), query, name, b)->Unit(benchmark::kMicrosecond);
    }
    if (name == "humanoid-2k" || name == "humanoid-20k" || name == "cesium")
      benchmark::RegisterBenchmark(("query/" + name + "/reference").c_str(), query, name, std::string("reference"))->Unit(benchmark::kMicrosecond);
    if (name == "humanoid-skinned-100k" || name.rfind("cesium", 0) == 0)
      benchmark::RegisterBenchmark(("update/" + name + "/mesh").c_str(), update, name)->Unit(benchmark::kMicrosecond);
  }
}

}  // namespace
}  // namespace untangle

int main(int argc, char** argv) {
  untangle::registerAll();
  benchmark::Initialize(&argc, argv);
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  return 0;
}
