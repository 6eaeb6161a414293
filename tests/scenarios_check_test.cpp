// `untangle check` on every scenario of ../shared/scenarios gives the independent checker's S, C, N
// (scenarios/README.md, expected.json), the same limb pairs, and 0 collisions at every key alone.
#include <map>

#include <nlohmann/json.hpp>

#include "support.h"

namespace untangle {
namespace {

using json = nlohmann::json;

TEST(ScenariosCheck, CountsMatchTheIndependentChecker) {
  UNTANGLE_REQUIRE_SHARED();
  const auto dir = test::sharedDir() / "scenarios";
  const json expected = json::parse(test::readText(dir / "expected.json"))["scenarios"];
  ASSERT_FALSE(expected.empty());
  for (const auto& [name, e] : expected.items()) {
    SCOPED_TRACE(name);
    const std::string file = (dir / (name + ".glb")).string();
    for (const char* backend : {"mesh", "reference"}) {
      const auto r = test::untangle("check '" + file + "' --fps " + e["fps"].dump() + " --backend " + backend);
      ASSERT_EQ(r.exitCode, 1) << r.err;
      const std::string last = r.out.substr(r.out.rfind("\nsamples=") + 1);
      EXPECT_EQ(last, "samples=" + e["samples"].dump() + " colliding_samples=" + e["colliding_samples"].dump() +
                          " collisions=" + e["collisions"].dump() + "\n")
          << backend;
      // Colliding samples per limb pair.
      std::map<std::string, int> pairs;
      for (size_t at = r.out.find("\nt="); at != std::string::npos; at = r.out.find("\nt=", at + 1)) {
        const size_t colon = r.out.find("):", at), end = r.out.find('\n', at + 1);
        std::string list = r.out.substr(colon + 3, end - colon - 3);
        for (size_t p = 0; p <= list.size();) {
          const size_t comma = std::min(list.find(", ", p), list.size());
          ++pairs[list.substr(p, comma - p)];
          p = comma + 2;
        }
      }
      for (const auto& [pair, count] : e["limb_pairs"].items()) EXPECT_EQ(pairs[pair], count.get<int>()) << backend << " " << pair;
      EXPECT_EQ(pairs.size(), e["limb_pairs"].size()) << backend;
    }
    for (const auto& t : e["key_times"]) {
      const auto r = test::untangle("check '" + file + "' --from " + t.dump() + " --to " + t.dump());
      EXPECT_EQ(r.exitCode, 0) << "key at " << t << ": " << r.out;
      EXPECT_NE(r.out.find("samples=1 colliding_samples=0 collisions=0"), std::string::npos) << r.out;
    }
  }
}

TEST(ScenariosCheck, JsonReportAndExitCodes) {
  test::TempDir dir;
  const auto out = dir / "report.json";
  const auto r = test::untangle("check '" + (test::sourceDir() / "models/humanoid.glb").string() + "' --json '" + out.string() + "'");
  EXPECT_EQ(r.exitCode, 0) << r.err;
  EXPECT_NE(r.out.find("samples=1 colliding_samples=0 collisions=0\n"), std::string::npos);
  const json report = json::parse(test::readText(out));
  EXPECT_EQ(report["samples"], 1);
  EXPECT_EQ(report["collisions"], 0);
  EXPECT_EQ(report["backend"], "mesh");
  const auto bad = test::untangle("check '" + (test::sourceDir() / "models/humanoid.glb").string() + "' --ignore head:nose --json '" +
                                  (dir / "no.json").string() + "'");
  EXPECT_EQ(bad.exitCode, 2);
  EXPECT_FALSE(std::filesystem::exists(dir / "no.json"));
  EXPECT_EQ(test::untangle("check '" + (test::sourceDir() / "models/humanoid.glb").string() + "' --skin 0.01 --skin-rel 0.01").exitCode, 2);
}

}  // namespace
}  // namespace untangle
