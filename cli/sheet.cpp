// `untangle sheet FILE`: a contact sheet of the frames, colliding limbs red.
#include <algorithm>
#include <cmath>
#include <iostream>

#include "commands.h"
#include "common.h"
#include "untangle/collision/backends.h"
#include "untangle/render/sheet.h"

namespace untangle::cli {

namespace {

struct SheetArgs {
  std::string file, animation, out = "sheet.png", compare, view = "auto";
  double fps = 30.0;
  InputArgs input;
  CollisionArgs collision;
};

int run(const SheetArgs& args) {
  auto input = loadInput(args.file, args.animation, args.input);
  if (!input) return kBadInput;
  const auto& [asset, animation] = *input;
  if (animation < 0) return fail(args.file + ": animations: the file has no animation to draw");
  std::vector<std::filesystem::path> inputs = withGivenFiles(io::sourceFiles(asset), args.collision);
  const Clip& clip = asset.animations[static_cast<size_t>(animation)];
  if (auto frames = checkTimes(args.file, &clip, args.fps, 1); !frames) return fail(frames.error());  // bounds the frame count
  std::vector<SheetRow> rows = {{&clip, clip.keyTimes(), {}}};
  std::optional<std::pair<io::Asset, int>> other;
  if (!args.compare.empty()) {
    // The animation of the same name, else the other file's only one (a solution saved under
    // another name).
    other = loadInput(args.compare, "", args.input);
    if (!other) return kBadInput;
    auto same = other->first.findAnimation(clip.name.empty() ? args.animation : clip.name);
    if (!same && other->first.animations.size() != 1) return fail(same.error());
    other->second = same ? *same : 0;
    if (other->second < 0) return fail(args.compare + ": animations: the file has no animation to compare");
    // Its clip drives this file's nodes by index: only the same skeleton makes that meaningful.
    const Skeleton &a = asset.character.skeleton, &b = other->first.character.skeleton;
    bool sameSkeleton = a.nodeCount() == b.nodeCount();
    for (int n = 0; sameSkeleton && n < a.nodeCount(); ++n) sameSkeleton = a.node(n).name == b.node(n).name && a.parent(n) == b.parent(n);
    if (!sameSkeleton) return fail(args.compare + ": nodes: not the skeleton of " + args.file + " (compare a file with its own solved or repaired version)");
    for (auto& p : io::sourceFiles(other->first)) inputs.push_back(std::move(p));
    const Clip& solved = other->first.animations[static_cast<size_t>(other->second)];
    // Keys in the other file that the first does not have are its sub-keyframes.
    std::vector<double> subkeys;
    for (double t : solved.keyTimes())
      if (!containsTime(rows[0].keyTimes, t)) subkeys.push_back(t);
    rows.push_back({&solved, rows[0].keyTimes, subkeys});
  }
  if (auto s = io::checkOutputPath(args.out, inputs); !s) return fail(s.error());
  auto setup = makeSetup(args.file, asset.character, asset.animations, args.collision);
  if (!setup) return kBadInput;
  auto backend = makeBackend(args.collision.backend, setup);
  SheetOptions options;
  options.fps = args.fps;
  options.view = args.view;
  const Image image = renderSheet(*setup, *backend, rows, options);
  if (auto s = writePng(args.out, image, inputs); !s) return fail(s.error());
  std::cout << printable(args.out) << ": " << image.width << " x " << image.height << " px, " << sheetLayout(clip, options).times.size()
            << " frames" << (rows.size() > 1 ? ", plain above, solved below" : "") << ", colliding limbs red (backend "
            << backend->name() << ")\n";
  return kOk;
}

}  // namespace

void addSheet(CLI::App& app, int& exitCode) {
  auto* cmd = app.add_subcommand("sheet", "Draw the frames of an animation as a PNG contact sheet, colliding limbs in red");
  auto args = std::make_shared<SheetArgs>();
  cmd->add_option("FILE", args->file, ".gltf or .glb file")->required();
  cmd->add_option("--animation", args->animation, "animation name or index (default: the first)");
  cmd->add_option("--fps", args->fps, "frame rate; long clips show every k-th frame, at most 48")->check(CLI::Range(0.001, 100000.0) & kFinite);
  cmd->add_option("-o,--output,--out", args->out, "PNG to write")->check(kPath);
  cmd->add_option("--compare", args->compare, "a second file (e.g. the solved one) drawn below, same animation");
  cmd->add_option("--view", args->view, "camera: auto (front three-quarters), front, side, top")->check(CLI::IsMember({"auto", "front", "side", "top"}));
  addInputOptions(*cmd, args->input);
  addCollisionOptions(*cmd, args->collision);
  cmd->callback([args, &exitCode] { exitCode = run(*args); });
}

}  // namespace untangle::cli
