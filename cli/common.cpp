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

// Messages and warnings quote paths and names as given: shown with their control characters as
// `?` (printable), so a file name cannot drive the terminal.
int fail(const std::string& message) {
  std::cerr << "untangle: " << printable(message) << "\n";
  return kBadInput;
}
int fail(const io::Error& error) { return fail(error.message); }

const CLI::Validator kFinite(
    [](std::string& value) {
      double x = 0.0;
      return CLI::detail::lexical_cast(value, x) && std::isfinite(x) ? std::string() : "not a finite number: " + value;
    },
    "FINITE");

const CLI::Validator kWhole(
    [](std::string& value) {
      long long x = 0;
      return CLI::detail::lexical_cast(value, x) ? std::string() : "not a whole number: " + value;
    },
    "INT");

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
  for (const std::string& w : asset->warnings) std::cerr << "warning: " << printable(w) << "\n";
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
      ->default_str("")
      ->check(kPath);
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

namespace {

// One UTF-8 code point of a text: its bytes [at, at + size) and its value (a malformed byte is a
// code point of its own, its value the byte).
struct CodePoint {
  size_t at, size;
  char32_t value;
};
std::vector<CodePoint> codePoints(std::string_view text) {
  std::vector<CodePoint> out;
  for (size_t i = 0; i < text.size();) {
    const auto b = static_cast<unsigned char>(text[i]);
    const size_t n = b >= 0xF0 ? 4 : b >= 0xE0 ? 3 : b >= 0xC0 ? 2 : 1;
    char32_t c = n == 1 ? b : b & (0x7F >> n);
    size_t k = 1;
    for (; k < n && i + k < text.size() && (static_cast<unsigned char>(text[i + k]) & 0xC0) == 0x80; ++k)
      c = (c << 6) | (static_cast<unsigned char>(text[i + k]) & 0x3F);
    out.push_back(k == n ? CodePoint{i, n, c} : CodePoint{i, 1, b});
    i += out.back().size;
  }
  return out;
}

// Terminal columns of one code point (as wcwidth would say for the common cases): combining marks,
// zero-width spaces and joiners and variation selectors 0; East Asian wide and fullwidth forms
// and emoji 2; the rest 1.
size_t columnsOf(char32_t c) {
  auto in = [c](char32_t a, char32_t b) { return c >= a && c <= b; };
  if (in(0x0300, 0x036F) || in(0x1AB0, 0x1AFF) || in(0x1DC0, 0x1DFF) || in(0x200B, 0x200F) || in(0x20D0, 0x20FF) ||
      in(0xFE00, 0xFE0F) || in(0xFE20, 0xFE2F) || in(0xE0100, 0xE01EF))
    return 0;
  if (in(0x1100, 0x115F) || in(0x2E80, 0x303E) || in(0x3041, 0x33FF) || in(0x3400, 0x4DBF) || in(0x4E00, 0x9FFF) ||
      in(0xA000, 0xA4CF) || in(0xAC00, 0xD7A3) || in(0xF900, 0xFAFF) || in(0xFE30, 0xFE4F) || in(0xFF00, 0xFF60) ||
      in(0xFFE0, 0xFFE6) || in(0x1F300, 0x1F64F) || in(0x1F900, 0x1F9FF) || in(0x20000, 0x3FFFD))
    return 2;
  return 1;
}

}  // namespace

std::string printable(std::string_view text) {
  std::string out;
  out.reserve(text.size());
  for (const CodePoint& p : codePoints(text))
    if (p.value < 0x20 || (p.value >= 0x7F && p.value <= 0x9F)) out += '?';
    else out.append(text.substr(p.at, p.size));
  return out;
}

size_t displayWidth(std::string_view text) {
  size_t width = 0;
  for (const CodePoint& p : codePoints(text)) width += columnsOf(p.value);
  return width;
}

std::string fitColumns(const std::string& text, size_t columns, bool keepEnd) {
  if (displayWidth(text) <= columns) return text;
  const auto points = codePoints(text);
  if (!keepEnd) {
    size_t width = 0, i = 0;
    for (; i < points.size() && width + columnsOf(points[i].value) <= columns; ++i) width += columnsOf(points[i].value);
    return text.substr(0, i < points.size() ? points[i].at : text.size());
  }
  if (columns <= 3) return std::string(columns, '.');
  // From the end, whole code points; the kept part starts on one that takes a column (a combining
  // mark without its base, or half a joined emoji, would be drawn on the dots).
  size_t width = 0, i = points.size();
  while (i > 0 && width + columnsOf(points[i - 1].value) <= columns - 3) width += columnsOf(points[--i].value);
  while (i < points.size() && columnsOf(points[i].value) == 0) ++i;
  return "..." + text.substr(i < points.size() ? points[i].at : text.size());
}

int threadCount(int requested) {
  // oneTBB keeps its workers to the cores and warns about a larger arena.
  const int cores = std::max(1, tbb::info::default_concurrency());
  return requested > 0 ? std::min(requested, cores) : cores;
}

}  // namespace untangle::cli
