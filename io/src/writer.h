// Internal: appending binary data to a glTF document, and writing a document to disk atomically.
#pragma once

#include <cstdint>
#include <filesystem>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "untangle/io/result.h"

namespace untangle::io {

/// Appends accessors (each with its own bufferView) to `json`, their bytes to `bin`, which is
/// the content of buffers[buffer]. The buffer's byteLength is updated by finish().
class DocumentBuilder {
 public:
  DocumentBuilder(nlohmann::ordered_json& json, std::vector<uint8_t>& bin, int buffer);

  /// `bytes` holds `count` elements of `type` ("SCALAR", "VEC3", …) of `componentType`.
  /// min/max are written when given (required for POSITION and animation inputs).
  int addAccessor(std::span<const uint8_t> bytes, int componentType, bool normalized, size_t count,
                  const char* type, const std::vector<double>& min = {},
                  const std::vector<double>& max = {}, std::optional<int> target = {});
  int addFloats(std::span<const float> values, size_t count, const char* type, bool withBounds,
                std::optional<int> target = {});
  void finish();

 private:
  nlohmann::ordered_json& json_;
  std::vector<uint8_t>& bin_;
  int buffer_;
};

/// Encodes `values` (components per element) in `componentType`: floats as float32, integers
/// with the glTF normalization when `normalized`.
std::vector<uint8_t> encode(std::span<const double> values, int componentType, bool normalized);

/// A data URI holding `bytes` (for buffers of .gltf files).
std::string dataUri(const std::vector<uint8_t>& bytes);

/// The bytes of a .glb (JSON chunk, then `bin` as the BIN chunk when non-empty) or of a .gltf
/// (JSON text; `bin` must be empty).
std::vector<uint8_t> serialize(const nlohmann::ordered_json& json, const std::vector<uint8_t>& bin, bool binary);

/// `path`'s extension in lower case (".glb", ".gltf"): file names say the format whatever their case.
std::string lowerExtension(const std::filesystem::path& path);

/// Writes to a temporary file beside `out`, then renames it into place: a failed write leaves no
/// partial output and an existing `out` unchanged.
Status writeAtomically(const std::filesystem::path& out, const std::vector<uint8_t>& bytes);

}  // namespace untangle::io
