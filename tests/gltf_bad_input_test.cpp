// Broken files, built here from a valid one, one fault each: every one is declined with exit 2 and
// one line naming the file, the glTF object and the fault.
#include <algorithm>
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
  cases.push_back({"inf-key.glb", accessor(output), "not finite (rotation output of animations[0]"});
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

// The message of a file declined by the loader: "FILE: OBJECT: fault", one line.
::testing::AssertionResult declined(const fs::path& file, const std::string& object, const std::string& fault,
                                    const io::LoadOptions& options = {}) {
  const auto asset = io::load(file, options);
  if (asset.ok()) return ::testing::AssertionFailure() << file << " was accepted";
  const std::string& m = asset.error().message;
  if (m.rfind(file.string() + ": ", 0) != 0 || m.find(object) == std::string::npos || m.find(fault) == std::string::npos ||
      m.find('\n') != std::string::npos)
    return ::testing::AssertionFailure() << "message: " << m;
  return ::testing::AssertionSuccess() << m;
}

// `rigid.gltf`'s JSON, edited by `edit`, written as `name`.
fs::path editedGltf(const test::TempDir& dir, const std::string& name, const std::function<void(json&)>& edit) {
  json j = json::parse(test::readText(dir / "rigid.gltf"));
  edit(j);
  test::writeText(dir / name, j.dump());
  return dir / name;
}

TEST_F(BadInput, AHugeAnimationIndexIsNoAnimation) {
  auto asset = io::load(dir / "rigid.glb");
  ASSERT_TRUE(asset.ok()) << asset.error().message;
  for (const char* choice : {"99999999999999999999", "1", "+0", "-0", " 0", "0x0"}) {
    const auto index = asset->findAnimation(choice);  // std::stoul threw std::out_of_range for the first
    ASSERT_FALSE(index.ok()) << choice;
    EXPECT_NE(index.error().message.find("no animation '" + std::string(choice) + "'"), std::string::npos) << index.error().message;
  }
  EXPECT_EQ(asset->findAnimation("0").value(), 0);
  EXPECT_EQ(asset->findAnimation("bend").value(), 0);
  EXPECT_EQ(test::untangle("info '" + (dir / "rigid.glb").string() + "' --animation 99999999999999999999").exitCode, 2);
}

TEST_F(BadInput, AccessorCountsAreBoundedBeforeAnythingIsAllocated) {
  int position = -1;
  mutate("rigid.glb", "probe.glb", [&](json& j, std::vector<uint8_t>&) { position = j["meshes"][0]["primitives"][0]["attributes"]["POSITION"]; });
  const std::string name = "accessors[" + std::to_string(position) + "]";
  // With a bufferView: the range is checked first (2^31 elements were allocated before: bad_alloc).
  const auto big = mutate("rigid.glb", "big.glb", [&](json& j, std::vector<uint8_t>&) { j["accessors"][static_cast<size_t>(position)]["count"] = 1u << 30; });
  EXPECT_TRUE(declined(big, name, "runs past bufferViews"));
  // Without one (zeros): the count itself is bounded (2^26 VEC3 took 1.5 GB and 12 s before).
  const auto zeros = mutate("rigid.glb", "zeros.glb", [&](json& j, std::vector<uint8_t>&) {
    j["accessors"][static_cast<size_t>(position)].erase("bufferView");
    j["accessors"][static_cast<size_t>(position)]["count"] = 1u << 26;
  });
  EXPECT_TRUE(declined(zeros, name, "values an accessor may hold"));
  // A stride that runs far past its view.
  const auto stride = mutate("rigid.glb", "stride.glb", [&](json& j, std::vector<uint8_t>&) {
    const size_t view = j["accessors"][static_cast<size_t>(position)]["bufferView"];
    j["bufferViews"][view]["byteStride"] = 252;
    j["accessors"][static_cast<size_t>(position)]["count"] = (1u << 26) / 3;
  });
  EXPECT_TRUE(declined(stride, name, "runs past bufferViews"));
  // A sparse accessor whose sparse count exceeds its count.
  const auto sparse = mutate("rigid.glb", "sparse.glb", [&](json& j, std::vector<uint8_t>&) {
    json& a = j["accessors"][static_cast<size_t>(position)];
    const int view = a["bufferView"];
    a["sparse"] = {{"count", 1u << 30}, {"indices", {{"bufferView", view}, {"componentType", 5125}}}, {"values", {{"bufferView", view}}}};
    a["count"] = 3;
  });
  EXPECT_TRUE(declined(sparse, name, "sparse count"));
}

TEST_F(BadInput, DeepJsonIsDeclinedBeforeAnyParserRecursesIntoIt) {
  const std::string deep = std::string(200000, '[') + std::string(200000, ']');
  const auto gltf = editedGltf(dir, "deep.gltf", [](json& j) { j["nodes"][3]["extras"] = "DEEP"; });
  std::string text = test::readText(gltf);
  text.replace(text.find("\"DEEP\""), 6, deep);
  test::writeText(gltf, text);  // overflowed the stack inside tinygltf before
  EXPECT_TRUE(declined(gltf, "JSON", "nested deeper than 512 levels"));
  auto parts = test::splitGlb(test::readBytes(dir / "rigid.glb"));
  parts.json.insert(parts.json.rfind('}'), ",\"extras\":" + deep);
  test::writeBytes(dir / "deep.glb", test::joinGlb(parts.json, parts.bin));
  EXPECT_TRUE(declined(dir / "deep.glb", "JSON", "nested deeper than 512 levels"));
  // Brackets inside strings do not count; 500 levels of extras are fine.
  const auto strings = editedGltf(dir, "strings.gltf", [&](json& j) {
    j["nodes"][3]["name"] = deep;
    json nested = json::array();
    for (int i = 0; i < 500; ++i) nested = json::array({nested});
    j["extras"] = nested;
  });
  const auto asset = io::load(strings);
  EXPECT_TRUE(asset.ok()) << asset.error().message;
  // A number beyond double is no crash either.
  std::string huge = test::readText(dir / "rigid.gltf");
  huge.replace(huge.find("\"version\""), 0, "\"extras\": 1e400, ");
  test::writeText(dir / "huge-number.gltf", huge);
  EXPECT_TRUE(declined(dir / "huge-number.gltf", "JSON", "not valid JSON"));
  // Objects of very many keys: ordered_json looks for each new key among the ones before it
  // (200,000 keys in one "extras": 40 s before).
  const auto keys = editedGltf(dir, "many-keys.gltf", [](json& j) {
    for (int i = 0; i < 200000; ++i) j["nodes"][3]["extras"]["k" + std::to_string(i)] = 0;
  });
  EXPECT_TRUE(declined(keys, "JSON", "objects hold too many keys to read in reasonable time (the one under 'extras'"));
  // A --limits file too.
  test::writeText(dir / "deep-limits.json", "{\"head\": " + deep + "}");
  Character character = makeHumanoid(6);
  const auto limits = io::applyLimitsFile(dir / "deep-limits.json", character);
  ASSERT_FALSE(limits.ok());
  EXPECT_EQ(limits.error().message, (dir / "deep-limits.json").string() + ": JSON: nested deeper than 512 levels");
}

TEST_F(BadInput, UrisLeavingTheFilesFolderAreRefusedUnlessAllowed) {
  json j = json::parse(test::readText(dir / "rigid.gltf"));
  // The humanoid's buffer as an external file outside the model's folder.
  const std::string dataUri = j["buffers"][0]["uri"];
  fs::create_directories(dir / "model/sub");
  {
    const std::string base64 = dataUri.substr(dataUri.find(',') + 1);
    // Decode the data URI into outside.bin (so that an allowed outside URI loads for real).
    std::vector<uint8_t> bytes;
    int value = 0, bits = 0;
    for (char c : base64) {
      const auto at = std::string("ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/").find(c);
      if (at == std::string::npos) break;
      value = (value << 6) | static_cast<int>(at);
      if ((bits += 6) >= 8) bytes.push_back(static_cast<uint8_t>((value >> (bits -= 8)) & 0xFF));
    }
    test::writeBytes(dir / "outside.bin", bytes);
    test::writeBytes(dir / "model/inside.bin", bytes);
  }
  const auto withUri = [&](const std::string& name, const std::string& uri) {
    json k = j;
    k["buffers"][0]["uri"] = uri;
    test::writeText(dir / "model" / name, k.dump());
    return dir / "model" / name;
  };
  EXPECT_TRUE(io::load(withUri("inside.gltf", "inside.bin")).ok());
  EXPECT_TRUE(io::load(withUri("inside2.gltf", "./sub/../inside.bin")).ok());
  const auto up = withUri("up.gltf", "../outside.bin");  // was opened and read before
  EXPECT_TRUE(declined(up, "buffers[0]", "URI '../outside.bin' leads outside the file's folder"));
  EXPECT_TRUE(declined(withUri("encoded.gltf", "%2E%2E/outside.bin"), "buffers[0]", "leads outside the file's folder"));
  EXPECT_TRUE(declined(withUri("passwd.gltf", "../../../../../../../../etc/passwd"), "buffers[0]", "leads outside"));
  EXPECT_TRUE(declined(withUri("absolute.gltf", (dir / "outside.bin").string()), "buffers[0]", "is an absolute path"));
  EXPECT_TRUE(declined(withUri("scheme.gltf", "file:///etc/passwd"), "buffers[0]", "is not a relative file name"));
  std::error_code ec;
  fs::create_symlink(dir / "outside.bin", dir / "model/link.bin", ec);
  if (!ec) {
    EXPECT_TRUE(declined(withUri("link.gltf", "link.bin"), "buffers[0]", "leads outside"));
  }
  // Asked for: read.
  io::LoadOptions allow;
  allow.allowOutsideUris = true;
  auto asset = io::load(up, allow);
  ASSERT_TRUE(asset.ok()) << asset.error().message;
  EXPECT_EQ(asset->character.triangleCount(), io::load(dir / "rigid.gltf")->character.triangleCount());
  // Images too, although their pixels are never needed.
  json k = j;
  k["images"] = json::array({{{"uri", "../../../../../../../../etc/hostname"}}});
  test::writeText(dir / "model/image.gltf", k.dump());
  EXPECT_TRUE(declined(dir / "model/image.gltf", "images[0]", "leads outside"));
  // The command line says so too, in one line.
  const auto r = test::untangle("info '" + up.string() + "'");
  EXPECT_EQ(r.exitCode, 2);
  EXPECT_EQ(r.out, "");
}

TEST_F(BadInput, StringsQuotedFromTheFileAreCut) {
  const std::string huge(16384, 'x');
  // A 16 KB buffer URI (also crashed: std::filesystem threw "File name too long").
  const auto uri = editedGltf(dir, "long-uri.gltf", [&](json& j) { j["buffers"][0]["uri"] = "data;" + huge; });
  const auto a = io::load(uri);
  ASSERT_FALSE(a.ok());
  EXPECT_LT(a.error().message.size(), uri.string().size() + 200) << a.error().message;
  EXPECT_NE(a.error().message.find("xxx…'"), std::string::npos) << a.error().message;
  // The same in a GLB, where tinygltf reports it.
  const auto missing = editedGltf(dir, "missing-long.gltf", [&](json& j) { j["buffers"][0]["uri"] = huge.substr(0, 200) + ".bin"; });
  const auto b = io::load(missing);
  ASSERT_FALSE(b.ok());
  EXPECT_LT(b.error().message.size(), missing.string().size() + 200) << b.error().message;
  // tinygltf's own messages quote the whole data URI: every long word is cut.
  const auto length = editedGltf(dir, "byte-length.gltf", [&](json& j) { j["buffers"][0]["byteLength"] = j["buffers"][0]["byteLength"].get<size_t>() + 1; });
  const auto f = io::load(length);
  ASSERT_FALSE(f.ok());
  EXPECT_LT(f.error().message.size(), length.string().size() + 200) << f.error().message;
  EXPECT_NE(f.error().message.find("glTF: "), std::string::npos) << f.error().message;
  // An interpolation name with a line break: cut and kept on one line.
  const auto interpolation = mutate("rigid.glb", "interpolation.glb", [&](json& j, std::vector<uint8_t>&) {
    j["animations"][0]["samplers"][0]["interpolation"] = "LINEAR\n" + huge;
  });
  const auto c = io::load(interpolation);
  ASSERT_FALSE(c.ok());
  EXPECT_EQ(c.error().message.find('\n'), std::string::npos);
  EXPECT_LT(c.error().message.size(), interpolation.string().size() + 200) << c.error().message;
  EXPECT_NE(c.error().message.find("'LINEAR\\nxxx"), std::string::npos) << c.error().message;
  // Animation names listed as choices.
  const auto named = mutate("rigid.glb", "named.glb", [&](json& j, std::vector<uint8_t>&) { j["animations"][0]["name"] = huge; });
  auto d = io::load(named);
  ASSERT_TRUE(d.ok()) << d.error().message;
  const auto none = d->findAnimation(huge + "y");
  ASSERT_FALSE(none.ok());
  EXPECT_LT(none.error().message.size(), named.string().size() + 300) << none.error().message;
  // UTF-8 is cut between characters, never inside one.
  std::string accents;
  for (int i = 0; i < 100; ++i) accents += "é";
  const auto e = d->findAnimation(accents);
  ASSERT_FALSE(e.ok());
  const std::string& m = e.error().message;
  const size_t at = m.find("'é");
  ASSERT_NE(at, std::string::npos);
  const size_t end = m.find("…'", at);
  ASSERT_NE(end, std::string::npos) << m;
  EXPECT_EQ((end - at - 1) % 2, 0u) << m;  // whole two-byte characters
}

TEST_F(BadInput, ParserWarningsReachTheAssetOnceEachNamingTheFile) {
  const auto image = editedGltf(dir, "image.gltf", [](json& j) {
    j["images"] = json::array({{{"uri", "missing.png"}}, {{"uri", "missing.png"}}});
  });
  auto asset = io::load(image);
  ASSERT_TRUE(asset.ok()) << asset.error().message;
  std::vector<std::string> parser;
  for (const std::string& w : asset->warnings) {
    EXPECT_EQ(w.rfind(image.string() + ": ", 0), 0u) << w;
    EXPECT_EQ(w.find('\n'), std::string::npos) << w;
    if (w.rfind(image.string() + ": glTF parser: ", 0) == 0) parser.push_back(w);
  }
  ASSERT_FALSE(parser.empty());  // tinygltf's "File not found" was dropped before
  EXPECT_NE(parser[0].find("missing.png"), std::string::npos) << parser[0];
  std::sort(parser.begin(), parser.end());
  EXPECT_EQ(std::adjacent_find(parser.begin(), parser.end()), parser.end());
  const auto r = test::untangle("info '" + image.string() + "'");
  EXPECT_EQ(r.exitCode, 0);
  EXPECT_NE(r.err.find("warning: " + image.string() + ": glTF parser: "), std::string::npos) << r.err;
}

TEST_F(BadInput, TenThousandNodesLoadInLinearTime) {
  // Joint limits were read by copying the nodes array once per node, and cycles were looked for
  // by walking up from every node: this file took 50 s to load before, 0.12 s after (Release,
  // measured once by hand). 5,000 more root nodes and a chain 5,000 deep.
  const auto many = editedGltf(dir, "many.gltf", [](json& j) {
    json& nodes = j["nodes"];
    const size_t first = nodes.size();
    for (size_t i = 0; i < 10000; ++i) {
      json node = {{"name", "extra" + std::to_string(i)}, {"translation", {0.0, 0.001, 0.0}}};
      node["extras"] = {{"untangle", {{"joint", "free"}}}};
      nodes.push_back(node);
    }
    for (size_t i = 0; i < 5000; ++i) j["scenes"][0]["nodes"].push_back(first + i);
    for (size_t i = 5000; i + 1 < 10000; ++i) nodes[first + i]["children"] = json::array({first + i + 1});
    j["scenes"][0]["nodes"].push_back(first + 5000);
  });
  auto asset = io::load(many);
  ASSERT_TRUE(asset.ok()) << asset.error().message;
  EXPECT_EQ(asset->character.skeleton.nodeCount(), 19 + 10000);
}

TEST_F(BadInput, AccessorsReadOverAndOverAreBounded) {
  // 0.5 MB: every mesh of the humanoid in one, used by enough nodes to read 2^25 values. Before,
  // every instance was read: 20,000 such nodes took 12 GB.
  ASSERT_TRUE(io::write(makeHumanoid(34), {}, dir / "fine.gltf").ok());
  json j = json::parse(test::readText(dir / "fine.gltf"));
  json primitives = json::array();
  size_t values = 0;
  for (const auto& mesh : j["meshes"])
    for (const auto& p : mesh["primitives"]) {
      primitives.push_back(p);
      values += 3 * j["accessors"][p["attributes"]["POSITION"].get<size_t>()]["count"].get<size_t>() +
                j["accessors"][p["indices"].get<size_t>()]["count"].get<size_t>();
    }
  j["meshes"][0]["primitives"] = primitives;
  const size_t first = j["nodes"].size();
  for (size_t i = 0; i <= (size_t{1} << 25) / values; ++i) {
    j["nodes"].push_back({{"mesh", 0}});
    j["scenes"][0]["nodes"].push_back(first + i);
  }
  const fs::path file = dir / "instances.gltf";
  test::writeText(file, j.dump());
  EXPECT_TRUE(declined(file, "accessors[", "more than 33554432 values read or made from the file's accessors in all"));
  // Morph targets hold a delta per vertex even when they name no accessor: 300,000 empty ones on
  // a mesh of 546 vertices (1.7 MB) took 30 s and 2 GB.
  json k = json::parse(test::readText(dir / "fine.gltf"));
  json& primitive = k["meshes"][0]["primitives"][0];
  const size_t vertices = k["accessors"][primitive["attributes"]["POSITION"].get<size_t>()]["count"];
  primitive["targets"] = json::array();
  for (size_t i = 0; i <= (size_t{1} << 25) / (3 * vertices); ++i) primitive["targets"].push_back(json::object());
  test::writeText(dir / "empty-targets.gltf", k.dump());
  EXPECT_TRUE(declined(dir / "empty-targets.gltf", "meshes[0].primitives[0]", "morph targets: more than 33554432 values"));
}

// 5,000 nodes each showing one small mesh are 5,000 limbs: 12.5M limb pairs, and before this
// bound `untangle info` ran on for minutes building their table.
TEST_F(BadInput, TooManyLimbsAreDeclinedBeforeThePairTableIsBuilt) {
  const fs::path file = editedGltf(dir, "many-limbs.gltf", [](json& j) {
    const size_t first = j["nodes"].size();
    for (size_t i = 0; i < 5000; ++i) {
      j["nodes"].push_back({{"mesh", 0}});
      j["scenes"][0]["nodes"].push_back(first + i);
    }
  });
  EXPECT_TRUE(declined(file, "nodes", "more than the 1024 one character may have"));
}

// A name with ESC, newline or NUL printed raw could steer the terminal or break a line of output.
TEST_F(BadInput, ControlCharactersInNamesAreShownAsQuestionMarks) {
  const fs::path file = editedGltf(dir, "names.gltf", [](json& j) {
    j["nodes"][0]["name"] = std::string("a\x1b[31mred\nb", 12);
    if (j.contains("animations")) j["animations"][0]["name"] = "clip\r";
  });
  auto asset = io::load(file);
  ASSERT_TRUE(asset.ok()) << asset.error().message;
  for (int n = 0; n < asset->character.skeleton.nodeCount(); ++n)
    for (char c : asset->character.skeleton.node(n).name) EXPECT_GE(static_cast<unsigned char>(c), 0x20);
  for (const Clip& clip : asset->animations)
    for (char c : clip.name) EXPECT_GE(static_cast<unsigned char>(c), 0x20);
  ASSERT_FALSE(asset->warnings.empty());
  EXPECT_NE(asset->warnings.front().find("control characters"), std::string::npos) << asset->warnings.front();
  const test::RunResult r = test::untangle("info '" + file.string() + "'");
  EXPECT_EQ(r.out.find('\x1b'), std::string::npos);
}

TEST_F(BadInput, FilesNamedOverAndOverAreNotReadOverAndOver) {
  // Images: never decoded nor needed, so not read (one 16 MB image named 1,000 times was 16 GB
  // read by tinygltf, 2.2 s here; now 0.14 s in all). A missing one is still a warning.
  test::writeBytes(dir / "large.png", std::vector<uint8_t>(16 << 20, 0));
  const auto images = editedGltf(dir, "images.gltf", [](json& j) {
    j["images"] = json::array();
    for (int i = 0; i < 1000; ++i) j["images"].push_back({{"uri", "large.png"}});
    j["images"].push_back({{"uri", "absent.png"}});
  });
  auto asset = io::load(images);
  ASSERT_TRUE(asset.ok()) << asset.error().message;
  EXPECT_TRUE(std::any_of(asset->warnings.begin(), asset->warnings.end(),
                          [](const std::string& w) { return w.find("absent.png") != std::string::npos; }));
  // Buffers are read whole, so their declared lengths are bounded in all (2 GiB) before any is.
  const auto buffers = editedGltf(dir, "buffers.gltf", [](json& j) {
    for (int i = 0; i < 3; ++i) j["buffers"].push_back({{"uri", "large.png"}, {"byteLength", 1u << 30}});
  });
  EXPECT_TRUE(declined(buffers, "buffers", "byteLengths add up to more than 2147483648 bytes"));
}

TEST_F(BadInput, WhatTheSpecificationForbidsIsDeclined) {
  std::vector<Broken> cases;
  const auto gltf = [&](const std::string& name, const std::string& object, const std::string& fault, const std::function<void(json&)>& edit) {
    editedGltf(dir, name, edit);
    cases.push_back({name, object, fault});
  };
  const auto glb = [&](const std::string& base, const std::string& name, const std::string& object, const std::string& fault,
                       const std::function<void(json&, std::vector<uint8_t>&)>& edit) {
    mutate(base, name, edit);
    cases.push_back({name, object, fault});
  };
  int position = -1, input = -1, output = -1;
  mutate("rigid.glb", "probe.glb", [&](json& j, std::vector<uint8_t>&) {
    position = j["meshes"][0]["primitives"][0]["attributes"]["POSITION"];
    input = j["animations"][0]["samplers"][0]["input"];
    output = j["animations"][0]["samplers"][0]["output"];
  });
  const auto accessor = [](int i) { return "accessors[" + std::to_string(i) + "]"; };
  gltf("version3.gltf", "asset.version", "'3.0' is not supported", [](json& j) { j["asset"]["version"] = "3.0"; });
  // glTF 2.0 section 3.2: no BOM, unique keys (nlohmann and tinygltf could each keep another copy).
  test::writeText(dir / "bom.gltf", "\xEF\xBB\xBF" + test::readText(dir / "rigid.gltf"));
  cases.push_back({"bom.gltf", "JSON", "byte order mark"});
  {
    std::string text = test::readText(dir / "rigid.gltf");
    text.insert(text.rfind('}'), ", \"nodes\": []");
    test::writeText(dir / "duplicate-key.gltf", text);
    cases.push_back({"duplicate-key.gltf", "JSON", "key 'nodes' appears twice"});
  }
  gltf("no-asset.gltf", "asset", "missing", [](json& j) { j.erase("asset"); });
  gltf("min-version.gltf", "asset.minVersion", "2.1", [](json& j) { j["asset"]["version"] = "2.1"; j["asset"]["minVersion"] = "2.1"; });
  glb("rigid.glb", "quantized.glb", accessor(position), "KHR_mesh_quantization is not in extensionsUsed", [&](json& j, std::vector<uint8_t>&) {
    j["accessors"][static_cast<size_t>(position)]["componentType"] = 5122;  // SHORT, the bytes read as shorts
    j["accessors"][static_cast<size_t>(position)]["count"] = 3;
  });
  glb("rigid.glb", "negative-time.glb", accessor(input), "negative", [&](json& j, std::vector<uint8_t>& bin) { poke(bin, offsetOf(j, input), -1.0f); });
  glb("rigid.glb", "zero-quaternion.glb", accessor(output), "rotation key 1", [&](json& j, std::vector<uint8_t>& bin) {
    for (int c = 0; c < 4; ++c) poke(bin, offsetOf(j, output) + 16 + 4 * static_cast<size_t>(c), 0.0f);
  });
  glb("rigid.glb", "integer-rotation.glb", accessor(output), "must be normalized", [&](json& j, std::vector<uint8_t>&) {
    j["accessors"][static_cast<size_t>(output)]["componentType"] = 5121;  // UNSIGNED_BYTE, not normalized
  });
  glb("rigid.glb", "two-channels.glb", "animations[0].channels[1]", "like channels[0]", [&](json& j, std::vector<uint8_t>&) {
    j["animations"][0]["channels"].push_back(j["animations"][0]["channels"][0]);
  });
  glb("skinned.glb", "joint-twice.glb", "skins[0]", "listed twice", [&](json& j, std::vector<uint8_t>&) {
    j["skins"][0]["joints"][3] = j["skins"][0]["joints"][2];
  });
  glb("skinned.glb", "skin-root.glb", "skins[0]", "skeleton 999 does not exist", [&](json& j, std::vector<uint8_t>&) { j["skins"][0]["skeleton"] = 999; });
  glb("skinned.glb", "projective-ibm.glb", "skins[0]", "matrix 2 is not affine", [&](json& j, std::vector<uint8_t>& bin) {
    const int ibm = j["skins"][0]["inverseBindMatrices"];
    poke(bin, offsetOf(j, ibm) + 2 * 64 + 3 * 4, 0.5f);  // matrix 2, column 0, row 3
  });
  gltf("scene-node.gltf", "scenes[0]", "node 99 does not exist", [](json& j) { j["scenes"][0]["nodes"].push_back(99); });
  gltf("scene-child.gltf", "scenes[0]", "nodes[5] is not a root node", [](json& j) { j["scenes"][0]["nodes"].push_back(5); });
  gltf("default-scene.gltf", "scene", "7 is not one of the 1 scenes", [](json& j) { j["scene"] = 7; });
  // Integers tinygltf would cast: 2^32 was index 0, -2 "none", 1e300 anything.
  gltf("negative-mesh.gltf", "nodes[1].mesh", "-5 is not a whole number from 0 to 2147483647", [](json& j) { j["nodes"][1]["mesh"] = -5; });
  gltf("wrapped-view.gltf", "accessors[0].bufferView", "4294967296 is not a whole number", [](json& j) { j["accessors"][0]["bufferView"] = 4294967296u; });
  gltf("float-offset.gltf", "accessors[0].byteOffset", "is not a whole number from 0 to 2^53", [](json& j) { j["accessors"][0]["byteOffset"] = 1e300; });
  gltf("float-mesh.gltf", "nodes[1].mesh", "without a fraction", [](json& j) { j["nodes"][1]["mesh"] = 1.0; });  // tinygltf: no mesh
  gltf("huge-child.gltf", "nodes[1].children[0]", "8589934592 is not a whole number", [](json& j) { j["nodes"][1]["children"] = {8589934592u}; });
  gltf("attribute.gltf", "meshes[0].primitives[0].attributes.POSITION", "2147483648 is not", [](json& j) {
    j["meshes"][0]["primitives"][0]["attributes"]["POSITION"] = 2147483648u;
  });
  gltf("mesh-out-of-range.gltf", "nodes[1]", "mesh 99 does not exist", [](json& j) { j["nodes"][1]["mesh"] = 99; });
  gltf("camera.gltf", "nodes[1]", "camera 0 does not exist", [](json& j) { j["nodes"][1]["camera"] = 0; });
  gltf("translation2.gltf", "nodes[1]", "translation must be 3 numbers", [](json& j) { j["nodes"][1]["translation"] = {1.0, 2.0}; });
  gltf("rotation3.gltf", "nodes[1]", "rotation must be 4 numbers", [](json& j) { j["nodes"][1]["rotation"] = {0.0, 0.0, 1.0}; });
  gltf("scale-strings.gltf", "nodes[1]", "scale must be 3 numbers", [](json& j) { j["nodes"][1]["scale"] = {"a", "b", "c"}; });
  gltf("matrix-and-trs.gltf", "nodes[1]", "both a matrix and", [](json& j) {
    j["nodes"][1]["matrix"] = {1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1};
  });
  glb("rigid.glb", "animated-matrix.glb", "animations[0].channels[0]", "has a matrix", [&](json& j, std::vector<uint8_t>&) {
    const int node = j["animations"][0]["channels"][0]["target"]["node"];
    j["nodes"][static_cast<size_t>(node)].erase("translation");
    j["nodes"][static_cast<size_t>(node)].erase("rotation");
    j["nodes"][static_cast<size_t>(node)]["matrix"] = {1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1};
  });
  // Magnitudes that overflow float once posed (Embree asserted: exit 134).
  glb("rigid.glb", "huge-position.glb", accessor(position), "above the limit 1e+09 for POSITION", [&](json& j, std::vector<uint8_t>& bin) {
    poke(bin, offsetOf(j, position) + 4, 3e38f);
  });
  // A buffer of byteLength 0 beside a BIN chunk: tinygltf threw from inside (exit 134).
  glb("rigid.glb", "empty-buffer.glb", "buffers[0]", "byteLength is 0 (glTF requires at least 1)",
      [&](json& j, std::vector<uint8_t>&) { j["buffers"][0]["byteLength"] = 0; });
  glb("rigid.glb", "huge-scale.glb", accessor(output), "above the limit 1e+06 for scale output", [&](json& j, std::vector<uint8_t>& bin) {
    j["animations"][0]["channels"][0]["target"]["path"] = "scale";
    j["accessors"][static_cast<size_t>(output)]["type"] = "VEC3";
    poke(bin, offsetOf(j, output), 1e30f);
  });
  gltf("huge-translation.gltf", "nodes[2]", "translation of magnitude 1e+10 is above the limit 1e+09", [](json& j) {
    j["nodes"][2]["translation"] = {0.0, 1e10, 0.0};
  });
  gltf("huge-node-scale.gltf", "nodes[2]", "scale of magnitude 1e+30", [](json& j) { j["nodes"][2]["scale"] = {1e30, 1.0, 1.0}; });
  gltf("scale-chain.gltf", "nodes[", "world transform at rest", [](json& j) {
    for (int n : {0, 1, 2}) j["nodes"][static_cast<size_t>(n)]["scale"] = {1000.0, 1000.0, 1000.0};
  });

  for (const Broken& c : cases) {
    SCOPED_TRACE(c.name);
    EXPECT_TRUE(declined(dir / c.name, c.object, c.fault));
  }
  // The command line: exit 2 and the message (no crash).
  for (const char* name : {"huge-position.glb", "huge-scale.glb", "empty-buffer.glb"}) {
    const auto r = test::untangle("check '" + (dir / name).string() + "'");
    EXPECT_EQ(r.exitCode, 2) << name << ": " << r.err;
  }
}

TEST_F(BadInput, WhatIsMerelyOddIsWarnedAbout) {
  int output = -1;
  const auto file = mutate("rigid.glb", "long-quaternion.glb", [&](json& j, std::vector<uint8_t>& bin) {
    output = j["animations"][0]["samplers"][0]["output"];
    for (int c = 0; c < 4; ++c) poke(bin, offsetOf(j, output) + 16 + 4 * static_cast<size_t>(c), 1.0f);  // length 2
    j["asset"]["version"] = "2.1";
  });
  auto asset = io::load(file);
  ASSERT_TRUE(asset.ok()) << asset.error().message;
  const auto has = [&](const std::string& text) {
    return std::any_of(asset->warnings.begin(), asset->warnings.end(), [&](const std::string& w) {
      return w.rfind(file.string() + ": ", 0) == 0 && w.find(text) != std::string::npos;
    });
  };
  EXPECT_TRUE(has("accessors[" + std::to_string(output) + "]: 1 of 3 rotation keys are not unit quaternions (length 1..2)"));
  EXPECT_TRUE(has("asset.version: '2.1' is newer than 2.0"));
  // The keys stay as stored (save writes them back as they were); sampling normalizes them.
  const Track& track = asset->animations[0].tracks[0];
  EXPECT_EQ(track.value(1)[0], 1.0);
}

// TRIANGLE_STRIP and TRIANGLE_FAN primitives are surfaces too (glTF 2.0 §3.7.2.1): their triangles
// are read, not skipped. The first mesh's first primitive keeps 4 indices as a strip (a quad of
// the forearm's side: 2 triangles, the second wound back) or 5 as a fan (a cap: 3 triangles);
// points and lines are warned about and skipped.
TEST_F(BadInput, StripsAndFansAreReadAsTriangles) {
  const std::vector<uint32_t> strip = {1, 7, 2, 8}, fan = {0, 1, 2, 3, 4};
  for (const int mode : {5, 6, 0}) {
    const std::vector<uint32_t>& given = mode == 6 ? fan : strip;
    const auto file = mutate("rigid.glb", "mode" + std::to_string(mode) + ".glb", [&](json& j, std::vector<uint8_t>& bin) {
      json& primitive = j["meshes"][0]["primitives"][0];
      primitive["mode"] = mode;
      const int indices = primitive["indices"];
      json& accessor = j["accessors"][static_cast<size_t>(indices)];
      accessor["count"] = given.size();
      accessor.erase("min");
      accessor.erase("max");
      const size_t at = offsetOf(j, indices);
      for (size_t k = 0; k < given.size(); ++k) {
        if (accessor["componentType"] == 5123) poke(bin, at + 2 * k, static_cast<uint16_t>(given[k]));
        else poke(bin, at + 4 * k, given[k]);
      }
    });
    auto asset = io::load(file);
    ASSERT_TRUE(asset.ok()) << asset.error().message;
    const std::vector<uint32_t> expected = mode == 5   ? std::vector<uint32_t>{1, 7, 2, 2, 7, 8}
                                           : mode == 6 ? std::vector<uint32_t>{0, 1, 2, 0, 2, 3, 0, 3, 4}
                                                       : std::vector<uint32_t>{};
    EXPECT_EQ(asset->character.meshes[0].mesh.indices, expected) << "mode " << mode;
    const bool warned = std::any_of(asset->warnings.begin(), asset->warnings.end(),
                                    [](const std::string& w) { return w.find("has no triangles; skipped") != std::string::npos; });
    EXPECT_EQ(warned, mode == 0) << "mode " << mode;
  }
  const auto seven = mutate("rigid.glb", "mode7.glb", [&](json& j, std::vector<uint8_t>&) { j["meshes"][0]["primitives"][0]["mode"] = 7; });
  EXPECT_TRUE(declined(seven, "meshes[0].primitives[0]", "mode 7 is not a glTF mode (0 to 6)"));
}

// A --limits file names a joint as reports do (Character::jointNames), or as name#index with the
// node's index in the file, or by a plain name (the first node of it when no report uses it). A
// key two nodes answer to, a key of neither kind, and two keys for one joint are declined.
TEST_F(BadInput, LimitsNameAJointAsReportsDo) {
  const auto limitsOf = [&](const std::string& gltf, const std::string& text) {
    auto asset = io::load(dir / gltf);
    EXPECT_TRUE(asset.ok()) << asset.error().message;
    test::writeText(dir / "limits.json", text);
    const auto applied = io::applyLimitsFile(dir / "limits.json", asset->character);
    return std::pair{applied.ok() ? std::string() : applied.error().message, asset->character.limits};
  };
  // Two limbs of one name: both are reported with their index; the plain name is the first.
  editedGltf(dir, "twins.gltf", [](json& j) { j["nodes"][5]["name"] = j["nodes"][9]["name"]; });
  {
    auto [error, limits] = limitsOf("twins.gltf", R"({"left_forearm#9": "fixed"})");
    EXPECT_EQ(error, "");
    EXPECT_EQ(limits[9].dofCount(), 0);
    EXPECT_NE(limits[5].dofCount(), 0);
    std::tie(error, limits) = limitsOf("twins.gltf", R"({"left_forearm": "fixed"})");
    EXPECT_EQ(limits[5].dofCount(), 0);
  }
  // A node without triangles named like a limb (nodes[3], the shoulder, its mesh taken away):
  // reports call the limb right_upper_arm and the shoulder right_upper_arm#3, and so does --limits.
  editedGltf(dir, "shoulder.gltf", [](json& j) {
    j["nodes"][3]["name"] = j["nodes"][4]["name"];
    j["nodes"][3].erase("mesh");
  });
  {
    auto [error, limits] = limitsOf("shoulder.gltf", R"({"right_upper_arm": "fixed", "right_upper_arm#3": "free"})");
    EXPECT_EQ(error, "");
    EXPECT_EQ(limits[4].dofCount(), 0) << "the limb the report calls right_upper_arm";
    std::tie(error, limits) = limitsOf("shoulder.gltf", R"({"right_upper_arm#4": "fixed"})");
    EXPECT_EQ(error, "");
    EXPECT_EQ(limits[4].dofCount(), 0);
    std::tie(error, limits) = limitsOf("shoulder.gltf", R"({"right_upper_arm": "fixed", "right_upper_arm#4": "free"})");
    EXPECT_NE(error.find("'right_upper_arm' and 'right_upper_arm#4' name the same joint"), std::string::npos) << error;
    std::tie(error, limits) = limitsOf("shoulder.gltf", R"({"right_upper_arm#99": "fixed"})");
    EXPECT_NE(error.find("'right_upper_arm#99': no joint of that name"), std::string::npos) << error;
  }
  // A node literally named like another's name#index: that key names two joints.
  editedGltf(dir, "literal.gltf", [](json& j) { j["nodes"][6]["name"] = j["nodes"][5]["name"].get<std::string>() + "#5"; });
  {
    const std::string key = "right_forearm#5";
    auto [error, limits] = limitsOf("literal.gltf", "{\"" + key + "\": \"fixed\"}");
    EXPECT_NE(error.find("'" + key + "': names two joints"), std::string::npos) << error;
  }
}

TEST_F(BadInput, LimitAxesUseTheOneToleranceOfJointLimits) {
  Character character = makeHumanoid(6);
  const auto limits = [&](const std::string& name, const std::string& text) {
    test::writeText(dir / name, text);
    return io::applyLimitsFile(dir / name, character);
  };
  // Slightly off (within kAxisTolerance): accepted and made exactly orthonormal, so that
  // JointLimits' own checks (the same tolerance) hold; before, 5e-7 passed io's 1e-6 and failed
  // core's 1e-9.
  ASSERT_TRUE(limits("near.json", R"({"right_forearm": [{"axis": [1, 0, 0], "min": 0, "max": 90},
                                                         {"axis": [5e-7, 1, 0], "min": -10, "max": 10}]})").ok());
  const int forearm = character.skeleton.find("right_forearm");
  const auto axes = character.limits[static_cast<size_t>(forearm)].axes();
  ASSERT_EQ(axes.size(), 2u);
  EXPECT_LE(std::abs(glm::dot(axes[0].axis, axes[1].axis)), 1e-15);
  EXPECT_LE(std::abs(glm::length(axes[1].axis) - 1.0), 1e-15);
  // Beyond it: the file, the joint and the axis (pair) named.
  const auto notUnit = limits("long.json", R"({"right_forearm": [{"axis": [0, 0, 2], "min": 0, "max": 90}]})");
  ASSERT_FALSE(notUnit.ok());
  EXPECT_EQ(notUnit.error().message.rfind((dir / "long.json").string() + ": 'right_forearm': axis 0 has length 2, not 1 within 1e-06", 0), 0u)
      << notUnit.error().message;
  const auto skew = limits("skew.json", R"({"right_forearm": [{"axis": [1, 0, 0], "min": 0, "max": 90},
                                                             {"axis": [0, 1, 0], "min": 0, "max": 90},
                                                             {"axis": [0.001, 0, 0.9999995], "min": 0, "max": 90}]})");
  ASSERT_FALSE(skew.ok());
  EXPECT_NE(skew.error().message.find("'right_forearm': axes 0 and 2 are not orthogonal"), std::string::npos) << skew.error().message;
  const auto huge = limits("inf.json", R"({"right_forearm": [{"axis": [1e400, 0, 0], "min": 0, "max": 90}]})");
  ASSERT_FALSE(huge.ok());
  EXPECT_EQ(huge.error().message, (dir / "inf.json").string() + ": JSON: a number does not fit a double");
  const auto nan = limits("nan.json", R"({"right_forearm": [{"axis": [NaN, 0, 0], "min": 0, "max": 90}]})");
  ASSERT_FALSE(nan.ok());
  EXPECT_NE(nan.error().message.find(": JSON: not valid JSON at byte 30"), std::string::npos) << nan.error().message;
  const auto twice = limits("twice.json", R"({"right_forearm": "free", "right_forearm": "fixed"})");  // which one?
  ASSERT_FALSE(twice.ok());
  EXPECT_EQ(twice.error().message, (dir / "twice.json").string() + ": JSON: key 'right_forearm' appears twice in one object (keys must be unique)");
  // The same rules for limits stored in a node's extras.
  const auto extras = mutate("rigid.glb", "extras-limits.glb", [&](json& j, std::vector<uint8_t>&) {
    j["nodes"][5]["extras"]["untangle"]["joint"] = json::parse(R"([{"axis": [1, 0, 0], "min": 0, "max": 90},
                                                                   {"axis": [0.01, 0.99995, 0], "min": 0, "max": 90}])");
  });
  EXPECT_TRUE(declined(extras, "nodes[5].extras.untangle.joint", "axes 0 and 1 are not orthogonal"));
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
