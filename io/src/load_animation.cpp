// glTF animations → Clips (docs/COLLISION_POLICY.md rule 1).
#include <cmath>
#include <cstdio>
#include <map>

#include "document.h"
#include "untangle/io/gltf.h"

namespace untangle::io {
namespace {

using tinygltf::Model;

Result<Interpolation> interpolationOf(const Document& doc, const std::string& s, const std::string& where) {
  if (s.empty() || s == "LINEAR") return Interpolation::Linear;
  if (s == "STEP") return Interpolation::Step;
  if (s == "CUBICSPLINE") return Interpolation::CubicSpline;
  return doc.error(where, "unknown interpolation " + quote(s));
}

int morphTargetCount(const Model& m, int node) {
  const int mesh = m.nodes[static_cast<size_t>(node)].mesh;
  if (mesh < 0 || static_cast<size_t>(mesh) >= m.meshes.size() || m.meshes[static_cast<size_t>(mesh)].primitives.empty()) return 0;
  return static_cast<int>(m.meshes[static_cast<size_t>(mesh)].primitives[0].targets.size());
}

Result<Track> readTrack(const Document& doc, int animation, int channel, std::vector<std::string>& warnings) {
  const Model& m = doc.model;
  const tinygltf::Animation& a = m.animations[static_cast<size_t>(animation)];
  const tinygltf::AnimationChannel& c = a.channels[static_cast<size_t>(channel)];
  const std::string where = object("animations", animation) + ".channels[" + std::to_string(channel) + "]";
  if (c.sampler < 0 || static_cast<size_t>(c.sampler) >= a.samplers.size())
    return doc.error(where, "sampler " + std::to_string(c.sampler) + " does not exist");
  const tinygltf::AnimationSampler& s = a.samplers[static_cast<size_t>(c.sampler)];
  const std::string samplerName = object("animations", animation) + ".samplers[" + std::to_string(c.sampler) + "]";

  Track track;
  track.node = c.target_node;
  if (c.target_path == "translation") track.path = TrackPath::Translation;
  else if (c.target_path == "rotation") track.path = TrackPath::Rotation;
  else if (c.target_path == "scale") track.path = TrackPath::Scale;
  else track.path = TrackPath::Weights;
  auto mode = interpolationOf(doc, s.interpolation, samplerName);
  if (!mode) return mode.error();
  track.interpolation = *mode;

  // An accessor's fault names the sampler that reads it, and so the animation.
  const std::string inputUse = "animation input of " + samplerName;
  auto input = readAccessor(doc, s.input, {{TINYGLTF_TYPE_SCALAR}, {TINYGLTF_COMPONENT_TYPE_FLOAT}, true, inputUse.c_str()});
  if (!input) return input.error();
  track.times = std::move(input->values);
  if (track.times.empty()) return doc.error(object("accessors", s.input), "animation input has no keys (" + samplerName + ")");
  if (track.times[0] < 0.0)
    return doc.error(object("accessors", s.input), "key time " + std::to_string(track.times[0]) +
                                                       " is negative (glTF requires times >= 0) (" + samplerName + ")");
  for (size_t k = 1; k < track.times.size(); ++k)
    if (!(track.times[k] > track.times[k - 1]))
      return doc.error(object("accessors", s.input), "key times are not increasing at key " + std::to_string(k) + " (" + samplerName + ")");

  const bool cubic = track.interpolation == Interpolation::CubicSpline;
  const std::vector<int> floatOrNormalized = {TINYGLTF_COMPONENT_TYPE_FLOAT, TINYGLTF_COMPONENT_TYPE_BYTE,
                                              TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE, TINYGLTF_COMPONENT_TYPE_SHORT,
                                              TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT};
  // Limits as for nodes (document.h): translations kMaxCoordinate, scales and weights kMaxScale.
  AccessorExpect expect{{}, {TINYGLTF_COMPONENT_TYPE_FLOAT}, true, "animation output"};
  switch (track.path) {
    case TrackPath::Rotation: expect.types = {TINYGLTF_TYPE_VEC4}; expect.componentTypes = floatOrNormalized; expect.use = "rotation output"; break;
    case TrackPath::Weights: expect.types = {TINYGLTF_TYPE_SCALAR}; expect.componentTypes = floatOrNormalized; expect.use = "weights output"; expect.limit = kMaxScale; break;
    case TrackPath::Scale: expect.types = {TINYGLTF_TYPE_VEC3}; expect.use = "scale output"; expect.limit = kMaxScale; break;
    case TrackPath::Translation: expect.types = {TINYGLTF_TYPE_VEC3}; expect.use = "translation output"; expect.limit = kMaxCoordinate; break;
  }
  const std::string outputUse = std::string(expect.use) + " of " + samplerName;
  expect.use = outputUse.c_str();
  auto output = readAccessor(doc, s.output, expect);
  if (!output) return output.error();
  if (const auto& acc = m.accessors[static_cast<size_t>(s.output)]; acc.componentType != TINYGLTF_COMPONENT_TYPE_FLOAT && !acc.normalized)
    return doc.error(object("accessors", s.output), "integer " + outputUse + " must be normalized");
  const size_t keys = track.times.size(), perKey = cubic ? 3 : 1;
  track.components = track.path == TrackPath::Weights ? morphTargetCount(m, c.target_node) : output->components;
  const size_t c3 = static_cast<size_t>(track.components);
  if (c3 == 0 || output->values.size() != keys * perKey * c3)
    return doc.error(object("accessors", s.output), "holds " + std::to_string(output->values.size()) + " values, " +
                                                        std::to_string(keys) + " keys need " + std::to_string(keys * perKey * c3) +
                                                        " (" + samplerName + ")");
  if (!cubic) {
    track.values = std::move(output->values);
  } else {  // glTF stores (in-tangent, value, out-tangent) per key
    for (size_t k = 0; k < keys; ++k) {
      const auto at = output->values.begin() + static_cast<std::ptrdiff_t>(3 * k * c3);
      const auto n = static_cast<std::ptrdiff_t>(c3);
      track.inTangents.insert(track.inTangents.end(), at, at + n);
      track.values.insert(track.values.end(), at + n, at + 2 * n);
      track.outTangents.insert(track.outTangents.end(), at + 2 * n, at + 3 * n);
    }
  }
  if (track.path == TrackPath::Rotation) {
    // Key values must be unit quaternions. Zero cannot be normalized: declined. Others off by more
    // than kUnitQuaternionSlack: a warning; the keys are kept as stored (Clip normalizes them when
    // it evaluates, and save writes them back unchanged). Cubic tangents are not quaternions.
    double lo = 1e300, hi = 0.0;
    size_t off = 0;
    for (size_t k = 0; k < keys; ++k) {
      const double* q = &track.values[4 * k];
      const double length = std::sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3]);
      if (length < 1e-6)
        return doc.error(object("accessors", s.output), "rotation key " + std::to_string(k) + " has length " +
                                                            std::to_string(length) + ", not a unit quaternion (" + samplerName + ")");
      lo = std::min(lo, length);
      hi = std::max(hi, length);
      if (std::abs(length - 1.0) > kUnitQuaternionSlack) ++off;
    }
    if (off > 0) {
      char line[200];
      std::snprintf(line, sizeof line, ": %s: %zu of %zu rotation keys are not unit quaternions (length %.4g..%.4g); normalized when evaluated (%s)",
                    object("accessors", s.output).c_str(), off, keys, lo, hi, samplerName.c_str());
      warnings.push_back(doc.file + line);
    }
  }
  return track;
}

}  // namespace

Status loadAnimations(const Document& doc, const std::vector<int>& toSkeleton, Asset& asset) {
  const Model& m = doc.model;
  for (size_t a = 0; a < m.animations.size(); ++a) {
    Clip clip;
    clip.name = printableName(doc, m.animations[a].name, object("animations", static_cast<int>(a)), asset.warnings);
    AnimationSource source;
    source.index = static_cast<int>(a);
    std::map<std::pair<int, std::string>, size_t> targets;  // (node, path) → first channel
    for (size_t c = 0; c < m.animations[a].channels.size(); ++c) {
      const auto& channel = m.animations[a].channels[c];
      const std::string where = doc.file + ": " + object("animations", static_cast<int>(a)) + ".channels[" + std::to_string(c) + "]";
      const std::string& path = channel.target_path;
      if (channel.target_node >= 0) {
        // glTF: "Within one animation, each target (a combination of a node and a path) MUST NOT
        // be used more than once."
        const auto [it, fresh] = targets.emplace(std::pair{channel.target_node, path}, c);
        if (!fresh)
          return Error{where + ": targets " + object("nodes", channel.target_node) + " " + quote(path) + " like channels[" +
                       std::to_string(it->second) + "] (glTF allows one channel per node and path)"};
      }
      if (path != "translation" && path != "rotation" && path != "scale" && path != "weights") {
        asset.warnings.push_back(where + ": target path " + quote(path) + " is not animated by untangle; kept as is");
        continue;
      }
      if (channel.target_node < 0) {
        asset.warnings.push_back(where + ": no target node; kept as is");
        continue;
      }
      if (static_cast<size_t>(channel.target_node) >= m.nodes.size())
        return Error{where + ": target node " + std::to_string(channel.target_node) + " does not exist"};
      if (m.nodes[static_cast<size_t>(channel.target_node)].matrix.size() == 16)
        return Error{where + ": targets " + object("nodes", channel.target_node) + ", which has a matrix (glTF animates only nodes with translation/rotation/scale)"};
      auto track = readTrack(doc, static_cast<int>(a), static_cast<int>(c), asset.warnings);
      if (!track) return track.error();
      track->node = toSkeleton[static_cast<size_t>(track->node)];
      clip.tracks.push_back(std::move(*track));
      source.channelOfTrack.push_back(static_cast<int>(c));
    }
    asset.animations.push_back(std::move(clip));
    asset.animationSources.push_back(std::move(source));
  }
  return Ok{};
}

}  // namespace untangle::io
