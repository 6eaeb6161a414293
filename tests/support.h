// Shared helpers for the tests: temporary folders, running the CLI, the glTF validator, GLB bytes.
#pragma once

#include <array>
#include <cstring>
#include <functional>
#include <sys/wait.h>
#include <unistd.h>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <optional>
#include <random>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "untangle/core/clip.h"

namespace untangle::test {

namespace fs = std::filesystem;

inline fs::path sourceDir() { return UNTANGLE_SOURCE_DIR; }
inline fs::path sharedDir() { return UNTANGLE_SHARED_DIR; }
inline fs::path cliPath() { return UNTANGLE_CLI; }

/// Each coordinate of `a` within `tol` of `b`'s.
inline void expectNear(const Vec3& a, const Vec3& b, double tol = 1e-12) {
  EXPECT_NEAR(a.x, b.x, tol);
  EXPECT_NEAR(a.y, b.y, tol);
  EXPECT_NEAR(a.z, b.z, tol);
}

/// Skips the test (with the reason) when ../shared is not beside the checkout.
#define UNTANGLE_REQUIRE_SHARED()                                                          \
  do {                                                                                     \
    if (!std::filesystem::is_directory(::untangle::test::sharedDir() / "models"))          \
      GTEST_SKIP() << "../shared/models is absent; this test reads other people's models"; \
  } while (0)

/// A fresh folder under the system temp folder, removed at the end of the test.
class TempDir {
 public:
  TempDir() {
    const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
    path_ = fs::temp_directory_path() / ("untangle-" + std::string(info->test_suite_name()) + "-" + info->name() + "-" +
                                         std::to_string(std::random_device{}()));
    fs::create_directories(path_);
  }
  ~TempDir() {
    std::error_code ec;
    fs::remove_all(path_, ec);
  }
  const fs::path& path() const { return path_; }
  fs::path operator/(const std::string& name) const { return path_ / name; }

 private:
  fs::path path_;
};

struct RunResult {
  int exitCode = -1;
  std::string out, err;
};

/// The file's bytes; a test failure (not a silent "") when it cannot be read.
inline std::string readText(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  if (!in) {
    ADD_FAILURE() << "cannot read " << p;
    return {};
  }
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}
inline std::vector<uint8_t> readBytes(const fs::path& p) {
  const std::string s = readText(p);
  return {s.begin(), s.end()};
}
inline void writeBytes(const fs::path& p, const std::vector<uint8_t>& bytes) {
  std::ofstream out(p, std::ios::binary);
  out.write(reinterpret_cast<const char*>(bytes.data()), static_cast<std::streamsize>(bytes.size()));
}
inline void writeText(const fs::path& p, const std::string& s) { writeBytes(p, {s.begin(), s.end()}); }

/// Runs a shell command line, capturing stdout and stderr.
inline RunResult run(const std::string& command) {
  static int counter = 0;
  const fs::path errFile = fs::temp_directory_path() / ("untangle-stderr-" + std::to_string(::getpid()) + "-" + std::to_string(counter++));
  RunResult r;
  FILE* pipe = ::popen((command + " 2>'" + errFile.string() + "'").c_str(), "r");
  if (!pipe) return r;
  std::array<char, 4096> buffer;
  size_t n;
  while ((n = std::fread(buffer.data(), 1, buffer.size(), pipe)) > 0) r.out.append(buffer.data(), n);
  const int status = ::pclose(pipe);
  r.exitCode = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  r.err = readText(errFile);
  fs::remove(errFile);
  return r;
}

/// Runs the untangle executable with `args`.
inline RunResult untangle(const std::string& args) { return run("'" + cliPath().string() + "' " + args); }

/// Whether script(1) (util-linux) is here to give a command a terminal.
inline bool haveScript() { return run("command -v script").exitCode == 0; }
/// Runs `command` (a shell line) on a pseudo-terminal of `columns` columns, through script(1): the
/// exit status, and in `shown` all the terminal showed (stdout and stderr, control codes kept).
inline int onTerminal(const std::string& command, int columns, std::string& shown) {
  static int counter = 0;
  const fs::path typescript = fs::temp_directory_path() / ("untangle-typescript-" + std::to_string(::getpid()) + "-" + std::to_string(counter++));
  const std::string line = "stty cols " + std::to_string(columns) + "; " + command;
  const int status = run("script -qec \"" + line + "\" '" + typescript.string() + "'").exitCode;
  shown = readText(typescript);
  fs::remove(typescript);
  return status;
}

/// Why the Khronos glTF-Validator cannot run here, or "" when it can (scripts/setup.sh installs it
/// into .tools/ when Node.js is present).
inline std::string validatorMissing() {
  if (run("command -v node >/dev/null").exitCode != 0) return "node (Node.js) is not installed";
  if (!fs::is_directory(sourceDir() / ".tools/node_modules/gltf-validator"))
    return (sourceDir() / ".tools/node_modules/gltf-validator").string() + " is absent (scripts/setup.sh installs it)";
  return {};
}

/// Skips the test, with the reason, when the validator cannot run, so that a test that validates
/// what it wrote is reported as skipped rather than passed. Like GTEST_SKIP, it returns from the
/// function it is written in (a helper: the rest of the test still runs, and the test is
/// reported skipped unless something failed).
#define UNTANGLE_REQUIRE_VALIDATOR()                                                                        \
  do {                                                                                                      \
    if (const std::string missing_ = ::untangle::test::validatorMissing(); !missing_.empty())               \
      GTEST_SKIP() << "the Khronos glTF-Validator cannot run: " << missing_ << "; written files are not validated"; \
  } while (0)

/// Error count the Khronos glTF-Validator reports for `file`, its output in `report`. The
/// validator must be there (UNTANGLE_REQUIRE_VALIDATOR); a run that gives no count, or that the
/// validator itself failed (tests/tools/validate.js prints "errors=1 validator failed"), is a test
/// failure (and returns −1).
inline int validatorErrors(const fs::path& file, std::string* report = nullptr) {
  const RunResult r = run("node '" + (sourceDir() / "tests/tools/validate.js").string() + "' '" + file.string() + "'");
  if (report) *report = r.out;
  int errors = -1;
  if (std::sscanf(r.out.c_str(), "errors=%d", &errors) != 1 || r.out.find("validator failed") != std::string::npos) {
    ADD_FAILURE() << "the glTF-Validator gave no error count for " << file << ":\n" << r.out << r.err;
    return -1;
  }
  return errors;
}

/// The JSON text and BIN chunk of a .glb; `joinGlb` makes a .glb from them.
struct GlbParts {
  std::string json;
  std::vector<uint8_t> bin;
};
inline uint32_t u32(const std::vector<uint8_t>& b, size_t at) {
  uint32_t v;
  std::memcpy(&v, b.data() + at, 4);
  return v;
}
inline GlbParts splitGlb(const std::vector<uint8_t>& b) {
  GlbParts parts;
  const uint32_t jsonLength = u32(b, 12);
  parts.json.assign(reinterpret_cast<const char*>(b.data() + 20), jsonLength);
  const size_t binAt = 20 + jsonLength;
  if (binAt + 8 <= b.size()) parts.bin.assign(b.begin() + static_cast<std::ptrdiff_t>(binAt + 8), b.begin() + static_cast<std::ptrdiff_t>(binAt + 8 + u32(b, binAt)));
  return parts;
}
inline std::vector<uint8_t> joinGlb(std::string json, std::vector<uint8_t> bin) {
  while (json.size() % 4) json += ' ';
  while (bin.size() % 4) bin.push_back(0);
  std::vector<uint8_t> out;
  auto put = [&](uint32_t v) {
    const size_t at = out.size();
    out.resize(at + 4);
    std::memcpy(out.data() + at, &v, 4);
  };
  put(0x46546C67);
  put(2);
  put(static_cast<uint32_t>(12 + 8 + json.size() + (bin.empty() ? 0 : 8 + bin.size())));
  put(static_cast<uint32_t>(json.size()));
  put(0x4E4F534A);
  out.insert(out.end(), json.begin(), json.end());
  if (!bin.empty()) {
    put(static_cast<uint32_t>(bin.size()));
    put(0x004E4942);
    out.insert(out.end(), bin.begin(), bin.end());
  }
  return out;
}

/// Every key of `before` is in `after` with bit-identical values; every other key of `after` lies
/// on a frame time t0 + j/fps (to float precision, as files store times).
inline void expectKeysKept(const Clip& before, const Clip& after, double t0, double fps) {
  for (const Track& b : before.tracks) {
    const auto it = std::find_if(after.tracks.begin(), after.tracks.end(), [&](const Track& a) { return a.node == b.node && a.path == b.path; });
    ASSERT_NE(it, after.tracks.end());
    const Track& a = *it;
    size_t k = 0;
    for (size_t i = 0; i < a.times.size(); ++i) {
      if (k < b.times.size() && a.times[i] == b.times[k]) {
        for (int c = 0; c < b.components; ++c)
          EXPECT_EQ(a.value(static_cast<int>(i))[static_cast<size_t>(c)], b.value(static_cast<int>(k))[static_cast<size_t>(c)]);
        ++k;
      } else {  // a sub-keyframe: on a frame time t0 + j/fps (as a float, as the file stores it)
        const double j = std::round((a.times[i] - t0) * fps);
        EXPECT_NEAR(a.times[i], t0 + j / fps, 1e-6) << "key at " << a.times[i] << " is not on a frame";
      }
    }
    EXPECT_EQ(k, b.times.size()) << "an animator's key is missing";
  }
}

}  // namespace untangle::test
