// Where the batch commands that write files (solve, repair) write them: one output per input,
// every path checked before any work and again, against the files the inputs reference, once
// they have loaded; each input's changed clips saved together; one JSON report for the run.
#pragma once

#include <filesystem>
#include <string>
#include <vector>

#include "batch.h"

namespace untangle::cli {

struct BatchOutputs {
  std::vector<std::filesystem::path> perInput;  ///< the output of each input, in input order
  std::filesystem::path report;                 ///< empty: no report
  std::vector<std::filesystem::path> reserved;  ///< inputs and the files given with them (limits, policy)

  /// Ok when no output is an input, a file an input references (`loaded`: empty before loading),
  /// a reserved file, or another output, and each is a path io/files.h may write.
  io::Status check(std::span<const BatchInput> loaded) const;
};

/// The outputs of a run over `inputs`: `output` is the output file of a single input, or (with
/// several inputs, or `folder`) a folder that receives DIR/<input's file name> each (two inputs of
/// one name are refused). `extra` are further files the run reads (--limits, --policy).
io::Result<BatchOutputs> planOutputs(std::span<const std::string> inputs, const std::string& output, const std::string& report,
                                     std::span<const std::string> extra, bool folder = false);

/// Saves each input's changed clips (results[i].changed) into its output in one io::saveFile,
/// input by input; a save that fails turns its clips' rows into errors. Then the report
/// ({"runs": ...}, `fileKey` naming the input field) when asked. Returns the files written, or
/// the report's error.
io::Result<size_t> writeOutputs(BatchRun& run, const BatchOutputs& outputs, const char* fileKey);

}  // namespace untangle::cli
