// Writing a Clip back into its document: only the changed samplers get new accessors.
#include <algorithm>

#include "document.h"
#include "untangle/io/files.h"
#include "untangle/io/gltf.h"
#include "writer.h"

namespace untangle::io {
namespace {

using json = nlohmann::ordered_json;

bool sameTrack(const Track& a, const Track& b) {
  return a.node == b.node && a.path == b.path && a.interpolation == b.interpolation && a.times == b.times &&
         a.values == b.values && a.inTangents == b.inTangents && a.outTangents == b.outTangents;
}

const char* pathName(TrackPath p) {
  switch (p) {
    case TrackPath::Translation: return "translation";
    case TrackPath::Rotation: return "rotation";
    case TrackPath::Scale: return "scale";
    case TrackPath::Weights: return "weights";
  }
  return "";
}

const char* interpolationName(Interpolation i) {
  switch (i) {
    case Interpolation::Step: return "STEP";
    case Interpolation::Linear: return "LINEAR";
    case Interpolation::CubicSpline: return "CUBICSPLINE";
  }
  return "";
}

// The sampler output as glTF stores it: values, or (in-tangent, value, out-tangent) per key.
std::vector<double> outputValues(const Track& t) {
  if (t.interpolation != Interpolation::CubicSpline) return t.values;
  std::vector<double> out;
  const size_t c = static_cast<size_t>(t.components);
  for (size_t k = 0; k < t.times.size(); ++k)
    for (const auto* v : {&t.inTangents, &t.values, &t.outTangents})
      out.insert(out.end(), v->begin() + static_cast<std::ptrdiff_t>(k * c), v->begin() + static_cast<std::ptrdiff_t>((k + 1) * c));
  return out;
}

// Writes `track` as a new (input, output) accessor pair; the output keeps `componentType`.
std::pair<int, int> addTrackData(DocumentBuilder& builder, const Track& track, int componentType, bool normalized) {
  std::vector<float> times(track.times.begin(), track.times.end());
  const int input = builder.addFloats(times, times.size(), "SCALAR", true);
  const std::vector<double> values = outputValues(track);
  const char* type = track.path == TrackPath::Rotation ? "VEC4" : track.path == TrackPath::Weights ? "SCALAR" : "VEC3";
  const size_t count = track.path == TrackPath::Weights ? values.size() : values.size() / static_cast<size_t>(track.components);
  const int output = builder.addAccessor(encode(values, componentType, normalized), componentType, normalized, count, type);
  return {input, output};
}

// Relative URIs of buffers and images point at files beside the input; when the output goes to
// another folder they are rewritten to reach the same files from there.
void rebaseUris(json& j, const std::filesystem::path& from, const std::filesystem::path& to) {
  std::error_code e1, e2;
  const auto fromDir = std::filesystem::absolute(from, e1).parent_path(), toDir = std::filesystem::absolute(to, e2).parent_path();
  if (e1 || e2 || fromDir.lexically_normal() == toDir.lexically_normal()) return;
  for (const char* kind : {"buffers", "images"}) {
    if (!j.contains(kind) || !j[kind].is_array()) continue;
    for (auto& item : j[kind]) {
      if (!item.is_object() || !item.contains("uri") || !item["uri"].is_string()) continue;
      const std::string uri = item["uri"].get<std::string>();
      if (uri.rfind("data:", 0) == 0 || uri.find("://") != std::string::npos || (!uri.empty() && uri[0] == '/')) continue;
      item["uri"] = (fromDir / uri).lexically_normal().lexically_relative(toDir).generic_string();
    }
  }
}

// Replaces the changed tracks of animation JSON `a` (which `original` was loaded from) by those of
// `clip`; tracks without a channel become new channels.
void writeTracks(const Document& doc, const std::vector<int>& gltfNode, const Clip& original,
                 const std::vector<int>& channelOfTrack, const Clip& clip, json& a, DocumentBuilder& builder) {
  // How many channels use each sampler: a shared sampler is copied, not changed in place.
  std::vector<int> users(a["samplers"].size(), 0);
  for (const auto& ch : a["channels"]) ++users[ch["sampler"].get<size_t>()];
  for (const Track& track : clip.tracks) {
    const auto it = std::find_if(original.tracks.begin(), original.tracks.end(),
                                 [&](const Track& o) { return o.node == track.node && o.path == track.path; });
    int componentType = TINYGLTF_COMPONENT_TYPE_FLOAT;
    bool normalized = false;
    size_t sampler;
    if (it != original.tracks.end()) {
      if (sameTrack(*it, track)) continue;
      json& channel = a["channels"][static_cast<size_t>(channelOfTrack[static_cast<size_t>(it - original.tracks.begin())])];
      sampler = channel["sampler"].get<size_t>();
      const auto& output = doc.model.accessors[a["samplers"][sampler]["output"].get<size_t>()];
      componentType = output.componentType;  // normalized integer rotations stay so
      normalized = output.normalized;
      if (users[sampler] > 1) {
        --users[sampler];
        a["samplers"].push_back(a["samplers"][sampler]);
        sampler = a["samplers"].size() - 1;
        channel["sampler"] = sampler;
      }
    } else {
      a["samplers"].push_back(json::object());
      sampler = a["samplers"].size() - 1;
      a["channels"].push_back({{"sampler", sampler},
                               {"target", {{"node", gltfNode[static_cast<size_t>(track.node)]}, {"path", pathName(track.path)}}}});
    }
    const auto [input, output] = addTrackData(builder, track, componentType, normalized);
    a["samplers"][sampler]["input"] = input;
    a["samplers"][sampler]["output"] = output;
    a["samplers"][sampler]["interpolation"] = interpolationName(track.interpolation);
  }
}

}  // namespace

std::vector<std::filesystem::path> sourceFiles(const Asset& asset) {
  std::vector<std::filesystem::path> files = {asset.path};
  const json& j = asset.document->json;
  for (const char* kind : {"buffers", "images"}) {
    if (!j.contains(kind) || !j[kind].is_array()) continue;
    for (const auto& item : j[kind])
      if (item.is_object() && item.contains("uri") && item["uri"].is_string()) {
        const std::string uri = item["uri"].get<std::string>();
        if (uri.rfind("data:", 0) != 0 && uri.find("://") == std::string::npos) files.push_back(asset.path.parent_path() / decodeUri(uri));
      }
  }
  return files;
}

std::vector<std::filesystem::path> reservedFor(const Asset& asset, const SaveOptions& options) {
  std::vector<std::filesystem::path> reserved = sourceFiles(asset);
  if (options.inPlace) reserved.erase(reserved.begin());  // the input itself may be replaced, its buffers never
  return reserved;
}

Result<OutputFile> saveFile(const Asset& asset, int animation, const Clip& clip, const std::filesystem::path& out,
                            const SaveOptions& options) {
  const ClipChange change{animation, &clip};
  return saveFile(asset, {&change, 1}, out, options);
}

Result<OutputFile> saveFile(const Asset& asset, std::span<const ClipChange> changes, const std::filesystem::path& out,
                            const SaveOptions& options) {
  const Document& doc = *asset.document;
  // A .glb is written as GLB bytes, a .gltf as JSON text: a name that says otherwise is refused.
  const std::string ext = lowerExtension(out);
  if ((doc.binary && ext == ".gltf") || (!doc.binary && ext == ".glb"))
    return Error{out.string() + ": the input " + asset.path.string() + " is " + (doc.binary ? "binary glTF; name the output .glb" : "glTF JSON; name the output .gltf")};
  if (!options.inPlace && sameFile(out, asset.path))
    return Error{out.string() + ": is the input file; choose another output or pass --in-place"};
  if (auto s = checkOutputPath(out, reservedFor(asset, options)); !s) return s.error();
  json j = doc.json;
  // New data goes after the GLB's own binary chunk (buffers[0] without a uri), else into a new
  // data-URI buffer.
  const bool hasBuffers = j.contains("buffers") && j["buffers"].is_array() && !j["buffers"].empty();
  const bool intoChunk = doc.binary && (!hasBuffers || !j["buffers"][0].contains("uri"));
  std::vector<uint8_t> bin;
  if (intoChunk) {  // room for a clip's new keys reserved: appending them rarely copies the chunk again
    bin.reserve(doc.bin.size() + (1 << 20));
    bin = doc.bin;
  }
  if (!hasBuffers) j["buffers"] = json::array();
  const bool newBuffer = !intoChunk || !hasBuffers;
  if (newBuffer) j["buffers"].push_back(json::object());
  const int buffer = intoChunk ? 0 : static_cast<int>(j["buffers"].size() - 1);
  const size_t before = bin.size();
  DocumentBuilder builder(j, bin, buffer);

  static const Clip kNoClip;
  static const std::vector<int> kNoChannels;
  for (const ClipChange& change : changes) {
    const Clip* original = &kNoClip;
    const std::vector<int>* channelOfTrack = &kNoChannels;
    json* a = nullptr;
    if (change.animation >= 0) {
      const AnimationSource& source = asset.animationSources[static_cast<size_t>(change.animation)];
      original = &asset.animations[static_cast<size_t>(change.animation)];
      channelOfTrack = &source.channelOfTrack;
      a = &j["animations"][static_cast<size_t>(source.index)];
    } else if (!change.clip->tracks.empty()) {  // a file without that animation gets a new one
      j["animations"].push_back({{"name", change.clip->name}, {"samplers", json::array()}, {"channels", json::array()}});
      a = &j["animations"].back();
    }
    if (a) writeTracks(doc, asset.character.sourceIndex, *original, *channelOfTrack, *change.clip, *a, builder);
  }
  if (bin.size() == before) {
    if (newBuffer) j["buffers"].erase(static_cast<size_t>(buffer));  // nothing was added
    if (j["buffers"].empty()) j.erase("buffers");
  } else {
    builder.finish();
    if (!intoChunk) {
      j["buffers"][static_cast<size_t>(buffer)]["uri"] = dataUri(bin);
      bin.clear();
    }
  }
  rebaseUris(j, asset.path, out);
  if (doc.binary && !intoChunk) bin = doc.bin;  // the BIN chunk as it was
  return OutputFile{out, serialize(j, bin, doc.binary)};
}

Status save(const Asset& asset, int animation, const Clip& clip, const std::filesystem::path& out, const SaveOptions& options) {
  auto file = saveFile(asset, animation, clip, out, options);
  if (!file) return file.error();
  return writeFiles({&*file, 1}, reservedFor(asset, options));
}

}  // namespace untangle::io
