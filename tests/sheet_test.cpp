// Contact sheets: size and cells, colliding limbs red and free limbs not, labels drawn.
#include "support.h"
#include "untangle/collision/backends.h"
#include "untangle/core/humanoid.h"
#include "untangle/core/humanoid_scenarios.h"
#include "untangle/render/sheet.h"

namespace untangle {
namespace {

const HumanoidScenario& scenario(const std::string& name) {
  for (const HumanoidScenario& s : humanoidScenarios())
    if (s.name == name) return s;
  return humanoidScenarios().front();
}

bool isRed(const Image& img, int x, int y) {
  const uint8_t* p = &img.rgb[3 * (static_cast<size_t>(y) * static_cast<size_t>(img.width) + static_cast<size_t>(x))];
  return p[0] > 120 && p[1] < 80 && p[2] < 80;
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
  const Image img = renderSheet(*setup, *mesh, rows, options);
  const SheetLayout layout = sheetLayout(clip, options);
  ASSERT_EQ(layout.times.size(), 10u);  // frames 0..9 at 10 fps
  EXPECT_EQ(img.width, 1600);
  EXPECT_EQ(layout.columns, 10);
  EXPECT_EQ(img.height, layout.strips * layout.cellHeight);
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
    for (int y = y0; y < y0 + 20; ++y)
      for (int x = x0; x < x0 + 40; ++x) dark += img.rgb[3 * (static_cast<size_t>(y) * static_cast<size_t>(img.width) + static_cast<size_t>(x))] < 60;
    EXPECT_GT(dark, 5) << "cell " << cell;
  }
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

}  // namespace
}  // namespace untangle
