// Writing output files safely. Every untangle output goes through here:
//  - checked before anything is written: a path that is empty, a folder, a symbolic link, a
//    device, FIFO or socket, in a folder that does not exist, or the same file as one of the
//    run's inputs (or a file an input references, such as its external .bin) is refused;
//  - written to a fresh temporary file beside the target (created exclusively, so it is never an
//    existing file or link, and two runs never share one), with the target's permissions when it
//    exists, then renamed into place: a failed write leaves no partial output and an existing
//    target unchanged, and SIGINT/SIGTERM remove the temporary files of a write in progress;
//  - several outputs of one run are written all or nothing (every temporary file complete before
//    the first rename).
#pragma once

#include <cstdint>
#include <filesystem>
#include <span>
#include <string>
#include <vector>

#include "untangle/io/result.h"

namespace untangle::io {

struct OutputFile {
  std::filesystem::path path;
  std::vector<uint8_t> bytes;
};

/// True when `a` and `b` are one file (one device and inode when both exist, else the same
/// place once links and ".." are resolved).
bool sameFile(const std::filesystem::path& a, const std::filesystem::path& b);

/// Ok when `out` may be written as an output and is none of `reserved` (the run's inputs, the
/// files they reference, its other outputs; compared as files, so links and hard links count).
Status checkOutputPath(const std::filesystem::path& out, std::span<const std::filesystem::path> reserved = {});

/// checkOutputPath for each of `outputs` against `reserved` and against the other outputs: the
/// check a run that writes several files makes before any work.
Status checkOutputPaths(std::span<const std::filesystem::path> outputs, std::span<const std::filesystem::path> reserved = {});

/// Writes every file of `files` (all or none), after checking each path against `reserved` and
/// against the other files.
Status writeFiles(std::span<const OutputFile> files, std::span<const std::filesystem::path> reserved = {});

/// The bytes of `path` (an error naming it when it cannot be read, or is a folder).
Result<std::vector<uint8_t>> readFile(const std::filesystem::path& path);

Status writeTextFile(const std::filesystem::path& out, const std::string& text,
                     std::span<const std::filesystem::path> reserved = {});

}  // namespace untangle::io
