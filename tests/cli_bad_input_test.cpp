// The command line at its boundary: every bad argument or path is exit 2 with one line naming the
// fault, nothing is written, and no output flag replaces an input (the defects of issue 12).
#include <nlohmann/json.hpp>

#include <sys/stat.h>

#include "support.h"
#include "untangle/core/humanoid.h"
#include "untangle/io/gltf.h"

namespace untangle {
namespace {

namespace fs = std::filesystem;
using json = nlohmann::json;

fs::path scenarios() { return test::sourceDir() / "models" / "humanoid-scenarios.glb"; }

std::string q(const fs::path& p) { return "'" + p.string() + "'"; }

// Runs `args`; expects exit 2 and stderr containing `message`.
void expectBadInput(const std::string& args, const std::string& message) {
  const test::RunResult r = test::untangle(args);
  EXPECT_EQ(r.exitCode, 2) << args << "\n" << r.err;
  EXPECT_NE(r.err.find(message), std::string::npos) << args << "\nstderr: " << r.err;
  EXPECT_EQ(r.err.find("terminate"), std::string::npos) << r.err;
}

TEST(CliBadInput, NumbersThatDoNotFitOrAreNotFinite) {
  const std::string in = q(scenarios());
  expectBadInput("check " + in + " --animation 99999999999999999999", "no animation '99999999999999999999'");
  expectBadInput("info " + in + " --animation 99999999999999999999", "no animation '99999999999999999999'");
  expectBadInput("info " + in + " --animation 99", "(the file has 8 animations: 0 'arm-behind-back', 1 'forearms-fold'");
  expectBadInput("check " + in + " --fps nan", "not a finite number");
  expectBadInput("check " + in + " --threads abc", "not a whole number: abc");
  expectBadInput("check " + in + " --substeps 2.5", "not a whole number: 2.5");
  expectBadInput("check " + in + " --skin nan", "not a finite number");
  expectBadInput("check " + in + " --skin-rel inf", "not a finite number");
  expectBadInput("check " + in + " --from nan", "not a finite number");
  expectBadInput("solve " + in + " -o x.glb --fps nan", "not a finite number");
  expectBadInput("check " + in + " --fps 100000 --substeps 1000", "more than the 2,000,000");
  expectBadInput("humanoid --resolution 7 -o x.glb", "even");
  expectBadInput("humanoid --resolution 2000 -o x.glb", "not in range");
  expectBadInput("humanoid --triangles 100000000 -o x.glb", "not in range");
  expectBadInput("frobnicate " + in, "unknown command 'frobnicate'");
  expectBadInput("check " + in + " --ignore NoSuch:torso", "--ignore NoSuch:torso: no limb is named 'NoSuch'; expected two different limb names");
  expectBadInput("check " + in + " --ignore torso:torso", "--ignore torso:torso: expected two different limb names");
}

TEST(CliBadInput, HugeKeyTimesAreRefusedBeforeTheSamplesAreAllocated) {
  test::TempDir dir;
  Clip clip;
  clip.name = "forever";
  clip.tracks.push_back({.node = 1, .path = TrackPath::Rotation, .interpolation = Interpolation::Linear, .components = 4,
                         .times = {0.0, 1e30}, .values = {0, 0, 0, 1, 0, 0, 0, 1}, .inTangents = {}, .outTangents = {}});
  ASSERT_TRUE(io::write(makeHumanoid(12), {&clip, 1}, dir / "forever.glb").ok());
  expectBadInput("check " + q(dir / "forever.glb"), "more than the 2,000,000");
  expectBadInput("solve " + q(dir / "forever.glb") + " -o " + q(dir / "out.glb"), "more than the 2,000,000");
  expectBadInput("sheet " + q(dir / "forever.glb") + " -o " + q(dir / "out.png"), "more than the 2,000,000");
  EXPECT_FALSE(fs::exists(dir / "out.glb"));
  EXPECT_FALSE(fs::exists(dir / "out.png"));
}

// Key times near 10^5 s, where floats (as a file stores times) are 7.8 ms apart: samples 8.3 ms
// apart cannot be told from the keys, so the commands refuse the clip rather than skip samples.
TEST(CliBadInput, KeyTimesTooFarFromZeroForTheSamplesAreRefused) {
  test::TempDir dir;
  Clip clip;
  clip.name = "late";
  clip.tracks.push_back({.node = 1, .path = TrackPath::Rotation, .interpolation = Interpolation::Linear, .components = 4,
                         .times = {1e5, 1e5 + 1.0}, .values = {0, 0, 0, 1, 0, 0, 0, 1}, .inTangents = {}, .outTangents = {}});
  ASSERT_TRUE(io::write(makeHumanoid(12), {&clip, 1}, dir / "late.glb").ok());
  const std::string fault = "known only to ±23.8421 ms, more than a tenth of the 8.33333 ms between samples";
  expectBadInput("check " + q(dir / "late.glb") + " --substeps 4", fault);
  expectBadInput("solve " + q(dir / "late.glb") + " -o " + q(dir / "out.glb"), fault);
  const test::RunResult repair = test::untangle("repair " + q(dir / "late.glb") + " -o " + q(dir / "out.glb"));
  EXPECT_EQ(repair.exitCode, 2);
  EXPECT_NE(repair.out.find(fault), std::string::npos) << repair.out;
  EXPECT_FALSE(fs::exists(dir / "out.glb"));
  EXPECT_EQ(test::untangle("check " + q(dir / "late.glb") + " --fps 1").exitCode, 0) << "one sample a second is fine there";
}

// Every output flag of every command, pointed at the input: refused, the input unchanged.
TEST(CliBadInput, NoOutputFlagReplacesTheInput) {
  test::TempDir dir;
  const fs::path in = dir / "in.glb";
  fs::copy_file(scenarios(), in);
  const std::vector<uint8_t> original = test::readBytes(in);
  const std::string i = q(in), out = q(dir / "out.glb");
  for (const std::string& args : {"check " + i + " -o " + i, "check " + i + " --json " + i, "sheet " + i + " -o " + i,
                                  "sheet " + i + " --out " + i, "solve " + i + " -o " + i, "solve " + i + " -o " + out + " --report " + i,
                                  "solve " + i + " -o " + out + " --sheet " + i, "solve " + i + " -o " + out + " --report " + out,
                                  "solve " + i + " -o " + out + " --sheet " + q(dir / "r.json") + " --report " + q(dir / "r.json")}) {
    const test::RunResult r = test::untangle(args);
    EXPECT_EQ(r.exitCode, 2) << args << "\n" << r.err;
    EXPECT_TRUE(r.err.find("same file") != std::string::npos || r.err.find("is the input file") != std::string::npos)
        << args << "\n" << r.err;
  }
  EXPECT_EQ(test::readBytes(in), original);
  EXPECT_FALSE(fs::exists(dir / "out.glb"));
  EXPECT_FALSE(fs::exists(dir / "r.json"));
}

TEST(CliBadInput, NoOutputReplacesTheInputsExternalBuffer) {
  UNTANGLE_REQUIRE_SHARED();
  test::TempDir dir;
  const fs::path model = test::sharedDir() / "models" / "SimpleSkin";
  ASSERT_TRUE(fs::is_directory(model)) << model;
  fs::copy(model, dir.path(), fs::copy_options::recursive);
  const fs::path bin = dir / "skinGeometry.bin";
  ASSERT_TRUE(fs::exists(bin));
  const std::vector<uint8_t> original = test::readBytes(bin);
  const std::string in = q(dir / "SimpleSkin.gltf");
  for (const std::string& args : {"solve " + in + " -o " + q(bin), "solve " + in + " -o " + q(bin) + " --in-place",
                                  "check " + in + " -o " + q(bin), "sheet " + in + " -o " + q(bin)}) {
    const test::RunResult r = test::untangle(args);
    EXPECT_EQ(r.exitCode, 2) << args << "\n" << r.err;
  }
  EXPECT_EQ(test::readBytes(bin), original);
}

TEST(CliBadInput, SolveWritesNothingWhenAnyOutputIsUnusable) {
  test::TempDir dir;
  const std::string in = q(scenarios()), out = q(dir / "out.glb");
  expectBadInput("solve " + in + " -o " + out + " --report " + q(dir / "missing" / "r.json"), "does not exist");
  expectBadInput("solve " + in + " -o " + out + " --sheet " + q(dir / "missing" / "s.png"), "does not exist");
  expectBadInput("solve " + in + " -o " + out + " --report " + q(dir.path()), "folder");
  expectBadInput("solve " + in + " -o " + q(dir / "out.gltf"), "name the output .glb");
  expectBadInput("solve " + in + " -o ''", "empty path");
  expectBadInput("solve " + in + " -o " + out + " --policy ''", "empty path");  // not "no policy"
  expectBadInput("info " + in + " --policy ''", "empty path");
  expectBadInput("solve " + in + " -o " + q(dir / std::string(300, 'd') / "out.glb"), "out.glb");
  EXPECT_TRUE(fs::is_empty(dir.path()));
}

TEST(CliBadInput, LinksDevicesAndFifosAreNotReplaced) {
  test::TempDir dir;
  test::writeText(dir / "victim.txt", "victim");
  fs::create_symlink(dir / "victim.txt", dir / "link.glb");
  fs::create_symlink(dir / "loop.glb", dir / "loop.glb");
  ASSERT_EQ(::mkfifo((dir / "fifo.glb").c_str(), 0644), 0);
  const std::string in = q(scenarios());
  expectBadInput("solve " + in + " -o " + q(dir / "link.glb"), "symbolic link");
  expectBadInput("solve " + in + " -o " + q(dir / "loop.glb"), "symbolic link");
  expectBadInput("solve " + in + " -o " + q(dir / "fifo.glb"), "not a regular file");
  expectBadInput("solve " + in + " -o /dev/null", "not a regular file");
  EXPECT_EQ(test::readText(dir / "victim.txt"), "victim");
  EXPECT_TRUE(fs::is_fifo(dir / "fifo.glb"));
}

TEST(CliBadInput, AFileKeepsItsPermissionsWhenReplaced) {
  test::TempDir dir;
  const fs::path out = dir / "out.glb";
  test::writeText(out, "old");
  ::chmod(out.c_str(), 0600);
  const test::RunResult r = test::untangle("solve " + q(scenarios()) + " --animation lotus -o " + q(out));
  ASSERT_EQ(r.exitCode, 0) << r.err;
  struct stat st {};
  ASSERT_EQ(::stat(out.c_str(), &st), 0);
  EXPECT_EQ(st.st_mode & 0777, 0600u);
  EXPECT_TRUE(io::load(out).ok());
}

TEST(CliBadInput, ANonUtf8PathStillGetsItsReport) {
  test::TempDir dir;
  const fs::path in = dir / "caf\xe9.glb";  // Latin-1 é: not UTF-8
  fs::copy_file(scenarios(), in);
  const test::RunResult r =
      test::untangle("solve " + q(in) + " --animation lotus -o " + q(dir / "out.glb") + " --report " + q(dir / "r.json"));
  ASSERT_EQ(r.exitCode, 0) << r.err;
  const json report = json::parse(test::readText(dir / "r.json"));
  EXPECT_NE(report["input"].get<std::string>().find("caf\xef\xbf\xbd.glb"), std::string::npos);  // U+FFFD
  const test::RunResult check = test::untangle("check " + q(in) + " --animation lotus -o " + q(dir / "c.json"));
  EXPECT_EQ(check.exitCode, 1) << check.err;
  EXPECT_TRUE(json::accept(test::readText(dir / "c.json")));
}

// A path holding terminal control sequences (here ESC [31m, "red from here on") is shown with them
// as `?`, on stdout and stderr, by every command that names it; the files keep their names.
TEST(CliBadInput, PathsWithControlCharactersCannotDriveTheTerminal) {
  test::TempDir dir;
  const std::string red = "\x1b[31m";
  const fs::path in = dir / ("in" + red + ".glb"), out = dir / ("out" + red + ".glb"), missing = dir / ("gone" + red + ".glb");
  fs::copy_file(scenarios(), in);
  const std::vector<std::string> commands = {
      "check " + q(in) + " --animation lotus",
      "check " + q(in) + " " + q(in) + " --animation lotus",
      "solve " + q(in) + " --animation lotus -o " + q(out) + " --report " + q(dir / ("r" + red + ".json")),
      "solve " + q(in) + " " + q(in) + " --animation lotus -o " + q(dir / ("folder" + red)),
      "check " + q(missing),
      "info " + q(in),
      "sheet " + q(in) + " --animation lotus -o " + q(dir / ("s" + red + ".png")),
      "'no" + red + "pe'",
  };
  for (const std::string& command : commands) {
    SCOPED_TRACE(command);
    const test::RunResult r = test::untangle(command);
    EXPECT_EQ(r.out.find('\x1b'), std::string::npos) << r.out;
    EXPECT_EQ(r.err.find('\x1b'), std::string::npos) << r.err;
    EXPECT_NE((r.out + r.err).find("?[31m"), std::string::npos) << "the path is still named";
  }
  EXPECT_TRUE(fs::exists(out));
  EXPECT_TRUE(fs::exists(dir / ("s" + red + ".png")));
}

TEST(CliBadInput, AFailedCorrectionWithoutAFrameNamesThePeriodAndTheReason) {
  test::TempDir dir;
  const test::RunResult r = test::untangle("solve " + q(scenarios()) + " --animation no-frame-between --fps 10 -o " + q(dir / "out.glb") +
                                           " --report " + q(dir / "r.json"));
  ASSERT_EQ(r.exitCode, 1) << r.err;
  const json report = json::parse(test::readText(dir / "r.json"));
  ASSERT_FALSE(report["corrections"].empty());
  const json& last = report["corrections"].back();
  EXPECT_EQ(last["result"], "no frame in reach");
  EXPECT_TRUE(last["time"].is_null());
  EXPECT_TRUE(last["frame"].is_null());
  EXPECT_NE(last["reason"].get<std::string>().find("add a key"), std::string::npos);
  EXPECT_LT(last["period"]["from"].get<double>(), last["period"]["to"].get<double>());
  EXPECT_EQ(last["period"]["limbs"].size(), 2u);
}

// A long clip that needs more sub-keyframes than allowed: the summary and the report say the
// limit stopped it, and which option raises it.
TEST(CliBadInput, ASolveStoppedByTheSubkeyLimitSaysSo) {
  test::TempDir dir;
  const test::RunResult r = test::untangle("solve " + q(scenarios()) + " --animation long-sequence --max-subkeys 1 -o " + q(dir / "out.glb") +
                                           " --report " + q(dir / "r.json"));
  ASSERT_EQ(r.exitCode, 1) << r.err;
  EXPECT_NE(r.out.find("the sub-keyframe limit (1) was reached (--max-subkeys raises it)"), std::string::npos) << r.out;
  const json report = json::parse(test::readText(dir / "r.json"));
  EXPECT_EQ(report["unsolved"], "the sub-keyframe limit (1) was reached");
  EXPECT_FALSE(report["collision_free"].get<bool>());
}

TEST(CliBadInput, SheetTakesTheDetectionOptionsOfCheck) {
  test::TempDir dir;
  const std::string in = q(scenarios()) + " --animation lotus";
  const test::RunResult r = test::untangle("sheet " + in + " --backend reference --skin 0.001 -o " + q(dir / "s.png"));
  ASSERT_EQ(r.exitCode, 0) << r.err;
  EXPECT_NE(r.out.find("backend reference"), std::string::npos) << r.out;
  expectBadInput("sheet " + in + " --ignore nope:nada -o " + q(dir / "t.png"), "--ignore nope:nada");
  expectBadInput("sheet " + in + " --backend fcl -o " + q(dir / "t.png"), "--backend");
}

// Found by the second campaign: two spellings of one output, the --policy file as an output,
// inputs that are devices or FIFOs, stdout that cannot be written, parity on the parsed number,
// the extension's case, and the range messages.
TEST(CliBadInput, SecondCampaign) {
  test::TempDir dir;
  const fs::path in = dir / "s.glb";
  fs::copy_file(scenarios(), in);
  const std::string i = q(in);
  // Run from the folder, so that "out.glb" and "./out.glb" are two spellings of one file.
  const std::string cd = "cd " + q(dir.path()) + " && ";
  auto inDir = [&](const std::string& args) { return test::run(cd + q(test::cliPath()) + " " + args); };
  for (const std::string& report : {std::string("./out.glb"), (dir / "out.glb").string(), std::string("sub/../out.glb")}) {
    fs::create_directories(dir / "sub");
    const test::RunResult r = inDir("solve s.glb --animation lotus -o out.glb --report '" + report + "'");
    EXPECT_EQ(r.exitCode, 2) << report << "\n" << r.err;
    EXPECT_FALSE(fs::exists(dir / "out.glb")) << report;
  }
  test::writeText(dir / "p.json", "{\"untangle_policy\": 1, \"disabled\": []}");
  const std::string policy = test::readText(dir / "p.json");
  for (const std::string& args : {"solve " + i + " -o " + q(dir / "o.glb") + " --policy " + q(dir / "p.json") + " --report " + q(dir / "p.json"),
                                  "check " + i + " --policy " + q(dir / "p.json") + " -o " + q(dir / "p.json"),
                                  "sheet " + i + " --policy " + q(dir / "p.json") + " -o " + q(dir / "p.json")})
    EXPECT_EQ(test::untangle(args).exitCode, 2) << args;
  EXPECT_EQ(test::readText(dir / "p.json"), policy);
  expectBadInput("check /dev/zero", "not a regular file");
  ASSERT_EQ(::mkfifo((dir / "fifo.glb").c_str(), 0644), 0);
  expectBadInput("check " + q(dir / "fifo.glb"), "not a regular file");  // used to wait for a writer forever
  expectBadInput("info " + i + " > /dev/full", "cannot write to the standard output");
  expectBadInput("humanoid --resolution 0x2d -o " + q(dir / "h.glb"), "even");
  expectBadInput("solve " + i + " -o " + q(dir / "o.GLTF"), "name the output .glb");
  expectBadInput("check " + i + " --from 0.8 --to 0.2", "--from 0.8 is after --to 0.2");
  if (fs::is_directory(test::sharedDir() / "scenarios"))  // another character's clip would drive these nodes by index
    expectBadInput("sheet " + i + " --compare " + q(test::sharedDir() / "scenarios" / "cesium_lotus.glb") + " -o " + q(dir / "c.png"),
                   "not the skeleton of");
  const test::RunResult late = test::untangle("check " + i + " --from 20");
  EXPECT_EQ(late.err.find("--to"), std::string::npos) << late.err;
}

}  // namespace
}  // namespace untangle
