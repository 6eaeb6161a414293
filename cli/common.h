// What several commands share: loading the input, choosing the animation, collision options,
// the sample times, and printing errors.
#pragma once

#include <memory>
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include <CLI/CLI.hpp>

#include "untangle/collision/setup.h"
#include "untangle/io/gltf.h"

namespace untangle::cli {

/// Prints "untangle: MESSAGE" on stderr and returns kBadInput.
int fail(const io::Error& error);
int fail(const std::string& message);

/// A finite number (CLI11's ranges let NaN through: every comparison with it is false).
extern const CLI::Validator kFinite;
/// A path that is not empty (`-o ''` is a mistake, not "no output").
extern const CLI::Validator kPath;
/// An integer, checked before a range (else "abc" would be "not in range").
extern const CLI::Validator kWhole;

struct InputArgs {
  bool allowOutsideUris = false;  ///< read buffers and images outside the file's folder
};
void addInputOptions(CLI::App& cmd, InputArgs& args);

/// Loads `file` and picks `animation`; prints the error (or the warnings) to stderr.
std::optional<std::pair<io::Asset, int>> loadInput(const std::string& file, const std::string& animation, const InputArgs& args);

struct CollisionArgs {
  std::string backend = "mesh";
  std::vector<std::string> ignore;  ///< "A:B" limb names
  double skin = 0.0;
  double skinRel = -1.0;
  std::string policy;  ///< a pair policy file (`untangle policy`): its pairs are not checked
};
/// --backend (unless `backend` is false: the command takes its own), --ignore, --skin, --skin-rel, --policy.
void addCollisionOptions(CLI::App& cmd, CollisionArgs& args, bool backend = true);
/// A time in seconds as the commands print it: 4 decimals.
std::string timeText(double t);
/// A limb pair as the commands print it: "A x B", the names (Character::limbNames) in alphabetical
/// order, as the scenarios' checker prints them.
std::string pairText(std::span<const std::string> names, const LimbPair& pair);

/// The columns of the terminal on file descriptor `fd` (80 when it does not say): a status line
/// drawn with "\r\033[K" must fit in one, or its rows pile up on the screen.
size_t terminalColumns(int fd);
/// `text` in at most `columns` terminal columns (displayWidth; never cut inside a code point): its
/// start, or with `keepEnd` "..." and its end.
std::string fitColumns(const std::string& text, size_t columns, bool keepEnd = false);
/// The columns `text` (UTF-8) takes on a terminal: East Asian wide characters and emoji two,
/// combining marks and zero-width characters none, the rest one.
size_t displayWidth(std::string_view text);
/// `text` with each control character (C0, DEL, C1) shown as '?': a file name may hold escape
/// sequences, which printed raw would drive the terminal (names inside files are made printable
/// when loaded, io::printableName).
std::string printable(std::string_view text);

/// The registered backends' names, and a help text with each one's summary.
std::vector<std::string> backendNames();
std::string backendHelp();

/// The files the collision options name (the --policy file): inputs no output may replace.
std::vector<std::filesystem::path> givenFiles(const CollisionArgs& args);
/// `files` and givenFiles(args) together.
std::vector<std::filesystem::path> withGivenFiles(std::vector<std::filesystem::path> files, const CollisionArgs& args);

/// The collision setup for `character` with the user's options; null after printing an error.
std::shared_ptr<const CollisionSetup> makeSetup(const std::string& file, const Character& character, std::span<const Clip> clips,
                                                const CollisionArgs& args);


/// The most samples one run checks: 2,000,000 (over 4 hours at 30 fps × 4 substeps), so that a
/// huge key time or frame rate is refused before the sample list is allocated.
constexpr double kMaxSamples = 2e6;

/// The times checked for `clip` (rule 1) from `from` to `to` (clamped to its key range) at
/// fps·substeps, or t = 0 without keys; an error (naming `file`) when the range lies outside the
/// keys or holds more than kMaxSamples samples.
io::Result<std::vector<double>> checkTimes(const std::string& file, const Clip* clip, double fps, int substeps,
                                           double from = -INFINITY, double to = INFINITY);

/// --threads: 0 for every core, and never more than there are (the results are the same on any count).
int threadCount(int requested);

}  // namespace untangle::cli
