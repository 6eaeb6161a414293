// io::save writes the same document back with only the animation changed; files it writes load
// again identically and pass the Khronos glTF-Validator.
#include <nlohmann/json.hpp>

#include "support.h"
#include "untangle/core/humanoid.h"
#include "untangle/io/gltf.h"

namespace untangle {
namespace {

namespace fs = std::filesystem;

// The project's own models, always there.
std::vector<fs::path> ownModels() {
  return {test::sourceDir() / "models/humanoid.glb", test::sourceDir() / "models/humanoid-skinned.glb",
          test::sourceDir() / "models/humanoid-scenarios.glb"};
}
// Other people's models in ../shared (the tests that use them skip, saying so, when it is absent;
// a listed file that is missing fails to load).
std::vector<fs::path> sharedModels() {
  std::vector<fs::path> files;
  for (const char* f : {"CesiumMan/CesiumMan.glb", "RiggedFigure/RiggedFigure.glb", "RobotExpressive/RobotExpressive.glb", "Fox/Fox.glb",
                        "RiggedSimple/RiggedSimple.glb", "SimpleSkin/SimpleSkin.gltf", "RecursiveSkeletons/RecursiveSkeletons.glb"})
    files.push_back(test::sharedDir() / "models" / f);
  return files;
}

// Every track of `a` and `b` samples to exactly the same values at every frame (30 fps, 2 substeps).
void expectSameSamples(const Clip& a, const Clip& b) {
  ASSERT_EQ(a.tracks.size(), b.tracks.size());
  for (const double t : sampleTimes(a.startTime(), a.endTime(), 30.0, 2)) {
    for (size_t i = 0; i < a.tracks.size(); ++i) {
      std::vector<double> va(static_cast<size_t>(a.tracks[i].components)), vb(va.size());
      sampleTrack(a.tracks[i], t, va);
      sampleTrack(b.tracks[i], t, vb);
      ASSERT_EQ(va, vb) << "track " << i << " at t = " << t;
    }
  }
}

// The validator finds no error in what we wrote. A file that had errors as published
// (RobotExpressive: 752 non-normalized skin weights) may keep exactly those, no more. Without
// the validator the test is reported as skipped, with the reason (the rest of it still runs).
void expectValid(const fs::path& file, const fs::path& input = {}) {
  UNTANGLE_REQUIRE_VALIDATOR();
  std::string report;
  const int errors = test::validatorErrors(file, &report);
  const int before = input.empty() ? 0 : test::validatorErrors(input);
  EXPECT_EQ(errors, before) << file << "\n" << report;
}

// Saving an unchanged clip keeps the document: every file of `files`.
void expectUnchangedRoundTrip(const std::vector<fs::path>& files) {
  test::TempDir dir;
  for (const fs::path& file : files) {
    SCOPED_TRACE(file.string());
    auto asset = io::load(file);
    ASSERT_TRUE(asset.ok()) << asset.error().message;
    const fs::path out = dir / ("same" + file.extension().string());
    const int animation = asset->animations.empty() ? -1 : 0;
    const Clip clip = animation < 0 ? Clip{} : asset->animations[0];
    ASSERT_TRUE(io::save(*asset, animation, clip, out).ok());
    // A .gltf written to another folder reaches its input's external buffers through "../": to
    // read it back is to ask for URIs outside its folder.
    auto again = io::load(out, {.allowOutsideUris = true});
    ASSERT_TRUE(again.ok()) << again.error().message;
    ASSERT_EQ(again->animations.size(), asset->animations.size());
    for (size_t a = 0; a < asset->animations.size(); ++a) expectSameSamples(asset->animations[a], again->animations[a]);
    EXPECT_EQ(again->character.triangleCount(), asset->character.triangleCount());
    if (file.extension() == ".glb") {
      // Nothing changed: the same JSON content and the same binary chunk.
      const auto before = test::splitGlb(test::readBytes(file)), after = test::splitGlb(test::readBytes(out));
      EXPECT_EQ(nlohmann::json::parse(before.json), nlohmann::json::parse(after.json));
      EXPECT_EQ(before.bin, after.bin);
    }
    expectValid(out, file);
  }
}

TEST(RoundTrip, UnchangedClipSamplesIdenticallyAndKeepsTheDocument) { expectUnchangedRoundTrip(ownModels()); }

TEST(RoundTrip, UnchangedClipSamplesIdenticallyAndKeepsTheDocumentOfSharedModels) {
  UNTANGLE_REQUIRE_SHARED();
  expectUnchangedRoundTrip(sharedModels());
}

// A key added to the last animation of each file of `files` (each must have an animation).
void expectAddedKeysRoundTrip(const std::vector<fs::path>& files) {
  test::TempDir dir;
  for (const fs::path& file : files) {
    SCOPED_TRACE(file.string());
    auto asset = io::load(file);
    ASSERT_TRUE(asset.ok()) << asset.error().message;
    ASSERT_FALSE(asset->animations.empty()) << "this test needs files with animations";
    const int animation = static_cast<int>(asset->animations.size()) - 1;  // the last: others must stay as they were
    Clip clip = asset->animations[static_cast<size_t>(animation)];
    // A new key halfway through the first rotation track's first segment.
    size_t r = 0;
    while (r < clip.tracks.size() && (clip.tracks[r].path != TrackPath::Rotation || clip.tracks[r].keyCount() < 2)) ++r;
    ASSERT_LT(r, clip.tracks.size());
    Track& track = clip.tracks[r];
    const double t = 0.5 * (track.times[0] + track.times[1]);
    const Quat q = glm::normalize(quatFromXyzw(0.1, 0.2, 0.3, 0.9));
    const std::vector<double> value = {q.x, q.y, q.z, q.w};
    insertKey(track, t, value);
    const fs::path out = dir / ("keyed" + file.extension().string());
    ASSERT_TRUE(io::save(*asset, animation, clip, out).ok());
    // A .gltf written here refers to its input's buffers where they are (URIs rebased), outside
    // its own folder: the loader follows them only when asked.
    auto again = io::load(out, {.allowOutsideUris = true});
    ASSERT_TRUE(again.ok()) << again.error().message;
    const Track& written = again->animations[static_cast<size_t>(animation)].tracks[r];
    ASSERT_EQ(written.keyCount(), track.keyCount());
    const Track& original = asset->animations[static_cast<size_t>(animation)].tracks[r];
    for (int k = 0, o = 0; k < written.keyCount(); ++k) {
      if (k == 1) continue;  // the new key
      EXPECT_EQ(written.times[static_cast<size_t>(k)], original.times[static_cast<size_t>(o)]);
      for (int c = 0; c < 4; ++c) EXPECT_EQ(written.value(k)[static_cast<size_t>(c)], original.value(o)[static_cast<size_t>(c)]);
      ++o;
    }
    EXPECT_EQ(written.times[1], static_cast<double>(static_cast<float>(t)));
    for (int c = 0; c < 4; ++c) EXPECT_NEAR(written.value(1)[static_cast<size_t>(c)], track.value(1)[static_cast<size_t>(c)], 1e-6);
    for (size_t a = 0; a + 1 < asset->animations.size(); ++a) expectSameSamples(asset->animations[a], again->animations[a]);
    expectValid(out, file);
  }
}

TEST(RoundTrip, AddedKeysAreWrittenAndTheAnimatorsKeysStayBitForBit) {
  expectAddedKeysRoundTrip({test::sourceDir() / "models/humanoid-scenarios.glb"});  // the own model with animations
}

TEST(RoundTrip, AddedKeysAreWrittenAndTheAnimatorsKeysStayBitForBitInSharedModels) {
  UNTANGLE_REQUIRE_SHARED();
  expectAddedKeysRoundTrip(sharedModels());  // all of them have animations
}

TEST(RoundTrip, NewTrackBecomesANewChannel) {
  test::TempDir dir;
  const Character humanoid = makeHumanoid(8);
  Clip clip;
  clip.name = "wave";
  Track t;
  t.node = humanoid.skeleton.find("right_forearm");
  t.times = {0.0, 1.0};
  const double h = static_cast<float>(std::sqrt(0.5));  // values a file can hold exactly
  t.values = {0, 0, 0, 1, 0, h, 0, h};
  clip.tracks.push_back(t);
  const fs::path first = dir / "wave.gltf";
  ASSERT_TRUE(io::write(humanoid, std::span(&clip, 1), first).ok());
  auto asset = io::load(first);
  ASSERT_TRUE(asset.ok()) << asset.error().message;
  Track head = t;
  head.node = asset->character.skeleton.find("head");
  head.interpolation = Interpolation::Step;
  Clip more = asset->animations[0];
  more.tracks.push_back(head);
  const fs::path second = dir / "wave2.gltf";
  ASSERT_TRUE(io::save(*asset, 0, more, second).ok());
  auto again = io::load(second);
  ASSERT_TRUE(again.ok()) << again.error().message;
  ASSERT_EQ(again->animations[0].tracks.size(), 2u);
  EXPECT_EQ(again->animations[0].tracks[1].node, head.node);
  EXPECT_EQ(again->animations[0].tracks[1].interpolation, Interpolation::Step);
  expectSameSamples(more, again->animations[0]);
  // A .gltf stays a .gltf (JSON text), a .glb a .glb.
  EXPECT_EQ(test::readText(second).substr(0, 1), "{");
  expectValid(second);
}

TEST(RoundTrip, ExternalBuffersStillResolveFromAnotherFolder) {
  UNTANGLE_REQUIRE_SHARED();
  test::TempDir dir;
  auto asset = io::load(test::sharedDir() / "models/SimpleSkin/SimpleSkin.gltf");
  ASSERT_TRUE(asset.ok());
  Clip clip = asset->animations[0];
  Track& track = clip.tracks[0];
  const std::vector<double> value(track.value(0).begin(), track.value(0).end());
  insertKey(track, 0.5 * (track.times[0] + track.times[1]), value);
  const fs::path out = dir / "sub/SimpleSkin.gltf";
  fs::create_directories(out.parent_path());
  ASSERT_TRUE(io::save(*asset, 0, clip, out).ok());
  auto again = io::load(out, {.allowOutsideUris = true});  // its buffer stays in ../shared, outside its folder
  ASSERT_TRUE(again.ok()) << again.error().message;
  EXPECT_EQ(again->character.triangleCount(), asset->character.triangleCount());
  expectSameSamples(clip, again->animations[0]);
  expectValid(out);
}

// Several clips of one file changed in one save: each gets its keys, the others stay as they were.
TEST(RoundTrip, SeveralClipsInOneSave) {
  test::TempDir dir;
  auto asset = io::load(test::sourceDir() / "models" / "humanoid-scenarios.glb");
  ASSERT_TRUE(asset.ok()) << asset.error().message;
  ASSERT_GE(asset->animations.size(), 4u);
  std::vector<Clip> changed = {asset->animations[1], asset->animations[3]};
  for (Clip& clip : changed) {
    Track& track = clip.tracks[0];
    const std::vector<double> value(track.value(0).begin(), track.value(0).end());
    insertKey(track, 0.5 * (track.times[0] + track.times[1]), value);
  }
  const io::ClipChange changes[] = {{1, &changed[0]}, {3, &changed[1]}};
  auto file = io::saveFile(*asset, changes, dir / "out.glb");
  ASSERT_TRUE(file.ok()) << file.error().message;
  ASSERT_TRUE(io::writeFiles({&*file, 1}).ok());
  auto again = io::load(dir / "out.glb");
  ASSERT_TRUE(again.ok()) << again.error().message;
  ASSERT_EQ(again->animations.size(), asset->animations.size());
  for (size_t a = 0; a < asset->animations.size(); ++a) {
    SCOPED_TRACE(a);
    expectSameSamples(a == 1 ? changed[0] : a == 3 ? changed[1] : asset->animations[a], again->animations[a]);
  }
  EXPECT_EQ(again->animations[1].tracks[0].times.size(), asset->animations[1].tracks[0].times.size() + 1);
  expectValid(dir / "out.glb");
}

TEST(RoundTrip, TheInputIsNeverOverwrittenUnlessAsked) {
  test::TempDir dir;
  const fs::path copy = dir / "humanoid.glb";
  fs::copy_file(test::sourceDir() / "models/humanoid.glb", copy);
  auto asset = io::load(copy);
  ASSERT_TRUE(asset.ok());
  const auto bytes = test::readBytes(copy);
  const auto refused = io::save(*asset, -1, Clip{}, copy);
  ASSERT_FALSE(refused.ok());
  EXPECT_NE(refused.error().message.find("--in-place"), std::string::npos);
  EXPECT_EQ(test::readBytes(copy), bytes);
  EXPECT_TRUE(io::save(*asset, -1, Clip{}, copy, {.inPlace = true}).ok());
  EXPECT_TRUE(io::load(copy).ok());
  // No temporary file is left behind.
  EXPECT_EQ(std::distance(fs::directory_iterator(dir.path()), fs::directory_iterator()), 1);
}

TEST(RoundTrip, SameInputSameBytes) {
  test::TempDir dir;
  auto asset = io::load(test::sourceDir() / "models/humanoid-skinned.glb");
  ASSERT_TRUE(asset.ok());
  Clip clip;
  Track t;
  t.node = asset->character.skeleton.find("left_shin");
  t.times = {0.0, 0.5};
  t.values = {0, 0, 0, 1, 0.5, 0, 0, std::sqrt(0.75)};
  clip.tracks.push_back(t);
  ASSERT_TRUE(io::save(*asset, -1, clip, dir / "a.glb").ok());
  ASSERT_TRUE(io::save(*asset, -1, clip, dir / "b.glb").ok());
  EXPECT_EQ(test::readBytes(dir / "a.glb"), test::readBytes(dir / "b.glb"));
}

}  // namespace
}  // namespace untangle
