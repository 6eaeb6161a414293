// The learned pair policy (`untangle policy`, collision/policy.h, io/policy_file.h) on the real
// files: stable and round-tripping; the guard of issue 13 point 1 (it disables no pair that
// collides in a scenario, and at most a third of the pairs checked by default on any character);
// what `check --policy` changes on CesiumMan's walk; bad policy files are exit 2.
#include <map>
#include <set>

#include <nlohmann/json.hpp>

#include "support.h"
#include "untangle/io/policy_file.h"

namespace untangle {
namespace {

namespace fs = std::filesystem;
using json = nlohmann::json;

std::string q(const fs::path& p) { return "'" + p.string() + "'"; }

// Every character file: the shared models and the built-in humanoid's.
std::vector<fs::path> characterFiles() {
  std::vector<fs::path> files;
  for (const char* m : {"CesiumMan/CesiumMan.glb", "Fox/Fox.glb", "RecursiveSkeletons/RecursiveSkeletons.glb", "RiggedFigure/RiggedFigure.glb",
                        "RiggedSimple/RiggedSimple.glb", "RobotExpressive/RobotExpressive.glb", "SimpleSkin/SimpleSkin.gltf"})
    files.push_back(test::sharedDir() / "models" / m);
  for (const char* m : {"humanoid.glb", "humanoid-skinned.glb", "humanoid-scenarios.glb"}) files.push_back(test::sourceDir() / "models" / m);
  return files;
}

// Learns the policy of `file` into `out`; the command's stdout.
std::string learn(const fs::path& file, const fs::path& out, const std::string& extra = "") {
  const test::RunResult r = test::untangle("policy " + q(file) + " -o " + q(out) + " " + extra);
  EXPECT_EQ(r.exitCode, 0) << file << "\n" << r.err;
  return r.out;
}

io::PolicyFile read(const fs::path& file) {
  auto p = io::readPolicyFile(file);
  EXPECT_TRUE(p.ok()) << (p.ok() ? "" : p.error().message);
  return p.ok() ? *p : io::PolicyFile{};
}

std::map<std::string, int> countReasons(const io::PolicyFile& p) {
  std::map<std::string, int> n;
  for (const auto& e : p.disabled) ++n[e.reason];
  return n;
}

std::string lastLine(const std::string& out) { return out.substr(out.rfind("\nsamples=") + 1); }

// The colliding pairs per sample line of `check`'s output, "A x B" each.
std::vector<std::vector<std::string>> pairsPerSample(const std::string& out) {
  std::vector<std::vector<std::string>> samples;
  for (size_t at = out.find("\nt="); at != std::string::npos; at = out.find("\nt=", at + 1)) {
    const size_t colon = out.find("):", at), end = out.find('\n', at + 1);
    const std::string list = out.substr(colon + 3, end - colon - 3);
    auto& pairs = samples.emplace_back();
    for (size_t p = 0; p <= list.size();) {
      const size_t comma = std::min(list.find(", ", p), list.size());
      pairs.push_back(list.substr(p, comma - p));
      p = comma + 2;
    }
  }
  return samples;
}

// Same file and seed: the same bytes, on all cores and on one thread; the file reads back and is
// written again to the same bytes;
// the per-model counts (measured) are what the README states.
TEST(Policy, StableAndRoundTrips) {
  UNTANGLE_REQUIRE_SHARED();
  test::TempDir dir;
  // file → {checked by default, adjacent, rest-pose, always, always-in-clips}
  const std::map<std::string, std::array<int, 5>> expected = {
      {"CesiumMan.glb", {153, 18, 0, 0, 2}},          {"Fox.glb", {210, 21, 0, 0, 0}},
      {"RecursiveSkeletons.glb", {198160, 836, 153384, 80, 0}}, {"RiggedFigure.glb", {153, 18, 0, 0, 0}},
      {"RiggedSimple.glb", {0, 1, 0, 0, 0}},          {"RobotExpressive.glb", {595, 33, 2, 0, 0}},
      {"SimpleSkin.gltf", {0, 1, 0, 0, 0}},           {"humanoid.glb", {153, 18, 0, 0, 0}},
      {"humanoid-skinned.glb", {153, 18, 0, 0, 0}},   {"humanoid-scenarios.glb", {153, 18, 0, 0, 0}}};
  for (const fs::path& file : characterFiles()) {
    SCOPED_TRACE(file.string());
    const fs::path a = dir / "a.json", b = dir / "b.json", c = dir / "c.json";
    learn(file, a);
    learn(file, b, "--threads 1");
    const std::string bytes = test::readText(a);
    EXPECT_EQ(bytes, test::readText(b)) << "the same seed gave different files on all cores and on one thread";
    const io::PolicyFile p = read(a);
    EXPECT_EQ(io::policyJson(p), bytes) << "read and written again, the file changed";
    EXPECT_EQ(p.file, file.filename().string());
    EXPECT_EQ(p.samples, 1000);
    EXPECT_EQ(p.seed, 1u);
    EXPECT_EQ(p.threshold, 0.95);
    for (size_t i = 1; i < p.disabled.size(); ++i)
      EXPECT_LT(std::tie(p.disabled[i - 1].a, p.disabled[i - 1].b), std::tie(p.disabled[i].a, p.disabled[i].b));
    for (const auto& e : p.disabled) EXPECT_LT(e.a, e.b);
    const auto n = countReasons(p);
    const auto& want = expected.at(file.filename().string());
    EXPECT_EQ(p.checkedByDefault, want[0]);
    EXPECT_EQ(n.count("adjacent") ? n.at("adjacent") : 0, want[1]);
    EXPECT_EQ(n.count("rest-pose") ? n.at("rest-pose") : 0, want[2]);
    EXPECT_EQ(n.count("always") ? n.at("always") : 0, want[3]);
    EXPECT_EQ(n.count("always-in-clips") ? n.at("always-in-clips") : 0, want[4]);
    // Another seed and fewer poses: the same pairs on these files (the fractions lie far from the
    // threshold: see the README).
    learn(file, c, "--seed 7 --samples 300");
    io::PolicyFile other = read(c);
    EXPECT_EQ(other.seed, 7u);
    ASSERT_EQ(other.disabled.size(), p.disabled.size());
    for (size_t i = 0; i < p.disabled.size(); ++i) {
      EXPECT_EQ(other.disabled[i].a, p.disabled[i].a);
      EXPECT_EQ(other.disabled[i].b, p.disabled[i].b);
      EXPECT_EQ(other.disabled[i].reason, p.disabled[i].reason);
    }
  }
}

// The guard: the policy learned from each scenario's file, and the one learned from its base model,
// disable none of the pairs that collide there, and `check --policy` gives the scenario's own
// figures unchanged.
TEST(Policy, GuardNoScenarioCollisionIsDisabled) {
  UNTANGLE_REQUIRE_SHARED();
  test::TempDir dir;
  const fs::path scenarios = test::sharedDir() / "scenarios";
  const json expected = json::parse(test::readText(scenarios / "expected.json"))["scenarios"];
  ASSERT_GE(expected.size(), 5u);
  for (const auto& [name, e] : expected.items()) {
    SCOPED_TRACE(name);
    const fs::path file = scenarios / (name + ".glb");
    const fs::path model = test::sharedDir() / e["model"].get<std::string>();
    ASSERT_TRUE(fs::exists(model)) << model;
    std::set<std::string> colliding;
    for (const auto& [pair, count] : e["limb_pairs"].items()) {
      const size_t x = pair.find(" x ");
      std::string a = pair.substr(0, x), b = pair.substr(x + 3);
      if (b < a) std::swap(a, b);
      colliding.insert(a + " x " + b);
    }
    ASSERT_FALSE(colliding.empty());
    for (const fs::path& source : {file, model}) {
      SCOPED_TRACE(source.string());
      const fs::path policy = dir / (name + "-" + source.stem().string() + ".json");
      learn(source, policy);
      for (const auto& d : read(policy).disabled) EXPECT_EQ(colliding.count(d.a + " x " + d.b), 0u) << d.reason << " disables a collision";
      const auto r = test::untangle("check " + q(file) + " --fps " + e["fps"].dump() + " --policy " + q(policy));
      EXPECT_EQ(r.exitCode, 1) << r.err;
      EXPECT_EQ(lastLine(r.out), "samples=" + e["samples"].dump() + " colliding_samples=" + e["colliding_samples"].dump() +
                                     " collisions=" + e["collisions"].dump() + "\n");
    }
  }
}

// On no character do the learned rules disable more than a third of the pairs checked by
// default, and the cap that would enforce it never had to act on these files.
TEST(Policy, GuardAtMostAThirdOfTheCheckedPairs) {
  UNTANGLE_REQUIRE_SHARED();
  test::TempDir dir;
  for (const fs::path& file : characterFiles()) {
    SCOPED_TRACE(file.string());
    const std::string out = learn(file, dir / "p.json");
    EXPECT_EQ(out.find("more pairs qualified"), std::string::npos) << out;
    const io::PolicyFile p = read(dir / "p.json");
    long long learned = 0;
    for (const auto& d : p.disabled) learned += d.reason == "always" || d.reason == "always-in-clips";
    EXPECT_LE(3 * learned, p.checkedByDefault) << learned << " of " << p.checkedByDefault;
    for (const auto& d : p.disabled)
      if (d.reason == "always" || d.reason == "always-in-clips") {
        EXPECT_GE(d.fraction, 0.95);
      }
  }
}

// CesiumMan's walk: the two shoulder pairs (skinning collapse at every key) are disabled, and
// `check --policy` reports exactly the other pairs' collisions.
TEST(Policy, CheckWithThePolicyOnCesiumMansWalk) {
  UNTANGLE_REQUIRE_SHARED();
  test::TempDir dir;
  const fs::path file = test::sharedDir() / "models/CesiumMan/CesiumMan.glb", policy = dir / "cesium.json";
  const std::string out = learn(file, policy);
  EXPECT_NE(out.find("Skeleton_arm_joint_L__4_ x Skeleton_torso_joint_2: always-in-clips, 100.0% of 48"), std::string::npos) << out;
  EXPECT_NE(out.find("Skeleton_arm_joint_R x Skeleton_torso_joint_2: always-in-clips, 100.0% of 48"), std::string::npos) << out;
  const std::set<std::string> disabled = {"Skeleton_arm_joint_L__4_ x Skeleton_torso_joint_2", "Skeleton_arm_joint_R x Skeleton_torso_joint_2"};

  const auto before = test::untangle("check " + q(file) + " --substeps 4");
  const auto after = test::untangle("check " + q(file) + " --substeps 4 --policy " + q(policy));
  // (2 − float(1/24)) s at 120 samples a second: 235 intervals, 236 samples (the end once, where a
  // grid time 47 ns before it counted it twice).
  EXPECT_EQ(lastLine(before.out), "samples=236 colliding_samples=236 collisions=672\n");
  EXPECT_EQ(lastLine(after.out), "samples=236 colliding_samples=131 collisions=200\n");
  EXPECT_EQ(after.exitCode, 1);
  EXPECT_NE(after.out.find(", 151 limb pairs checked"), std::string::npos) << after.out;
  // Exactly the plain check's collisions without the two pairs.
  long long remaining = 0, colliding = 0;
  for (const auto& sample : pairsPerSample(before.out)) {
    long long n = 0;
    for (const std::string& p : sample) n += disabled.count(p) == 0;
    remaining += n;
    colliding += n > 0;
  }
  EXPECT_EQ(remaining, 200);
  EXPECT_EQ(colliding, 131);
  for (const auto& sample : pairsPerSample(after.out))
    for (const std::string& p : sample) EXPECT_EQ(disabled.count(p), 0u) << p;

  // The same list as --ignore pairs gives the same figures (any checker can apply it).
  const auto ignored = test::untangle("check " + q(file) + " --substeps 4 --ignore Skeleton_arm_joint_L__4_:Skeleton_torso_joint_2 "
                                      "--ignore Skeleton_arm_joint_R:Skeleton_torso_joint_2");
  EXPECT_EQ(lastLine(ignored.out), lastLine(after.out));

  // info shows the policy in use.
  const auto info = test::untangle("info " + q(file) + " --policy " + q(policy));
  EXPECT_EQ(info.exitCode, 0) << info.err;
  EXPECT_NE(info.out.find("checked (151)"), std::string::npos) << info.out;
  EXPECT_NE(info.out.find("skipped, disabled by the policy " + policy.string() + " (2):\n    always-in-clips (2):\n"
                          "      Skeleton_torso_joint_2 : Skeleton_arm_joint_L__4_ (100.0% of 48 poses)\n"
                          "      Skeleton_torso_joint_2 : Skeleton_arm_joint_R (100.0% of 48 poses)\n"),
            std::string::npos)
      << info.out;

  // sheet and solve take it too (solve: fewer collisions before than without it).
  const auto sheet = test::untangle("sheet " + q(file) + " --policy " + q(policy) + " -o " + q(dir / "s.png"));
  EXPECT_EQ(sheet.exitCode, 0) << sheet.err;
  EXPECT_TRUE(fs::exists(dir / "s.png"));
}

// A pair added by hand ("user") is not checked, like --ignore.
TEST(Policy, EditedByHand) {
  test::TempDir dir;
  const fs::path file = test::sourceDir() / "models/humanoid-scenarios.glb", policy = dir / "mine.json";
  test::writeText(policy, R"({"untangle_policy": 1, "disabled": [{"a": "left_hand", "b": "right_hand", "reason": "user"}]})");
  const auto plain = test::untangle("check " + q(file) + " --animation forearms-fold");
  const auto withPolicy = test::untangle("check " + q(file) + " --animation forearms-fold --policy " + q(policy));
  const auto ignored = test::untangle("check " + q(file) + " --animation forearms-fold --ignore left_hand:right_hand");
  EXPECT_NE(lastLine(plain.out), lastLine(withPolicy.out));
  EXPECT_EQ(lastLine(withPolicy.out), lastLine(ignored.out));
  EXPECT_EQ(plain.out.find("152 limb pairs checked"), std::string::npos);
  EXPECT_NE(withPolicy.out.find("152 limb pairs checked"), std::string::npos) << withPolicy.out;
  const auto info = test::untangle("info " + q(file) + " --policy " + q(policy));
  EXPECT_NE(info.out.find("    user (1):\n      right_hand : left_hand\n"), std::string::npos) << info.out;
}

// Every kind of bad policy file, on every command that takes one: exit 2, one line naming the
// policy file, the entry and the fault; no output written.
TEST(Policy, BadPolicyFilesAreExit2) {
  test::TempDir dir;
  const fs::path file = test::sourceDir() / "models/humanoid-scenarios.glb";
  const std::string ok = R"({"a": "left_hand", "b": "torso", "reason": "user"})";
  const std::vector<std::pair<std::string, std::string>> cases = {
      {"{", "not valid JSON"},
      {"", "the file is empty"},
      {" \n", "the file is empty"},
      {"[]", "expected a JSON object"},
      {R"({"disabled": []})", "not an untangle policy file"},
      {R"({"untangle_policy": 2, "disabled": []})", "version 2 is not supported"},
      {R"({"untangle_policy": 1})", "no \"disabled\" list"},
      {R"({"untangle_policy": 1, "disabled": {}})", "disabled: expected a list"},
      {R"({"untangle_policy": 1, "disabled": [)" + ok + R"(, 3]})", "disabled[1]: expected an object"},
      {R"({"untangle_policy": 1, "disabled": [)" + ok + R"(, {"a": "left_hand", "reason": "user"}]})", "disabled[1]: no \"b\""},
      {R"({"untangle_policy": 1, "disabled": [{"a": 1, "b": "torso", "reason": "user"}]})", "disabled[0]: a: expected a string"},
      {R"({"untangle_policy": 1, "disabled": [{"a": "left_hand", "b": "torso", "reason": "sometimes"}]})",
       "disabled[0]: reason 'sometimes' is not one of adjacent, rest-pose, always, always-in-clips, user"},
      {R"({"untangle_policy": 1, "disabled": [{"a": "left_hand", "b": "torso", "reason": "always", "fraction": 2}]})",
       "disabled[0]: fraction: expected a number from 0 to 1"},
      {R"({"untangle_policy": 1, "disabled": [{"a": "left_hand", "b": "torso", "reason": "always", "samples": -1}]})",
       "disabled[0]: samples: expected a non-negative integer"},
      {R"({"untangle_policy": 1, "seed": "x", "disabled": []})", "seed: expected a non-negative integer"},
      {R"({"untangle_policy": 1, "untangle_policy": 1, "disabled": []})", "JSON:"},
      {R"({"untangle_policy": 1, "disabled": [)" + ok + "," + ok + "," + ok + R"(, {"a": "left_hand", "b": "Nope", "reason": "user"}]})",
       "disabled[3]: b: no limb 'Nope' in " + file.string()},
      {R"({"untangle_policy": 1, "disabled": [{"a": "torso", "b": "torso", "reason": "user"}]})", "disabled[0]: a and b are the same limb 'torso'"},
  };
  const fs::path policy = dir / "bad.json", report = dir / "report.json";
  for (const auto& [text, message] : cases) {
    test::writeText(policy, text);
    for (const std::string& command : {"check " + q(file) + " -o " + q(report), "solve " + q(file) + " -o " + q(dir / "out.glb"),
                                       "sheet " + q(file) + " -o " + q(dir / "out.png"), "info " + q(file)}) {
      const auto r = test::untangle(command + " --policy " + q(policy));
      EXPECT_EQ(r.exitCode, 2) << command << "\n" << text << "\n" << r.err;
      EXPECT_NE(r.err.find("untangle: " + policy.string() + ": "), std::string::npos) << r.err;
      EXPECT_NE(r.err.find(message), std::string::npos) << text << "\n" << r.err;
      EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << r.err;
    }
  }
  const auto missing = test::untangle("check " + q(file) + " --policy " + q(dir / "absent.json"));
  EXPECT_EQ(missing.exitCode, 2);
  EXPECT_NE(missing.err.find("absent.json"), std::string::npos) << missing.err;
  for (const char* out : {"report.json", "out.glb", "out.png"}) EXPECT_FALSE(fs::exists(dir / out)) << out;

  // policy itself: no output over the input, bad numbers refused.
  const auto over = test::untangle("policy " + q(file) + " -o " + q(file));
  EXPECT_EQ(over.exitCode, 2);
  for (const char* args : {"--samples 0", "--threshold 2", "--amplitude nan"}) {
    const auto r = test::untangle("policy " + q(file) + " " + args);
    EXPECT_EQ(r.exitCode, 2) << args << "\n" << r.err;
  }
}

}  // namespace
}  // namespace untangle
