// untangle: self-collision-free keyframe interpolation for glTF characters.
#include <iostream>

#include "commands.h"
#include "common.h"

int main(int argc, char** argv) {
  CLI::App app{"untangle: finds where a glTF character's limbs pass through each other and adds the\n"
               "in-between keys that take them around. Exit codes: 0 ok, 1 found a problem, 2 bad input."};
  app.option_defaults()->always_capture_default();  // every option's help shows its default
  app.set_version_flag("--version", std::string("untangle ") + UNTANGLE_VERSION);
  app.require_subcommand(1);
  int exitCode = untangle::cli::kOk;
  untangle::cli::addInfo(app, exitCode);
  untangle::cli::addHumanoid(app, exitCode);
  untangle::cli::addCheck(app, exitCode);
  untangle::cli::addSolve(app, exitCode);
  untangle::cli::addRepair(app, exitCode);
  untangle::cli::addDemo(app, exitCode);
  untangle::cli::addSheet(app, exitCode);
  untangle::cli::addPolicy(app, exitCode);
  untangle::cli::addBench(app, exitCode);
  // A first word that is not a command is named as such (CLI11 alone says "A subcommand is required").
  if (argc > 1 && argv[1][0] != '-') {
    std::string commands;
    bool known = false;
    for (const CLI::App* sub : app.get_subcommands({})) {
      known = known || sub->get_name() == argv[1];
      commands += (commands.empty() ? "" : ", ") + sub->get_name();
    }
    if (!known) {
      std::cerr << "untangle: unknown command '" << untangle::cli::printable(argv[1]) << "' (commands: " << commands << "; see untangle --help)\n";
      return untangle::cli::kBadInput;
    }
  }
  try {
    app.parse(argc, argv);
  } catch (const CLI::CallForHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForAllHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForVersion& e) {
    return app.exit(e);
  } catch (const CLI::ParseError& e) {
    app.exit(e);
    return untangle::cli::kBadInput;
  }
  // Output that did not reach stdout (a full disk, a closed pipe) is a failure, not a success.
  std::cout.flush();
  if (!std::cout) {
    std::cerr << "untangle: cannot write to the standard output\n";
    return untangle::cli::kBadInput;
  }
  return exitCode;
}
