// Broken files, built here from a valid one, one fault each: every one is declined with exit 2 and
// one line naming the file, the glTF object and the fault.
#include <cmath>
#include <limits>

#include <nlohmann/json.hpp>

#include "support.h"
#include "untangle/core/humanoid.h"
#include "untangle/io/gltf.h"

namespace untangle {
namespace {

namespace fs = std::filesystem;
using json = nlohmann::json;

struct Broken {
  std::string name;    // file name in the temp folder
  std::string object;  // what the message must name
  std::string fault;   // and a word of the fault
};

class BadInput : public ::testing::Test {
 protected:
  void SetUp() override {
    Clip clip;
    clip.name = "bend";
    Track t;
    t.node = 5;  // right_forearm
    t.times = {0.0, 0.5, 1.0};
    t.values = {0, 0, 0, 1, 0, 0.5, 0, std::sqrt(0.75), 0, 0, 0, 1};
    clip.tracks.push_back(t);
    ASSERT_TRUE(io::write(makeHumanoid(6), std::span(&clip, 1), dir / "rigid.glb").ok());
    ASSERT_TRUE(io::write(makeSkinnedHumanoid(6), {}, dir / "skinned.glb").ok());
    ASSERT_TRUE(io::write(makeHumanoid(6), {}, dir / "rigid.gltf").ok());
  }

  // A copy of `base` with its JSON and binary chunk edited by `edit`.
  fs::path mutate(const std::string& base, const std::string& name, const std::function<void(json&, std::vector<uint8_t>&)>& edit) {
    auto parts = test::splitGlb(test::readBytes(dir / base));
    json j = json::parse(parts.json);
    edit(j, parts.bin);
    const fs::path out = dir / name;
    test::writeBytes(out, test::joinGlb(j.dump(), parts.bin));
    return out;
  }
  // Byte offset in the binary chunk of element 0 of accessors[a].
  static size_t offsetOf(const json& j, int a) {
    const json& accessor = j["accessors"][static_cast<size_t>(a)];
    return j["bufferViews"][accessor["bufferView"].get<size_t>()]["byteOffset"].get<size_t>() + accessor.value("byteOffset", size_t{0});
  }
  template <class T>
  static void poke(std::vector<uint8_t>& bin, size_t at, T value) {
    std::memcpy(bin.data() + at, &value, sizeof value);
  }

  test::TempDir dir;
};

TEST_F(BadInput, EachFaultIsNamedAndDeclined) {
  std::vector<Broken> cases;
  {
    auto bytes = test::readBytes(dir / "rigid.glb");
    bytes.resize(bytes.size() / 2);
    test::writeBytes(dir / "truncated.glb", bytes);
    cases.push_back({"truncated.glb", "GLB header", "truncated"});
    bytes = test::readBytes(dir / "rigid.glb");
    bytes[0] = 'X';
    test::writeBytes(dir / "magic.glb", bytes);
    cases.push_back({"magic.glb", "GLB header", "magic"});
    bytes = test::readBytes(dir / "rigid.glb");
    bytes.resize(10);
    test::writeBytes(dir / "tiny.glb", bytes);
    cases.push_back({"tiny.glb", "GLB header", "truncated"});
    bytes = test::readBytes(dir / "rigid.glb");
    poke(bytes, 12, uint32_t{0x7FFFFFF0});
    test::writeBytes(dir / "chunk.glb", bytes);
    cases.push_back({"chunk.glb", "GLB chunk 0", "runs past"});
  }
  int position = -1, indices = -1, joints = -1, input = -1, output = -1;
  mutate("rigid.glb", "probe.glb", [&](json& j, std::vector<uint8_t>&) {
    position = j["meshes"][0]["primitives"][0]["attributes"]["POSITION"];
    indices = j["meshes"][0]["primitives"][0]["indices"];
    input = j["animations"][0]["samplers"][0]["input"];
    output = j["animations"][0]["samplers"][0]["output"];
  });
  mutate("skinned.glb", "probe2.glb", [&](json& j, std::vector<uint8_t>&) { joints = j["meshes"][0]["primitives"][0]["attributes"]["JOINTS_0"]; });
  const auto accessor = [](int i) { return "accessors[" + std::to_string(i) + "]"; };

  mutate("rigid.glb", "past-view.glb", [&](json& j, std::vector<uint8_t>&) { j["accessors"][static_cast<size_t>(position)]["count"] = 100000; });
  cases.push_back({"past-view.glb", accessor(position), "runs past bufferViews"});
  mutate("rigid.glb", "index.glb", [&](json& j, std::vector<uint8_t>& bin) { poke(bin, offsetOf(j, indices), uint16_t{60000}); });
  cases.push_back({"index.glb", accessor(indices), "≥ vertex count"});
  mutate("skinned.glb", "joint.glb", [&](json& j, std::vector<uint8_t>& bin) { poke(bin, offsetOf(j, joints), uint16_t{200}); });
  cases.push_back({"joint.glb", accessor(joints), "≥ joint count"});
  mutate("rigid.glb", "nan.glb", [&](json& j, std::vector<uint8_t>& bin) { poke(bin, offsetOf(j, position) + 4, std::numeric_limits<float>::quiet_NaN()); });
  cases.push_back({"nan.glb", accessor(position), "not finite"});
  mutate("rigid.glb", "inf-key.glb", [&](json& j, std::vector<uint8_t>& bin) { poke(bin, offsetOf(j, output) + 16, std::numeric_limits<float>::infinity()); });
  cases.push_back({"inf-key.glb", accessor(output), "not finite"});
  mutate("rigid.glb", "times.glb", [&](json& j, std::vector<uint8_t>& bin) { poke(bin, offsetOf(j, input) + 8, 0.25f); });
  cases.push_back({"times.glb", accessor(input), "not increasing"});
  mutate("rigid.glb", "two-parents.glb", [&](json& j, std::vector<uint8_t>&) { j["nodes"][2]["children"].push_back(5); });
  cases.push_back({"two-parents.glb", "nodes[5]", "two parents"});
  mutate("rigid.glb", "cycle.glb", [&](json& j, std::vector<uint8_t>&) { j["nodes"][18]["children"] = json::array({0}); });
  cases.push_back({"cycle.glb", "nodes[", "cycle"});
  mutate("skinned.glb", "skin-scene.glb", [&](json& j, std::vector<uint8_t>&) { j["scenes"][0]["nodes"] = json::array({19}); j["nodes"][0].erase("children"); });
  cases.push_back({"skin-scene.glb", "skins[0]", "not in the scene"});
  mutate("rigid.glb", "extension.glb", [&](json& j, std::vector<uint8_t>&) {
    j["extensionsUsed"] = json::array({"EXT_made_up"});
    j["extensionsRequired"] = json::array({"EXT_made_up"});
  });
  cases.push_back({"extension.glb", "extensionsRequired", "EXT_made_up"});
  mutate("rigid.glb", "mesh-index.glb", [&](json& j, std::vector<uint8_t>&) { j["nodes"][3]["mesh"] = 99; });
  cases.push_back({"mesh-index.glb", "nodes[3]", "does not exist"});
  {
    json j = json::parse(test::readText(dir / "rigid.gltf"));
    j["buffers"][0]["uri"] = "missing.bin";
    test::writeText(dir / "missing-bin.gltf", j.dump());
    cases.push_back({"missing-bin.gltf", "buffers[0]", "'missing.bin' not found"});
    test::writeText(dir / "not-json.gltf", "{\"asset\": {\"version\": \"2.0\"}, ");
    cases.push_back({"not-json.gltf", "JSON", "not valid JSON"});
  }

  for (const Broken& c : cases) {
    SCOPED_TRACE(c.name);
    const fs::path file = dir / c.name;
    const auto asset = io::load(file);
    ASSERT_FALSE(asset.ok());
    const std::string& message = asset.error().message;
    EXPECT_EQ(message.rfind(file.string() + ": ", 0), 0u) << message;
    EXPECT_NE(message.find(c.object), std::string::npos) << message;
    EXPECT_NE(message.find(c.fault), std::string::npos) << message;
    EXPECT_EQ(message.find('\n'), std::string::npos) << message;
    // The command line: exit 2, exactly that one line on stderr, nothing on stdout.
    const auto r = test::untangle("info '" + file.string() + "'");
    EXPECT_EQ(r.exitCode, 2);
    EXPECT_EQ(r.err, "untangle: " + message + "\n");
    EXPECT_EQ(r.out, "");
  }
}

TEST_F(BadInput, TheValidFilesTheCorpusStartsFromLoad) {
  for (const char* name : {"rigid.glb", "skinned.glb", "rigid.gltf"}) {
    auto asset = io::load(dir / name);
    ASSERT_TRUE(asset.ok()) << asset.error().message;
    EXPECT_TRUE(asset->warnings.empty());
  }
  EXPECT_EQ(test::untangle("info '" + (dir / "rigid.glb").string() + "'").exitCode, 0);
}

TEST_F(BadInput, UsageErrorsExitTwo) {
  EXPECT_EQ(test::untangle("").exitCode, 2);
  EXPECT_EQ(test::untangle("frobnicate").exitCode, 2);
  EXPECT_EQ(test::untangle("info").exitCode, 2);
  EXPECT_EQ(test::untangle("info '" + (dir / "nope.glb").string() + "'").exitCode, 2);
  EXPECT_EQ(test::untangle("info '" + (dir / "rigid.glb").string() + "' --animation nope").exitCode, 2);
  const auto written = test::untangle("humanoid -o '" + (dir / "h.obj").string() + "'");
  EXPECT_EQ(written.exitCode, 2);
  EXPECT_FALSE(fs::exists(dir / "h.obj"));
  const auto help = test::untangle("--help");
  EXPECT_EQ(help.exitCode, 0);
  EXPECT_NE(help.out.find("info"), std::string::npos);
  EXPECT_EQ(test::untangle("--version").out, "untangle 0.1.0\n");
}

}  // namespace
}  // namespace untangle
