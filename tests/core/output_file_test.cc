// Output files that never lie (modules/core/output_file.h): renamed into
// place when committed, kept as NAME.partial.EXT with whole contents when
// not, removed when a write failed, written directly to a device.
#include "modules/core/output_file.h"

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <string>

#include <gtest/gtest.h>

#include "modules/core/csv.h"
#include "modules/core/errors.h"

namespace retrotrack {
namespace {

namespace fs = std::filesystem;

class OutputFileTest : public testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::path(RETROTRACK_BINARY_DIR) / "output_file_test" /
           testing::UnitTest::GetInstance()->current_test_info()->name();
    fs::remove_all(dir_);
    fs::create_directories(dir_);
  }
  std::string Path(const std::string& name) const { return (dir_ / name).string(); }
  static std::string Read(const std::string& path) {
    std::ifstream in(path, std::ios::binary);
    return std::string(std::istreambuf_iterator<char>(in),
                       std::istreambuf_iterator<char>());
  }
  static bool Kept(const std::string& path) {
    const std::vector<std::string> kept = KeptPartialFiles();
    return std::find(kept.begin(), kept.end(), path) != kept.end();
  }
  fs::path dir_;
};

TEST(PartialPath, KeepsTheExtension) {
  EXPECT_EQ(PartialPath("out/poses.csv"), "out/poses.partial.csv");
  EXPECT_EQ(PartialPath("tcp.json"), "tcp.partial.json");
  EXPECT_EQ(PartialPath("a.b/report"), "a.b/report.partial");
  EXPECT_EQ(PartialPath("dir/.hidden"), "dir/.hidden.partial");
  EXPECT_EQ(PartialPath("node1/000007.png"), "node1/000007.partial.png");
}

TEST_F(OutputFileTest, CommitRenamesIntoPlace) {
  const std::string path = Path("log.csv");
  {
    OutputFile file(path);
    file.Write("a,b\n");
    EXPECT_FALSE(fs::exists(path));  // nothing under the final name yet
    EXPECT_TRUE(fs::exists(PartialPath(path)));
    file.Commit();
  }
  EXPECT_EQ(Read(path), "a,b\n");
  EXPECT_FALSE(fs::exists(PartialPath(path)));
  EXPECT_FALSE(Kept(PartialPath(path)));
}

TEST_F(OutputFileTest, NotCommittedItIsKeptAsPartialAndTheOldFileIsUntouched) {
  const std::string path = Path("poses.csv");
  WriteFileAtomically(path, "old complete file\n");
  {
    CsvWriter csv(path, {"frame", "x"});
    csv.WriteRow({"0", "1.5"});
    // Destroyed unclosed: an exception or SIGINT unwinding.
  }
  EXPECT_EQ(Read(path), "old complete file\n");
  EXPECT_EQ(Read(PartialPath(path)), "frame,x\n0,1.5\n");
  EXPECT_TRUE(Kept(PartialPath(path)));
}

TEST_F(OutputFileTest, NotCommittedWithOnlyItsHeaderItIsRemoved) {
  // A command that failed before its first row (a bad input found while
  // indexing) has nothing to keep: no partial file named in its message.
  const std::string path = Path("empty.csv");
  { CsvWriter csv(path, {"frame", "x"}); }
  EXPECT_FALSE(fs::exists(PartialPath(path)));
  EXPECT_FALSE(Kept(PartialPath(path)));
}

TEST_F(OutputFileTest, AFullDeviceIsAnErrorNamingIt) {
  // Written directly (a device cannot be renamed over); the write or the
  // final flush fails with ENOSPC.
  try {
    OutputFile file("/dev/full");
    file.Write(std::string(100000, 'x'));
    file.Commit();
    FAIL() << "/dev/full took the bytes";
  } catch (const IoError& e) {
    const std::string what = e.what();
    EXPECT_EQ(what.rfind("/dev/full: cannot write: No space left on device", 0), 0u)
        << what;
  }
  EXPECT_TRUE(fs::exists("/dev/full"));
  EXPECT_TRUE(fs::is_character_file("/dev/full"));
}

TEST_F(OutputFileTest, ADeviceIsWrittenDirectly) {
  OutputFile file("/dev/null");
  file.Write("nothing\n");
  file.Commit();
  EXPECT_TRUE(fs::is_character_file("/dev/null"));
  EXPECT_FALSE(fs::exists(PartialPath("/dev/null")));
}

TEST_F(OutputFileTest, AFolderOrAMissingFolderIsRefusedNamingThePath) {
  try {
    OutputFile file(dir_.string());
    FAIL();
  } catch (const IoError& e) {
    EXPECT_NE(std::string(e.what()).find("it is a folder"), std::string::npos)
        << e.what();
  }
  try {
    OutputFile file(Path("missing/out.csv"));
    FAIL();
  } catch (const IoError& e) {
    EXPECT_EQ(
        std::string(e.what()).rfind(Path("missing/out.csv") + ": cannot create", 0), 0u)
        << e.what();
  }
}

}  // namespace
}  // namespace retrotrack
