// The one input and output policy of every command: regular files only,
// never an input written over, symlinks written through, nothing left
// half-written on a failure, and the system's reason in every message.
#include <fcntl.h>
#include <sys/resource.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <csignal>
#include <filesystem>
#include <fstream>
#include <string>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "mocap/core/file_io.h"

namespace mocap {
namespace {

namespace fs = std::filesystem;
using ::testing::HasSubstr;

class FileIoTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() / ("mocap_file_io_" + std::to_string(::getpid()) + "_" +
                                        ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::remove_all(dir_);
    fs::create_directories(dir_);
  }
  void TearDown() override { fs::remove_all(dir_); }
  void Write(const fs::path& path, const std::string& text) { std::ofstream(path, std::ios::binary) << text; }
  std::string Read(const fs::path& path) {
    std::ifstream in(path, std::ios::binary);
    return std::string((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  }
  // Files in the folder whose names end in ".partial".
  int PartialFiles() {
    int n = 0;
    for (const auto& entry : fs::directory_iterator(dir_)) n += entry.path().extension() == ".partial";
    return n;
  }
  fs::path dir_;
};

TEST_F(FileIoTest, ReadInputFileRefusesFifosWithoutBlocking) {
  const fs::path fifo = dir_ / "pipe.htr";
  ASSERT_EQ(::mkfifo(fifo.c_str(), 0600), 0);
  auto read = ReadInputFile(fifo, "motion file");
  ASSERT_FALSE(read.ok());  // (opening it for reading used to block forever)
  EXPECT_THAT(read.status().message(), HasSubstr("is a FIFO, expected a motion file"));
  EXPECT_EQ(CheckInputFile(fifo).code(), ErrorCode::kIoError);
  EXPECT_THAT(CheckInputFile(dir_).message(), HasSubstr("is a folder"));
}

TEST_F(FileIoTest, ReadInputFileNamesTheSystemsReason) {
  auto missing = ReadInputFile(dir_ / "none.bvh");
  ASSERT_FALSE(missing.ok());
  EXPECT_EQ(missing.status().code(), ErrorCode::kNotFound);
  EXPECT_THAT(missing.status().message(), HasSubstr("No such file or directory"));
  Write(dir_ / "a.bvh", "HIERARCHY");
  auto read = ReadInputFile(dir_ / "a.bvh");
  ASSERT_TRUE(read.ok());
  EXPECT_EQ(*read, "HIERARCHY");
}

TEST(ErrnoErrorTest, PermissionProblemsSaySo) {
  // (A permission failure used to read "NotFound".)
  const Status denied = ErrnoError("/data/walk.c3d", "cannot open file", EACCES);
  EXPECT_EQ(denied.code(), ErrorCode::kPermissionDenied);
  EXPECT_EQ(denied.message(), "/data/walk.c3d: cannot open file: Permission denied");
  EXPECT_EQ(ErrnoError("x", "cannot open file", ENOENT).code(), ErrorCode::kNotFound);
  EXPECT_EQ(ErrnoError("x", "read failed", EIO).code(), ErrorCode::kIoError);
}

TEST_F(FileIoTest, OutputMustNotBeAnInputEvenThroughALink) {
  const fs::path input = dir_ / "s.htr";
  Write(input, "motion");
  OutputRules rules{.extensions = {".htr"}, .inputs = {input}};
  EXPECT_THAT(CheckOutputPath(input, rules, "-o").message(), HasSubstr("is an input of this command"));
  fs::create_symlink(input, dir_ / "link.htr");
  EXPECT_FALSE(CheckOutputPath(dir_ / "link.htr", rules, "-o").ok());
  ASSERT_EQ(::link(input.c_str(), (dir_ / "hard.htr").c_str()), 0);
  EXPECT_FALSE(CheckOutputPath(dir_ / "hard.htr", rules, "-o").ok());
  EXPECT_TRUE(CheckOutputPath(dir_ / "new.htr", rules, "-o").ok());
  EXPECT_EQ(Read(input), "motion");
}

TEST_F(FileIoTest, OutputExtensionsAreChecked) {
  OutputRules rules{.extensions = {".c3d"}};
  const Status wrong = CheckOutputPath(dir_ / "detections.bin", rules, "--c3d");
  EXPECT_EQ(wrong.code(), ErrorCode::kInvalidArgument);
  EXPECT_THAT(wrong.message(), HasSubstr("--c3d"));
  EXPECT_THAT(wrong.message(), HasSubstr("expected a file ending in .c3d"));
  EXPECT_TRUE(CheckOutputPath(dir_ / "OUT.C3D", rules, "--c3d").ok());  // case-insensitive
}

TEST_F(FileIoTest, ExistingFilesOfAnInputFolderAreNeverWrittenOver) {
  const fs::path take = dir_ / "take";
  fs::create_directories(take);
  Write(take / "walk.c3d", "recorded");
  OutputRules rules{.extensions = {".c3d"}, .input_folders = {take}};
  EXPECT_THAT(CheckOutputPath(take / "walk.c3d", rules, "--c3d").message(),
              HasSubstr("is a file of the take being read"));
  EXPECT_TRUE(CheckOutputPath(take / "new.c3d", rules, "--c3d").ok());  // new files may be added
}

TEST_F(FileIoTest, NothingButRegularFilesIsReplaced) {
  const fs::path fifo = dir_ / "out.csv";
  ASSERT_EQ(::mkfifo(fifo.c_str(), 0600), 0);
  EXPECT_THAT(CheckOutputPath(fifo, {}, "-o").message(), HasSubstr("is a FIFO"));
  const Status written = WriteFileAtomically(fifo, "data");
  EXPECT_FALSE(written.ok());
  EXPECT_TRUE(fs::is_fifo(fifo));  // still the FIFO
  EXPECT_FALSE(WriteFileAtomically("/dev/null", "data").ok());
  EXPECT_TRUE(fs::is_character_file("/dev/null"));
  EXPECT_FALSE(WriteFileAtomically(dir_, "data").ok());
  EXPECT_EQ(PartialFiles(), 0);
}

TEST_F(FileIoTest, SymlinksAreWrittenThrough) {
  fs::create_directories(dir_ / "real");
  Write(dir_ / "real" / "rig.yaml", "old");
  fs::create_symlink(fs::path("real") / "rig.yaml", dir_ / "rig.yaml");
  ASSERT_TRUE(WriteFileAtomically(dir_ / "rig.yaml", "new").ok());
  EXPECT_TRUE(fs::is_symlink(dir_ / "rig.yaml"));  // the link stays a link
  EXPECT_EQ(Read(dir_ / "real" / "rig.yaml"), "new");
  // A dangling link gets its target created.
  fs::create_symlink(fs::path("real") / "made.yaml", dir_ / "made.yaml");
  ASSERT_TRUE(WriteFileAtomically(dir_ / "made.yaml", "made").ok());
  EXPECT_TRUE(fs::is_symlink(dir_ / "made.yaml"));
  EXPECT_EQ(Read(dir_ / "real" / "made.yaml"), "made");
}

TEST_F(FileIoTest, ReplacingKeepsTheFilesMode) {
  Write(dir_ / "a.yaml", "old");
  fs::permissions(dir_ / "a.yaml", fs::perms::owner_read | fs::perms::owner_write | fs::perms::group_read);
  ASSERT_TRUE(WriteFileAtomically(dir_ / "a.yaml", "new").ok());
  EXPECT_EQ(fs::status(dir_ / "a.yaml").permissions() & fs::perms::all,
            fs::perms::owner_read | fs::perms::owner_write | fs::perms::group_read);
}

// A write that fails part-way (the file-size limit stands in for a full
// disk): the reason is named, the previous file is intact, and no partial
// file is left. In a child process, which alone gets the limit.
TEST_F(FileIoTest, AFailedWriteLeavesNothingHalfWritten) {
  const fs::path out = dir_ / "positions.csv";
  Write(out, "previous");
  const std::string big(1 << 20, 'x');
  const pid_t child = ::fork();
  ASSERT_GE(child, 0);
  if (child == 0) {
    std::signal(SIGXFSZ, SIG_IGN);  // EFBIG instead of the signal
    const rlimit limit{64 * 1024, 64 * 1024};
    ::setrlimit(RLIMIT_FSIZE, &limit);
    const Status whole = WriteFileAtomically(out, big);
    auto writer = AtomicFileWriter::Open(dir_ / "streamed.csv");
    const Status piece = writer.ok() ? writer->Write(big) : writer.status();
    const bool named = whole.message().find("File too large") != std::string::npos &&
                       whole.message().find(out.string()) != std::string::npos && !piece.ok();
    ::_exit(!whole.ok() && named ? 0 : 1);
  }
  int status = 0;
  ASSERT_EQ(::waitpid(child, &status, 0), child);
  ASSERT_TRUE(WIFEXITED(status));
  EXPECT_EQ(WEXITSTATUS(status), 0) << "the write should fail with the system's reason";
  EXPECT_EQ(Read(out), "previous");
  EXPECT_FALSE(fs::exists(dir_ / "streamed.csv"));
  EXPECT_EQ(PartialFiles(), 0);
}

TEST_F(FileIoTest, AnUncommittedWriterLeavesNoFile) {
  {
    auto writer = AtomicFileWriter::Open(dir_ / "out.csv");
    ASSERT_TRUE(writer.ok());
    ASSERT_TRUE(writer->Write("half").ok());
  }
  EXPECT_FALSE(fs::exists(dir_ / "out.csv"));
  EXPECT_EQ(PartialFiles(), 0);
  auto writer = AtomicFileWriter::Open(dir_ / "out.csv");
  ASSERT_TRUE(writer.ok());
  ASSERT_TRUE(writer->Write("a,b\n").ok());
  ASSERT_TRUE(writer->Commit().ok());
  EXPECT_EQ(Read(dir_ / "out.csv"), "a,b\n");
  EXPECT_FALSE(writer->Write("more").ok());  // committed
}

}  // namespace
}  // namespace mocap
