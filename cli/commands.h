// The untangle commands. Each registers its sub-command on the app and returns the exit code
// through `exitCode` when it runs.
#pragma once

#include <CLI/CLI.hpp>

namespace untangle::cli {

/// Exit codes shared by every command.
enum ExitCode : int {
  kOk = 0,        ///< done, nothing found
  kProblem = 1,   ///< done, and found a problem (collisions, for check and solve)
  kBadInput = 2,  ///< bad file or bad usage; nothing written
};

void addInfo(CLI::App& app, int& exitCode);
void addHumanoid(CLI::App& app, int& exitCode);
void addCheck(CLI::App& app, int& exitCode);
void addSolve(CLI::App& app, int& exitCode);
void addRepair(CLI::App& app, int& exitCode);
void addDemo(CLI::App& app, int& exitCode);
void addSheet(CLI::App& app, int& exitCode);
void addPolicy(CLI::App& app, int& exitCode);
void addBench(CLI::App& app, int& exitCode);

}  // namespace untangle::cli
