#include "writer.h"

#include "untangle/io/files.h"

#include <cmath>
#include <cstring>

#include <tiny_gltf.h>

namespace untangle::io {
namespace {

void pad4(std::vector<uint8_t>& bytes, uint8_t fill) {
  while (bytes.size() % 4) bytes.push_back(fill);
}

std::string base64(const std::vector<uint8_t>& bytes) {
  static const char* table = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
  std::string out;
  out.reserve((bytes.size() + 2) / 3 * 4);
  for (size_t i = 0; i < bytes.size(); i += 3) {
    const uint32_t b0 = bytes[i], b1 = i + 1 < bytes.size() ? bytes[i + 1] : 0, b2 = i + 2 < bytes.size() ? bytes[i + 2] : 0;
    const uint32_t v = (b0 << 16) | (b1 << 8) | b2;
    out += table[(v >> 18) & 63];
    out += table[(v >> 12) & 63];
    out += i + 1 < bytes.size() ? table[(v >> 6) & 63] : '=';
    out += i + 2 < bytes.size() ? table[v & 63] : '=';
  }
  return out;
}

void appendU32(std::vector<uint8_t>& out, uint32_t v) {
  const size_t at = out.size();
  out.resize(at + 4);
  std::memcpy(out.data() + at, &v, 4);
}

}  // namespace

DocumentBuilder::DocumentBuilder(nlohmann::ordered_json& json, std::vector<uint8_t>& bin, int buffer)
    : json_(json), bin_(bin), buffer_(buffer) {}

int DocumentBuilder::addAccessor(std::span<const uint8_t> bytes, int componentType, bool normalized, size_t count,
                                 const char* type, const std::vector<double>& min, const std::vector<double>& max,
                                 std::optional<int> target) {
  pad4(bin_, 0);
  nlohmann::ordered_json view = {{"buffer", buffer_}, {"byteOffset", bin_.size()}, {"byteLength", bytes.size()}};
  if (target) view["target"] = *target;
  bin_.insert(bin_.end(), bytes.begin(), bytes.end());
  if (!json_.contains("bufferViews")) json_["bufferViews"] = nlohmann::ordered_json::array();
  json_["bufferViews"].push_back(view);
  nlohmann::ordered_json accessor = {{"bufferView", json_["bufferViews"].size() - 1},
                                     {"componentType", componentType}, {"count", count}, {"type", type}};
  if (normalized) accessor["normalized"] = true;
  if (!min.empty()) accessor["min"] = min;
  if (!max.empty()) accessor["max"] = max;
  if (!json_.contains("accessors")) json_["accessors"] = nlohmann::ordered_json::array();
  json_["accessors"].push_back(accessor);
  return static_cast<int>(json_["accessors"].size() - 1);
}

int DocumentBuilder::addFloats(std::span<const float> values, size_t count, const char* type, bool withBounds,
                               std::optional<int> target) {
  std::vector<double> lo, hi;
  if (withBounds && count > 0) {
    const size_t c = values.size() / count;
    lo.assign(c, INFINITY);
    hi.assign(c, -INFINITY);
    for (size_t i = 0; i < values.size(); ++i) {
      lo[i % c] = std::min(lo[i % c], static_cast<double>(values[i]));
      hi[i % c] = std::max(hi[i % c], static_cast<double>(values[i]));
    }
  }
  const auto* p = reinterpret_cast<const uint8_t*>(values.data());
  return addAccessor({p, values.size() * 4}, TINYGLTF_COMPONENT_TYPE_FLOAT, false, count, type, lo, hi, target);
}

void DocumentBuilder::finish() {
  pad4(bin_, 0);
  json_["buffers"][static_cast<size_t>(buffer_)]["byteLength"] = bin_.size();
}

std::vector<uint8_t> encode(std::span<const double> values, int componentType, bool normalized) {
  std::vector<uint8_t> out;
  auto put = [&](const void* p, size_t n) {
    const auto* b = static_cast<const uint8_t*>(p);
    out.insert(out.end(), b, b + n);
  };
  for (double v : values) {
    switch (componentType) {
      case TINYGLTF_COMPONENT_TYPE_BYTE: { const int8_t x = static_cast<int8_t>(normalized ? std::lround(std::clamp(v, -1.0, 1.0) * 127.0) : std::lround(v)); put(&x, 1); break; }
      case TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE: { const uint8_t x = static_cast<uint8_t>(normalized ? std::lround(std::clamp(v, 0.0, 1.0) * 255.0) : std::lround(v)); put(&x, 1); break; }
      case TINYGLTF_COMPONENT_TYPE_SHORT: { const int16_t x = static_cast<int16_t>(normalized ? std::lround(std::clamp(v, -1.0, 1.0) * 32767.0) : std::lround(v)); put(&x, 2); break; }
      case TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT: { const uint16_t x = static_cast<uint16_t>(normalized ? std::lround(std::clamp(v, 0.0, 1.0) * 65535.0) : std::lround(v)); put(&x, 2); break; }
      case TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT: { const uint32_t x = static_cast<uint32_t>(std::llround(v)); put(&x, 4); break; }
      default: { const float x = static_cast<float>(v); put(&x, 4); break; }
    }
  }
  return out;
}

std::string dataUri(const std::vector<uint8_t>& bytes) {
  return "data:application/octet-stream;base64," + base64(bytes);
}

std::vector<uint8_t> serialize(const nlohmann::ordered_json& json, const std::vector<uint8_t>& bin, bool binary) {
  std::vector<uint8_t> out;
  if (!binary) {
    const std::string text = json.dump(2) + "\n";
    return {text.begin(), text.end()};
  }
  // Each chunk padded to 4 bytes (glTF 2.0, section 4.4), written once into a buffer of the
  // file's size: a copy of a large BIN chunk is a page fault per 4 KiB touched.
  const std::string text = json.dump();
  auto padded = [](size_t n) { return (n + 3) / 4 * 4; };
  const size_t total = 12 + 8 + padded(text.size()) + (bin.empty() ? 0 : 8 + padded(bin.size()));
  out.reserve(total);
  appendU32(out, 0x46546C67);
  appendU32(out, 2);
  appendU32(out, static_cast<uint32_t>(total));
  appendU32(out, static_cast<uint32_t>(padded(text.size())));
  appendU32(out, 0x4E4F534A);
  out.insert(out.end(), text.begin(), text.end());
  pad4(out, ' ');
  if (!bin.empty()) {
    appendU32(out, static_cast<uint32_t>(padded(bin.size())));
    appendU32(out, 0x004E4942);
    out.insert(out.end(), bin.begin(), bin.end());
    pad4(out, 0);
  }
  return out;
}

std::string lowerExtension(const std::filesystem::path& path) {
  std::string ext = path.extension().string();
  for (char& c : ext) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return ext;
}

Status writeAtomically(const std::filesystem::path& out, const std::vector<uint8_t>& bytes) {
  const OutputFile file{out, bytes};
  return writeFiles({&file, 1});
}

}  // namespace untangle::io
