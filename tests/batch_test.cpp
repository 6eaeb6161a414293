// Many files and clips in one run (cli/batch.h) through the real command line: `check` and `solve`
// with several files and --all give one summary-table row per clip in input order, with the same
// figures as one run per clip; the exit code is the worst row's; a file that does not load is a row
// with its error while the others run; outputs are byte-identical whatever the thread count; no
// output replaces an input.
#include <regex>

#include <nlohmann/json.hpp>

#include "support.h"
#include "untangle/io/gltf.h"

namespace untangle {
namespace {

namespace fs = std::filesystem;
using json = nlohmann::json;

std::string q(const fs::path& p) { return "'" + p.string() + "'"; }
fs::path scenarios() { return test::sourceDir() / "models" / "humanoid-scenarios.glb"; }
fs::path robot() { return test::sharedDir() / "models" / "RobotExpressive" / "RobotExpressive.glb"; }
fs::path cesium() { return test::sharedDir() / "models" / "CesiumMan" / "CesiumMan.glb"; }

// The names of the humanoid scenarios, in file order (core/humanoid_scenarios.h).
const std::vector<std::string> kScenarioNames = {"arm-behind-back",  "forearms-fold",           "legs-cross",    "lotus",
                                                 "hand-across-face", "belly-to-shoulder-blade", "long-sequence", "no-frame-between"};

// The summary table: one vector of cells per row (columns are separated by two spaces or more).
struct Table {
  std::vector<std::string> header;
  std::vector<std::vector<std::string>> rows;
  std::string footer;
};
std::vector<std::string> cells(const std::string& line) {
  std::vector<std::string> out;
  const std::regex gap("  +");
  for (std::sregex_token_iterator it(line.begin(), line.end(), gap, -1), end; it != end; ++it)
    if (!it->str().empty()) out.push_back(*it);
  return out;
}
Table parseTable(const std::string& out) {
  Table t;
  std::istringstream in(out);
  std::string line;
  while (std::getline(in, line)) {
    if (t.header.empty()) {
      if (line.rfind("file ", 0) == 0) t.header = cells(line);
    } else if (line.find(" clips in ") != std::string::npos || line.find(" clip in ") != std::string::npos) {
      t.footer = line;
      break;
    } else {
      t.rows.push_back(cells(line));
    }
  }
  return t;
}
// The cell of `row` under `column`.
std::string cell(const Table& t, size_t row, const std::string& column) {
  const auto at = std::find(t.header.begin(), t.header.end(), column);
  if (at == t.header.end() || row >= t.rows.size()) {
    ADD_FAILURE() << "no column '" << column << "' or row " << row;
    return {};
  }
  const size_t c = static_cast<size_t>(at - t.header.begin());
  return c < t.rows[row].size() ? t.rows[row][c] : std::string();
}

// collisions=N from the last line of a one-clip `check`.
long long singleCheckCollisions(const std::string& args) {
  const test::RunResult r = test::untangle("check " + args);
  const size_t at = r.out.rfind(" collisions=");
  if (at == std::string::npos) {
    ADD_FAILURE() << args << ": " << r.out << r.err;
    return -1;
  }
  return std::stoll(r.out.substr(at + 12));
}

// A report with the fields that depend on the run (not the result) removed: timings, and the output path.
json withoutRunFields(json j) {
  for (auto& run : j["runs"]) {
    run.erase("timings");
    run.erase("output");
  }
  return j;
}

TEST(Batch, CheckAllGivesOneRowPerClipWithTheFiguresOfOneRunEach) {
  const test::RunResult r = test::untangle("check " + q(scenarios()) + " --all --substeps 4 --threads 2");
  EXPECT_EQ(r.exitCode, 1) << r.err;  // every scenario's plain interpolation collides
  const Table t = parseTable(r.out);
  EXPECT_EQ(t.header, (std::vector<std::string>{"file", "clip", "samples", "collisions", "ms", "result"}));
  ASSERT_EQ(t.rows.size(), kScenarioNames.size()) << r.out;
  for (size_t i = 0; i < kScenarioNames.size(); ++i) {
    SCOPED_TRACE(kScenarioNames[i]);
    EXPECT_EQ(cell(t, i, "file"), scenarios().string());
    EXPECT_EQ(cell(t, i, "clip"), kScenarioNames[i]);
    EXPECT_EQ(std::stoll(cell(t, i, "collisions")),
              singleCheckCollisions(q(scenarios()) + " --animation " + kScenarioNames[i] + " --substeps 4"));
    EXPECT_EQ(cell(t, i, "result"), "collides");
  }
  EXPECT_EQ(t.footer, "8 clips in 1 file: 0 free, 8 with collisions, 0 failed");
  // Progress went to stderr, one line per clip (stderr is not a terminal here), never to stdout.
  EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 8) << r.err;
  EXPECT_NE(r.err.find("[8/8] " + scenarios().string()), std::string::npos) << r.err;
  EXPECT_EQ(r.out.find("[1/8]"), std::string::npos);
}

// Terminal columns of UTF-8 text as the tests' names use it: CJK (three-byte, U+3000 and up) two,
// other code points one.
size_t columnsOf(const std::string& text) {
  size_t n = 0;
  for (size_t i = 0; i < text.size(); ++i) {
    const auto b = static_cast<unsigned char>(text[i]);
    if ((b & 0xC0) == 0x80) continue;
    n += b == 0xE3 || (b >= 0xE4 && b <= 0xE9) ? 2 : 1;
  }
  return n;
}

// A file name holding an escape sequence and a newline reaches neither the table nor the progress
// lines raw (they would drive the terminal and split a row), and the table's columns line up on
// screen with a clip name of wide characters.
TEST(Batch, FileNamesArePrintedPrintableAndTheTableLinesUpOnScreen) {
  test::TempDir dir;
  const fs::path evil = dir / "a\x1b[2Jb\nc.glb", wide = dir / "wide.glb";
  fs::copy_file(scenarios(), evil);
  auto parts = test::splitGlb(test::readBytes(scenarios()));
  json j = json::parse(parts.json);
  j["animations"][0]["name"] = "日本語の腕";
  test::writeBytes(wide, test::joinGlb(j.dump(), parts.bin));
  const test::RunResult r = test::untangle("check " + q(evil) + " " + q(wide) + " --animation 0 --substeps 1 --threads 1");
  EXPECT_EQ(r.exitCode, 1) << r.err;
  EXPECT_EQ(r.out.find('\x1b'), std::string::npos) << r.out;
  EXPECT_EQ(r.err.find('\x1b'), std::string::npos) << r.err;
  EXPECT_NE(r.out.find((dir / "a?[2Jb?c.glb").string() + "  "), std::string::npos) << r.out;
  std::vector<std::string> lines;
  for (size_t at = 0, end; (end = r.out.find('\n', at)) != std::string::npos; at = end + 1) lines.push_back(r.out.substr(at, end - at));
  ASSERT_GE(lines.size(), 4u) << r.out;  // header, two rows, totals
  // Every column before the last (`result`, not padded) ends where the header's does.
  auto beforeResult = [](const std::string& line, const std::string& result) { return columnsOf(line.substr(0, line.rfind("  " + result))); };
  for (size_t i = 1; i < 3; ++i) EXPECT_EQ(beforeResult(lines[i], "collides"), beforeResult(lines[0], "result")) << lines[0] << "\n" << lines[i];
  EXPECT_NE(lines[2].find("日本語の腕"), std::string::npos) << lines[2];
}

TEST(Batch, ExitCodeIsTheWorstRowsAndABadFileIsARowWhileTheOthersRun) {
  test::TempDir dir;
  test::writeText(dir / "broken.glb", "this is not a glTF file");
  const fs::path rigid = test::sourceDir() / "models" / "humanoid.glb";  // no animation: its rest pose, free
  const test::RunResult free = test::untangle("check " + q(rigid) + " " + q(rigid) + " --threads 2");
  EXPECT_EQ(free.exitCode, 0) << free.out << free.err;
  Table t = parseTable(free.out);
  ASSERT_EQ(t.rows.size(), 2u) << free.out;
  EXPECT_EQ(cell(t, 0, "clip"), "rest pose");
  EXPECT_EQ(cell(t, 1, "result"), "free");

  const test::RunResult collides = test::untangle("check " + q(rigid) + " " + q(scenarios()));
  EXPECT_EQ(collides.exitCode, 1) << collides.out << collides.err;  // arm-behind-back collides: worst is 1

  const test::RunResult bad = test::untangle("check " + q(rigid) + " " + q(dir / "broken.glb") + " " + q(scenarios()) + " -o " + q(dir / "run.json"));
  EXPECT_EQ(bad.exitCode, 2) << bad.out << bad.err;
  t = parseTable(bad.out);
  ASSERT_EQ(t.rows.size(), 3u) << bad.out;
  EXPECT_EQ(cell(t, 0, "result"), "free");
  EXPECT_EQ(cell(t, 1, "file"), (dir / "broken.glb").string());
  EXPECT_EQ(cell(t, 1, "collisions"), "-");
  EXPECT_EQ(cell(t, 1, "result").rfind("error: " + (dir / "broken.glb").string(), 0), 0u) << cell(t, 1, "result");
  EXPECT_EQ(cell(t, 2, "clip"), "arm-behind-back");  // the first animation
  EXPECT_EQ(cell(t, 2, "result"), "collides");
  EXPECT_EQ(t.footer, "3 clips in 3 files: 1 free, 1 with collisions, 1 failed");
  // The run's JSON: one entry per row, in order; the broken file's entry carries its error.
  const json runs = json::parse(test::readText(dir / "run.json"))["runs"];
  ASSERT_EQ(runs.size(), 3u);
  EXPECT_EQ(runs[0]["file"], rigid.string());
  EXPECT_TRUE(runs[0]["animation"].is_null());
  EXPECT_EQ(runs[1]["file"], (dir / "broken.glb").string());
  EXPECT_NE(runs[1]["error"].get<std::string>().find("broken.glb"), std::string::npos);
  EXPECT_EQ(runs[2]["animation"], "arm-behind-back");
  EXPECT_EQ(runs[2]["collisions"].get<long long>(), std::stoll(cell(t, 2, "collisions")));
}

TEST(Batch, AnAnimationMissingFromOneFileIsThatFilesError) {
  // --animation names a clip per file: a file without it is an error row, the others run.
  const fs::path still = test::sourceDir() / "models" / "humanoid-skinned.glb";  // no animation
  const test::RunResult r = test::untangle("check " + q(scenarios()) + " " + q(still) + " --animation lotus");
  EXPECT_EQ(r.exitCode, 2) << r.out << r.err;
  const Table t = parseTable(r.out);
  ASSERT_EQ(t.rows.size(), 2u) << r.out;
  EXPECT_EQ(cell(t, 0, "result"), "collides");
  EXPECT_NE(cell(t, 1, "result").find("no animation 'lotus'"), std::string::npos) << cell(t, 1, "result");
}

TEST(Batch, SolveAllWritesOneFileWithEveryClipSolvedTheSameOnOneAndTwoThreads) {
  test::TempDir dir;
  fs::create_directories(dir / "one");
  fs::create_directories(dir / "two");
  const std::string in = q(scenarios());
  const test::RunResult one = test::untangle("solve " + in + " --all -o " + q(dir / "one") + " --report " + q(dir / "one.json") + " --threads 1");
  const test::RunResult two = test::untangle("solve " + in + " --all -o " + q(dir / "two") + " --report " + q(dir / "two.json") + " --threads 2");
  ASSERT_NE(one.exitCode, 2) << one.out << one.err;
  EXPECT_EQ(one.exitCode, two.exitCode);
  const fs::path outOne = dir / "one" / "humanoid-scenarios.glb", outTwo = dir / "two" / "humanoid-scenarios.glb";
  EXPECT_EQ(test::readBytes(outOne), test::readBytes(outTwo)) << "the solved file depends on the thread count";
  const json reportOne = json::parse(test::readText(dir / "one.json")), reportTwo = json::parse(test::readText(dir / "two.json"));
  EXPECT_EQ(withoutRunFields(reportOne), withoutRunFields(reportTwo)) << "the report depends on the thread count";

  // The table: the report's figures, row by row in file order; the exit code is the worst clip's.
  const Table t = parseTable(one.out);
  EXPECT_EQ(t.header, (std::vector<std::string>{"file", "clip", "samples", "before", "after", "sub-keys", "ms", "result"}));
  const json& runs = reportOne["runs"];
  ASSERT_EQ(runs.size(), kScenarioNames.size());
  ASSERT_EQ(t.rows.size(), kScenarioNames.size()) << one.out;
  int worst = 0;
  for (size_t i = 0; i < kScenarioNames.size(); ++i) {
    SCOPED_TRACE(kScenarioNames[i]);
    EXPECT_EQ(cell(t, i, "clip"), kScenarioNames[i]);
    EXPECT_EQ(runs[i]["options"]["animation"], kScenarioNames[i]);
    EXPECT_EQ(runs[i]["output"], outOne.string());
    EXPECT_EQ(std::stoll(cell(t, i, "before")), runs[i]["before"]["collisions"].get<long long>());
    EXPECT_EQ(std::stoll(cell(t, i, "after")), runs[i]["after"]["collisions"].get<long long>());
    EXPECT_EQ(std::stoull(cell(t, i, "sub-keys")), runs[i]["subkeyframes"].size());
    const bool free = runs[i]["collision_free"].get<bool>();
    EXPECT_EQ(cell(t, i, "result"), free ? "free" : "collisions remain");
    worst = std::max(worst, free ? 0 : 1);
  }
  EXPECT_EQ(one.exitCode, worst);
  EXPECT_NE(one.out.find("wrote 1 file into " + (dir / "one").string()), std::string::npos) << one.out;

  // One output holds every solved clip: each animation is the solution for that clip, with the
  // animator's keys kept, and re-checks as the report says.
  auto before = io::load(scenarios()), after = io::load(outOne);
  ASSERT_TRUE(before.ok() && after.ok());
  ASSERT_EQ(after->animations.size(), kScenarioNames.size());
  for (size_t i = 0; i < kScenarioNames.size(); ++i) {
    SCOPED_TRACE(kScenarioNames[i]);
    EXPECT_EQ(after->animations[i].name, kScenarioNames[i]);
    test::expectKeysKept(before->animations[i], after->animations[i], before->animations[i].startTime(), 30.0);
    EXPECT_EQ(after->animations[i].keyTimes().size(), before->animations[i].keyTimes().size() + runs[i]["subkeyframes"].size());
  }
  const test::RunResult recheck = test::untangle("check " + q(outOne) + " --all --substeps 4");
  const Table r = parseTable(recheck.out);
  ASSERT_EQ(r.rows.size(), kScenarioNames.size()) << recheck.out << recheck.err;
  for (size_t i = 0; i < kScenarioNames.size(); ++i)
    EXPECT_EQ(std::stoll(cell(r, i, "collisions")), runs[i]["after"]["collisions"].get<long long>()) << kScenarioNames[i];
}

// repair orders its clips by their collisions (BatchOptions::estimate), not their length: what it
// writes does not depend on that order or on the thread count.
TEST(Batch, RepairAllWritesTheSameOnOneAndTwoThreads) {
  UNTANGLE_REQUIRE_SHARED();
  test::TempDir dir;
  fs::create_directories(dir / "one");
  fs::create_directories(dir / "two");
  const std::string args = "repair " + q(cesium()) + " " + q(scenarios()) + " --all --policy learn -o ";
  const test::RunResult one = test::untangle(args + q(dir / "one") + " --report " + q(dir / "one.json") + " --threads 1");
  const test::RunResult two = test::untangle(args + q(dir / "two") + " --report " + q(dir / "two.json") + " --threads 2");
  ASSERT_EQ(one.exitCode, 0) << one.out << one.err;
  EXPECT_EQ(two.exitCode, 0) << two.out << two.err;
  for (const char* name : {"CesiumMan.glb", "humanoid-scenarios.glb"})
    EXPECT_EQ(test::readBytes(dir / "one" / name), test::readBytes(dir / "two" / name)) << name;
  EXPECT_EQ(withoutRunFields(json::parse(test::readText(dir / "one.json"))), withoutRunFields(json::parse(test::readText(dir / "two.json"))));
  const Table t = parseTable(one.out);
  ASSERT_EQ(t.rows.size(), 1 + kScenarioNames.size()) << one.out;
  EXPECT_EQ(cell(t, 0, "clip"), "#0");  // input order, whichever ran first
  for (size_t i = 0; i < kScenarioNames.size(); ++i) EXPECT_EQ(cell(t, 1 + i, "clip"), kScenarioNames[i]);
}

// One clip's samples spread over the threads: the same lines and report, byte for byte.
TEST(Batch, OneClipCheckedOnTwoThreadsIsTheSame) {
  UNTANGLE_REQUIRE_SHARED();
  test::TempDir dir;
  const std::string args = "check " + q(robot()) + " --animation Dance --substeps 4 -o ";
  const test::RunResult one = test::untangle(args + q(dir / "one.json") + " --threads 1");
  const test::RunResult two = test::untangle(args + q(dir / "two.json") + " --threads 2");
  EXPECT_EQ(one.exitCode, 1) << one.err;  // Dance collides
  EXPECT_EQ(two.exitCode, 1) << two.err;
  EXPECT_EQ(one.out, two.out);
  EXPECT_NE(one.out.find("intersection periods:"), std::string::npos);
  EXPECT_EQ(test::readText(dir / "one.json"), test::readText(dir / "two.json"));
  // More threads than cores: as many as there are cores, the same output, no warning of oneTBB's.
  const test::RunResult many = test::untangle(args + q(dir / "many.json") + " --threads 64");
  EXPECT_EQ(many.out, one.out);
  EXPECT_EQ(many.err.find("TBB Warning"), std::string::npos) << many.err;
  EXPECT_EQ(test::readText(dir / "many.json"), test::readText(dir / "one.json"));
}

TEST(Batch, SeveralFilesEachGoToTheFolderUnderTheirOwnName) {
  test::TempDir dir;
  fs::create_directories(dir / "out");
  fs::copy_file(scenarios(), dir / "copy.glb");
  const test::RunResult r =
      test::untangle("solve " + q(scenarios()) + " " + q(dir / "copy.glb") + " --animation lotus -o " + q(dir / "out"));
  EXPECT_EQ(r.exitCode, 0) << r.out << r.err;  // the lotus is solved (README)
  const Table t = parseTable(r.out);
  ASSERT_EQ(t.rows.size(), 2u) << r.out;
  EXPECT_EQ(cell(t, 1, "file"), (dir / "copy.glb").string());
  // Same input bytes, same options: the same output bytes; only the lotus changed.
  const auto a = test::readBytes(dir / "out" / "humanoid-scenarios.glb"), b = test::readBytes(dir / "out" / "copy.glb");
  EXPECT_FALSE(a.empty());
  EXPECT_EQ(a, b);
  auto before = io::load(scenarios()), after = io::load(dir / "out" / "copy.glb");
  ASSERT_TRUE(before.ok() && after.ok());
  ASSERT_EQ(after->animations.size(), before->animations.size());
  for (size_t i = 0; i < before->animations.size(); ++i)
    if (before->animations[i].name != "lotus") {
      EXPECT_EQ(after->animations[i].keyTimes(), before->animations[i].keyTimes()) << before->animations[i].name;
    }
}

TEST(Batch, NoOutputReplacesAnInput) {
  test::TempDir dir;
  fs::copy_file(scenarios(), dir / "in.glb");
  const std::vector<uint8_t> original = test::readBytes(dir / "in.glb");
  const std::string in = q(dir / "in.glb");
  auto refused = [&](const std::string& args, const std::string& message) {
    const test::RunResult r = test::untangle(args);
    EXPECT_EQ(r.exitCode, 2) << args << "\n" << r.out << r.err;
    EXPECT_NE(r.err.find(message), std::string::npos) << args << "\nstderr: " << r.err;
    EXPECT_EQ(r.out, "") << "refused before any clip ran: " << args;
    EXPECT_EQ(test::readBytes(dir / "in.glb"), original) << args;
  };
  // -o DIR would write DIR/in.glb over the input itself.
  refused("solve " + in + " --all -o " + q(dir.path()), "in.glb");
  refused("solve " + q(scenarios()) + " " + in + " -o " + q(dir.path()), "in.glb");
  // --report, check's -o: the input.
  fs::create_directories(dir / "out");
  refused("solve " + in + " --all -o " + q(dir / "out") + " --report " + in, "in.glb");
  refused("check " + in + " --all -o " + in, "in.glb");
  // -o must be a folder with several inputs or --all.
  refused("solve " + in + " --all -o " + q(dir / "out" / "x.glb"), "the folder does not exist");
  EXPECT_FALSE(fs::exists(dir / "out" / "x.glb"));
  test::writeText(dir / "file.glb", "x");
  refused("solve " + in + " --all -o " + q(dir / "file.glb"), "is not a folder");
  // Two inputs of the same name would both be written to DIR/in.glb.
  fs::create_directories(dir / "other");
  fs::copy_file(scenarios(), dir / "other" / "in.glb");
  refused("solve " + in + " " + q(dir / "other" / "in.glb") + " -o " + q(dir / "out"), "would both be written to");
  EXPECT_TRUE(fs::is_empty(dir / "out"));
  // --in-place and --sheet are for one clip.
  refused("solve " + in + " --all -o " + q(dir / "out") + " --in-place", "--in-place takes one input");
  refused("solve " + in + " --all -o " + q(dir / "out") + " --sheet " + q(dir / "s.png"), "--sheet takes one input");
  // --all and --animation exclude each other.
  EXPECT_EQ(test::untangle("check " + in + " --all --animation lotus").exitCode, 2);
}

// A file an input references (an external .bin) is known only once the input has loaded; it is
// refused then, before anything is written.
TEST(Batch, NoOutputReplacesAFileAnInputReferences) {
  UNTANGLE_REQUIRE_SHARED();
  test::TempDir dir;
  fs::copy(test::sharedDir() / "models" / "SimpleSkin", dir / "skin", fs::copy_options::recursive);
  const fs::path bin = dir / "skin" / "skinGeometry.bin";
  ASSERT_TRUE(fs::exists(bin));
  const std::vector<uint8_t> original = test::readBytes(bin);
  const std::string inputs = q(scenarios()) + " " + q(dir / "skin" / "SimpleSkin.gltf");
  fs::create_directories(dir / "out");
  for (const std::string& args : {"check " + inputs + " -o " + q(bin), "solve " + inputs + " -o " + q(dir / "out") + " --report " + q(bin)}) {
    const test::RunResult r = test::untangle(args);
    EXPECT_EQ(r.exitCode, 2) << args << "\n" << r.out << r.err;
    EXPECT_NE(r.err.find("skinGeometry.bin: is the same file as"), std::string::npos) << r.err;
    EXPECT_EQ(r.out, "");
  }
  EXPECT_EQ(test::readBytes(bin), original);
  EXPECT_TRUE(fs::is_empty(dir / "out"));
}

TEST(Batch, SharedModelsEveryClipDeterministic) {
  UNTANGLE_REQUIRE_SHARED();
  test::TempDir dir;
  const std::string args = "check " + q(robot()) + " " + q(cesium()) + " --all --substeps 2 -o ";
  const test::RunResult one = test::untangle(args + q(dir / "one.json") + " --threads 1");
  const test::RunResult two = test::untangle(args + q(dir / "two.json") + " --threads 2");
  EXPECT_EQ(one.exitCode, 1) << one.err;  // RobotExpressive collides in 9 of its 14 clips, CesiumMan's walk everywhere
  EXPECT_EQ(two.exitCode, 1) << two.err;
  // check's reports have no timings: the whole file is byte-identical.
  EXPECT_EQ(test::readText(dir / "one.json"), test::readText(dir / "two.json"));
  const Table t1 = parseTable(one.out), t2 = parseTable(two.out);
  ASSERT_EQ(t1.rows.size(), 15u) << one.out;
  ASSERT_EQ(t2.rows.size(), 15u) << two.out;
  auto robotFile = io::load(robot());
  ASSERT_TRUE(robotFile.ok());
  ASSERT_EQ(robotFile->animations.size(), 14u);
  size_t colliding = 0;
  for (size_t i = 0; i < 15; ++i) {
    for (const char* column : {"file", "clip", "samples", "collisions", "result"}) EXPECT_EQ(cell(t1, i, column), cell(t2, i, column)) << i;
    if (i < 14) {
      EXPECT_EQ(cell(t1, i, "clip"), robotFile->animations[i].name);
      colliding += cell(t1, i, "result") == "collides";
    }
  }
  EXPECT_EQ(colliding, 9u);
  EXPECT_EQ(cell(t1, 14, "file"), cesium().string());
  EXPECT_EQ(cell(t1, 14, "clip"), "#0");  // CesiumMan's one animation has no name
  // A row is what one run of that clip finds.
  EXPECT_EQ(std::stoll(cell(t1, 3, "collisions")),
            singleCheckCollisions(q(robot()) + " --animation " + robotFile->animations[3].name + " --substeps 2"));
  const json runs = json::parse(test::readText(dir / "one.json"))["runs"];
  ASSERT_EQ(runs.size(), 15u);
  for (size_t i = 0; i < 15; ++i) EXPECT_EQ(runs[i]["collisions"].get<long long>(), std::stoll(cell(t1, i, "collisions"))) << i;
}

}  // namespace
}  // namespace untangle
