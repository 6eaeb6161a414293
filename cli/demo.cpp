// `untangle demo [--out DIR]`: the built-in humanoid's scenarios, written and solved.
#include <cstdio>
#include <filesystem>
#include <iostream>

#include "commands.h"
#include "solve.h"
#include "untangle/io/files.h"
#include "untangle/core/humanoid.h"
#include "untangle/core/humanoid_scenarios.h"

namespace untangle::cli {
namespace {

int run(const std::string& out, const std::string& docs) {
  std::error_code ec;
  std::filesystem::create_directories(out, ec);
  if (ec) return fail(out + ": cannot create the folder: " + ec.message());
  if (!docs.empty()) std::filesystem::create_directories(docs, ec);
  if (ec) return fail(docs + ": cannot create the folder: " + ec.message());
  // Every output checked before any work (no output is a link, a FIFO or another output).
  std::vector<std::filesystem::path> outputs = {std::filesystem::path(out) / "humanoid-scenarios.glb"};
  for (const HumanoidScenario& s : humanoidScenarios())
    for (const char* ext : {".glb", ".json", ".png"}) outputs.push_back(std::filesystem::path(out) / (s.name + ext));
  if (!docs.empty()) outputs.push_back(std::filesystem::path(docs) / "lotus-sheet.png");
  if (auto s = io::checkOutputPaths(outputs); !s) return fail(s.error());
  const Character humanoid = makeHumanoid(34);
  std::vector<Clip> clips;
  for (const HumanoidScenario& s : humanoidScenarios()) clips.push_back(scenarioClip(humanoid, s));
  const std::string scenes = (std::filesystem::path(out) / "humanoid-scenarios.glb").string();
  if (auto s = io::write(humanoid, clips, scenes); !s) return fail(s.error());
  auto asset = io::load(scenes);
  if (!asset) return fail(asset.error());
  std::printf("%-24s %8s %13s %8s %8s  %s\n", "scenario", "before", "sub-keyframes", "after", "ms", "expected");
  bool asExpected = true;
  for (size_t i = 0; i < humanoidScenarios().size(); ++i) {
    const HumanoidScenario& scenario = humanoidScenarios()[i];
    SolveArgs args;
    args.input = scenes;
    args.output = (std::filesystem::path(out) / (scenario.name + ".glb")).string();
    args.report = (std::filesystem::path(out) / (scenario.name + ".json")).string();
    args.fps = scenario.fps;
    args.quiet = true;
    args.sheet = (std::filesystem::path(out) / (scenario.name + ".png")).string();
    SolveSummary summary;
    const int code = solveAsset(*asset, static_cast<int>(i), args, &summary);
    if (code == kBadInput) return kBadInput;
    const bool ok = scenario.solvable ? code == kOk : code == kProblem;
    asExpected = asExpected && ok;
    std::printf("%-24s %8lld %13zu %8lld %8.1f  %s\n", scenario.name.c_str(), summary.before, summary.subkeys, summary.after,
                summary.planMs, scenario.solvable ? (ok ? "solved" : "NOT SOLVED") : (ok ? "needs a key (reported)" : "UNEXPECTED"));
  }
  std::cout << "collisions counted over every sample (4 substeps per frame); files, reports and sheets in " << printable(out) << "/\n";
  if (!docs.empty()) {  // the README's picture, written as every output is (io/files.h)
    auto png = io::readFile(std::filesystem::path(out) / "lotus.png");
    if (!png) return fail(png.error());
    const io::OutputFile copy{std::filesystem::path(docs) / "lotus-sheet.png", std::move(*png)};
    if (auto s = io::writeFiles({&copy, 1}); !s) return fail(s.error());
  }
  return asExpected ? kOk : kProblem;
}

}  // namespace

void addDemo(CLI::App& app, int& exitCode) {
  auto* cmd = app.add_subcommand("demo", "Write the humanoid's scenarios and solve them (files and reports in --out)");
  auto out = std::make_shared<std::string>("out");
  auto docs = std::make_shared<std::string>();
  cmd->add_option("-o,--output,--out", *out, "output folder")->check(kPath);
  cmd->add_option("--docs", *docs, "also copy the lotus sheet there as lotus-sheet.png (make demo: docs/)");
  cmd->callback([out, docs, &exitCode] { exitCode = run(*out, *docs); });
}

}  // namespace untangle::cli
