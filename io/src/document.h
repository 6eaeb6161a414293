// Internal: a glTF file as read, and reading its accessors with bounds and value checks.
#pragma once

#include <cstdint>
#include <filesystem>
#include <memory>
#include <string>
#include <string_view>
#include <vector>

#include <nlohmann/json.hpp>
#include <tiny_gltf.h>

#include "untangle/io/gltf.h"
#include "untangle/io/files.h"
#include "untangle/io/result.h"

namespace untangle::io {

// Limits on what a file may hold, far beyond any real character, so that hostile or broken files
// are declined with a message instead of exhausting memory or the stack, or overflowing float
// arithmetic later (Embree, skinning):
/// JSON nesting (objects and arrays), checked on the text before any parser recurses into it.
inline constexpr int kMaxJsonDepth = 512;
/// Values (elements × components) in one accessor: 2^26 = 67,108,864 (22 million VEC3).
inline constexpr size_t kMaxAccessorValues = size_t{1} << 26;
/// Values read from all accessors of one file, counted each time one is read: 2^25 = 33,554,432
/// (a small file may use one accessor for thousands of mesh instances, primitives or morph
/// targets; 2^27 let a 1.5 MB file take 73 s and 3.8 GB; the 2M-triangle humanoid reads 12M).
inline constexpr size_t kMaxValuesRead = size_t{1} << 25;
/// Bytes of all buffers (byteLength summed; several buffers may name one large file): 2 GiB.
inline constexpr uint64_t kMaxBufferBytes = uint64_t{1} << 31;
/// Bytes of one file read (a .glb, .gltf, limits or policy file; a GLB's length field is 32 bits).
inline constexpr uint64_t kMaxFileBytes = uint64_t{1} << 32;
/// |coordinate| of positions, morph target deltas and translations (rest, animated, matrices).
inline constexpr double kMaxCoordinate = 1e9;
/// |scale| (rest, animated), |entries| of the 3×3 part of matrices, |morph weights|.
inline constexpr double kMaxScale = 1e6;
/// Limbs (nodes with triangles) of one character: the pair policy holds a table of limbs² and
/// tests every pair at rest, so 1,024 limbs are a million pairs (about 30 s for 1,000 identical
/// overlapping limbs); RecursiveSkeletons, the largest real file here, has 840.
inline constexpr int kMaxLimbs = 1024;
/// Rotations whose length differs from 1 by more than this get a warning: a node's is normalized,
/// animation keys are kept as stored (Clip normalizes them when sampling, save writes them back
/// unchanged). Below length 1e-6 they are declined.
inline constexpr double kUnitQuaternionSlack = 1e-3;
/// Quoted strings from the file (URIs, names) are cut to this many bytes in messages.
inline constexpr size_t kMaxQuoted = 80;
/// A line of tinygltf's (which may itself quote the file) is cut to this many bytes.
inline constexpr size_t kMaxParserLine = 200;

/// `s` for a message: control characters escaped, cut to `max` bytes (at a UTF-8 character
/// boundary) with "…" appended when it was longer.
std::string excerpt(std::string_view s, size_t max = kMaxQuoted);
/// A name from the file as untangle shows and matches it: control characters (newlines, ESC,
/// NUL) become '?', so a name cannot break a line of output or steer the terminal. Adds a warning
/// naming `object` to `warnings` when it changed anything.
std::string printableName(const Document& doc, const std::string& name, const std::string& object, std::vector<std::string>& warnings);
/// `'excerpt(s)'`.
inline std::string quote(std::string_view s) { return "'" + excerpt(s) + "'"; }
/// True when `text` nests objects and arrays (outside strings) at most `limit` levels deep.
bool nestingWithin(std::string_view text, int limit);
/// Why JSON `text` must not be parsed, or "": nested deeper than kMaxJsonDepth, a key twice in
/// one object, or objects with so many keys that building ordered_json would take minutes.
/// Invalid JSON is left to the parser to report.
std::string jsonShapeFault(std::string_view text);

struct Document {
  std::filesystem::path path;
  std::string file;  ///< the path as shown in messages
  bool binary = false;
  nlohmann::ordered_json json;  ///< the JSON exactly as read (key order kept), patched by save()
  std::vector<uint8_t> bin;     ///< the GLB BIN chunk (empty for .gltf or a GLB without one)
  tinygltf::Model model;        ///< the parsed model (buffers loaded; images not decoded)
  std::vector<std::string> warnings;  ///< "FILE: OBJECT: ..." lines found while reading
  mutable size_t valuesRead = 0;      ///< by readAccessor, bounded by kMaxValuesRead

  Error error(const std::string& object, const std::string& fault) const {
    return {file + ": " + object + ": " + fault};
  }
};

/// Reads the container (GLB header and chunks, or JSON text), checks what tinygltf would accept
/// silently or report unclearly (required extensions, missing buffer files), then parses.
/// `bytes` are the file's content; `path` names it in messages and locates external buffers.
/// URIs leading outside the file's folder are declined unless `options.allowOutsideUris`.
Result<std::shared_ptr<Document>> readDocument(std::vector<uint8_t> bytes, const std::filesystem::path& path,
                                               const LoadOptions& options = {});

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
  double limit = 0.0;               ///< reject values of larger magnitude (0: no limit)
};

Result<AccessorData> readAccessor(const Document& doc, int index, const AccessorExpect& expect);
/// Counts `values` (decoded or made, e.g. a skin's matrices copied into each of its instances)
/// against kMaxValuesRead; the error names `object` and `use`.
Status spend(const Document& doc, size_t values, const std::string& object, const char* use);

/// Percent-decoding of a relative URI (glTF URIs are RFC 3986).
std::string decodeUri(const std::string& uri);

/// "accessors[12]" and friends.
inline std::string object(const char* kind, int index) {
  return std::string(kind) + "[" + std::to_string(index) + "]";
}

}  // namespace untangle::io
