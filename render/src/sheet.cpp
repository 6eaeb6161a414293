#include "untangle/render/sheet.h"

#include <embree3/rtcore.h>

#include <algorithm>
#include <cmath>
#include <cstring>

#include "untangle/collision/posed_meshes.h"
#include "untangle/io/files.h"

#define STB_IMAGE_WRITE_IMPLEMENTATION
#define STB_IMAGE_WRITE_STATIC
#include <stb_image_write.h>

namespace untangle {
namespace {

// A 3×5 pixel font for the labels: digits, K and S (bit 2 is the left column).
const uint8_t* glyph(char c) {
  static const uint8_t digits[10][5] = {{7, 5, 5, 5, 7}, {2, 6, 2, 2, 7}, {7, 1, 7, 4, 7}, {7, 1, 7, 1, 7}, {5, 5, 7, 1, 1},
                                         {7, 4, 7, 1, 7}, {7, 4, 7, 5, 7}, {7, 1, 1, 1, 1}, {7, 5, 7, 5, 7}, {7, 5, 7, 1, 7}};
  static const uint8_t k[5] = {5, 5, 6, 5, 5}, s[5] = {7, 4, 7, 1, 7};
  if (c >= '0' && c <= '9') return digits[c - '0'];
  return c == 'K' ? k : c == 'S' ? s : nullptr;
}

void drawText(Image& img, int x, int y, const std::string& text, int scale, const uint8_t color[3]) {
  for (char c : text) {
    if (const uint8_t* g = glyph(c)) {
      for (int row = 0; row < 5; ++row)
        for (int col = 0; col < 3; ++col)
          if (g[row] & (4 >> col))
            for (int dy = 0; dy < scale; ++dy)
              for (int dx = 0; dx < scale; ++dx) {
                const int px = x + col * scale + dx, py = y + row * scale + dy;
                if (px < 0 || py < 0 || px >= img.width || py >= img.height) continue;
                std::memcpy(&img.rgb[3 * (static_cast<size_t>(py) * static_cast<size_t>(img.width) + static_cast<size_t>(px))], color, 3);
              }
    }
    x += 4 * scale;
  }
}

// The direction from the figure towards the camera.
Vec3 viewDirection(const std::string& view) {
  if (view == "front") return {0, 0.05, 1};
  if (view == "side") return {-1, 0.05, 0};
  if (view == "top") return {0, 1, 0.02};
  return glm::normalize(Vec3(-0.55, 0.25, 0.8));  // front three-quarters, from the figure's right
}

}  // namespace

SheetLayout sheetLayout(const Clip& clip, const SheetOptions& o) {
  SheetLayout layout;
  const std::vector<double> frames = sampleTimes(clip.startTime(), clip.endTime(), o.fps);
  const size_t step = (frames.size() + static_cast<size_t>(o.maxCells) - 1) / static_cast<size_t>(o.maxCells);
  for (size_t i = 0; i < frames.size(); i += std::max<size_t>(step, 1)) {
    layout.times.push_back(frames[i]);
    layout.frames.push_back(static_cast<int>(i));
  }
  layout.columns = std::min<int>(static_cast<int>(layout.times.size()), 12);
  layout.cellWidth = o.width / layout.columns;
  layout.cellHeight = layout.cellWidth * 2;
  layout.strips = (static_cast<int>(layout.times.size()) + layout.columns - 1) / layout.columns;
  return layout;
}

Image renderSheet(const CollisionSetup& setup, CollisionBackend& backend, std::span<const SheetRow> rows, const SheetOptions& o) {
  const Character& c = setup.character();
  const SheetLayout layout = sheetLayout(*rows[0].clip, o);
  const int rowCount = static_cast<int>(rows.size());
  Image img;
  img.width = std::max(o.width, layout.columns * layout.cellWidth);  // the remainder stays background
  img.height = layout.strips * rowCount * layout.cellHeight;
  img.rgb.assign(static_cast<size_t>(img.width) * static_cast<size_t>(img.height) * 3, 255);

  // Poses and colliding limbs of every cell; the camera frames all of them.
  const Vec3 back = viewDirection(o.view), forward = -back;
  const Vec3 right = glm::normalize(glm::cross(forward, std::abs(forward.y) > 0.9 ? Vec3(0, 0, -1) : Vec3(0, 1, 0)));
  const Vec3 up = glm::cross(right, forward);
  PosedMeshes posed(setup);
  struct Cell {
    std::vector<std::vector<Vec3>> positions;  // per mesh instance
    std::vector<bool> red;                     // per node
  };
  std::vector<Cell> cells;
  Vec3 lo(1e300), hi(-1e300);
  double ground = 1e300;
  Pose pose;
  std::vector<Mat4> world(static_cast<size_t>(c.skeleton.nodeCount()));
  std::vector<LimbPair> pairs;
  for (const SheetRow& row : rows)
    for (double t : layout.times) {
      samplePose(*row.clip, c.skeleton, t, pose);
      computeWorld(c.skeleton, pose, world);
      posed.setPose(world, &pose);
      backend.setPose(world, pose);
      backend.collidingPairs(pairs);
      Cell cell;
      cell.red.assign(world.size(), false);
      for (const LimbPair& p : pairs) cell.red[static_cast<size_t>(p.a)] = cell.red[static_cast<size_t>(p.b)] = true;
      for (size_t i = 0; i < c.meshes.size(); ++i) {
        const auto pos = posed.positions(static_cast<int>(i));
        cell.positions.emplace_back(pos.begin(), pos.end());
        for (const Vec3& p : pos) {
          const Vec3 q(glm::dot(p, right), glm::dot(p, up), 0.0);
          lo = glm::min(lo, q), hi = glm::max(hi, q);
          ground = std::min(ground, p.y);
        }
      }
      cells.push_back(std::move(cell));
    }
  const double span = std::max((hi.x - lo.x) * layout.cellHeight / layout.cellWidth, hi.y - lo.y) * 1.12;
  const double scale = span / layout.cellHeight;  // metres per pixel
  const Vec3 centre = 0.5 * (lo.x + hi.x) * right + 0.5 * (lo.y + hi.y) * up;
  const Vec3 light = glm::normalize(Vec3(-0.4, 1.0, 0.6));

  RTCDevice device = rtcNewDevice("threads=1");
  const uint8_t black[3] = {20, 20, 20}, blue[3] = {30, 60, 200};
  for (size_t k = 0; k < cells.size(); ++k) {
    const Cell& cell = cells[k];
    const int rowIndex = static_cast<int>(k / layout.times.size()), index = static_cast<int>(k % layout.times.size());
    const int strip = index / layout.columns, column = index % layout.columns;
    const int x0 = column * layout.cellWidth, y0 = (strip * rowCount + rowIndex) * layout.cellHeight;
    // The posed figure as one triangle mesh; primitive → limb for the colours.
    RTCScene scene = rtcNewScene(device);
    RTCGeometry geometry = rtcNewGeometry(device, RTC_GEOMETRY_TYPE_TRIANGLE);
    size_t vertices = 0, triangles = 0;
    for (size_t i = 0; i < c.meshes.size(); ++i) vertices += cell.positions[i].size(), triangles += c.meshes[i].triangleLimb.size();
    auto* v = static_cast<float*>(rtcSetNewGeometryBuffer(geometry, RTC_BUFFER_TYPE_VERTEX, 0, RTC_FORMAT_FLOAT3, 12, vertices + 1));
    auto* tri = static_cast<uint32_t*>(rtcSetNewGeometryBuffer(geometry, RTC_BUFFER_TYPE_INDEX, 0, RTC_FORMAT_UINT3, 12, triangles));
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
    rtcAttachGeometry(scene, geometry);
    rtcReleaseGeometry(geometry);
    rtcCommitScene(scene);
    RTCIntersectContext context;
    rtcInitIntersectContext(&context);
    for (int py = 0; py < layout.cellHeight; ++py)
      for (int px = 0; px < layout.cellWidth; ++px) {
        const Vec3 origin = centre + ((px + 0.5 - layout.cellWidth / 2.0) * scale) * right + ((layout.cellHeight / 2.0 - py - 0.5) * scale) * up +
                            10.0 * back;
        RTCRayHit rh;
        rh.ray.org_x = static_cast<float>(origin.x), rh.ray.org_y = static_cast<float>(origin.y), rh.ray.org_z = static_cast<float>(origin.z);
        rh.ray.dir_x = static_cast<float>(forward.x), rh.ray.dir_y = static_cast<float>(forward.y), rh.ray.dir_z = static_cast<float>(forward.z);
        rh.ray.tnear = 0.0f, rh.ray.tfar = 1e30f, rh.ray.mask = 0xFFFFFFFFu, rh.ray.flags = 0, rh.ray.time = 0.0f;
        rh.hit.geomID = RTC_INVALID_GEOMETRY_ID;
        rtcIntersect1(scene, &context, &rh);
        double r = 0.96, g = 0.96, b = 0.96;  // background
        if (rh.hit.geomID != RTC_INVALID_GEOMETRY_ID) {
          Vec3 n = glm::normalize(Vec3(rh.hit.Ng_x, rh.hit.Ng_y, rh.hit.Ng_z));
          if (glm::dot(n, forward) > 0.0) n = -n;
          const double shade = 0.25 + 0.75 * std::max(0.0, glm::dot(n, light));
          const bool red = cell.red[static_cast<size_t>(limbOf[rh.hit.primID])];
          r = shade * (red ? 0.95 : 0.78), g = shade * (red ? 0.15 : 0.78), b = shade * (red ? 0.12 : 0.80);
        } else if (forward.y < -1e-6 || forward.y > 1e-6) {
          const double t = (ground - origin.y) / forward.y;  // the ground plane under the figure
          if (t > 0.0) {
            const Vec3 p = origin + t * forward;
            RTCRay shadow;
            shadow.org_x = static_cast<float>(p.x), shadow.org_y = static_cast<float>(p.y + 1e-3), shadow.org_z = static_cast<float>(p.z);
            shadow.dir_x = static_cast<float>(light.x), shadow.dir_y = static_cast<float>(light.y), shadow.dir_z = static_cast<float>(light.z);
            shadow.tnear = 0.0f, shadow.tfar = 1e30f, shadow.mask = 0xFFFFFFFFu, shadow.flags = 0, shadow.time = 0.0f;
            rtcOccluded1(scene, &context, &shadow);
            const double ground_ = shadow.tfar < 0.0f ? 0.62 : 0.88;
            r = g = b = ground_;
          }
        }
        uint8_t* out = &img.rgb[3 * (static_cast<size_t>(y0 + py) * static_cast<size_t>(img.width) + static_cast<size_t>(x0 + px))];
        out[0] = static_cast<uint8_t>(std::clamp(r, 0.0, 1.0) * 255.0);
        out[1] = static_cast<uint8_t>(std::clamp(g, 0.0, 1.0) * 255.0);
        out[2] = static_cast<uint8_t>(std::clamp(b, 0.0, 1.0) * 255.0);
      }
    rtcReleaseScene(scene);
    // The label: frame number, K on an animator's key, S on a sub-keyframe.
    const double t = layout.times[static_cast<size_t>(index)];
    const SheetRow& row = rows[static_cast<size_t>(rowIndex)];
    std::string label = std::to_string(layout.frames[static_cast<size_t>(index)]);
    const uint8_t* color = black;
    if (containsTime(row.keyTimes, t)) label += " K";
    else if (containsTime(row.subkeyTimes, t)) label += " S", color = blue;
    drawText(img, x0 + 6, y0 + 6, label, std::max(2, layout.cellWidth / 60), color);
  }
  rtcReleaseDevice(device);
  return img;
}

io::Status writePng(const std::filesystem::path& out, const Image& image) {
  std::string bytes;
  stbi_write_png_to_func([](void* context, void* data, int size) { static_cast<std::string*>(context)->append(static_cast<char*>(data), static_cast<size_t>(size)); },
                         &bytes, image.width, image.height, 3, image.rgb.data(), image.width * 3);
  if (bytes.empty()) return io::Error{out.string() + ": PNG encoding failed"};
  return io::writeTextFile(out, bytes);
}

}  // namespace untangle
