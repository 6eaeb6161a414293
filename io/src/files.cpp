// Output files: checked paths, exclusive temporary files, all-or-nothing renames (files.h).
#include "untangle/io/files.h"

#include <array>
#include <atomic>
#include <cerrno>
#include <csignal>
#include <cstdio>
#include <cstring>
#include <mutex>

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

namespace untangle::io {
namespace fs = std::filesystem;
namespace {

std::string quoted(const fs::path& p) { return "'" + p.string() + "'"; }
std::string lastError() { return std::strerror(errno); }

// Temporary files being written, removed by the SIGINT/SIGTERM/SIGHUP handler. A fixed table of
// fixed buffers: the handler may only call async-signal-safe functions (unlink, signal, raise).
constexpr size_t kPendingSlots = 64;
constexpr size_t kPathBytes = 4096;
std::array<std::array<char, kPathBytes>, kPendingSlots> gPending{};
// A slot is free, taken (its name being filled in: the handler skips it) or armed.
enum SlotState : int { kFree, kTaken, kArmed };
std::array<std::atomic<int>, kPendingSlots> gPendingState{};

extern "C" void removePendingAndExit(int signal) {
  for (size_t i = 0; i < kPendingSlots; ++i)
    if (gPendingState[i].load() == kArmed) ::unlink(gPending[i].data());
  std::signal(signal, SIG_DFL);  // then die of the signal as the process would have
  std::raise(signal);
}

// Installs the handler once, for signals whose disposition is still the default (a program that
// handles them itself keeps its handler).
void installSignalCleanup() {
  static std::once_flag once;
  std::call_once(once, [] {
    for (int s : {SIGINT, SIGTERM, SIGHUP}) {
      struct sigaction old {};
      if (::sigaction(s, nullptr, &old) != 0 || old.sa_handler != SIG_DFL) continue;
      struct sigaction act {};
      act.sa_handler = removePendingAndExit;
      sigemptyset(&act.sa_mask);
      ::sigaction(s, &act, nullptr);
    }
  });
}

// A temporary file beside its target, registered for removal on a signal until released.
class TempFile {
 public:
  TempFile() = default;
  TempFile(const TempFile&) = delete;
  TempFile& operator=(const TempFile&) = delete;
  ~TempFile() { discard(); }

  Status create(const fs::path& target) {
    // The name starts with a dot and is cut short so that a long target name still fits NAME_MAX.
    const std::string base = target.filename().string().substr(0, 100);
    // The process id in the name: mkstemp fills the handler's own copy in place (below), so a
    // signal while it tries names would have the handler unlink the name being tried; with our
    // pid in it, that name can only be ours (or a dead process's leftover).
    path_ = (target.parent_path().empty() ? fs::path(".") : target.parent_path()) /
            ("." + base + ".untangle-" + std::to_string(::getpid()) + "-XXXXXX");
    std::string name = path_.string();
    if (name.size() >= kPathBytes) return Error{target.string() + ": cannot write: the path is too long"};
    for (size_t i = 0; i < kPendingSlots && slot_ < 0; ++i) {
      int expected = kFree;
      if (!gPendingState[i].compare_exchange_strong(expected, kTaken)) continue;
      slot_ = static_cast<int>(i);
    }
    // mkstemp fills in the name in place, so it runs on the handler's own copy: from the moment the
    // file exists the handler unlinks the right name (a signal between creation and a later copy
    // left the file behind). Without a free slot the name is not registered.
    char* registered = slot_ >= 0 ? gPending[static_cast<size_t>(slot_)].data() : name.data();
    if (slot_ >= 0) {
      std::memcpy(registered, name.c_str(), name.size() + 1);
      gPendingState[static_cast<size_t>(slot_)].store(kArmed);
    }
    fd_ = ::mkstemp(registered);  // O_CREAT | O_EXCL, mode 0600: never an existing file or link
    if (fd_ < 0) {
      releaseSlot();
      return Error{target.string() + ": cannot write: " + lastError()};
    }
    path_ = std::string(registered);
    return Ok{};
  }

  // Writes `bytes` and gives the file `target`'s permissions (and owner, where allowed) when the
  // target exists, else those of a new file under the process umask.
  Status write(const fs::path& target, const std::vector<uint8_t>& bytes) {
    for (size_t done = 0; done < bytes.size();) {
      const ssize_t n = ::write(fd_, bytes.data() + done, bytes.size() - done);
      if (n < 0 && errno == EINTR) continue;
      if (n <= 0) return Error{target.string() + ": cannot write: " + lastError()};
      done += static_cast<size_t>(n);
    }
    struct stat existing {};
    if (::stat(target.c_str(), &existing) == 0) {
      if (::fchown(fd_, existing.st_uid, existing.st_gid) != 0) {
        // Not the owner's to give (not root): the file becomes ours, as any editor's save would.
      }
      ::fchmod(fd_, existing.st_mode & 0777);  // not setuid, setgid or sticky: new contents get no privileges
    } else {
      ::fchmod(fd_, 0666 & ~processUmask());
    }
    const int fd = fd_;
    fd_ = -1;
    if (::close(fd) != 0) return Error{target.string() + ": cannot write: " + lastError()};
    return Ok{};
  }

  Status renameTo(const fs::path& target) {
    if (::rename(path_.c_str(), target.c_str()) != 0) return Error{target.string() + ": cannot replace the file: " + lastError()};
    path_.clear();
    releaseSlot();
    return Ok{};
  }

 private:
  // The process umask, from /proc (reading it with umask() means setting it, which would race
  // with other threads creating files); 022 when /proc is not there.
  static mode_t processUmask() {
    std::FILE* f = std::fopen("/proc/self/status", "r");
    unsigned mask = 022;
    if (f) {
      char line[256];
      while (std::fgets(line, sizeof line, f))
        if (std::sscanf(line, "Umask: %o", &mask) == 1) break;
      std::fclose(f);
    }
    return static_cast<mode_t>(mask);
  }
  void releaseSlot() {
    if (slot_ >= 0) gPendingState[static_cast<size_t>(slot_)].store(kFree);
    slot_ = -1;
  }
  void discard() {
    if (fd_ >= 0) ::close(fd_);
    fd_ = -1;
    if (!path_.empty()) ::unlink(path_.c_str());
    path_.clear();
    releaseSlot();
  }

  fs::path path_;
  int fd_ = -1;
  int slot_ = -1;
};

}  // namespace

bool sameFile(const fs::path& a, const fs::path& b) {
  struct stat sa {}, sb {};
  const bool ea = ::stat(a.c_str(), &sa) == 0, eb = ::stat(b.c_str(), &sb) == 0;
  if (ea && eb) return sa.st_dev == sb.st_dev && sa.st_ino == sb.st_ino;
  if (ea || eb) return false;
  // Absolute first: weakly_canonical leaves a bare relative name ("out.glb") relative, so it
  // would not meet "./out.glb" or "$PWD/out.glb".
  std::error_code e1, e2, e3, e4;
  const fs::path ca = fs::weakly_canonical(fs::absolute(a, e1), e2), cb = fs::weakly_canonical(fs::absolute(b, e3), e4);
  return !e1 && !e2 && !e3 && !e4 && ca.lexically_normal() == cb.lexically_normal();
}

Status checkOutputPath(const fs::path& out, std::span<const fs::path> reserved) {
  if (out.empty()) return Error{"untangle: an output path is empty"};
  const std::string name = out.string();
  if (!out.has_filename()) return Error{name + ": names a folder, not a file"};
  struct stat st {};
  if (::lstat(out.c_str(), &st) == 0) {
    if (S_ISLNK(st.st_mode))
      return Error{name + ": is a symbolic link; untangle does not write through links (name the file itself, or another path)"};
    if (S_ISDIR(st.st_mode)) return Error{name + ": is a folder, not a file"};
    if (!S_ISREG(st.st_mode)) return Error{name + ": is not a regular file (a device, FIFO or socket); it is not replaced"};
  } else if (errno != ENOENT) {
    return Error{name + ": cannot write: " + lastError()};
  }
  const fs::path folder = out.parent_path().empty() ? fs::path(".") : out.parent_path();
  struct stat fst {};
  if (::stat(folder.c_str(), &fst) != 0 || !S_ISDIR(fst.st_mode))
    return Error{name + ": the folder " + quoted(folder) + " does not exist"};
  if (::access(folder.c_str(), W_OK) != 0) return Error{name + ": the folder " + quoted(folder) + " is not writable: " + lastError()};
  for (const fs::path& r : reserved)
    if (sameFile(out, r)) return Error{name + ": is the same file as " + quoted(r) + ", which this run reads or writes; choose another output"};
  return Ok{};
}

Status checkOutputPaths(std::span<const fs::path> outputs, std::span<const fs::path> reserved) {
  for (size_t i = 0; i < outputs.size(); ++i) {
    std::vector<fs::path> others(reserved.begin(), reserved.end());
    for (size_t k = 0; k < outputs.size(); ++k)
      if (k != i) others.push_back(outputs[k]);
    if (auto s = checkOutputPath(outputs[i], others); !s) return s;
  }
  return Ok{};
}

Status writeFiles(std::span<const OutputFile> files, std::span<const fs::path> reserved) {
  std::vector<fs::path> paths;
  for (const OutputFile& f : files) paths.push_back(f.path);
  if (auto s = checkOutputPaths(paths, reserved); !s) return s;
  installSignalCleanup();
  std::vector<TempFile> temps(files.size());
  for (size_t i = 0; i < files.size(); ++i) {
    if (auto s = temps[i].create(files[i].path); !s) return s;
    if (auto s = temps[i].write(files[i].path, files[i].bytes); !s) return s;
  }
  for (size_t i = 0; i < files.size(); ++i)
    if (auto s = temps[i].renameTo(files[i].path); !s) return s;
  return Ok{};
}

Status writeTextFile(const fs::path& out, const std::string& text, std::span<const fs::path> reserved) {
  const OutputFile file{out, {text.begin(), text.end()}};
  return writeFiles({&file, 1}, reserved);
}

}  // namespace untangle::io
