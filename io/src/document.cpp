#include "document.h"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <charconv>
#include <cerrno>
#include <cmath>
#include <cstdio>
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

}  // namespace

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

namespace {

// What the URIs of a file may reach: its folder (canonical), unless outside URIs are allowed.
struct UriScope {
  std::filesystem::path folder;
  bool allowOutside = false;
  std::set<std::filesystem::path> bufferFiles;  // canonical: the only files tinygltf needs to read
};

std::filesystem::path folderOf(const std::filesystem::path& file) {
  const auto parent = file.parent_path();
  return parent.empty() ? std::filesystem::path(".") : parent;
}

// True when `file` (weakly canonical, so symbolic links are followed) lies inside `folder`
// (canonical).
bool inside(const std::filesystem::path& folder, const std::filesystem::path& file) {
  std::error_code ec;
  const auto f = std::filesystem::weakly_canonical(file, ec);
  if (ec) return false;
  const auto rel = f.lexically_relative(folder);
  return !rel.empty() && *rel.begin() != ".." && !rel.is_absolute();
}

// A URI with a scheme ("http:", "file:", and also "C:"), RFC 3986 section 3.1.
bool hasScheme(const std::string& uri) {
  const size_t colon = uri.find(':');
  if (colon == std::string::npos || colon == 0 || !std::isalpha(static_cast<unsigned char>(uri[0]))) return false;
  return std::all_of(uri.begin(), uri.begin() + static_cast<std::ptrdiff_t>(colon), [](char c) {
    return std::isalnum(static_cast<unsigned char>(c)) || c == '+' || c == '-' || c == '.';
  });
}

// tinygltf's file access, confined to the scope: it looks for a file in the base folder and then
// in the current directory, and would otherwise read whatever it is pointed at.
bool scopedFileExists(const std::string& file, void* user) {
  const auto& scope = *static_cast<const UriScope*>(user);
  std::error_code ec;
  if (!std::filesystem::is_regular_file(file, ec)) return false;
  return scope.allowOutside || inside(scope.folder, file);
}
std::string scopedExpandFilePath(const std::string& file, void*) { return file; }
bool scopedReadWholeFile(std::vector<unsigned char>* out, std::string* err, const std::string& file, void* user) {
  if (!scopedFileExists(file, user)) {
    if (err) *err += "not a readable file inside the file's folder";
    return false;
  }
  // Image files are never decoded nor saved from the model (save keeps their URIs): one byte
  // stands in, so that a file listing one large image a thousand times is not read a thousand times.
  std::error_code ec;
  const auto& scope = *static_cast<const UriScope*>(user);
  if (!scope.bufferFiles.count(std::filesystem::weakly_canonical(file, ec))) {
    out->assign(1, 0);
    return true;
  }
  std::ifstream in(file, std::ios::binary);
  if (!in) {
    if (err) *err += "cannot open";
    return false;
  }
  out->assign(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
  return !in.bad();
}
bool noWriting(std::string* err, const std::string&, const std::vector<unsigned char>&, void*) {
  if (err) *err += "writing is not allowed while loading";
  return false;
}

// Finds the first key that appears twice in one object (SAX events of nlohmann::json), and
// objects with so many keys that ordered_json (which looks for each new key among the ones before
// it) would take minutes to build them: 200,000 keys in one "extras" took 40 s.
struct UniqueKeys {
  using json = nlohmann::ordered_json;
  static constexpr uint64_t kMaxComparisons = uint64_t{1} << 27;  // one object of 16,000 keys
  std::vector<std::set<std::string>> open;  // the keys of each object being read
  std::vector<std::string> under;           // the key each open object is the value of
  std::string lastKey = "(top level)";
  std::string duplicate, crowded;
  uint64_t comparisons = 0;
  bool null() { return true; }
  bool boolean(bool) { return true; }
  bool number_integer(json::number_integer_t) { return true; }
  bool number_unsigned(json::number_unsigned_t) { return true; }
  bool number_float(json::number_float_t, const json::string_t&) { return true; }
  bool string(json::string_t&) { return true; }
  bool binary(json::binary_t&) { return true; }
  bool start_object(size_t) {
    open.emplace_back();
    under.push_back(lastKey);
    return true;
  }
  bool key(json::string_t& k) {
    comparisons += open.back().size();
    if (comparisons > kMaxComparisons) crowded = under.back();
    if (!open.back().insert(k).second) duplicate = k;
    lastKey = k;
    return duplicate.empty() && crowded.empty();  // stops at the first
  }
  bool end_object() {
    open.pop_back();
    under.pop_back();
    return true;
  }
  bool start_array(size_t) { return true; }
  bool end_array() { return true; }
  bool parse_error(size_t, const std::string&, const nlohmann::detail::exception&) { return false; }  // parse() reports it
};

// A line of tinygltf's: it quotes URIs and names in full, so every word longer than kMaxQuoted
// is cut, then the line.
std::string parserLine(const std::string& line) {
  std::string out;
  for (size_t at = 0; at < line.size();) {
    const size_t end = std::min(line.find(' ', at), line.size());
    out += excerpt(std::string_view(line).substr(at, end - at));
    if (end < line.size()) out += ' ';
    at = end + 1;
  }
  return excerpt(out, kMaxParserLine);
}

bool noImageDecoding(tinygltf::Image*, const int, std::string*, std::string*, int, int,
                     const unsigned char*, int, void*) {
  return true;  // images are kept as bytes in the document; we never need their pixels
}

// Splits a GLB into its JSON text and where its BIN chunk lies in `bytes` (`bin`: offset and
// length, {0, 0} when it has none), checking the container (glTF 2.0, section 4.4).
Status splitGlb(const Document& doc, const std::vector<uint8_t>& bytes, std::string& json, std::pair<size_t, size_t>& bin) {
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
    if (chunk == 1 && type == kChunkBin) bin = {at + 8, chunkLength};
    at += 8 + chunkLength;  // chunks of unknown type are skipped, as the specification says
  }
  if (json.empty()) return doc.error("GLB", "no JSON chunk");
  return Ok{};
}

// "2.0" → {2, 0}; the glTF pattern is ^[0-9]+\.[0-9]+$.
std::optional<std::pair<unsigned, unsigned>> parseVersion(const std::string& v) {
  unsigned major = 0, minor = 0;
  const char* end = v.data() + v.size();
  auto [p, ec] = std::from_chars(v.data(), end, major);
  if (ec != std::errc() || p == v.data() || p == end || *p != '.') return std::nullopt;
  const char* q = p + 1;
  auto [r, ec2] = std::from_chars(q, end, minor);
  if (ec2 != std::errc() || r == q || r != end) return std::nullopt;
  return std::pair{major, minor};
}

// asset.version is required and names the glTF version: major 2 is read (a newer minor version
// with a warning, as the specification allows), anything else is declined, as is a minVersion
// above 2.0.
Status checkVersion(Document& doc) {
  const auto& j = doc.json;
  if (!j.contains("asset") || !j["asset"].is_object()) return doc.error("asset", "missing (glTF requires asset.version)");
  const auto& asset = j["asset"];
  if (!asset.contains("version") || !asset["version"].is_string())
    return doc.error("asset.version", "missing or not a string (glTF requires it)");
  const std::string version = asset["version"].get<std::string>();
  const auto v = parseVersion(version);
  if (!v) return doc.error("asset.version", quote(version) + " is not a version MAJOR.MINOR");
  if (v->first != 2) return doc.error("asset.version", quote(version) + " is not supported (only glTF 2.x is)");
  if (asset.contains("minVersion")) {
    const auto min = asset["minVersion"].is_string() ? parseVersion(asset["minVersion"].get<std::string>()) : std::nullopt;
    if (!min) return doc.error("asset.minVersion", "is not a version MAJOR.MINOR");
    const std::string quoted = quote(asset["minVersion"].get<std::string>());
    if (*min > *v) return doc.error("asset.minVersion", quoted + " is above asset.version " + quote(version));
    if (*min > std::pair{2u, 0u}) return doc.error("asset.minVersion", quoted + ": only glTF 2.0 is supported");
  }
  if (v->second != 0) doc.warnings.push_back(doc.file + ": asset.version: " + quote(version) + " is newer than 2.0; read as 2.0");
  return Ok{};
}

// A buffer or image URI: data: URIs are left to tinygltf; anything else must name a file inside
// the file's folder (after percent-decoding and following symbolic links) unless outside URIs are
// allowed. Buffers must exist (a missing image is only a warning, from tinygltf).
Status checkUri(const Document& doc, const std::string& name, const std::string& uri, UriScope& scope, bool buffer) {
  if (uri.rfind("data:", 0) == 0) return Ok{};
  const std::string decoded = decodeUri(uri);
  if (decoded.empty()) return doc.error(name, "URI is empty");
  if (std::any_of(decoded.begin(), decoded.end(), [](char c) { return static_cast<unsigned char>(c) < 0x20; }))
    return doc.error(name, "URI " + quote(uri) + " holds a control character after percent-decoding");
  const std::filesystem::path file = std::filesystem::path(decoded);
  const std::filesystem::path full = scope.folder / file;
  std::error_code ec;
  (void)std::filesystem::weakly_canonical(full, ec);
  if (ec) return doc.error(name, "URI " + quote(uri) + " is not a usable file name (" + ec.message() + ")");
  if (!scope.allowOutside) {
    const char* why = hasScheme(decoded) ? "is not a relative file name or a data: URI"
                      : file.is_absolute() || decoded.front() == '/' ? "is an absolute path"
                      : !inside(scope.folder, full) ? "leads outside the file's folder"
                      : nullptr;
    if (why) return doc.error(name, "URI " + quote(uri) + " " + why + "; refused (--allow-outside-uris allows it)");
  }
  if (buffer && !std::filesystem::is_regular_file(full, ec)) return doc.error(name, "file " + quote(uri) + " not found");
  if (buffer) scope.bufferFiles.insert(std::filesystem::weakly_canonical(full, ec));
  return Ok{};
}

// Integer properties of the glTF schema, all ≥ 0. tinygltf reads them into int or size_t by a
// plain cast, so 4294967296 became index 0, 1e300 anything, and -2 "none", without a word.
enum class IntKind { Index, Size };
std::optional<IntKind> integerProperty(const std::string& key) {
  static const std::set<std::string> indices = {
      "bufferView", "buffer", "mesh", "skin", "camera", "node", "sampler", "input", "output", "indices", "material",
      "source", "texture", "index", "inverseBindMatrices", "skeleton", "scene", "componentType", "mode", "count",
      "byteStride", "target", "texCoord"};
  static const std::set<std::string> sizes = {"byteOffset", "byteLength"};
  if (indices.count(key)) return IntKind::Index;
  if (sizes.count(key)) return IntKind::Size;
  return std::nullopt;
}

// "accessors[3].bufferView" from the walk's stack of keys and array positions.
std::string pathOf(const std::vector<std::pair<std::string, size_t>>& path) {
  std::string s;
  for (const auto& [key, index] : path) {
    if (key.empty()) s += "[" + std::to_string(index) + "]";
    else s += (s.empty() ? "" : ".") + excerpt(key);
  }
  return s.empty() ? "JSON" : s;
}

// Every integer property (and the node indices in children, nodes, joints, attributes and
// targets) outside extras and extensions is a whole number from 0 to 2^31 − 1 (sizes: to 2^53).
Status checkIntegers(const Document& doc, const nlohmann::ordered_json& v, std::vector<std::pair<std::string, size_t>>& path,
                     std::optional<IntKind> kind) {
  if (v.is_number() && kind) {
    // Written as an integer, too: tinygltf drops "mesh": 2.0 as if it were absent (and glTF 2.0
    // section 3.2 requires integers without a fraction or exponent).
    const double limit = *kind == IntKind::Index ? 2147483647.0 : 9007199254740992.0;
    const double x = v.is_number_unsigned() ? static_cast<double>(v.get<uint64_t>())
                     : v.is_number_integer() ? static_cast<double>(v.get<int64_t>())
                                             : -1.0;
    if (!(x >= 0.0 && x <= limit))
      return doc.error(pathOf(path), excerpt(v.dump()) + " is not a whole number from 0 to " +
                                         (*kind == IntKind::Index ? std::string("2147483647") : std::string("2^53")) +
                                         " written without a fraction or exponent");
    return Ok{};
  }
  if (v.is_object()) {
    const bool indexValues = !path.empty() && (path.back().first == "attributes" || (path.size() >= 2 && path[path.size() - 2].first == "targets"));
    for (const auto& [key, value] : v.items()) {
      if (key == "extras" || key == "extensions") continue;
      path.emplace_back(key, 0);
      auto s = checkIntegers(doc, value, path, indexValues ? std::optional(IntKind::Index) : integerProperty(key));
      path.pop_back();
      if (!s) return s;
    }
  } else if (v.is_array()) {
    const std::string& key = path.empty() ? std::string() : path.back().first;
    const bool indexElements = key == "children" || key == "nodes" || key == "joints";
    for (size_t i = 0; i < v.size(); ++i) {
      path.emplace_back("", i);
      auto s = checkIntegers(doc, v[i], path, indexElements ? std::optional(IntKind::Index) : std::nullopt);
      path.pop_back();
      if (!s) return s;
    }
  }
  return Ok{};
}

Status checkBeforeParsing(Document& doc, UriScope& scope) {
  const auto& j = doc.json;
  if (!j.is_object()) return doc.error("JSON", "the top level is not an object");
  if (auto s = checkVersion(doc); !s) return s;
  std::vector<std::pair<std::string, size_t>> path;
  if (auto s = checkIntegers(doc, j, path, std::nullopt); !s) return s;
  if (j.contains("extensionsRequired") && j["extensionsRequired"].is_array())
    for (const auto& e : j["extensionsRequired"])
      if (!e.is_string() || !understoodExtension(e.get<std::string>()))
        return doc.error("extensionsRequired", "required extension " + excerpt(e.dump()) + " is not supported");
  // Buffers are loaded whole, external ones maybe the same file many times over: bounded in all.
  if (j.contains("buffers") && j["buffers"].is_array()) {
    uint64_t total = 0;
    for (size_t i = 0; i < j["buffers"].size(); ++i) {
      const auto& b = j["buffers"][i];
      if (!b.is_object() || !b.contains("byteLength") || !b["byteLength"].is_number_unsigned()) continue;
      // The schema's minimum: tinygltf indexed an empty buffer and threw (an abort) on one.
      if (b["byteLength"].get<uint64_t>() == 0) return doc.error(object("buffers", static_cast<int>(i)), "byteLength is 0 (glTF requires at least 1)");
      total += std::min<uint64_t>(b["byteLength"].get<uint64_t>(), kMaxBufferBytes + 1);
    }
    if (total > kMaxBufferBytes)
      return doc.error("buffers", "their byteLengths add up to more than " + std::to_string(kMaxBufferBytes) +
                                      " bytes, the most read here");
  }
  for (const char* kind : {"buffers", "images"}) {
    if (!j.contains(kind) || !j[kind].is_array()) continue;
    const auto& list = j[kind];
    for (size_t i = 0; i < list.size(); ++i) {
      if (!list[i].is_object() || !list[i].contains("uri") || !list[i]["uri"].is_string()) continue;
      const std::string uri = list[i]["uri"].get<std::string>();
      const bool buffer = kind == std::string("buffers");
      if (auto s = checkUri(doc, object(kind, static_cast<int>(i)), uri, scope, buffer); !s) return s;
      // A buffer file of another size than its byteLength is declined before it is read (a 6 GB
      // file named by a 168-byte buffer was read whole before tinygltf said "size mismatch").
      std::error_code ec;
      const auto bytes = buffer && uri.rfind("data:", 0) != 0 ? std::filesystem::file_size(scope.folder / decodeUri(uri), ec) : 0;
      if (buffer && !ec && uri.rfind("data:", 0) != 0 && list[i].contains("byteLength") && list[i]["byteLength"].is_number_unsigned() &&
          bytes < list[i]["byteLength"].get<uint64_t>())
        return doc.error(object(kind, static_cast<int>(i)), "file " + quote(uri) + " holds " + std::to_string(bytes) +
                                                                " bytes, fewer than its byteLength " + list[i]["byteLength"].dump());
      if (buffer && !ec && uri.rfind("data:", 0) != 0 && bytes > kMaxBufferBytes)
        return doc.error(object(kind, static_cast<int>(i)), "file " + quote(uri) + " holds " + std::to_string(bytes) +
                                                                " bytes, more than the " + std::to_string(kMaxBufferBytes) + " a buffer may have");
    }
  }
  return Ok{};
}

}  // namespace

std::string excerpt(std::string_view s, size_t max) {
  std::string out;
  size_t i = 0;
  for (; i < s.size() && out.size() < max; ++i) {
    const auto c = static_cast<unsigned char>(s[i]);
    if (c == '\n') out += "\\n";
    else if (c == '\t') out += "\\t";
    else if (c < 0x20 || c == 0x7F) {
      char hex[8];
      std::snprintf(hex, sizeof hex, "\\x%02X", c);
      out += hex;
    } else {
      out += static_cast<char>(c);
    }
  }
  if (i == s.size()) return out;
  // Cut: drop a UTF-8 sequence left incomplete at the end.
  size_t lead = out.size();
  while (lead > 0 && (static_cast<unsigned char>(out[lead - 1]) & 0xC0) == 0x80) --lead;
  if (lead > 0 && (static_cast<unsigned char>(out[lead - 1]) & 0xC0) == 0xC0) {
    const auto b = static_cast<unsigned char>(out[lead - 1]);
    const size_t length = b >= 0xF0 ? 4 : b >= 0xE0 ? 3 : 2;
    if (out.size() - (lead - 1) < length) out.resize(lead - 1);
  }
  return out + "…";
}

bool nestingWithin(std::string_view text, int limit) {
  int depth = 0;
  bool inString = false;
  for (size_t i = 0; i < text.size(); ++i) {
    const char c = text[i];
    if (inString) {
      if (c == '\\') ++i;  // the escaped character cannot end the string
      else if (c == '"') inString = false;
    } else if (c == '"') {
      inString = true;
    } else if (c == '[' || c == '{') {
      if (++depth > limit) return false;
    } else if (c == ']' || c == '}') {
      --depth;
    }
  }
  return true;
}

std::string jsonShapeFault(std::string_view text) {
  // Both JSON parsers recurse per level: deep nesting would overflow the stack.
  if (!nestingWithin(text, kMaxJsonDepth)) return "nested deeper than " + std::to_string(kMaxJsonDepth) + " levels";
  // A SAX pass (nlohmann's parse callbacks take quadratic time on long arrays of objects).
  UniqueKeys keys;
  nlohmann::ordered_json::sax_parse(text.begin(), text.end(), &keys);
  if (!keys.duplicate.empty()) return "key " + quote(keys.duplicate) + " appears twice in one object (keys must be unique)";
  if (!keys.crowded.empty())
    return "objects hold too many keys to read in reasonable time (the one under " + quote(keys.crowded) + " had reached " +
           std::to_string(keys.open.back().size()) + "; glTF's hold a few dozen)";
  return "";
}

std::string printableName(const Document& doc, const std::string& name, const std::string& object, std::vector<std::string>& warnings) {
  std::string out = name;
  bool changed = false;
  for (char& c : out)
    if (static_cast<unsigned char>(c) < 0x20 || c == 0x7f) c = '?', changed = true;
  if (changed) warnings.push_back(doc.file + ": " + object + ": the name holds control characters; shown and matched as " + quote(out));
  return out;
}

Result<std::vector<uint8_t>> readFile(const std::filesystem::path& path) {
  // O_NONBLOCK: a FIFO without a writer must not hang the open; only regular files are read.
  const int fd = ::open(path.c_str(), O_RDONLY | O_NONBLOCK | O_CLOEXEC);
  if (fd < 0) return Error{path.string() + ": cannot open the file: " + std::strerror(errno)};
  struct Closer {
    int fd;
    ~Closer() { ::close(fd); }
  } closer{fd};
  struct stat st {};
  if (::fstat(fd, &st) != 0) return Error{path.string() + ": cannot read: " + std::strerror(errno)};
  if (S_ISDIR(st.st_mode)) return Error{path.string() + ": is a folder, not a file"};
  if (!S_ISREG(st.st_mode)) return Error{path.string() + ": is not a regular file (a device, FIFO or socket); untangle reads files only"};
  if (static_cast<uint64_t>(st.st_size) > kMaxFileBytes)
    return Error{path.string() + ": " + std::to_string(st.st_size) + " bytes, more than the " + std::to_string(kMaxFileBytes) +
                 " a glTF file (or a limits or policy file) may have"};
  std::vector<uint8_t> bytes(static_cast<size_t>(st.st_size));
  for (size_t done = 0; done < bytes.size();) {
    const ssize_t n = ::read(fd, bytes.data() + done, bytes.size() - done);
    if (n < 0 && errno == EINTR) continue;
    if (n < 0) return Error{path.string() + ": read error: " + std::strerror(errno)};
    if (n == 0) {  // the file shrank while being read
      bytes.resize(done);
      break;
    }
    done += static_cast<size_t>(n);
  }
  return bytes;
}

Result<std::shared_ptr<Document>> readDocument(std::vector<uint8_t> content, const std::filesystem::path& path,
                                               const LoadOptions& options) {
  auto doc = std::make_shared<Document>();
  doc->path = path;
  doc->file = path.string();
  const std::vector<uint8_t>* bytes = &content;
  // A .glb, or anything starting with the GLB magic, is read as a binary container.
  doc->binary = path.extension() == ".glb" || (bytes->size() >= 4 && readU32(*bytes, 0) == kGlbMagic);
  std::string json;
  std::pair<size_t, size_t> bin{0, 0};  // the BIN chunk's offset and length in content
  if (doc->binary) {
    if (auto s = splitGlb(*doc, *bytes, json, bin); !s) return s.error();
  } else {
    json.assign(bytes->begin(), bytes->end());
  }
  // glTF 2.0 section 3.2: UTF-8 without a BOM, unique keys in every object (tinygltf and
  // nlohmann would each keep one of two "nodes" arrays, maybe not the same one).
  if (json.rfind("\xEF\xBB\xBF", 0) == 0) return doc->error("JSON", "starts with a byte order mark (glTF requires UTF-8 without one)");
  if (const std::string fault = jsonShapeFault(json); !fault.empty()) return doc->error("JSON", fault);
  try {
    doc->json = nlohmann::ordered_json::parse(json);
  } catch (const nlohmann::ordered_json::parse_error& e) {
    return doc->error("JSON", "not valid JSON (at byte " + std::to_string(e.byte) + ")");
  } catch (const nlohmann::ordered_json::exception&) {
    return doc->error("JSON", "not valid JSON (a number out of range?)");
  }
  UriScope scope;
  std::error_code ec;
  scope.folder = std::filesystem::weakly_canonical(folderOf(path), ec);
  if (ec) scope.folder = folderOf(path).lexically_normal();
  scope.allowOutside = options.allowOutsideUris;
  if (auto s = checkBeforeParsing(*doc, scope); !s) return s.error();

  tinygltf::TinyGLTF parser;
  parser.SetImageLoader(noImageDecoding, nullptr);
  parser.SetFsCallbacks({scopedFileExists, scopedExpandFilePath, scopedReadWholeFile, noWriting, &scope});
  std::string err, warn;
  const std::string base = path.parent_path().string();
  bool parsed = false;
  try {  // a fault the checks above do not foresee must not abort the command
    parsed = doc->binary ? parser.LoadBinaryFromMemory(&doc->model, &err, &warn, bytes->data(), static_cast<unsigned>(bytes->size()), base)
                         : parser.LoadASCIIFromString(&doc->model, &err, &warn, json.data(), static_cast<unsigned>(json.size()), base);
  } catch (const std::exception& e) {
    return doc->error("glTF", std::string("rejected by the glTF parser (it failed with: ") + e.what() + ")");
  }
  if (!parsed) {
    std::string first = err.substr(0, err.find('\n'));
    return doc->error("glTF", first.empty() ? "rejected by the glTF parser" : parserLine(first));
  }
  // tinygltf's warnings (a missing image, an unknown property...): one line each, once each.
  std::set<std::string> seen;
  for (size_t at = 0; at < warn.size();) {
    const size_t end = std::min(warn.find('\n', at), warn.size());
    const std::string line = warn.substr(at, end - at);
    at = end + 1;
    if (line.empty() || !seen.insert(line).second) continue;
    doc->warnings.push_back(doc->file + ": glTF parser: " + parserLine(line));
  }
  // The BIN chunk kept in content's own pages, moved to its front: no copy of its size to touch
  // (a first touch of a page costs 10-25 us under some hypervisors). Copied when what comes
  // before it (the JSON) is larger, so that the document does not keep that room.
  const auto from = content.begin() + static_cast<std::ptrdiff_t>(bin.first);
  if (bin.first >= bin.second) {  // no BIN chunk ({0, 0}): nothing kept
    doc->bin.assign(from, from + static_cast<std::ptrdiff_t>(bin.second));
  } else {
    content.erase(content.begin(), from);
    content.resize(bin.second);
    doc->bin = std::move(content);
  }
  return doc;
}

Status spend(const Document& doc, size_t values, const std::string& object, const char* use) {
  if (values > kMaxValuesRead - doc.valuesRead)
    return doc.error(object, std::string(use) + ": more than " + std::to_string(kMaxValuesRead) +
                                 " values read or made from the file's accessors in all (data shared by many meshes, nodes or morph targets?)");
  doc.valuesRead += values;
  return Ok{};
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
    // offset + stride·(count − 1) + element ≤ byteLength, without overflowing size_t.
    const size_t room = offset <= bv.byteLength ? bv.byteLength - offset : 0;
    if (offset > bv.byteLength || element > room || count - 1 > (room - element) / stride)
      return doc.error(what, "byteOffset " + std::to_string(offset) + " + " + std::to_string(count) +
                                 " elements of " + std::to_string(element) + " bytes (stride " + std::to_string(stride) +
                                 ") runs past " + bvName + " (byteLength " + std::to_string(bv.byteLength) + ")");
    return data.data() + bv.byteOffset + offset;
  };

  // Every range is checked before the values are allocated.
  const uint8_t* dense = nullptr;
  size_t stride = elementSize;
  if (a.bufferView >= 0) {
    const auto& bv = m.bufferViews.size() > static_cast<size_t>(a.bufferView) ? m.bufferViews[static_cast<size_t>(a.bufferView)] : tinygltf::BufferView();
    stride = bv.byteStride ? bv.byteStride : elementSize;
    if (stride < elementSize) return doc.error(name, "byteStride " + std::to_string(stride) + " is smaller than an element");
    auto base = viewBytes(a.bufferView, a.byteOffset, a.count, stride, elementSize, name);
    if (!base) return base.error();
    dense = *base;
  }
  const uint8_t* sparseIndices = nullptr;
  const uint8_t* sparseValues = nullptr;
  size_t sparseCount = 0, isize = 0;
  if (a.sparse.isSparse) {
    const int ic = a.sparse.indices.componentType;
    if (ic != TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE && ic != TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT && ic != TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT)
      return doc.error(name, "sparse indices componentType must be unsigned");
    isize = static_cast<size_t>(tinygltf::GetComponentSizeInBytes(static_cast<uint32_t>(ic)));
    if (a.sparse.count < 1 || static_cast<size_t>(a.sparse.count) > a.count)
      return doc.error(name, "sparse count " + std::to_string(a.sparse.count) + " is not within 1..count " + std::to_string(a.count));
    sparseCount = static_cast<size_t>(a.sparse.count);
    if (a.sparse.indices.byteOffset < 0 || a.sparse.values.byteOffset < 0) return doc.error(name, "sparse byteOffset is negative");
    auto idx = viewBytes(a.sparse.indices.bufferView, static_cast<size_t>(a.sparse.indices.byteOffset), sparseCount, isize, isize, name + ".sparse.indices");
    if (!idx) return idx.error();
    auto val = viewBytes(a.sparse.values.bufferView, static_cast<size_t>(a.sparse.values.byteOffset), sparseCount, elementSize, elementSize, name + ".sparse.values");
    if (!val) return val.error();
    sparseIndices = *idx;
    sparseValues = *val;
  }

  // Bounded before anything is allocated: accessors without a bufferView (zeros, maybe sparse)
  // have no bytes in the file that would bound their count.
  if (a.count > kMaxAccessorValues / static_cast<size_t>(components))
    return doc.error(name, "count " + std::to_string(a.count) + " × " + std::to_string(components) +
                               " components is more than the " + std::to_string(kMaxAccessorValues) +
                               " values an accessor may hold here (" + expect.use + ")");
  if (auto s = spend(doc, a.count * static_cast<size_t>(components), name, expect.use); !s) return s.error();
  out.values.assign(a.count * static_cast<size_t>(components), 0.0);
  if (dense)
    for (size_t i = 0; i < a.count; ++i) decode(dense + i * stride, &out.values[i * static_cast<size_t>(components)]);
  if (sparseIndices) {
    const uint8_t* const idx = sparseIndices;
    const uint8_t* const val = sparseValues;
    for (size_t k = 0; k < sparseCount; ++k) {
      uint32_t target = 0;
      std::memcpy(&target, idx + k * isize, isize);  // little-endian: the low bytes first
      if (target >= a.count) return doc.error(name, "sparse index " + std::to_string(target) + " ≥ count " + std::to_string(a.count));
      decode(val + k * elementSize, &out.values[target * static_cast<size_t>(components)]);
    }
  }
  if (expect.finite)
    for (size_t i = 0; i < out.values.size(); ++i)
      if (!std::isfinite(out.values[i]))
        return doc.error(name, std::string("element ") + std::to_string(i / static_cast<size_t>(components)) +
                                   " is not finite (" + expect.use + ")");
  if (expect.limit > 0.0)
    for (size_t i = 0; i < out.values.size(); ++i)
      if (std::abs(out.values[i]) > expect.limit) {
        char line[160];
        std::snprintf(line, sizeof line, "element %zu holds %g, above the limit %g for %s (posing would overflow)",
                      i / static_cast<size_t>(components), out.values[i], expect.limit, expect.use);
        return doc.error(name, line);
      }
  return out;
}

}  // namespace untangle::io
