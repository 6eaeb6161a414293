// io/files.h: what an output may not replace, and how it is written (exclusive temporary files,
// the target's permissions, all or nothing, concurrent runs, a signal in the middle of a write).
#include <csignal>
#include <thread>

#include <sys/stat.h>
#include <sys/wait.h>

#include "support.h"
#include "untangle/io/files.h"

namespace untangle {
namespace {

namespace fs = std::filesystem;

std::vector<fs::path> leftovers(const fs::path& dir) {
  std::vector<fs::path> temps;
  for (const auto& e : fs::directory_iterator(dir))
    if (e.path().filename().string().find(".untangle-") != std::string::npos) temps.push_back(e.path());
  return temps;
}

TEST(OutputFiles, RefusesLinksDevicesFoldersAndReservedFiles) {
  test::TempDir dir;
  test::writeText(dir / "input.glb", "input");
  test::writeText(dir / "victim.txt", "victim");
  fs::create_symlink(dir / "victim.txt", dir / "link.json");
  fs::create_symlink(dir / "loop1", dir / "loop2");
  fs::create_symlink(dir / "loop2", dir / "loop1");
  fs::create_hard_link(dir / "input.glb", dir / "hard.glb");
  ASSERT_EQ(::mkfifo((dir / "fifo").c_str(), 0644), 0);
  const std::vector<fs::path> inputs = {dir / "input.glb"};
  const std::pair<fs::path, const char*> refused[] = {
      {"", "empty"},
      {dir / "link.json", "symbolic link"},
      {dir / "loop1", "symbolic link"},
      {dir / "fifo", "not a regular file"},
      {"/dev/null", "not a regular file"},
      {dir.path(), "folder"},
      {dir / "missing" / "x.json", "does not exist"},
      {dir / std::string(300, 'a') / "x.json", ""},
      {dir / "input.glb", "same file"},
      {dir / "hard.glb", "same file"},
      {dir / "." / "input.glb", "same file"},
  };
  for (const auto& [path, why] : refused) {
    const io::Status s = io::writeTextFile(path, "{}", inputs);
    ASSERT_FALSE(s.ok()) << path;
    EXPECT_NE(s.error().message.find(why), std::string::npos) << s.error().message;
    EXPECT_EQ(s.error().message.find("Success"), std::string::npos) << s.error().message;
  }
  EXPECT_EQ(test::readText(dir / "victim.txt"), "victim");
  EXPECT_EQ(test::readText(dir / "input.glb"), "input");
  EXPECT_TRUE(leftovers(dir.path()).empty());
}

TEST(OutputFiles, KeepsTheTargetsPermissionsAndGivesNewFilesTheUmasks) {
  test::TempDir dir;
  test::writeText(dir / "private.json", "old");
  fs::permissions(dir / "private.json", fs::perms::owner_read | fs::perms::owner_write);
  ASSERT_TRUE(io::writeTextFile(dir / "private.json", "new").ok());
  EXPECT_EQ(test::readText(dir / "private.json"), "new");
  EXPECT_EQ(fs::status(dir / "private.json").permissions() & fs::perms::all, fs::perms::owner_read | fs::perms::owner_write);

  const mode_t before = ::umask(027);
  ASSERT_TRUE(io::writeTextFile(dir / "fresh.json", "x").ok());
  ::umask(before);
  struct stat st {};
  ASSERT_EQ(::stat((dir / "fresh.json").c_str(), &st), 0);
  EXPECT_EQ(st.st_mode & 0777, 0640u);  // 0666 under umask 027, as any new file
}

TEST(OutputFiles, ReplacingASetuidFileGivesTheNewContentsNoPrivileges) {
  test::TempDir dir;
  test::writeText(dir / "tool", "old");
  ASSERT_EQ(::chmod((dir / "tool").c_str(), 04755), 0);
  ASSERT_TRUE(io::writeTextFile(dir / "tool", "new").ok());
  struct stat st {};
  ASSERT_EQ(::stat((dir / "tool").c_str(), &st), 0);
  EXPECT_EQ(st.st_mode & 07777, 0755u);
}

TEST(OutputFiles, TwoSpellingsOfOneNewFileAreOneFile) {
  test::TempDir dir;
  const fs::path here = fs::current_path();
  fs::current_path(dir.path());
  EXPECT_TRUE(io::sameFile("out.glb", "./out.glb"));
  EXPECT_TRUE(io::sameFile("out.glb", dir / "out.glb"));
  EXPECT_FALSE(io::sameFile("out.glb", "out.json"));
  const io::OutputFile twice[] = {{"out.glb", {'1'}}, {"./out.glb", {'2'}}};
  EXPECT_FALSE(io::writeFiles(twice).ok());
  fs::current_path(here);
  EXPECT_FALSE(fs::exists(dir / "out.glb"));
}

TEST(OutputFiles, NeverFollowsALinkAtTheOldTemporaryName) {
  test::TempDir dir;
  test::writeText(dir / "victim.txt", "victim");
  fs::create_symlink(dir / "victim.txt", dir / "out.glb.untangle-tmp");  // the name earlier versions used
  ASSERT_TRUE(io::writeTextFile(dir / "out.glb", "output").ok());
  EXPECT_EQ(test::readText(dir / "victim.txt"), "victim");
  EXPECT_EQ(test::readText(dir / "out.glb"), "output");
}

TEST(OutputFiles, SeveralFilesAllOrNothing) {
  test::TempDir dir;
  test::writeText(dir / "a.json", "old a");
  const io::OutputFile bad[] = {{dir / "a.json", {'n', 'e', 'w'}}, {dir / "missing" / "b.json", {'b'}}};
  EXPECT_FALSE(io::writeFiles(bad).ok());
  EXPECT_EQ(test::readText(dir / "a.json"), "old a");
  const io::OutputFile twice[] = {{dir / "c.json", {'1'}}, {dir / "." / "c.json", {'2'}}};
  const io::Status s = io::writeFiles(twice);
  ASSERT_FALSE(s.ok());
  EXPECT_NE(s.error().message.find("same file"), std::string::npos) << s.error().message;
  EXPECT_FALSE(fs::exists(dir / "c.json"));
  EXPECT_TRUE(leftovers(dir.path()).empty());
}

TEST(OutputFiles, ConcurrentWritersEachLeaveACompleteFile) {
  test::TempDir dir;
  std::vector<std::thread> writers;
  std::vector<int> ok(8, 0);
  for (int w = 0; w < 8; ++w)
    writers.emplace_back([&, w] {
      const std::string text(100000, static_cast<char>('a' + w));
      for (int k = 0; k < 20; ++k) ok[static_cast<size_t>(w)] += io::writeTextFile(dir / "out.json", text).ok();
    });
  for (auto& t : writers) t.join();
  for (int n : ok) EXPECT_EQ(n, 20);
  const std::string last = test::readText(dir / "out.json");
  ASSERT_EQ(last.size(), 100000u);
  EXPECT_EQ(last.find_first_not_of(last[0]), std::string::npos) << "two writers' bytes mixed in one file";
  EXPECT_TRUE(leftovers(dir.path()).empty());
}

TEST(OutputFiles, ASignalDuringAWriteRemovesTheTemporaryFile) {
  test::TempDir dir;
  const pid_t child = ::fork();
  ASSERT_GE(child, 0);
  if (child == 0) {
    // Sends SIGTERM to this process as soon as the temporary file appears.
    std::thread watcher([&] {
      for (;;) {
        if (!leftovers(dir.path()).empty()) ::kill(::getpid(), SIGTERM);
        std::this_thread::sleep_for(std::chrono::microseconds(200));
      }
    });
    watcher.detach();
    const std::string big(size_t{256} << 20, 'x');  // long enough to be caught in the middle
    (void)io::writeTextFile(dir / "out.bin", big);
    ::_exit(0);  // the write finished first: the parent's checks fail
  }
  int status = 0;
  ASSERT_EQ(::waitpid(child, &status, 0), child);
  ASSERT_TRUE(WIFSIGNALED(status)) << "the child was not stopped by the signal";
  EXPECT_EQ(WTERMSIG(status), SIGTERM);
  EXPECT_FALSE(fs::exists(dir / "out.bin"));
  EXPECT_TRUE(leftovers(dir.path()).empty()) << leftovers(dir.path()).front();
}

}  // namespace
}  // namespace untangle
