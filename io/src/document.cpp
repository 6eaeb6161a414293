#include "document.h"

#include <cmath>
#include <cstring>
#include <fstream>
#include <set>

namespace untangle::io {
namespace {

constexpr uint32_t kGlbMagic = 0x46546C67;  // "glTF"
constexpr uint32_t kChunkJson = 0x4E4F534A;
constexpr uint32_t kChunkBin = 0x004E4942;

uint32_t readU32(const std::vector<uint8_t>& bytes, size_t at) {
  uint32_t v;
  std::memcpy(&v, bytes.data() + at, 4);
  return v;  // glTF is little-endian, as are the machines we build for
}

// Extensions that change only materials, textures, lights or cameras: geometry and animation read
// the same with or without them. Anything else listed in extensionsRequired is declined.
bool understoodExtension(const std::string& name) {
  static const std::set<std::string> known = {
      "KHR_mesh_quantization",  // integer positions: readAccessor decodes every component type
      "KHR_texture_transform", "KHR_texture_basisu", "KHR_materials_unlit",
      "KHR_materials_emissive_strength", "KHR_materials_ior", "KHR_materials_specular",
      "KHR_materials_transmission", "KHR_materials_volume", "KHR_materials_clearcoat",
      "KHR_materials_sheen", "KHR_materials_iridescence", "KHR_materials_variants",
      "KHR_materials_pbrSpecularGlossiness", "KHR_lights_punctual", "EXT_texture_webp"};
  return known.count(name) > 0;
}

// Percent-decoding of a relative URI (glTF URIs are RFC 3986).
std::string decodeUri(const std::string& uri) {
  std::string out;
  for (size_t i = 0; i < uri.size(); ++i) {
    if (uri[i] == '%' && i + 2 < uri.size() && std::isxdigit(static_cast<unsigned char>(uri[i + 1])) &&
        std::isxdigit(static_cast<unsigned char>(uri[i + 2]))) {
      out += static_cast<char>(std::stoi(uri.substr(i + 1, 2), nullptr, 16));
      i += 2;
    } else {
      out += uri[i];
    }
  }
  return out;
}

bool noImageDecoding(tinygltf::Image*, const int, std::string*, std::string*, int, int,
                     const unsigned char*, int, void*) {
  return true;  // images are kept as bytes in the document; we never need their pixels
}

// Splits a GLB into its JSON text and BIN chunk, checking the container (glTF 2.0, section 4.4).
Status splitGlb(const Document& doc, const std::vector<uint8_t>& bytes, std::string& json,
                std::vector<uint8_t>& bin) {
  if (bytes.size() < 12) return doc.error("GLB header", "truncated: " + std::to_string(bytes.size()) + " bytes, a header needs 12");
  if (readU32(bytes, 0) != kGlbMagic) return doc.error("GLB header", "wrong magic (not a binary glTF file)");
  if (readU32(bytes, 4) != 2) return doc.error("GLB header", "version " + std::to_string(readU32(bytes, 4)) + ", only 2 is supported");
  const uint32_t length = readU32(bytes, 8);
  if (length > bytes.size())
    return doc.error("GLB header", "truncated: the header declares " + std::to_string(length) +
                                       " bytes, the file has " + std::to_string(bytes.size()));
  size_t at = 12;
  for (int chunk = 0; at < length; ++chunk) {
    const std::string name = "GLB chunk " + std::to_string(chunk);
    if (length - at < 8) return doc.error(name, "truncated chunk header");
    const uint32_t chunkLength = readU32(bytes, at), type = readU32(bytes, at + 4);
    if (chunkLength > length - at - 8)
      return doc.error(name, "length " + std::to_string(chunkLength) + " runs past the end of the file");
    const uint8_t* data = bytes.data() + at + 8;
    if (chunk == 0 && type != kChunkJson) return doc.error(name, "the first chunk must be JSON");
    if (chunk == 0) json.assign(reinterpret_cast<const char*>(data), chunkLength);
    if (chunk == 1 && type == kChunkBin) bin.assign(data, data + chunkLength);
    at += 8 + chunkLength;  // chunks of unknown type are skipped, as the specification says
  }
  if (json.empty()) return doc.error("GLB", "no JSON chunk");
  return Ok{};
}

Status checkBeforeParsing(const Document& doc) {
  const auto& j = doc.json;
  if (!j.is_object()) return doc.error("JSON", "the top level is not an object");
  if (j.contains("extensionsRequired") && j["extensionsRequired"].is_array())
    for (const auto& e : j["extensionsRequired"])
      if (!e.is_string() || !understoodExtension(e.get<std::string>()))
        return doc.error("extensionsRequired", "required extension " + e.dump() + " is not supported");
  if (j.contains("buffers") && j["buffers"].is_array()) {
    const auto& buffers = j["buffers"];
    for (size_t i = 0; i < buffers.size(); ++i) {
      if (!buffers[i].is_object() || !buffers[i].contains("uri") || !buffers[i]["uri"].is_string()) continue;
      const std::string uri = buffers[i]["uri"].get<std::string>();
      if (uri.rfind("data:", 0) == 0) continue;
      const auto file = doc.path.parent_path() / decodeUri(uri);
      if (!std::filesystem::is_regular_file(file))
        return doc.error(object("buffers", static_cast<int>(i)), "file '" + uri + "' not found");
    }
  }
  return Ok{};
}

}  // namespace

Result<std::vector<uint8_t>> readFile(const std::filesystem::path& path) {
  std::error_code ec;
  if (std::filesystem::is_directory(path, ec)) return Error{path.string() + ": is a folder, not a glTF file"};
  std::ifstream in(path, std::ios::binary);
  if (!in) return Error{path.string() + ": cannot open the file"};
  std::vector<uint8_t> bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  if (in.bad()) return Error{path.string() + ": read error"};
  return bytes;
}

Result<std::shared_ptr<Document>> readDocument(std::vector<uint8_t> content, const std::filesystem::path& path) {
  auto doc = std::make_shared<Document>();
  doc->path = path;
  doc->file = path.string();
  const std::vector<uint8_t>* bytes = &content;
  // A .glb, or anything starting with the GLB magic, is read as a binary container.
  doc->binary = path.extension() == ".glb" || (bytes->size() >= 4 && readU32(*bytes, 0) == kGlbMagic);
  std::string json;
  if (doc->binary) {
    if (auto s = splitGlb(*doc, *bytes, json, doc->bin); !s) return s.error();
  } else {
    json.assign(bytes->begin(), bytes->end());
  }
  doc->json = nlohmann::ordered_json::parse(json, nullptr, false);
  if (doc->json.is_discarded()) return doc->error("JSON", "not valid JSON");
  if (auto s = checkBeforeParsing(*doc); !s) return s.error();

  tinygltf::TinyGLTF parser;
  parser.SetImageLoader(noImageDecoding, nullptr);
  std::string err, warn;
  const std::string base = path.parent_path().string();
  const bool parsed =
      doc->binary ? parser.LoadBinaryFromMemory(&doc->model, &err, &warn, bytes->data(),
                                                static_cast<unsigned>(bytes->size()), base)
                  : parser.LoadASCIIFromString(&doc->model, &err, &warn, json.data(),
                                               static_cast<unsigned>(json.size()), base);
  if (!parsed) {
    std::string first = err.substr(0, err.find('\n'));
    return doc->error("glTF", first.empty() ? "rejected by the glTF parser" : first);
  }
  return doc;
}

Result<AccessorData> readAccessor(const Document& doc, int index, const AccessorExpect& expect) {
  const auto& m = doc.model;
  const std::string name = object("accessors", index);
  if (index < 0 || static_cast<size_t>(index) >= m.accessors.size())
    return doc.error(name, std::string("does not exist (") + expect.use + ")");
  const tinygltf::Accessor& a = m.accessors[static_cast<size_t>(index)];
  const int components = tinygltf::GetNumComponentsInType(static_cast<uint32_t>(a.type));
  const int size = tinygltf::GetComponentSizeInBytes(static_cast<uint32_t>(a.componentType));
  if (components <= 0 || size <= 0 || size == 8) return doc.error(name, "invalid type or componentType");
  auto allowed = [](const std::vector<int>& list, int v) { return list.empty() || std::find(list.begin(), list.end(), v) != list.end(); };
  if (!allowed(expect.types, a.type) || !allowed(expect.componentTypes, a.componentType))
    return doc.error(name, std::string("wrong type or componentType for ") + expect.use);
  if (a.type == TINYGLTF_TYPE_MAT2 || a.type == TINYGLTF_TYPE_MAT3 || a.type == TINYGLTF_TYPE_MAT4)
    if (a.componentType != TINYGLTF_COMPONENT_TYPE_FLOAT) return doc.error(name, "integer matrices are not supported");

  AccessorData out;
  out.components = components;
  out.values.assign(a.count * static_cast<size_t>(components), 0.0);
  const size_t elementSize = static_cast<size_t>(components * size);

  // Decodes element `i` of `count` elements at `data` with `stride` into out.values at `dst`.
  auto decode = [&](const uint8_t* p, double* dst) {
    for (int c = 0; c < components; ++c, p += size) {
      double v = 0.0;
      switch (a.componentType) {
        case TINYGLTF_COMPONENT_TYPE_FLOAT: { float f; std::memcpy(&f, p, 4); v = f; break; }
        case TINYGLTF_COMPONENT_TYPE_BYTE: { int8_t x; std::memcpy(&x, p, 1); v = a.normalized ? std::max(x / 127.0, -1.0) : x; break; }
        case TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE: v = a.normalized ? *p / 255.0 : *p; break;
        case TINYGLTF_COMPONENT_TYPE_SHORT: { int16_t x; std::memcpy(&x, p, 2); v = a.normalized ? std::max(x / 32767.0, -1.0) : x; break; }
        case TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT: { uint16_t x; std::memcpy(&x, p, 2); v = a.normalized ? x / 65535.0 : x; break; }
        case TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT: { uint32_t x; std::memcpy(&x, p, 4); v = x; break; }
        default: break;
      }
      dst[c] = v;
    }
  };
  // The bytes of bufferViews[view] from `offset`, with room for `count` elements at `stride`.
  auto viewBytes = [&](int view, size_t offset, size_t count, size_t stride, size_t element,
                       const std::string& what) -> Result<const uint8_t*> {
    if (view < 0 || static_cast<size_t>(view) >= m.bufferViews.size())
      return doc.error(what, "bufferView " + std::to_string(view) + " does not exist");
    const tinygltf::BufferView& bv = m.bufferViews[static_cast<size_t>(view)];
    const std::string bvName = object("bufferViews", view);
    if (bv.buffer < 0 || static_cast<size_t>(bv.buffer) >= m.buffers.size())
      return doc.error(bvName, "buffer " + std::to_string(bv.buffer) + " does not exist");
    const auto& data = m.buffers[static_cast<size_t>(bv.buffer)].data;
    if (bv.byteOffset > data.size() || bv.byteLength > data.size() - bv.byteOffset)
      return doc.error(bvName, "byteOffset " + std::to_string(bv.byteOffset) + " + byteLength " +
                                   std::to_string(bv.byteLength) + " runs past " + object("buffers", bv.buffer) +
                                   " (" + std::to_string(data.size()) + " bytes)");
    if (count == 0) return data.data();
    const size_t need = offset + stride * (count - 1) + element;
    if (offset > bv.byteLength || need > bv.byteLength || stride * (count - 1) / stride != count - 1)
      return doc.error(what, "byteOffset " + std::to_string(offset) + " + " + std::to_string(count) +
                                 " elements of " + std::to_string(element) + " bytes (stride " + std::to_string(stride) +
                                 ") runs past " + bvName + " (byteLength " + std::to_string(bv.byteLength) + ")");
    return data.data() + bv.byteOffset + offset;
  };

  if (a.bufferView >= 0) {
    const auto& bv = m.bufferViews.size() > static_cast<size_t>(a.bufferView) ? m.bufferViews[static_cast<size_t>(a.bufferView)] : tinygltf::BufferView();
    const size_t stride = bv.byteStride ? bv.byteStride : elementSize;
    if (stride < elementSize) return doc.error(name, "byteStride " + std::to_string(stride) + " is smaller than an element");
    auto base = viewBytes(a.bufferView, a.byteOffset, a.count, stride, elementSize, name);
    if (!base) return base.error();
    for (size_t i = 0; i < a.count; ++i) decode(*base + i * stride, &out.values[i * static_cast<size_t>(components)]);
  }
  if (a.sparse.isSparse) {
    const auto sparseCount = static_cast<size_t>(std::max(a.sparse.count, 0));
    const int ic = a.sparse.indices.componentType;
    const size_t isize = static_cast<size_t>(tinygltf::GetComponentSizeInBytes(static_cast<uint32_t>(ic)));
    if (ic != TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE && ic != TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT && ic != TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT)
      return doc.error(name, "sparse indices componentType must be unsigned");
    auto idx = viewBytes(a.sparse.indices.bufferView, static_cast<size_t>(a.sparse.indices.byteOffset), sparseCount, isize, isize, name + ".sparse.indices");
    if (!idx) return idx.error();
    auto val = viewBytes(a.sparse.values.bufferView, static_cast<size_t>(a.sparse.values.byteOffset), sparseCount, elementSize, elementSize, name + ".sparse.values");
    if (!val) return val.error();
    for (size_t k = 0; k < sparseCount; ++k) {
      uint32_t target = 0;
      std::memcpy(&target, *idx + k * isize, isize);  // little-endian: the low bytes first
      if (target >= a.count) return doc.error(name, "sparse index " + std::to_string(target) + " ≥ count " + std::to_string(a.count));
      decode(*val + k * elementSize, &out.values[target * static_cast<size_t>(components)]);
    }
  }
  if (expect.finite)
    for (size_t i = 0; i < out.values.size(); ++i)
      if (!std::isfinite(out.values[i]))
        return doc.error(name, std::string("element ") + std::to_string(i / static_cast<size_t>(components)) +
                                   " is not finite (" + expect.use + ")");
  return out;
}

}  // namespace untangle::io
