// Repair time per clip of the shared models (core/repair.h), with each model's learned pair
// policy, mesh backend, 30 fps x 4 substeps. See bench/README.md.
#include <benchmark/benchmark.h>

#include <algorithm>
#include <filesystem>
#include <memory>

#include "untangle/collision/backends.h"
#include "untangle/collision/policy.h"
#include "untangle/core/detect.h"
#include "untangle/core/repair.h"
#include "untangle/io/gltf.h"

namespace untangle {
namespace {

struct Model {
  io::Asset asset;
  std::shared_ptr<const CollisionSetup> setup;  // with the learned policy's pairs ignored
};

void repairClip(benchmark::State& state, std::shared_ptr<Model> m, size_t clip) {
  auto backend = makeMeshBackend(m->setup);
  RepairResult result;
  for (auto _ : state) {
    result = repair(m->asset.character, m->asset.animations[clip], *backend, RepairOptions{});
    benchmark::DoNotOptimize(result.clip.tracks.data());
  }
  const long long before = collisionCount(result.before), after = collisionCount(result.after);
  state.counters["samples"] = static_cast<double>(result.times.size());
  state.counters["collisions_before"] = static_cast<double>(before);
  state.counters["collisions_after"] = static_cast<double>(after);
  state.counters["windows"] = static_cast<double>(result.windows.size());
}

void registerAll() {
  const std::filesystem::path shared = UNTANGLE_SHARED_DIR;
  for (const char* file : {"CesiumMan/CesiumMan.glb", "RobotExpressive/RobotExpressive.glb", "Fox/Fox.glb"}) {
    auto asset = io::load(shared / "models" / file);
    if (!asset) continue;  // ../shared absent: nothing to measure
    auto model = std::make_shared<Model>();
    model->asset = std::move(*asset);
    const Character& c = model->asset.character;
    CollisionOptions options;
    for (const PolicyPair& p : learnPolicy(CollisionSetup::create(c, {}), model->asset.animations).disabled)
      if (p.reason == PolicyReason::Always || p.reason == PolicyReason::AlwaysInClips) options.ignore.push_back(p.pair);
    model->setup = CollisionSetup::create(c, options);
    auto probe = makeMeshBackend(model->setup);
    for (size_t k = 0; k < model->asset.animations.size(); ++k) {
      const Clip& clip = model->asset.animations[k];
      // Only clips that collide at some frame: a free clip is one detection pass, measured by check.
      const std::vector<double> frames = sampleTimes(clip.startTime(), clip.endTime(), 30.0, 1);
      const SampleDetection detected = detectSamples(c, &clip, frames, *probe);
      const bool collides = std::any_of(detected.perSample.begin(), detected.perSample.end(), [](const auto& s) { return !s.empty(); });
      if (!collides) continue;
      const std::string name = std::string("repair/") + std::filesystem::path(file).stem().string() + "/" +
                               (clip.name.empty() ? "#" + std::to_string(k) : clip.name);
      benchmark::RegisterBenchmark(name.c_str(), repairClip, model, k)->Unit(benchmark::kMillisecond);
    }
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
