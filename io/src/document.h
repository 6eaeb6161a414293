// Internal: a glTF file as read, and reading its accessors with bounds and value checks.
#pragma once

#include <cstdint>
#include <filesystem>
#include <memory>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>
#include <tiny_gltf.h>

#include "untangle/io/result.h"

namespace untangle::io {

struct Document {
  std::filesystem::path path;
  std::string file;  ///< the path as shown in messages
  bool binary = false;
  nlohmann::ordered_json json;  ///< the JSON exactly as read (key order kept), patched by save()
  std::vector<uint8_t> bin;     ///< the GLB BIN chunk (empty for .gltf or a GLB without one)
  tinygltf::Model model;        ///< the parsed model (buffers loaded; images not decoded)

  Error error(const std::string& object, const std::string& fault) const {
    return {file + ": " + object + ": " + fault};
  }
};

/// Reads the container (GLB header and chunks, or JSON text), checks what tinygltf would accept
/// silently or report unclearly (required extensions, missing buffer files), then parses.
/// `bytes` are the file's content; `path` names it in messages and locates external buffers.
Result<std::shared_ptr<Document>> readDocument(std::vector<uint8_t> bytes, const std::filesystem::path& path);
Result<std::vector<uint8_t>> readFile(const std::filesystem::path& path);

/// Values of one accessor as doubles, `components` per element (normalized integers decoded as
/// the glTF specification says; sparse substitution applied).
struct AccessorData {
  int components = 0;
  std::vector<double> values;
  size_t count() const { return components ? values.size() / static_cast<size_t>(components) : 0; }
};

struct AccessorExpect {
  std::vector<int> types;           ///< allowed TINYGLTF_TYPE_* (empty: any)
  std::vector<int> componentTypes;  ///< allowed TINYGLTF_COMPONENT_TYPE_* (empty: any)
  bool finite = true;               ///< reject NaN and infinities
  const char* use = "";             ///< what the accessor is read for, e.g. "POSITION"
};

Result<AccessorData> readAccessor(const Document& doc, int index, const AccessorExpect& expect);

/// "accessors[12]" and friends.
inline std::string object(const char* kind, int index) {
  return std::string(kind) + "[" + std::to_string(index) + "]";
}

}  // namespace untangle::io
