#include "untangle/render/sheet.h"

#include <embree3/rtcore.h>
#include <oneapi/tbb/task_arena.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <memory>

#include "untangle/collision/posed_meshes.h"
#include "untangle/core/detect.h"
#include "untangle/io/files.h"

#define STB_IMAGE_WRITE_IMPLEMENTATION
#define STB_IMAGE_WRITE_STATIC
#include <stb_image_write.h>

namespace untangle {
namespace {

// A 5×7 pixel font for the labels: digits, K and S (bit 4 is the left column). S has a rounded
// top so that it does not read as 5.
constexpr int kGlyphWidth = 5, kGlyphHeight = 7, kAdvance = 6;

const uint8_t* glyph(char c) {
  static const uint8_t digits[10][7] = {
      {0x0E, 0x11, 0x13, 0x15, 0x19, 0x11, 0x0E}, {0x04, 0x0C, 0x04, 0x04, 0x04, 0x04, 0x0E}, {0x0E, 0x11, 0x01, 0x02, 0x04, 0x08, 0x1F},
      {0x1F, 0x02, 0x04, 0x02, 0x01, 0x11, 0x0E}, {0x02, 0x06, 0x0A, 0x12, 0x1F, 0x02, 0x02}, {0x1F, 0x10, 0x1E, 0x01, 0x01, 0x11, 0x0E},
      {0x06, 0x08, 0x10, 0x1E, 0x11, 0x11, 0x0E}, {0x1F, 0x01, 0x02, 0x04, 0x08, 0x08, 0x08}, {0x0E, 0x11, 0x11, 0x0E, 0x11, 0x11, 0x0E},
      {0x0E, 0x11, 0x11, 0x0F, 0x01, 0x02, 0x0C}};
  static const uint8_t k[7] = {0x11, 0x12, 0x14, 0x18, 0x14, 0x12, 0x11}, s[7] = {0x0F, 0x10, 0x10, 0x0E, 0x01, 0x01, 0x1E};
  if (c >= '0' && c <= '9') return digits[c - '0'];
  return c == 'K' ? k : c == 'S' ? s : nullptr;
}

struct Rgb {
  uint8_t r, g, b;
};

void fillRect(Image& img, int x0, int y0, int w, int h, Rgb c) {
  for (int y = std::max(y0, 0); y < std::min(y0 + h, img.height); ++y)
    for (int x = std::max(x0, 0); x < std::min(x0 + w, img.width); ++x) {
      uint8_t* p = &img.rgb[3 * (static_cast<size_t>(y) * static_cast<size_t>(img.width) + static_cast<size_t>(x))];
      p[0] = c.r, p[1] = c.g, p[2] = c.b;
    }
}

int textWidth(const std::string& text, int scale) { return text.empty() ? 0 : (static_cast<int>(text.size()) * kAdvance - 1) * scale; }

void drawText(Image& img, int x, int y, const std::string& text, int scale, Rgb color) {
  for (char c : text) {
    if (const uint8_t* g = glyph(c))
      for (int row = 0; row < kGlyphHeight; ++row)
        for (int col = 0; col < kGlyphWidth; ++col)
          if (g[row] & (0x10 >> col)) fillRect(img, x + col * scale, y + row * scale, scale, scale, color);
    x += kAdvance * scale;
  }
}

// The label box: its padding around the text, its distance from the cell's corner, and the band
// at the top of every cell that it needs (kept free of the figure).
int labelPadding(int scale) { return scale + 1; }
int labelMargin(int scale) { return scale + 1; }
int labelBand(int scale) { return 2 * labelMargin(scale) + 2 * labelPadding(scale) + kGlyphHeight * scale; }

// The frame number on a white box; keys on a black box, sub-keyframes on a blue one.
void drawLabel(Image& img, int x0, int y0, const std::string& text, bool key, bool subkey, int scale) {
  const int pad = labelPadding(scale), m = labelMargin(scale);
  const int w = textWidth(text, scale) + 2 * pad, h = kGlyphHeight * scale + 2 * pad;
  const Rgb box = key ? Rgb{30, 30, 30} : subkey ? Rgb{25, 80, 215} : Rgb{255, 255, 255};
  const Rgb border = key || subkey ? box : Rgb{140, 140, 140};
  const Rgb ink = key || subkey ? Rgb{255, 255, 255} : Rgb{20, 20, 20};
  fillRect(img, x0 + m - 1, y0 + m - 1, w + 2, h + 2, border);
  fillRect(img, x0 + m, y0 + m, w, h, box);
  drawText(img, x0 + m + pad, y0 + m + pad, text, scale, ink);
}

// The direction from the figure towards the camera.
Vec3 viewDirection(const std::string& view) {
  if (view == "front") return {0, 0.05, 1};
  if (view == "side") return {-1, 0.05, 0};
  if (view == "top") return {0, 1, 0.02};
  return glm::normalize(Vec3(-0.55, 0.25, 0.8));  // front three-quarters, from the figure's right
}

const char* embreeErrorName(RTCError code) {
  switch (code) {
    case RTC_ERROR_NONE: return "no error";
    case RTC_ERROR_UNKNOWN: return "unknown error";
    case RTC_ERROR_INVALID_ARGUMENT: return "invalid argument";
    case RTC_ERROR_INVALID_OPERATION: return "invalid operation";
    case RTC_ERROR_OUT_OF_MEMORY: return "out of memory";
    case RTC_ERROR_UNSUPPORTED_CPU: return "unsupported CPU";
    case RTC_ERROR_CANCELLED: return "cancelled";
  }
  return "unknown error";
}

// Embree reports errors to this callback (the first one is kept); the renderer checks after each
// step and turns an error into Image::error instead of drawing on.
void recordEmbreeError(void* user, RTCError code, const char* message) {
  auto& first = *static_cast<std::string*>(user);
  if (first.empty()) first = std::string("Embree: ") + embreeErrorName(code) + (message && *message ? std::string(": ") + message : "");
}

struct DeviceRelease {
  void operator()(RTCDevice d) const { rtcReleaseDevice(d); }
};
struct SceneRelease {
  void operator()(RTCScene s) const { rtcReleaseScene(s); }
};

// At most this many columns; fewer when the figure is wide (see sheet.h).
constexpr int kMaxColumns = 12, kMinColumns = 4;
constexpr double kFigurePixels = 180.0;  // the figure height a sheet aims for at least

// Strips and columns for the layout's cells, at most `maxColumns` a strip, the strips as full as
// each other (25 cells: 3 strips of 9, not 12 + 12 + 1).
void arrange(SheetLayout& layout, int width, int maxColumns) {
  const int n = std::max(static_cast<int>(layout.times.size()), 1);
  layout.strips = (n + maxColumns - 1) / maxColumns;
  layout.columns = (n + layout.strips - 1) / layout.strips;
  layout.cellWidth = std::max(width / layout.columns, 24);
  layout.labelScale = std::clamp(layout.cellWidth / 56, 2, 4);
}

Image failed(std::string why) {
  Image img;
  img.error = std::move(why);
  return img;
}

}  // namespace

SheetLayout sheetLayout(const Clip& clip, const SheetOptions& o) {
  SheetLayout layout;
  const std::vector<double> frames = sampleTimes(clip.startTime(), clip.endTime(), o.fps);
  const size_t maxCells = static_cast<size_t>(std::max(o.maxCells, 1));
  const size_t step = std::max<size_t>((frames.size() + maxCells - 1) / maxCells, 1);
  for (size_t i = 0; i < frames.size(); i += step) {
    layout.times.push_back(frames[i]);
    layout.frames.push_back(static_cast<int>(i));
  }
  arrange(layout, o.width, kMaxColumns);
  return layout;
}

Image renderSheet(const CollisionSetup& setup, CollisionBackend& backend, std::span<const SheetRow> rows, const SheetOptions& o,
                  SheetLayout* used) {
  if (rows.empty()) return failed("no animation to draw");
  for (const SheetRow& row : rows)
    if (!row.clip) return failed("a sheet row has no animation");
  const Character& c = setup.character();
  SheetLayout layout = sheetLayout(*rows[0].clip, o);
  if (layout.times.empty()) return failed("the animation has no frame to draw");
  const int rowCount = static_cast<int>(rows.size());
  const size_t n = layout.times.size();

  // The camera: orthographic, looking along `forward`; `right` and `up` span the view plane.
  const Vec3 back = viewDirection(o.view), forward = -back;
  const Vec3 right = glm::normalize(glm::cross(forward, std::abs(forward.y) > 0.9 ? Vec3(0, 0, -1) : Vec3(0, 1, 0)));
  const Vec3 up = glm::cross(right, forward);

  // Every cell's posed surfaces and colliding limbs, with the caller's setup and backend (the
  // shared sample → forward kinematics → detect loop); the figure is drawn without skin offset.
  PosedMeshes posed(setup, false);
  struct Cell {
    std::vector<std::vector<Vec3>> positions;  // per mesh instance
    std::vector<bool> red;                     // per node
  };
  std::vector<Cell> cells(n * rows.size());
  Vec3 lo(1e300), hi(-1e300);  // view-plane box of every figure (x: right, y: up, z: towards the camera)
  double ground = 1e300;
  for (size_t r = 0; r < rows.size(); ++r) {
    const SampleDetection detection =
        detectSamples(c, rows[r].clip, layout.times, backend, [&](size_t i, const Pose& pose, std::span<const Mat4> world) {
          posed.setPose(world, &pose);
          Cell& cell = cells[r * n + i];
          for (size_t m = 0; m < c.meshes.size(); ++m) {
            const auto pos = posed.positions(static_cast<int>(m));
            cell.positions.emplace_back(pos.begin(), pos.end());
            for (const Vec3& p : pos) {
              const Vec3 q(glm::dot(p, right), glm::dot(p, up), glm::dot(p, back));
              lo = glm::min(lo, q), hi = glm::max(hi, q);
              ground = std::min(ground, p.y);
            }
          }
        });
    if (!detection.fault.empty()) return failed("cannot draw " + std::string(rows.size() > 1 ? "row " + std::to_string(r + 1) + ": " : "") + detection.fault);
    for (size_t i = 0; i < n; ++i) {
      cells[r * n + i].red.assign(static_cast<size_t>(c.skeleton.nodeCount()), false);
      for (const LimbPair& p : detection.perSample[i]) cells[r * n + i].red[static_cast<size_t>(p.a)] = cells[r * n + i].red[static_cast<size_t>(p.b)] = true;
    }
  }
  if (lo.x > hi.x) lo = hi = Vec3(0.0), ground = 0.0;  // no surfaces: an empty ground

  // Framing (see sheet.h): fewer columns for a wide figure, so that it is drawn about
  // kFigurePixels tall or more; the box of all figures fills the cell's width; the cell is as tall
  // as the box's proportions ask, within 0.75 to 2.4 cell widths; if it is clamped, the box is
  // fitted to the height instead. One scale and one camera for every cell.
  const double boxW = std::max(hi.x - lo.x, 1e-9), boxH = std::max(hi.y - lo.y, 1e-9);
  const double wantedWidth = 1.07 * kFigurePixels * boxW / boxH;
  arrange(layout, o.width, std::clamp(static_cast<int>(o.width / std::max(wantedWidth, 1.0)), kMinColumns, kMaxColumns));
  const int w = layout.cellWidth, band = labelBand(layout.labelScale), pad = std::max(3, w / 30);
  double ppm = (w - 2 * pad) / boxW;  // pixels per metre
  const int h = static_cast<int>(std::clamp(band + pad + std::ceil(boxH * ppm), (3.0 * w + 3.0) / 4.0, 12.0 * w / 5.0));
  ppm = std::min(ppm, (h - band - pad) / boxH);
  layout.cellHeight = h;
  const double centreX = 0.5 * (lo.x + hi.x), centreY = 0.5 * (lo.y + hi.y);
  const double pixelCentreY = band + 0.5 * (h - band - pad);
  const double depth = hi.z + 0.1 * (boxW + boxH) + 0.01;  // ray origins in front of every figure
  const Vec3 light = glm::normalize(Vec3(-0.4, 1.0, 0.6));

  Image img;
  img.width = std::max(o.width, layout.columns * w);  // the remainder stays background
  img.height = layout.strips * rowCount * h;

  std::string embreeError;  // outlives the device that reports into it
  // Made inside a one-thread arena, the device's own arena (where Embree runs every scene build)
  // has one thread: the same BVH, so the same sheet, on any machine and whatever runs beside it.
  std::unique_ptr<RTCDeviceTy, DeviceRelease> device;
  tbb::task_arena(1).execute([&] { device.reset(rtcNewDevice(o.device.c_str())); });
  if (!device) return failed(std::string("Embree: cannot create a device (\"") + o.device + "\"): " + embreeErrorName(rtcGetDeviceError(nullptr)));
  rtcSetDeviceErrorFunction(device.get(), recordEmbreeError, &embreeError);
  img.rgb.assign(static_cast<size_t>(img.width) * static_cast<size_t>(img.height) * 3, 255);

  for (size_t k = 0; k < cells.size(); ++k) {
    const Cell& cell = cells[k];
    const int rowIndex = static_cast<int>(k / n), index = static_cast<int>(k % n);
    const int strip = index / layout.columns, column = index % layout.columns;
    const int x0 = column * w, y0 = (strip * rowCount + rowIndex) * h;
    // The posed figure as one triangle mesh; primitive → limb for the colours.
    std::unique_ptr<RTCSceneTy, SceneRelease> scene(rtcNewScene(device.get()));
    RTCGeometry geometry = scene ? rtcNewGeometry(device.get(), RTC_GEOMETRY_TYPE_TRIANGLE) : nullptr;
    if (!geometry) return failed(embreeError.empty() ? "Embree: cannot create a scene" : embreeError);
    size_t vertices = 0, triangles = 0;
    for (size_t i = 0; i < c.meshes.size(); ++i) vertices += cell.positions[i].size(), triangles += c.meshes[i].triangleLimb.size();
    auto* v = static_cast<float*>(rtcSetNewGeometryBuffer(geometry, RTC_BUFFER_TYPE_VERTEX, 0, RTC_FORMAT_FLOAT3, 12, vertices + 1));
    auto* tri = static_cast<uint32_t*>(rtcSetNewGeometryBuffer(geometry, RTC_BUFFER_TYPE_INDEX, 0, RTC_FORMAT_UINT3, 12, triangles));
    if (!v || !tri || !embreeError.empty()) {
      rtcReleaseGeometry(geometry);
      return failed(embreeError.empty() ? "Embree: cannot allocate the figure's buffers" : embreeError);
    }
    std::vector<int> limbOf;
    limbOf.reserve(triangles);
    size_t base = 0, t3 = 0;
    for (size_t i = 0; i < c.meshes.size(); ++i) {
      for (const Vec3& p : cell.positions[i]) *v++ = static_cast<float>(p.x), *v++ = static_cast<float>(p.y), *v++ = static_cast<float>(p.z);
      for (size_t t = 0; t < c.meshes[i].triangleLimb.size(); ++t) {
        for (size_t j = 0; j < 3; ++j) tri[t3++] = static_cast<uint32_t>(base + c.meshes[i].mesh.indices[3 * t + j]);
        limbOf.push_back(c.meshes[i].triangleLimb[t]);
      }
      base += cell.positions[i].size();
    }
    rtcCommitGeometry(geometry);
    rtcAttachGeometry(scene.get(), geometry);
    rtcReleaseGeometry(geometry);
    rtcCommitScene(scene.get());
    if (!embreeError.empty()) return failed(embreeError);
    RTCIntersectContext context;
    rtcInitIntersectContext(&context);
    for (int py = 0; py < h; ++py)
      for (int px = 0; px < w; ++px) {
        const Vec3 origin = (centreX + (px + 0.5 - 0.5 * w) / ppm) * right + (centreY - (py + 0.5 - pixelCentreY) / ppm) * up + depth * back;
        RTCRayHit rh;
        rh.ray.org_x = static_cast<float>(origin.x), rh.ray.org_y = static_cast<float>(origin.y), rh.ray.org_z = static_cast<float>(origin.z);
        rh.ray.dir_x = static_cast<float>(forward.x), rh.ray.dir_y = static_cast<float>(forward.y), rh.ray.dir_z = static_cast<float>(forward.z);
        rh.ray.tnear = 0.0f, rh.ray.tfar = 1e30f, rh.ray.mask = 0xFFFFFFFFu, rh.ray.flags = 0, rh.ray.time = 0.0f;
        rh.hit.geomID = RTC_INVALID_GEOMETRY_ID;
        rtcIntersect1(scene.get(), &context, &rh);
        double r = 0.96, g = 0.96, b = 0.96;  // background
        if (rh.hit.geomID != RTC_INVALID_GEOMETRY_ID) {
          Vec3 nrm = glm::normalize(Vec3(rh.hit.Ng_x, rh.hit.Ng_y, rh.hit.Ng_z));
          if (glm::dot(nrm, forward) > 0.0) nrm = -nrm;
          const double shade = 0.25 + 0.75 * std::max(0.0, glm::dot(nrm, light));
          const bool red = cell.red[static_cast<size_t>(limbOf[rh.hit.primID])];
          r = shade * (red ? 0.95 : 0.78), g = shade * (red ? 0.15 : 0.78), b = shade * (red ? 0.12 : 0.80);
        } else if (forward.y < -1e-6 || forward.y > 1e-6) {
          // The ground plane under the lowest foot of the sheet (orthographic: wherever the line meets it).
          const Vec3 p = origin + ((ground - origin.y) / forward.y) * forward;
          RTCRay shadow;
          shadow.org_x = static_cast<float>(p.x), shadow.org_y = static_cast<float>(p.y + 1e-3), shadow.org_z = static_cast<float>(p.z);
          shadow.dir_x = static_cast<float>(light.x), shadow.dir_y = static_cast<float>(light.y), shadow.dir_z = static_cast<float>(light.z);
          shadow.tnear = 0.0f, shadow.tfar = 1e30f, shadow.mask = 0xFFFFFFFFu, shadow.flags = 0, shadow.time = 0.0f;
          rtcOccluded1(scene.get(), &context, &shadow);
          r = g = b = shadow.tfar < 0.0f ? 0.62 : 0.88;
        }
        uint8_t* out = &img.rgb[3 * (static_cast<size_t>(y0 + py) * static_cast<size_t>(img.width) + static_cast<size_t>(x0 + px))];
        out[0] = static_cast<uint8_t>(std::clamp(r, 0.0, 1.0) * 255.0);
        out[1] = static_cast<uint8_t>(std::clamp(g, 0.0, 1.0) * 255.0);
        out[2] = static_cast<uint8_t>(std::clamp(b, 0.0, 1.0) * 255.0);
      }
    if (!embreeError.empty()) return failed(embreeError);
    // Cell edges; with several rows, a dark line under each strip's last row.
    const Rgb edge{200, 200, 200};
    fillRect(img, x0 + w - 1, y0, 1, h, edge);
    fillRect(img, x0, y0 + h - 1, w, 1, edge);
    if (rowCount > 1 && rowIndex == rowCount - 1) fillRect(img, x0, y0 + h - 3, w, 3, Rgb{90, 90, 90});
    // The label: frame number, K on an animator's key, S on a sub-keyframe.
    const double t = layout.times[static_cast<size_t>(index)];
    const SheetRow& row = rows[static_cast<size_t>(rowIndex)];
    const bool key = containsTime(row.keyTimes, t), subkey = !key && containsTime(row.subkeyTimes, t);
    const std::string label = std::to_string(layout.frames[static_cast<size_t>(index)]) + (key ? " K" : subkey ? " S" : "");
    drawLabel(img, x0, y0, label, key, subkey, layout.labelScale);
  }
  if (used) *used = layout;
  return img;
}

io::Result<io::OutputFile> encodePng(const std::filesystem::path& out, const Image& image) {
  if (!image.ok()) return io::Error{out.string() + ": the sheet was not drawn: " + image.error};
  io::OutputFile file{out, {}};
  stbi_write_png_to_func([](void* context, void* data, int size) {
                           auto* bytes = static_cast<std::vector<uint8_t>*>(context);
                           bytes->insert(bytes->end(), static_cast<uint8_t*>(data), static_cast<uint8_t*>(data) + size);
                         },
                         &file.bytes, image.width, image.height, 3, image.rgb.data(), image.width * 3);
  if (file.bytes.empty()) return io::Error{out.string() + ": PNG encoding failed"};
  return file;
}

io::Status writePng(const std::filesystem::path& out, const Image& image, std::span<const std::filesystem::path> reserved) {
  auto file = encodePng(out, image);
  if (!file) return file.error();
  return io::writeFiles({&*file, 1}, reserved);
}

}  // namespace untangle
