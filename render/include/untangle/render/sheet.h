// Contact sheets: one cell per frame, the figure ray-cast with Embree (primary rays, Lambert
// shading, one light, a ground plane with the figure's shadow), colliding limbs red, each cell
// labelled with its frame number, K on the animator's keys and S on sub-keyframes.
#pragma once

#include <cstdint>
#include <filesystem>
#include <span>
#include <string>
#include <vector>

#include "untangle/collision/setup.h"
#include "untangle/core/clip.h"
#include "untangle/io/result.h"

namespace untangle {

struct Image {
  int width = 0, height = 0;
  std::vector<uint8_t> rgb;  ///< width × height × 3, rows top to bottom
};

/// One row of the sheet: a clip, with the times to mark K (animator's keys) and S (sub-keyframes).
struct SheetRow {
  const Clip* clip = nullptr;
  std::vector<double> keyTimes;
  std::vector<double> subkeyTimes;
};

struct SheetOptions {
  int width = 1600;            ///< pixels (columns of width / columns; the remainder is margin)
  double fps = 30.0;           ///< cells are frames t0 + k/fps (every k-th one beyond maxCells)
  std::string view = "auto";   ///< auto (front three-quarters), front, side, top
  int maxCells = 48;
};

/// The layout a sheet uses: which frame times, and how many columns of cells.
struct SheetLayout {
  std::vector<double> times;
  std::vector<int> frames;
  int columns = 0, cellWidth = 0, cellHeight = 0, strips = 0;
};
SheetLayout sheetLayout(const Clip& clip, const SheetOptions& options);

/// Renders `rows` (same clip range; each strip of cells shows every row, top to bottom) of
/// `setup`'s character; limbs `backend` finds colliding at a frame are drawn red.
Image renderSheet(const CollisionSetup& setup, CollisionBackend& backend, std::span<const SheetRow> rows, const SheetOptions& options);

/// PNG (stb_image_write), written to a temporary file and renamed into place.
io::Status writePng(const std::filesystem::path& out, const Image& image);

}  // namespace untangle
