#include "server/glintd/store.h"

#include <gtest/gtest.h>

#include <cerrno>
#include <filesystem>
#include <string_view>
#include <vector>
#include <unistd.h>

#include "core/util/error.h"

namespace glint::glintd {
namespace {

namespace fs = std::filesystem;

class StoreTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() / ("glintd-store-" + std::to_string(::getpid()) + "-" +
                                        ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::remove_all(dir_);
    options_.data_dir = dir_.string();
    options_.min_free_bytes = 0;
  }
  void TearDown() override { fs::remove_all(dir_); }

  proto::SessionRecord MakeSession(SessionStore& store, const std::string& id) {
    store.BeginSession(id);
    proto::SessionRecord r{id, "name", proto::SessionSource::kUpload, UtcNow(), ""};
    store.WriteSessionRecord(r);
    return r;
  }
  proto::PhotoRecord Record(int number) {
    proto::PhotoRecord p;
    p.number = number;
    p.light_dir_rti = Eigen::Vector3d(0, 0.6, 0.8);
    p.width = 4;
    p.height = 4;
    p.channels = 3;
    p.bit_depth = 8;
    return p;
  }
  std::vector<std::string> Names(const fs::path& d) {
    std::vector<std::string> out;
    for (const auto& e : fs::directory_iterator(d)) out.push_back(e.path().filename().string());
    std::sort(out.begin(), out.end());
    return out;
  }

  fs::path dir_;
  StoreOptions options_;
};

TEST_F(StoreTest, DurableWriteLeavesOnlyTheFile) {
  fs::create_directories(dir_);
  const std::string path = (dir_ / "a.bin").string();
  WriteFileDurably(path, std::string("hello\0world", 11));
  EXPECT_EQ(ReadFileBytes(path), std::string("hello\0world", 11));
  WriteFileDurably(path, "second");
  EXPECT_EQ(ReadFileBytes(path), "second");
  EXPECT_EQ(Names(dir_), std::vector<std::string>{"a.bin"});
}

TEST_F(StoreTest, ShortWritesAreCompleted) {
  fs::create_directories(dir_);
  const WriteFn dribble = [](int fd, const void* data, size_t n) { return ::write(fd, data, std::min<size_t>(n, 3)); };
  WriteFileDurably((dir_ / "b").string(), "0123456789abcdef", dribble);
  EXPECT_EQ(ReadFileBytes((dir_ / "b").string()), "0123456789abcdef");
}

TEST_F(StoreTest, DiskFullIsStorageFullAndLeavesNothing) {
  fs::create_directories(dir_);
  WriteFileDurably((dir_ / "keep").string(), "old");
  int calls = 0;
  const WriteFn full = [&](int fd, const void* data, size_t n) -> ssize_t {
    if (++calls > 1) {
      errno = ENOSPC;
      return -1;
    }
    return ::write(fd, data, std::min<size_t>(n, 2));
  };
  EXPECT_THROW(WriteFileDurably((dir_ / "keep").string(), "new content", full), StorageFullError);
  EXPECT_EQ(ReadFileBytes((dir_ / "keep").string()), "old");  // the old version is untouched
  EXPECT_EQ(Names(dir_), std::vector<std::string>{"keep"});   // no temporary left behind
  const WriteFn eio = [](int, const void*, size_t) -> ssize_t {
    errno = EIO;
    return -1;
  };
  EXPECT_THROW(WriteFileDurably((dir_ / "x").string(), "y", eio), StorageError);
}

TEST_F(StoreTest, PhotosAreCommittedByTheirRecord) {
  SessionStore store(options_);
  MakeSession(store, "s1");
  EXPECT_EQ(store.ListSessions(), std::vector<std::string>{"s1"});
  proto::PhotoRecord r0 = Record(store.NextPhotoNumber("s1"));
  EXPECT_EQ(r0.number, 0);
  const std::string path = store.StorePhoto("s1", "PNGBYTES-0", "png", &r0);
  EXPECT_EQ(r0.file, "0000.png");
  EXPECT_EQ(r0.bytes, 10u);
  EXPECT_EQ(r0.sha256, Sha256Hex("PNGBYTES-0"));
  EXPECT_EQ(ReadFileBytes(path), "PNGBYTES-0");
  proto::PhotoRecord r1 = Record(store.NextPhotoNumber("s1"));
  store.StorePhoto("s1", "PNGBYTES-1", "png", &r1);
  // What a crash can leave: a temporary, and an image whose record was never written.
  const fs::path photos = fs::path(store.SessionDir("s1")) / "photos";
  WriteFileDurably((photos / "0002.png").string(), "unacknowledged");
  WriteFileDurably((photos / "0003.json.tmp").string(), "{");
  std::vector<std::string> problems;
  const auto stored = store.ReadPhotos("s1", &problems);
  ASSERT_EQ(stored.size(), 2u);
  EXPECT_EQ(stored[0].record.number, 0);
  EXPECT_EQ(stored[1].record.number, 1);
  EXPECT_EQ(stored[1].record.sha256, Sha256Hex("PNGBYTES-1"));
  EXPECT_TRUE(problems.empty());
  EXPECT_EQ(Names(photos), (std::vector<std::string>{"0000.json", "0000.png", "0001.json", "0001.png"}));
}

TEST_F(StoreTest, APhotoGivenInPiecesIsStoredAsTheirConcatenationWithItsTiming) {
  SessionStore store(options_);
  MakeSession(store, "s1");
  // The known digest of "abc" (FIPS 180-2), whole and in pieces.
  const std::string abc = "ba7816bf8f01cfea414140de5dae2223b00361a396177a9cb410ff61f20015ad";
  EXPECT_EQ(Sha256Hex("abc"), abc);
  EXPECT_EQ(Sha256Hex(std::vector<std::string_view>{"a", "", "bc"}), abc);
  const std::string header = "HEADER", pixels(100000, '\x7f');
  proto::PhotoRecord r = Record(0);
  StoreTiming timing;
  const std::string path =
      store.StorePhoto("s1", std::vector<std::string_view>{header, pixels}, "tif", &r, &timing);
  EXPECT_EQ(ReadFileBytes(path), header + pixels);
  EXPECT_EQ(r.bytes, header.size() + pixels.size());
  EXPECT_EQ(r.sha256, Sha256Hex(header + pixels));
  EXPECT_GT(timing.sha256_ms, 0);
  EXPECT_GT(timing.write_ms, 0);
  EXPECT_GT(timing.fsync_ms, 0);
  const auto stored = store.ReadPhotos("s1");
  ASSERT_EQ(stored.size(), 1u);
  EXPECT_EQ(stored[0].record.sha256, r.sha256);
}

TEST_F(StoreTest, ABrokenRecordIsReportedAndKept) {
  SessionStore store(options_);
  MakeSession(store, "s1");
  proto::PhotoRecord r0 = Record(0);
  store.StorePhoto("s1", "IMG", "png", &r0);
  const fs::path json = fs::path(store.SessionDir("s1")) / "photos" / "0000.json";
  WriteFileDurably(json.string(), "{\"format\": \"glint-photo\"");
  std::vector<std::string> problems;
  EXPECT_TRUE(store.ReadPhotos("s1", &problems).empty());
  ASSERT_EQ(problems.size(), 1u);
  EXPECT_NE(problems[0].find("0000.json"), std::string::npos) << problems[0];
  EXPECT_TRUE(fs::exists(json));  // never deleted: a person decides
}

TEST_F(StoreTest, RemovedPhotosMoveAndTheirNumbersAreNotReused) {
  SessionStore store(options_);
  MakeSession(store, "s1");
  for (int i = 0; i < 3; ++i) {
    proto::PhotoRecord r = Record(store.NextPhotoNumber("s1"));
    store.StorePhoto("s1", "IMG" + std::to_string(i), "png", &r);
  }
  EXPECT_TRUE(store.RemovePhoto("s1", 2));
  EXPECT_FALSE(store.RemovePhoto("s1", 2));
  EXPECT_FALSE(store.RemovePhoto("s1", 9));
  EXPECT_EQ(store.ReadPhotos("s1").size(), 2u);
  EXPECT_EQ(store.NextPhotoNumber("s1"), 3);
  const fs::path removed = fs::path(store.SessionDir("s1")) / "removed";
  EXPECT_EQ(Names(removed), (std::vector<std::string>{"0002.json", "0002.png"}));
}

TEST_F(StoreTest, ARemovedPhotosBracketFramesMoveWithIt) {
  SessionStore store(options_);
  MakeSession(store, "s1");
  for (int number = 0; number < 2; ++number) {
    for (int k = 0; k < 3; ++k) {
      uint64_t bytes = 0;
      std::string sha;
      const std::string frame = "frame " + std::to_string(number) + "-" + std::to_string(k);
      EXPECT_EQ(store.StoreBracketFrame("s1", number, k, {frame}, &bytes, &sha),
                "brackets/000" + std::to_string(number) + "-" + std::to_string(k) + ".tif");
      EXPECT_EQ(bytes, frame.size());
    }
    proto::PhotoRecord r = Record(store.NextPhotoNumber("s1"));
    ASSERT_EQ(r.number, number);
    store.StorePhoto("s1", "merged", "tif", &r);
  }
  EXPECT_TRUE(store.RemovePhoto("s1", 0));
  const fs::path session = store.SessionDir("s1");
  EXPECT_EQ(Names(session / "brackets"), (std::vector<std::string>{"0001-0.tif", "0001-1.tif", "0001-2.tif"}));
  EXPECT_EQ(Names(session / "removed"), (std::vector<std::string>{"0000.json", "0000.tif", "brackets"}));
  EXPECT_EQ(Names(session / "removed" / "brackets"),
            (std::vector<std::string>{"0000-0.tif", "0000-1.tif", "0000-2.tif"}));
  EXPECT_EQ(ReadFileBytes((session / "removed" / "brackets" / "0000-1.tif").string()), "frame 0-1");
  // A photo without a bracket leaves brackets/ as it is.
  proto::PhotoRecord r = Record(store.NextPhotoNumber("s1"));
  store.StorePhoto("s1", "plain", "png", &r);
  EXPECT_TRUE(store.RemovePhoto("s1", r.number));
  EXPECT_EQ(Names(session / "brackets").size(), 3u);
  EXPECT_EQ(Names(session / "removed" / "brackets").size(), 3u);
}

TEST_F(StoreTest, SessionsAreCreatedOnceAndDeletedIntoTrash) {
  SessionStore store(options_);
  MakeSession(store, "s1");
  try {
    store.BeginSession("s1");
    FAIL() << "no error";
  } catch (const proto::CodedInputError& e) {
    EXPECT_EQ(e.code(), "session_exists");
  }
  // An interrupted creation (no session.json) is invisible and can be redone.
  fs::create_directories(fs::path(store.SessionDir("s2")) / "photos");
  EXPECT_EQ(store.ListSessions(), std::vector<std::string>{"s1"});
  EXPECT_NO_THROW(store.BeginSession("s2"));
  store.WriteCamera("s1", Camera{});
  store.DeleteSession("s1");
  EXPECT_TRUE(store.ListSessions().empty());
  ASSERT_EQ(Names(dir_ / "trash").size(), 1u);
  EXPECT_EQ(Names(dir_ / "trash")[0].substr(0, 3), "s1.");
}

TEST_F(StoreTest, RefusesPhotosWhenTooLittleDiskIsFree) {
  options_.min_free_bytes = 1ull << 62;  // more than any disk has
  SessionStore store(options_);
  MakeSession(store, "s1");
  proto::PhotoRecord r = Record(0);
  try {
    store.StorePhoto("s1", "IMG", "png", &r);
    FAIL() << "no error";
  } catch (const StorageFullError& e) {
    EXPECT_NE(std::string(e.what()).find("min_free_mb"), std::string::npos) << e.what();
  }
  EXPECT_TRUE(Names(fs::path(store.SessionDir("s1")) / "photos").empty());
}

TEST_F(StoreTest, AFullDiskDuringTheRecordRemovesTheImage) {
  int writes = 0;
  options_.write = [&](int fd, const void* data, size_t n) -> ssize_t {
    // session.json, then the image; the record's write fails.
    if (++writes == 3) {
      errno = ENOSPC;
      return -1;
    }
    return ::write(fd, data, n);
  };
  SessionStore store(options_);
  MakeSession(store, "s1");
  proto::PhotoRecord r = Record(0);
  EXPECT_THROW(store.StorePhoto("s1", "IMG", "png", &r), StorageFullError);
  EXPECT_TRUE(Names(fs::path(store.SessionDir("s1")) / "photos").empty());
}

}  // namespace
}  // namespace glint::glintd
