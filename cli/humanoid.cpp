// `untangle humanoid`: writes the paper's humanoid (rigid or skinned) as a glTF file.
#include <iostream>

#include "commands.h"
#include "common.h"
#include "untangle/core/humanoid.h"
#include "untangle/core/humanoid_scenarios.h"
#include "untangle/io/gltf.h"

namespace untangle::cli {

void addHumanoid(CLI::App& app, int& exitCode) {
  auto* cmd = app.add_subcommand("humanoid", "Write the built-in humanoid (19 limbs, 15 joints) as .glb or .gltf");
  struct Options {
    int resolution = 34;
    long long triangles = 0;
    bool skinned = false;
    bool scenarios = false;
    std::string out;
  };
  auto options = std::make_shared<Options>();
  // Bounded before anything is built: 460 segments are 4.0M triangles (about 1 GB while writing).
  cmd->add_option("--resolution", options->resolution, "segments around each limb (even, 6 to 460); 34 gives about 20k triangles")
      ->check(CLI::Range(6, 460) & CLI::Validator(
                [](std::string& v) {
                  int n = 0;
                  return CLI::detail::lexical_cast(v, n) && n % 2 == 0 ? std::string() : std::string("the resolution must be an even number");
                },
                "EVEN"));
  cmd->add_option("--triangles", options->triangles, "choose the resolution for at least this many triangles instead (at most 4,000,000)")
      ->check(CLI::Range(1LL, 4'000'000LL))
      ->default_str("");
  cmd->add_flag("--skinned", options->skinned, "one skinned mesh with smooth weights instead of rigid limb meshes");
  cmd->add_flag("--scenarios", options->scenarios, "add the built-in scenarios as animations (those `untangle demo` solves)");
  cmd->add_option("-o,--output", options->out, "output file (.glb or .gltf)")->check(kPath)->required();
  cmd->callback([options, &exitCode] {
    const int segments = options->triangles > 0 ? humanoidSegmentsFor(options->triangles) : options->resolution;
    const Character figure = options->skinned ? makeSkinnedHumanoid(segments) : makeHumanoid(segments);
    std::vector<Clip> clips;
    if (options->scenarios)
      for (const HumanoidScenario& scenario : humanoidScenarios()) clips.push_back(scenarioClip(figure, scenario));
    if (const auto status = io::write(figure, clips, options->out); !status) {
      exitCode = fail(status.error());
      return;
    }
    std::cout << printable(options->out) << ": " << (options->skinned ? "skinned" : "rigid") << " humanoid, "
              << figure.triangleCount() << " triangles (resolution " << segments + segments % 2 << ")\n";
  });
}

}  // namespace untangle::cli
