#include "common.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <iostream>

#include <sys/ioctl.h>

#include <oneapi/tbb/info.h>

#include "commands.h"
#include "policy.h"
#include "untangle/collision/backends.h"
#include "untangle/core/text.h"

namespace untangle::cli {

int fail(const std::string& message) {
  std::cerr << "untangle: " << message << "\n";
  return kBadInput;
}
int fail(const io::Error& error) { return fail(error.message); }

const CLI::Validator kFinite(
    [](std::string& value) {
      double x = 0.0;
      return CLI::detail::lexical_cast(value, x) && std::isfinite(x) ? std::string() : "not a finite number: " + value;
    },
    "FINITE");

const CLI::Validator kPath([](std::string& value) { return value.empty() ? std::string("an empty path") : std::string(); }, "PATH");

void addInputOptions(CLI::App& cmd, InputArgs& args) {
  cmd.add_flag("--allow-outside-uris", args.allowOutsideUris,
               "read buffers and images that the file references outside its own folder (refused by default)");
}

std::optional<std::pair<io::Asset, int>> loadInput(const std::string& file, const std::string& animation, const InputArgs& args) {
  auto asset = io::load(file, {.allowOutsideUris = args.allowOutsideUris});
  if (!asset) {
    fail(asset.error());
    return std::nullopt;
  }
  auto index = asset->findAnimation(animation);
  if (!index) {
    fail(index.error());
    return std::nullopt;
  }
  for (const std::string& w : asset->warnings) std::cerr << "warning: " << w << "\n";
  return std::pair{std::move(*asset), *index};
}

std::string timeText(double t) {
  char s[32];
  std::snprintf(s, sizeof s, "%.4f", t);
  return s;
}

std::string pairText(std::span<const std::string> names, const LimbPair& pair) {
  const std::string &a = names[static_cast<size_t>(pair.a)], &b = names[static_cast<size_t>(pair.b)];
  return a <= b ? a + " x " + b : b + " x " + a;
}

std::string backendHelp() {
  std::string help = "collision backend:";
  for (const BackendInfo& b : backendRegistry()) help += "\n  " + std::string(b.name) + ": " + std::string(b.summary);
  return help;
}

std::vector<std::string> backendNames() {
  std::vector<std::string> names;
  for (const BackendInfo& b : backendRegistry()) names.emplace_back(b.name);
  return names;
}

void addCollisionOptions(CLI::App& cmd, CollisionArgs& args, bool backend) {
  if (backend) cmd.add_option("--backend", args.backend, backendHelp())->check(CLI::IsMember(backendNames()));
  cmd.add_option("--ignore", args.ignore, "limb pair never checked, as A:B (limb names); repeatable")->default_str("");
  auto* skin = cmd.add_option("--skin", args.skin, "skin offset D in metres: contacts shallower than about 2D are not collisions")
                   ->check(CLI::NonNegativeNumber & kFinite);
  cmd.add_option("--skin-rel", args.skinRel, "skin offset as a fraction of the character's largest rest extent (instead of --skin)")
      ->check(CLI::NonNegativeNumber & kFinite)
      ->excludes(skin)
      ->default_str("");
  cmd.add_option("--policy", args.policy, "pair policy JSON (written by `untangle policy`): the limb pairs it lists are not checked; "
                 "`learn`: learn each file's policy as `untangle policy` would")
      ->default_str("");
}

std::vector<std::filesystem::path> givenFiles(const CollisionArgs& args) {
  if (args.policy.empty() || args.policy == kLearnPolicy) return {};
  return {args.policy};
}

std::vector<std::filesystem::path> withGivenFiles(std::vector<std::filesystem::path> files, const CollisionArgs& args) {
  for (auto& f : givenFiles(args)) files.push_back(std::move(f));
  return files;
}

std::shared_ptr<const CollisionSetup> makeSetup(const std::string& file, const Character& character, std::span<const Clip> clips,
                                                const CollisionArgs& args) {
  CollisionOptions options;
  options.skin = args.skin;
  options.skinRel = args.skinRel;
  const std::vector<std::string> names = character.limbNames();
  auto find = [&](const std::string& name) {
    for (size_t i = 0; i < names.size(); ++i)
      if (!names[i].empty() && names[i] == name) return static_cast<int>(i);
    return -1;
  };
  for (const std::string& pair : args.ignore) {
    const size_t colon = pair.find(':');
    const int a = colon == std::string::npos ? -1 : find(pair.substr(0, colon));
    const int b = colon == std::string::npos ? -1 : find(pair.substr(colon + 1));
    if (a < 0 || b < 0 || a == b) {
      const std::string unknown = colon == std::string::npos ? "" : a < 0 ? pair.substr(0, colon) : b < 0 ? pair.substr(colon + 1) : "";
      fail(file + ": --ignore " + pair + ": " + (unknown.empty() ? "" : "no limb is named '" + unknown + "'; ") +
           "expected two different limb names as A:B (see `untangle info " + file + "`)");
      return nullptr;
    }
    options.ignore.push_back({std::min(a, b), std::max(a, b)});
  }
  if (!args.policy.empty()) {
    auto policy = policyFor(args.policy, file, character, clips);
    if (!policy) {
      fail(policy.error());
      return nullptr;
    }
    return setupWithPolicy(character, std::move(options), *policy);
  }
  return CollisionSetup::create(character, options);
}

io::Result<std::vector<double>> checkTimes(const std::string& file, const Clip* clip, double fps, int substeps, double from, double to) {
  if (!clip || clip->tracks.empty()) return std::vector<double>{0.0};
  const double start = clip->startTime(), end = clip->endTime();
  // Key times are stored as float: a time within float's rounding of the range counts as its end.
  if (from > to) return io::Error{file + ": --from " + formatNumber(from) + " is after --to " + formatNumber(to)};
  if (from > end + timeTolerance(end) || to < start - timeTolerance(start)) {
    const std::string given = from > end + timeTolerance(end) ? "--from " + formatNumber(from) : "--to " + formatNumber(to);
    return io::Error{file + ": " + given + " lies outside the animation (" + formatNumber(start) + " to " + formatNumber(end) + " s)"};
  }
  const double first = std::clamp(from, start, end), last = std::clamp(to, start, end);
  const double samples = (last - first) * fps * substeps + 1.0;
  if (!(samples <= kMaxSamples))
    return io::Error{file + ": animation '" + clip->name + "': " + formatNumber(last - first) + " s at " + formatNumber(fps) +
                     " fps x " + std::to_string(substeps) + " substeps is " + formatNumber(samples) +
                     " samples, more than the 2,000,000 one run checks; lower --fps or --substeps, or check a part with --from/--to"};
  // A file holds times as float: far from 0 its steps grow too coarse to tell samples from keys.
  if (const double far = std::max(std::abs(start), std::abs(end)); timeTolerance(far) > 0.1 / (fps * substeps))
    return io::Error{file + ": animation '" + clip->name + "': its times reach " + formatNumber(far) + " s, where key times (floats, as glTF stores them) are known only to ±" +
                     formatNumber(timeTolerance(far) * 1e3) + " ms, more than a tenth of the " + formatNumber(1e3 / (fps * substeps)) +
                     " ms between samples: move the animation's times nearer 0, or lower --fps or --substeps"};
  return sampleTimes(first, last, fps, substeps);
}

size_t terminalColumns(int fd) {
  winsize size{};
  return ::ioctl(fd, TIOCGWINSZ, &size) == 0 && size.ws_col > 0 ? size.ws_col : 80;
}

std::string fitColumns(const std::string& text, size_t columns, bool keepEnd) {
  std::vector<size_t> starts;  // byte offset of each code point
  for (size_t i = 0; i < text.size(); ++i)
    if ((static_cast<unsigned char>(text[i]) & 0xC0) != 0x80) starts.push_back(i);
  if (starts.size() <= columns) return text;
  if (!keepEnd) return text.substr(0, starts[columns]);
  if (columns <= 3) return std::string(columns, '.');
  return "..." + text.substr(starts[starts.size() - (columns - 3)]);
}

int threadCount(int requested) {
  // oneTBB keeps its workers to the cores and warns about a larger arena.
  const int cores = std::max(1, tbb::info::default_concurrency());
  return requested > 0 ? std::min(requested, cores) : cores;
}

}  // namespace untangle::cli
