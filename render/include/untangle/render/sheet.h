// Contact sheets: one cell per frame, the figure ray-cast with Embree (primary rays, Lambert
// shading, one light, a ground plane with the figure's shadow), colliding limbs red, each cell
// labelled with its frame number, K on the animator's keys and S on sub-keyframes.
//
// Framing: one orthographic camera and one scale for every cell of a sheet (all rows), so that
// motion reads from cell to cell (a figure sitting down sinks in its cells). The box of every
// cell's figure together (the union over all frames and rows, in the view plane) fills the width
// of a cell, and the cells are as tall as that box's proportions ask (between 0.75 and 2.4 cell
// widths), so the tallest pose fills the height below the label band; nothing is cropped. A wide
// figure (T-pose) gets fewer columns (at least 4, at most 12), so that it is drawn about 180 px
// tall or more; a figure with its arms down narrow tall cells.
#pragma once

#include <cstdint>
#include <filesystem>
#include <span>
#include <string>
#include <vector>

#include "untangle/collision/setup.h"
#include "untangle/core/clip.h"
#include "untangle/io/files.h"
#include "untangle/io/result.h"

namespace untangle {

struct Image {
  int width = 0, height = 0;
  std::vector<uint8_t> rgb;  ///< width × height × 3, rows top to bottom
  /// Empty when drawn. Otherwise why nothing was drawn (no pixels; e.g. the Embree device could
  /// not be created, or a pose overflows); writePng refuses such an image with this message.
  std::string error;
  bool ok() const { return error.empty(); }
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
  /// Embree device configuration. Its scene builds run on one thread whatever it says (renderSheet);
  /// "threads=0" keeps it from capping the whole process's oneTBB while it lives.
  std::string device = "threads=0";
};

/// The layout a sheet uses: which frame times, and how many columns of cells (at most 12, the
/// strips balanced: 25 frames are 3 strips of 9, not 12 + 12 + 1). sheetLayout() gives the times
/// and the most columns; renderSheet() may use fewer for a wide figure (see above).
struct SheetLayout {
  std::vector<double> times;
  std::vector<int> frames;
  int columns = 0, cellWidth = 0, strips = 0;  ///< strips: rows of cells (each shows every SheetRow)
  int cellHeight = 0;  ///< 0 from sheetLayout(); the figure's proportions decide it (renderSheet)
  int labelScale = 0;  ///< pixels per font pixel of the labels (5 × 7 font), from the cell width
};
SheetLayout sheetLayout(const Clip& clip, const SheetOptions& options);

/// Renders `rows` (same clip range; each strip of cells shows every row, top to bottom) of
/// `setup`'s character; limbs `backend` finds colliding at a frame are drawn red. The caller's
/// setup and backend decide what collides (backend, skin offset, ignored pairs); the figure is
/// drawn with its exact surfaces. `layout`, when given, receives the layout drawn (with its
/// cellHeight). On failure the image has no pixels and says why (Image::error).
Image renderSheet(const CollisionSetup& setup, CollisionBackend& backend, std::span<const SheetRow> rows, const SheetOptions& options,
                  SheetLayout* layout = nullptr);

/// The PNG bytes (stb_image_write) of `image`, to be written to `out` (io::writeFiles). An image
/// that was not drawn (Image::error) is an error naming `out` and the reason.
io::Result<io::OutputFile> encodePng(const std::filesystem::path& out, const Image& image);
/// encodePng, written as io/files.h writes every output (never over one of `reserved`).
io::Status writePng(const std::filesystem::path& out, const Image& image, std::span<const std::filesystem::path> reserved = {});

}  // namespace untangle
