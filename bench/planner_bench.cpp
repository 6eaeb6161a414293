// Solve time per scenario and backend: the humanoid's scenarios (about 20k triangles) and, when
// ../shared is present, the shared scenarios on other people's models. See bench/README.md.
#include <benchmark/benchmark.h>

#include <filesystem>
#include <memory>

#include "untangle/collision/backends.h"
#include "untangle/core/humanoid.h"
#include "untangle/core/humanoid_scenarios.h"
#include "untangle/core/planner.h"
#include "shared_scenarios.h"
#include "untangle/io/gltf.h"
#include "untangle/render/sheet.h"

namespace untangle {
namespace {

struct Case {
  std::shared_ptr<Character> character;
  Clip clip;
  double fps;
};

void solve(benchmark::State& state, Case c, const std::string& backendName) {
  auto setup = CollisionSetup::create(*c.character, {});
  auto backend = makeBackend(backendName, setup);
  PlannerOptions options;
  options.fps = c.fps;
  PlanResult result;
  const CollisionStats start = backend->stats();
  for (auto _ : state) {
    result = plan(*c.character, c.clip, *backend, options);
    benchmark::DoNotOptimize(result.subkeyTimes.data());
  }
  const long long before = collisionCount(result.before), after = collisionCount(result.after);
  state.counters["triangles"] = c.character->triangleCount();
  state.counters["collisions_before"] = static_cast<double>(before);
  state.counters["collisions_after"] = static_cast<double>(after);
  state.counters["subkeys"] = static_cast<double>(result.subkeyTimes.size());
  const double runs = static_cast<double>(state.iterations());
  state.counters["poses"] = static_cast<double>(backend->stats().poses - start.poses) / runs;
  state.counters["pair_queries"] = static_cast<double>(backend->stats().pairQueries - start.pairQueries) / runs;
}

// A 17-frame contact sheet of the 20k-triangle humanoid (the lotus), 1,600 px wide.
void sheet(benchmark::State& state) {
  const Character humanoid = makeHumanoid(34);
  const HumanoidScenario* lotus = &humanoidScenarios().front();
  for (const HumanoidScenario& s : humanoidScenarios())
    if (s.name == "lotus") lotus = &s;
  const Clip clip = scenarioClip(humanoid, *lotus);
  auto setup = CollisionSetup::create(humanoid, {});
  auto backend = makeMeshBackend(setup);
  SheetOptions options;
  options.fps = lotus->fps;
  const std::vector<SheetRow> rows = {{&clip, {}, {}}};
  Image image;
  for (auto _ : state) {
    image = renderSheet(*setup, *backend, rows, options);
    benchmark::DoNotOptimize(image.rgb.data());
  }
  state.counters["cells"] = static_cast<double>(sheetLayout(clip, options).times.size());
  state.counters["pixels"] = static_cast<double>(image.width) * image.height;
}

void registerAll() {
  benchmark::RegisterBenchmark("sheet/humanoid-20k/lotus-17-frames", sheet)->Unit(benchmark::kMillisecond);
  auto humanoid = std::make_shared<Character>(makeHumanoid(34));
  for (const HumanoidScenario& s : humanoidScenarios())
    for (const char* b : {"mesh", "capsule", "reference"})
      benchmark::RegisterBenchmark(("solve/humanoid/" + s.name + "/" + b).c_str(), solve, Case{humanoid, scenarioClip(*humanoid, s), s.fps},
                                   std::string(b))
          ->Unit(benchmark::kMillisecond);
  for (SharedScenario& s : sharedScenarios())
    benchmark::RegisterBenchmark(("solve/shared/" + s.name + "/mesh").c_str(), solve, Case{s.character, std::move(s.clip), s.fps}, std::string("mesh"))
        ->Unit(benchmark::kMillisecond);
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
