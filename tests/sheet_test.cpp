// Contact sheets: size and cells, colliding limbs red and free limbs not, labels drawn and
// readable, the figure filling the cell's height, the caller's policy, Embree failures reported.
#include <oneapi/tbb/task_arena.h>

#include "support.h"
#include "untangle/collision/backends.h"
#include "untangle/core/detect.h"
#include "untangle/core/humanoid.h"
#include "untangle/core/humanoid_scenarios.h"
#include "untangle/io/gltf.h"
#include "untangle/render/sheet.h"

namespace untangle {
namespace {

const HumanoidScenario& scenario(const std::string& name) {
  for (const HumanoidScenario& s : humanoidScenarios())
    if (s.name == name) return s;
  return humanoidScenarios().front();
}

const uint8_t* pixel(const Image& img, int x, int y) {
  return &img.rgb[3 * (static_cast<size_t>(y) * static_cast<size_t>(img.width) + static_cast<size_t>(x))];
}

bool isRed(const Image& img, int x, int y) {
  const uint8_t* p = pixel(img, x, y);
  return p[0] > 120 && p[1] < 80 && p[2] < 80;
}

// The figure is shaded with a (slightly blue) grey or red; ground, shadow, background, cell edges
// and the frame-number and key boxes are neutral grey (r = g = b).
bool isFigure(const Image& img, int x, int y) {
  const uint8_t* p = pixel(img, x, y);
  return p[0] != p[2];
}

struct Box {
  int x0 = 1 << 30, y0 = 1 << 30, x1 = -1, y1 = -1;  // inclusive; empty when x1 < x0
  int width() const { return x1 < x0 ? 0 : x1 - x0 + 1; }
  int height() const { return y1 < y0 ? 0 : y1 - y0 + 1; }
};

// The box of the pixels of `cell` (in its top `rows` rows; all when 0) for which pred(x, y) holds.
template <class Pred>
Box boxOf(const SheetLayout& layout, int cell, Pred pred, int rows = 0) {
  Box b;
  const int x0 = (cell % layout.columns) * layout.cellWidth, y0 = (cell / layout.columns) * layout.cellHeight;
  for (int y = y0; y < y0 + (rows > 0 ? rows : layout.cellHeight); ++y)
    for (int x = x0; x < x0 + layout.cellWidth; ++x)
      if (pred(x, y)) b.x0 = std::min(b.x0, x - x0), b.y0 = std::min(b.y0, y - y0), b.x1 = std::max(b.x1, x - x0), b.y1 = std::max(b.y1, y - y0);
  return b;
}

// A clip that holds the rest pose (for glTF characters from Mixamo-style rigs, the T-pose) for 1 s.
Clip restClip(const Character& c) {
  Track t;
  t.node = 0;
  while (t.node + 1 < c.skeleton.nodeCount() && c.skeleton.node(t.node).matrix) ++t.node;
  const Quat q = c.skeleton.node(t.node).rest.rotation;
  t.times = {0.0, 1.0};
  t.values = {q.x, q.y, q.z, q.w, q.x, q.y, q.z, q.w};
  Clip clip;
  clip.tracks.push_back(t);
  return clip;
}

TEST(Sheet, CellsLabelsAndRedLimbs) {
  const Character h = makeHumanoid(16);
  const HumanoidScenario& s = scenario("arm-behind-back");
  const Clip clip = scenarioClip(h, s);
  const auto setup = CollisionSetup::create(h, {});
  auto mesh = makeMeshBackend(setup);
  SheetOptions options;
  options.fps = s.fps;
  const std::vector<SheetRow> rows = {{&clip, {0.0, 0.9}, {}}};
  SheetLayout layout;
  const Image img = renderSheet(*setup, *mesh, rows, options, &layout);
  ASSERT_TRUE(img.ok()) << img.error;
  ASSERT_EQ(layout.times.size(), 10u);  // frames 0..9 at 10 fps
  EXPECT_EQ(sheetLayout(clip, options).times, layout.times);
  EXPECT_EQ(sheetLayout(clip, options).columns, 10);
  EXPECT_EQ(img.width, 1600);
  EXPECT_EQ(layout.columns, 10);  // arms by the sides: narrow enough for all 10 in a strip
  EXPECT_EQ(img.height, layout.strips * layout.cellHeight);
  EXPECT_GE(layout.cellHeight, layout.cellWidth * 3 / 4);
  EXPECT_LE(layout.cellHeight, layout.cellWidth * 12 / 5);
  // Frames 3 to 6 collide (forearm through the trunk): red pixels there, none in frame 0.
  auto redIn = [&](int cell) {
    int red = 0;
    const int x0 = (cell % layout.columns) * layout.cellWidth, y0 = (cell / layout.columns) * layout.cellHeight;
    for (int y = y0; y < y0 + layout.cellHeight; ++y)
      for (int x = x0; x < x0 + layout.cellWidth; ++x) red += isRed(img, x, y);
    return red;
  };
  EXPECT_EQ(redIn(0), 0);
  EXPECT_GT(redIn(4), 20);
  // Labels: dark pixels in each cell's top-left corner (the frame number, and K on keys).
  for (int cell = 0; cell < static_cast<int>(layout.times.size()); ++cell) {
    int dark = 0;
    const int x0 = (cell % layout.columns) * layout.cellWidth, y0 = (cell / layout.columns) * layout.cellHeight;
    for (int y = y0; y < y0 + 30; ++y)
      for (int x = x0; x < x0 + 50; ++x) dark += pixel(img, x, y)[0] < 60;
    EXPECT_GT(dark, 20) << "cell " << cell;
  }
  // Readable at 1,600 px: a 5 × 7 font at 2× or more. Keys are white on a black box, at least
  // 7 font pixels (14 px) tall and as wide as "0 K"; a plain frame's number is dark on white.
  EXPECT_GE(layout.labelScale, 2);
  const auto dark = [&](int x, int y) { const uint8_t* p = pixel(img, x, y); return p[0] < 60 && p[0] == p[1] && p[1] == p[2]; };
  const int band = layout.cellHeight / 5;  // the label band above the figure is within it
  const Box keyBox = boxOf(layout, 0, dark, band);
  EXPECT_GE(keyBox.height(), 7 * layout.labelScale + 2);
  EXPECT_GE(keyBox.width(), (3 * 6 - 1) * layout.labelScale);
  EXPECT_LT(keyBox.y1, band - 1);
  for (int cell = 0; cell < static_cast<int>(layout.times.size()); ++cell)
    EXPECT_EQ(boxOf(layout, cell, [&](int x, int y) { return isFigure(img, x, y); }, keyBox.y1 + 1).height(), 0)
        << "cell " << cell << ": the figure stays below the labels";
  int white = 0;
  for (int y = keyBox.y0; y <= keyBox.y1; ++y)
    for (int x = keyBox.x0; x <= keyBox.x1; ++x) white += pixel(img, x, y)[0] > 240;
  EXPECT_GE(white, 2 * 7 * layout.labelScale * layout.labelScale) << "the white text on the key's box";
  const Box plainBox = boxOf(layout, 1, dark, band);  // "1": ink only
  EXPECT_GE(plainBox.height(), 7 * layout.labelScale);
}

// Every cell of a sheet of `c`'s rest pose: the figure spans most of the cell's height and width,
// uncropped, at least 100 px tall at the default width of 1,600 px.
void expectTheFigureFillsTheCells(const Character& c, const std::string& view) {
  const Clip clip = restClip(c);
  const auto setup = CollisionSetup::create(c, {});
  auto mesh = makeMeshBackend(setup);
  SheetOptions options;
  options.fps = 10;
  options.view = view;
  const std::vector<SheetRow> rows = {{&clip, {0.0, 1.0}, {}}};
  SheetLayout layout;
  const Image img = renderSheet(*setup, *mesh, rows, options, &layout);
  ASSERT_TRUE(img.ok()) << img.error;
  ASSERT_EQ(layout.times.size(), 11u);
  for (int cell : {0, 5, 10}) {
    const Box figure = boxOf(layout, cell, [&](int x, int y) { return isFigure(img, x, y); });
    const std::string where = view + " view, cell " + std::to_string(cell) + " of " + std::to_string(layout.cellWidth) + " x " +
                              std::to_string(layout.cellHeight) + ": figure " + std::to_string(figure.width()) + " x " +
                              std::to_string(figure.height());
    EXPECT_GE(figure.height(), layout.cellHeight * 7 / 10) << where;
    EXPECT_GE(figure.width(), layout.cellWidth * 8 / 10) << where;
    EXPECT_GT(figure.x0, 0) << where << ": not cropped";
    EXPECT_LT(figure.x1, layout.cellWidth - 1) << where << ": not cropped";
    EXPECT_LT(figure.y1, layout.cellHeight - 1) << where << ": not cropped";
    EXPECT_GE(figure.height(), 100) << where;
  }
}

TEST(Sheet, ATPosedFigureFillsTheCellHeight) {
  // The built-in humanoid's rest pose is a T-pose: arms spread as wide as the figure is tall.
  const Character h = makeHumanoid(16);
  expectTheFigureFillsTheCells(h, "auto");
  expectTheFigureFillsTheCells(h, "front");
}

TEST(Sheet, CesiumManFillsTheCellHeight) {
  UNTANGLE_REQUIRE_SHARED();
  auto asset = io::load(test::sharedDir() / "models/CesiumMan/CesiumMan.glb");
  ASSERT_TRUE(asset) << asset.error().message;
  expectTheFigureFillsTheCells(asset->character, "auto");  // its rest pose: arms spread at 45 degrees
  expectTheFigureFillsTheCells(asset->character, "front");
}

TEST(Sheet, UsesTheCallersPolicy) {
  // Ignoring every pair that collides in arm-behind-back leaves no red limb.
  const Character h = makeHumanoid(16);
  const HumanoidScenario& s = scenario("arm-behind-back");
  const Clip clip = scenarioClip(h, s);
  SheetOptions options;
  options.fps = s.fps;
  const SheetLayout layout = sheetLayout(clip, options);
  auto plain = CollisionSetup::create(h, {});
  auto plainBackend = makeMeshBackend(plain);
  CollisionOptions ignoring;
  for (const auto& pairs : detectSamples(h, &clip, layout.times, *plainBackend).perSample) ignoring.ignore.insert(ignoring.ignore.end(), pairs.begin(), pairs.end());
  ASSERT_FALSE(ignoring.ignore.empty());
  const auto setup = CollisionSetup::create(h, ignoring);
  auto backend = makeMeshBackend(setup);
  const std::vector<SheetRow> rows = {{&clip, {}, {}}};
  const Image img = renderSheet(*setup, *backend, rows, options);
  ASSERT_TRUE(img.ok()) << img.error;
  int red = 0;
  for (int y = 0; y < img.height; ++y)
    for (int x = 0; x < img.width; ++x) red += isRed(img, x, y);
  EXPECT_EQ(red, 0);
}

// The sheet's scene builds run on one thread whatever the caller runs on (renderSheet), so the
// pixels cannot depend on the machine's cores: the same image from arenas of one and two threads.
TEST(Sheet, TheSameSheetOnAnyNumberOfThreads) {
  const Character h = makeSkinnedHumanoid(16);
  const Clip clip = scenarioClip(h, scenario("lotus"));
  const auto setup = CollisionSetup::create(h, {});
  auto mesh = makeMeshBackend(setup);
  const std::vector<SheetRow> rows = {{&clip, {}, {}}};
  Image one, two;
  tbb::task_arena(1).execute([&] { one = renderSheet(*setup, *mesh, rows, SheetOptions{}); });
  tbb::task_arena(2).execute([&] { two = renderSheet(*setup, *mesh, rows, SheetOptions{}); });
  ASSERT_TRUE(one.ok()) << one.error;
  ASSERT_TRUE(two.ok()) << two.error;
  EXPECT_EQ(one.rgb, two.rgb);
}

TEST(Sheet, AnEmbreeFailureIsAnErrorNotABlankImage) {
  const Character h = makeHumanoid(8);
  const Clip clip = scenarioClip(h, scenario("lotus"));
  const auto setup = CollisionSetup::create(h, {});
  auto mesh = makeMeshBackend(setup);
  SheetOptions options;
  options.device = "threads=not-a-number";  // rtcNewDevice refuses it
  const std::vector<SheetRow> rows = {{&clip, {}, {}}};
  const Image img = renderSheet(*setup, *mesh, rows, options);
  EXPECT_FALSE(img.ok());
  EXPECT_TRUE(img.rgb.empty());
  EXPECT_NE(img.error.find("Embree"), std::string::npos) << img.error;
  test::TempDir dir;
  const auto status = writePng(dir / "s.png", img);
  ASSERT_FALSE(status);
  EXPECT_NE(status.error().message.find("s.png"), std::string::npos) << status.error().message;
  EXPECT_NE(status.error().message.find("Embree"), std::string::npos) << status.error().message;
  EXPECT_FALSE(std::filesystem::exists(dir / "s.png"));
  EXPECT_FALSE(renderSheet(*setup, *mesh, {}, SheetOptions{}).ok());
}

TEST(Sheet, LongClipsShowAtMost48Cells) {
  Clip clip;
  Track t;
  t.node = 5;
  t.times = {0.0, 10.0};
  t.values = {0, 0, 0, 1, 0, 0, 0, 1};
  clip.tracks.push_back(t);
  SheetOptions options;
  options.fps = 30;
  const SheetLayout layout = sheetLayout(clip, options);
  EXPECT_LE(layout.times.size(), 48u);
  EXPECT_GE(layout.times.size(), 40u);
}

TEST(Sheet, SolveWritesAComparisonSheet) {
  test::TempDir dir;
  const auto r = test::untangle("demo --out '" + dir.path().string() + "'");
  ASSERT_EQ(r.exitCode, 0) << r.err;
  const auto png = test::readBytes(dir / "lotus.png");
  ASSERT_GT(png.size(), 1000u);
  EXPECT_EQ(std::string(png.begin() + 1, png.begin() + 4), "PNG");
  const auto sheet = test::untangle("sheet '" + (dir / "humanoid-scenarios.glb").string() + "' --animation lotus --fps 8 --compare '" +
                                    (dir / "lotus.glb").string() + "' --out '" + (dir / "s.png").string() + "'");
  EXPECT_EQ(sheet.exitCode, 0) << sheet.err;
  EXPECT_NE(sheet.out.find("17 frames, plain above, solved below"), std::string::npos) << sheet.out;
}

// A solution saved under another animation name (the shared hand solutions are NAME_solution)
// is compared with its only animation.
TEST(Sheet, ComparesWithASolutionSavedUnderAnotherName) {
  UNTANGLE_REQUIRE_SHARED();
  test::TempDir dir;
  const std::filesystem::path scenarios = test::sharedDir() / "scenarios";
  const auto sheet = test::untangle("sheet '" + (scenarios / "cesium_lotus.glb").string() + "' --fps 8 --compare '" +
                                    (scenarios / "solutions" / "cesium_lotus_solution.glb").string() + "' -o '" +
                                    (dir / "s.png").string() + "'");
  EXPECT_EQ(sheet.exitCode, 0) << sheet.err;
  EXPECT_NE(sheet.out.find("plain above, solved below"), std::string::npos) << sheet.out;
}

}  // namespace
}  // namespace untangle
