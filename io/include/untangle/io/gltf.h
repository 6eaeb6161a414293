// glTF 2.0 in and out: a file (.gltf with external or data-URI buffers, or .glb) becomes a
// Character with its animations as Clips; a Clip is written back into the same document.
#pragma once

#include <filesystem>
#include <memory>
#include <string>
#include <string_view>
#include <vector>

#include "untangle/core/character.h"
#include "untangle/core/clip.h"
#include "untangle/io/files.h"
#include "untangle/io/result.h"

namespace untangle::io {

struct Document;  // the file as read (JSON, binary chunk, parsed model), kept for save()

/// Per animation: for each track of the Clip, the glTF channel it came from.
struct AnimationSource {
  int index = -1;  ///< animations[index]
  std::vector<int> channelOfTrack;
};

struct Asset {
  std::filesystem::path path;
  Character character;
  std::vector<Clip> animations;  ///< every animation of the file, in file order
  std::vector<AnimationSource> animationSources;
  std::vector<std::string> warnings;  ///< things accepted but worth telling (one line each)
  std::shared_ptr<const Document> document;

  /// The animation called `nameOrIndex`, or with that decimal index; "" picks the first (or -1
  /// when the file has none). The error names the file and the choices.
  Result<int> findAnimation(std::string_view nameOrIndex) const;
};

struct LoadOptions {
  /// Follow buffer and image URIs that lead outside the file's folder (`../x.bin`, absolute paths,
  /// symbolic links out of it, other URI schemes than data:). Off: such a file is declined.
  bool allowOutsideUris = false;
};

/// Reads and checks a glTF file. Errors name the file, the glTF object (e.g. `accessors[12]`)
/// and the fault. See docs/COLLISION_POLICY.md rules 2–4 for how geometry becomes limbs.
Result<Asset> load(const std::filesystem::path& path, const LoadOptions& options = {});
/// The same from bytes in memory; `path` names the file in messages and locates external buffers.
Result<Asset> loadMemory(std::vector<uint8_t> bytes, const std::filesystem::path& path,
                         const LoadOptions& options = {});

struct SaveOptions {
  bool inPlace = false;  ///< allow `out` to be the file the asset was loaded from
};

/// Writes the asset's document to `out` with animation `animation`'s tracks replaced by `clip`'s
/// (tracks are matched by node and path; new tracks become new channels). Everything else —
/// meshes, materials, images, other animations, extensions, extras, names — is kept as it was;
/// a .glb stays a .glb. Written to a temporary file next to `out`, then renamed into place.
/// Refused before anything is written: `out` is one of sourceFiles(asset) (the input itself only
/// without inPlace), or is not a path files.h may write, or its extension says another format.
Status save(const Asset& asset, int animation, const Clip& clip, const std::filesystem::path& out,
            const SaveOptions& options = {});
/// The same checks and bytes without writing, for callers that write several outputs together
/// (writeFiles; reserve sourceFiles(asset) there too).
Result<OutputFile> saveFile(const Asset& asset, int animation, const Clip& clip, const std::filesystem::path& out,
                            const SaveOptions& options = {});
/// One animation's new tracks: `animation` indexes asset.animations (−1: a new animation).
struct ClipChange {
  int animation = -1;
  const Clip* clip = nullptr;
};
/// Several animations of one file replaced at once (e.g. every clip of a file repaired).
Result<OutputFile> saveFile(const Asset& asset, std::span<const ClipChange> changes, const std::filesystem::path& out,
                            const SaveOptions& options = {});

/// The files `asset` was read from: the file itself, then the external buffers and images it
/// references. No output may replace one of them.
std::vector<std::filesystem::path> sourceFiles(const Asset& asset);

/// Reads joint limits from a JSON file {"joint name": "free" | "fixed" | [{"axis": [x, y, z],
/// "min": degrees, "max": degrees}, ...], ...} (axes in the joint's rest frame) into `character`.
Status applyLimitsFile(const std::filesystem::path& file, Character& character);

/// Writes `character` (rigid or skinned, as built in code) with `clips` as a new .glb or .gltf
/// (by extension). Joint limits go into each node's `extras.untangle`, and are read back by load().
Status write(const Character& character, std::span<const Clip> clips,
             const std::filesystem::path& out);

}  // namespace untangle::io
