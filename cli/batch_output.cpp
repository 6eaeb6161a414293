#include "batch_output.h"

#include "commands.h"
#include "untangle/io/files.h"

namespace untangle::cli {
namespace fs = std::filesystem;

io::Status BatchOutputs::check(std::span<const BatchInput> loaded) const {
  std::vector<fs::path> written(perInput.begin(), perInput.end());
  if (!report.empty()) written.push_back(report);
  std::vector<fs::path> inputs = reserved;
  for (auto& f : inputFiles(loaded)) inputs.push_back(std::move(f));
  return io::checkOutputPaths(written, inputs);
}

io::Result<BatchOutputs> planOutputs(std::span<const std::string> inputs, const std::string& output, const std::string& report,
                                     std::span<const std::string> extra, bool folder) {
  BatchOutputs out;
  out.report = report;
  out.reserved.assign(inputs.begin(), inputs.end());
  for (const std::string& e : extra)
    if (!e.empty()) out.reserved.emplace_back(e);
  if (inputs.size() == 1 && !folder) {
    out.perInput.emplace_back(output);
  } else {
    std::error_code ec;
    if (!fs::is_directory(output, ec))
      return io::Error{output + (fs::exists(fs::symlink_status(output, ec)) ? ": is not a folder" : ": the folder does not exist") +
                       "; with several inputs (or solve --all), -o names the folder that receives one file per input"};
    for (size_t i = 0; i < inputs.size(); ++i) {
      out.perInput.push_back(fs::path(output) / fs::path(inputs[i]).filename());
      for (size_t k = 0; k < i; ++k)
        if (out.perInput[k].filename() == out.perInput[i].filename())
          return io::Error{inputs[k] + " and " + inputs[i] + " would both be written to " + out.perInput[i].string() +
                           "; give them different folders"};
    }
  }
  if (auto s = out.check({}); !s) return s.error();
  return out;
}

io::Result<size_t> writeOutputs(BatchRun& run, const BatchOutputs& outputs, const char* fileKey) {
  std::vector<fs::path> reserved = outputs.reserved;
  for (auto& f : inputFiles(run.inputs)) reserved.push_back(std::move(f));
  if (!outputs.report.empty()) reserved.push_back(outputs.report);
  size_t files = 0;
  for (size_t f = 0; f < run.inputs.size(); ++f) {
    std::vector<io::ClipChange> changes;
    for (const BatchJob& job : run.jobs)
      if (job.file == f && run.results[job.index].changed) changes.push_back({job.animation, &*run.results[job.index].changed});
    if (changes.empty()) continue;
    auto file = io::saveFile(*run.inputs[f].asset, changes, outputs.perInput[f]);
    const io::Status status = file ? io::writeFiles({&*file, 1}, reserved) : io::Status(file.error());
    if (!status) {
      for (const BatchJob& job : run.jobs)
        if (job.file == f && run.results[job.index].changed) {
          run.results[job.index].result = "error: " + status.error().message;
          run.results[job.index].exitCode = kBadInput;
        }
      continue;
    }
    ++files;
  }
  if (!outputs.report.empty()) {
    std::vector<fs::path> others = reserved;
    std::erase(others, outputs.report);
    others.insert(others.end(), outputs.perInput.begin(), outputs.perInput.end());
    if (auto s = io::writeTextFile(outputs.report, runsJson(run, fileKey), others); !s) return s.error();
  }
  return files;
}

}  // namespace untangle::cli
