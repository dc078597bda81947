#include "server/glintd/session.h"

#include <gtest/gtest.h>

#include <atomic>
#include <condition_variable>
#include <mutex>
#include <thread>
#include <cerrno>
#include <filesystem>
#include <fstream>
#include <map>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <unistd.h>

#include "core/mesh/mesh_io.h"
#include "core/sim/simulator.h"
#include "core/util/error.h"
#include "tests/server/glintd/glintd_test_util.h"

namespace glint::glintd {
namespace {

using namespace glint::glintd::testing;
namespace fs = std::filesystem;

class SessionTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = std::make_unique<TempDir>(std::string("session-") +
                                     ::testing::UnitTest::GetInstance()->current_test_info()->name());
    StoreOptions so;
    so.data_dir = dir_->File("data");
    so.min_free_bytes = 0;
    store_ = std::make_unique<SessionStore>(so);
    config_.live.planner.method = PlannerMethod::kSeedBins;
    renderer_ = std::make_unique<CaptureRenderer>(SmallScene());
    store_->BeginSession("s1");
    store_->WriteCamera("s1", renderer_->Capture().camera);
    store_->WriteSessionRecord(proto::SessionRecord{"s1", "", proto::SessionSource::kUpload, UtcNow(), ""});
    WritePly(dir_->File("mesh.ply"), renderer_->Capture().mesh, PlyVertexProperties{});
    std::ifstream in(dir_->File("mesh.ply"), std::ios::binary);
    mesh_bytes_.assign((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  }
  IncomingPhoto Photo(const Eigen::Vector3d& light, int index) {
    IncomingPhoto p;
    p.image = renderer_->Render(light, index).image;
    p.bytes = PngBytes(p.image);
    p.ext = "png";
    p.bit_depth = p.image.depth() == CV_16U ? 16 : 8;
    p.light.light_dir_rti = light.normalized();
    return p;
  }

  std::unique_ptr<TempDir> dir_;
  std::unique_ptr<SessionStore> store_;
  SessionConfig config_;
  Metrics metrics_;
  std::unique_ptr<CaptureRenderer> renderer_;
  std::string mesh_bytes_;
};

TEST_F(SessionTest, ABadMeshChangesNothing) {
  Session s(store_.get(), "s1", config_, &metrics_);
  EXPECT_EQ(s.State(), SessionState::kAwaitingMesh);
  EXPECT_THROW(s.SetMesh("ply\nformat garbage\n", "ply"), InputError);
  EXPECT_THROW(s.SetMesh("v 0 0 0\nv 1 0 0\nf 1 2\n", "obj"), InputError);
  EXPECT_EQ(s.State(), SessionState::kAwaitingMesh);
  EXPECT_FALSE(fs::exists(store_->SessionDir("s1") + "/mesh.ply"));
  EXPECT_FALSE(fs::exists(store_->SessionDir("s1") + "/mesh.upload.ply"));
  EXPECT_TRUE(s.Record().mesh_file.empty());
}

// An upload holds the fit's background rounds while its body arrives (HoldFitRounds);
// the hold ends once the photo is in the fit's queue, before the store. The file may be
// the request's shared body, stored from there.
TEST_F(SessionTest, AHoldOnTheFitsRoundsEndsOnceThePhotoIsQueued) {
  Session s(store_.get(), "s1", config_, &metrics_);
  EXPECT_EQ(s.HoldFitRounds(), nullptr) << "no fit before the mesh";
  s.SetMesh(mesh_bytes_, "ply");
  std::shared_ptr<void> hold = s.HoldFitRounds();
  ASSERT_NE(hold, nullptr);
  IncomingPhoto p = Photo({0.2, 0.1, 0.95}, 0);
  const std::string png = p.bytes;
  p.bytes.clear();
  p.shared_bytes.Append(png.data(), png.size());
  int queued = 0;
  bool stored_when_queued = true;
  p.on_queued = [&] {
    ++queued;
    stored_when_queued = fs::exists(store_->PhotoPath("s1", 0, "png"));
    hold.reset();
  };
  std::shared_future<int> fit;
  const proto::PhotoRecord rec = s.AddPhoto(p, &fit);
  EXPECT_EQ(queued, 1);
  EXPECT_FALSE(stored_when_queued) << "the hold ends before the store";
  EXPECT_EQ(hold, nullptr);
  EXPECT_EQ(fit.get(), 0) << "fitted";
  EXPECT_EQ(ReadFileBytes(store_->PhotoPath("s1", 0, "png")), png) << "stored as sent from the shared body";
  EXPECT_EQ(rec.sha256, Sha256Hex(png));
  EXPECT_EQ(rec.bytes, png.size());
}

TEST_F(SessionTest, PhotosAreStoredFittedRemovedAndReplayed) {
  {
    Session s(store_.get(), "s1", config_, &metrics_);
    s.SetMesh(mesh_bytes_, "ply");
    EXPECT_EQ(s.State(), SessionState::kReady);
    EXPECT_EQ(s.GetMesh()->NumVertices(), 642);
    IncomingPhoto wrong = Photo({0, 0, 1}, 0);
    cv::resize(wrong.image, wrong.image, cv::Size(50, 40));
    try {
      s.AddPhoto(wrong);
      FAIL() << "no error";
    } catch (const proto::CodedInputError& e) {
      EXPECT_EQ(e.code(), "image_size_mismatch");
      EXPECT_NE(std::string(e.what()).find("50x40"), std::string::npos);
    }
    std::shared_future<int> fit;
    for (int i = 0; i < 3; ++i) {
      const proto::PhotoRecord r = s.AddPhoto(Photo(Eigen::Vector3d(0.3 * (i - 1), 0.2, 0.9), i), &fit);
      EXPECT_EQ(r.number, i);
    }
    EXPECT_EQ(fit.get(), 2);
    ASSERT_TRUE(s.WaitForFit(std::chrono::seconds(60)));
    EXPECT_EQ(s.Snapshot()->num_photos, 3);
    EXPECT_EQ(metrics_.photos_stored.load(), 3u);
    // Mesh and camera are fixed now.
    EXPECT_THROW(s.SetMesh(mesh_bytes_, "ply"), proto::CodedInputError);
    EXPECT_THROW(s.SetCamera(*s.GetCamera()), proto::CodedInputError);
    std::shared_future<void> removed;
    EXPECT_TRUE(s.RemovePhoto(1, &removed));
    EXPECT_FALSE(s.RemovePhoto(1));
    removed.get();
    ASSERT_TRUE(s.WaitForFit(std::chrono::seconds(60)));
    EXPECT_EQ(s.Snapshot()->num_photos, 2);
    const auto events = s.Events().WaitAfter(0, std::chrono::milliseconds(0));
    int stored = 0, fits = 0, removed_events = 0;
    for (const auto& e : events) {
      stored += e.type == "photo_stored";
      fits += e.type == "fit_updated";
      removed_events += e.type == "photo_removed";
    }
    EXPECT_EQ(stored, 3);
    EXPECT_GE(fits, 4);
    EXPECT_EQ(removed_events, 1);
  }
  // Reopened: the two remaining photos are replayed, the removed one is not.
  Session again(store_.get(), "s1", config_, &metrics_);
  ASSERT_TRUE(again.WaitForFit(std::chrono::seconds(60)));
  EXPECT_EQ(again.State(), SessionState::kReady);
  EXPECT_EQ(again.Snapshot()->num_photos, 2);
  ASSERT_EQ(again.Photos().size(), 2u);
  EXPECT_EQ(again.Photos()[0].record.number, 0);
  EXPECT_EQ(again.Photos()[1].record.number, 2);
  EXPECT_EQ(metrics_.photos_replayed.load(), 2u);
  // New photos continue the numbering past the removed one.
  EXPECT_EQ(again.AddPhoto(Photo({0, 0.5, 0.8}, 7)).number, 3);
}

// With background convergence on (the default), photos that come while a round runs
// preempt it: each enters the fit once, in order, the fit ends converged over all of
// them, and the session reports its rounds (finished, interrupted).
TEST_F(SessionTest, PhotosDuringBackgroundConvergenceAreEachFittedOnceAndItsRoundsReported) {
  ASSERT_TRUE(config_.live.background_converge) << "the daemon's default";
  config_.live.fitter.incremental_steps = 1;  // leave the rounds work
  Session s(store_.get(), "s1", config_, &metrics_);
  s.SetMesh(mesh_bytes_, "ply");
  constexpr int kPhotos = 6;
  std::vector<std::shared_future<int>> fits(kPhotos);
  for (int i = 0; i < kPhotos; ++i)
    EXPECT_EQ(s.AddPhoto(Photo(Eigen::Vector3d(0.25 * (i - 2), 0.15 * (i % 3), 0.9), i), &fits[i]).number, i);
  for (int i = 0; i < kPhotos; ++i) EXPECT_EQ(fits[i].get(), i);
  ASSERT_TRUE(s.WaitForFit(std::chrono::seconds(60)));
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(120);
  while (s.Snapshot()->stage != SnapshotStage::kConverged && std::chrono::steady_clock::now() < deadline)
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  const auto snap = s.Snapshot();
  EXPECT_EQ(snap->stage, SnapshotStage::kConverged);
  EXPECT_EQ(snap->num_photos, kPhotos);
  ASSERT_EQ(snap->lights.size(), static_cast<std::size_t>(kPhotos));
  for (int i = 0; i < kPhotos; ++i) EXPECT_EQ(snap->lights[i].photo_path, s.Photos()[i].image_path) << i;
  const proto::Json rounds = s.ToJson()["fit"]["background_rounds"];
  ASSERT_TRUE(rounds.is_object()) << s.ToJson()["fit"].dump();
  EXPECT_GE(rounds["finished"].get<int>(), 1);
  EXPECT_GE(rounds["interrupted"].get<int>(), 0);
}

// Reopened, every stored photo is listed and readable at once, while the fit takes
// them in the background; one removed during the replay stays out of the fit.
TEST_F(SessionTest, StoredPhotosAreListedBeforeTheReplayFitsThem) {
  constexpr int kPhotos = 12;
  std::map<int, std::string> bytes;
  {
    Session s(store_.get(), "s1", config_, &metrics_);
    s.SetMesh(mesh_bytes_, "ply");
    for (int i = 0; i < kPhotos; ++i) {
      const IncomingPhoto p = Photo(Eigen::Vector3d(0.1 * (i - 6), 0.3, 0.9), i);
      bytes[s.AddPhoto(p).number] = p.bytes;
    }
  }
  Session again(store_.get(), "s1", config_, &metrics_);
  // Straight after the constructor: nothing waits for the fit.
  const auto listed = again.Photos();
  ASSERT_EQ(listed.size(), std::size_t(kPhotos));
  for (const auto& [number, b] : bytes) {
    const auto p = again.FindPhoto(number);
    ASSERT_TRUE(p) << "photo " << number << " is not listed before its replay";
    EXPECT_EQ(ReadFileBytes(p->image_path), b) << "photo " << number;
    EXPECT_EQ(p->record.sha256, Sha256Hex(b));
  }
  const proto::Json j = again.ToJson();
  EXPECT_EQ(j["num_photos"], kPhotos);
  EXPECT_EQ(j["replay"]["total"], kPhotos);
  EXPECT_LE(j["replay"]["done"].get<int>(), kPhotos);
  // Removed while the replay may still be running: never fitted, or fitted and removed.
  EXPECT_TRUE(again.RemovePhoto(kPhotos - 1));
  ASSERT_TRUE(again.WaitForFit(std::chrono::seconds(120)));
  EXPECT_EQ(again.State(), SessionState::kReady);
  EXPECT_EQ(again.Snapshot()->num_photos, kPhotos - 1);
  EXPECT_EQ(again.Photos().size(), std::size_t(kPhotos - 1));
  EXPECT_EQ(again.ToJson()["replay"]["done"], kPhotos);
  EXPECT_TRUE(again.ReplayProblems().empty());
}

TEST_F(SessionTest, CameraFramesAreFittedWhileStoredAndLeaveTheFitWhenTheStoreFails) {
  std::atomic<bool> disk_full{false};
  StoreOptions so;
  so.data_dir = dir_->File("data");
  so.min_free_bytes = 0;
  so.write = [&](int fd, const void* data, size_t n) -> ssize_t {
    if (disk_full) {
      errno = ENOSPC;
      return -1;
    }
    return ::write(fd, data, n);
  };
  SessionStore store(so);
  auto frame = [&](const Eigen::Vector3d& light, int index) {
    IncomingPhoto p = Photo(light, index);
    p.bytes.clear();
    p.ext.clear();
    p.encode = PhotoFileFormat::kTiff;
    p.source = proto::PhotoSource::kCamera;
    return p;
  };
  {
    Session s(&store, "s1", config_, &metrics_);
    s.SetMesh(mesh_bytes_, "ply");
    const IncomingPhoto first = frame({0.2, 0.1, 0.95}, 0);
    std::shared_future<int> fit;
    const proto::PhotoRecord r0 = s.AddPhoto(first, &fit);
    EXPECT_EQ(r0.number, 0);
    EXPECT_EQ(r0.file, "0000.tif");
    EXPECT_EQ(fit.get(), 0);
    // Stored losslessly, as a standard TIFF.
    const cv::Mat stored = cv::imread(store.PhotoPath("s1", 0, "tif"), cv::IMREAD_UNCHANGED);
    ASSERT_EQ(stored.type(), first.image.type());
    EXPECT_EQ(cv::norm(stored, first.image, cv::NORM_INF), 0);

    disk_full = true;  // the fit has the frame already; its store fails
    EXPECT_THROW(s.AddPhoto(frame({-0.3, 0.2, 0.9}, 1)), StorageFullError);
    disk_full = false;
    ASSERT_TRUE(s.WaitForFit(std::chrono::seconds(60)));
    EXPECT_EQ(s.Snapshot()->num_photos, 1) << "a frame that was not stored must leave the fit";
    EXPECT_EQ(s.Photos().size(), 1u);
    EXPECT_FALSE(fs::exists(store.PhotoPath("s1", 1, "tif")));

    const proto::PhotoRecord r1 = s.AddPhoto(frame({0.4, -0.2, 0.9}, 2), &fit);
    EXPECT_EQ(r1.number, 1);
    EXPECT_EQ(fit.get(), 1);
    ASSERT_TRUE(s.WaitForFit(std::chrono::seconds(60)));
    EXPECT_EQ(s.Snapshot()->num_photos, 2);
  }
  // The stored TIFFs replay into the fit after a restart.
  Session again(&store, "s1", config_, &metrics_);
  ASSERT_TRUE(again.WaitForFit(std::chrono::seconds(60)));
  EXPECT_EQ(again.Snapshot()->num_photos, 2);
  EXPECT_TRUE(again.ReplayProblems().empty());
}

TEST_F(SessionTest, TheFitAndItsSuggestionGoOnWhileAPhotoIsBeingStored) {
  // A disk that holds every write until released.
  std::mutex m;
  std::condition_variable cv;
  bool hold = false, held = false;
  StoreOptions so;
  so.data_dir = dir_->File("data");
  so.min_free_bytes = 0;
  so.write = [&](int fd, const void* data, size_t n) -> ssize_t {
    std::unique_lock<std::mutex> lock(m);
    if (hold) {
      held = true;
      cv.notify_all();
      cv.wait(lock, [&] { return !hold; });
    }
    return ::write(fd, data, n);
  };
  SessionStore store(so);
  Session s(&store, "s1", config_, &metrics_);
  s.SetMesh(mesh_bytes_, "ply");
  IncomingPhoto frame = Photo({0.2, 0.1, 0.95}, 0);
  frame.bytes.clear();
  frame.ext.clear();
  frame.encode = PhotoFileFormat::kTiff;
  const uint64_t before = s.Events().LastId();
  {
    std::lock_guard<std::mutex> lock(m);
    hold = true;
  }
  proto::PhotoRecord rec;
  std::thread add([&] { rec = s.AddPhoto(frame); });
  {
    std::unique_lock<std::mutex> lock(m);
    ASSERT_TRUE(cv.wait_for(lock, std::chrono::seconds(60), [&] { return held; }));
  }
  // The store is held: the fit takes the photo and publishes its snapshot with a new
  // suggestion; reads of the session answer meanwhile.
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(60);
  while (s.Snapshot()->num_photos < 1 && std::chrono::steady_clock::now() < deadline)
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  const auto snap = s.Snapshot();
  EXPECT_EQ(snap->num_photos, 1);
  EXPECT_EQ(snap->plan_version, snap->version) << "the suggestion is the new snapshot's";
  EXPECT_TRUE(s.Photos().empty()) << "not listed before it is durable";
  EXPECT_EQ(s.ToJson()["num_photos"], 0);
  EXPECT_THROW(s.SetMesh(mesh_bytes_, "ply"), proto::CodedInputError) << "a photo is on its way";
  std::vector<std::string> types;
  for (const Event& e : s.Events().WaitAfter(before, std::chrono::milliseconds(0))) types.push_back(e.type);
  EXPECT_NE(std::find(types.begin(), types.end(), "fit_updated"), types.end());
  EXPECT_EQ(std::find(types.begin(), types.end(), "photo_stored"), types.end());
  {
    std::lock_guard<std::mutex> lock(m);
    hold = false;
  }
  cv.notify_all();
  add.join();
  EXPECT_EQ(rec.number, 0);
  ASSERT_EQ(s.Photos().size(), 1u);
  EXPECT_TRUE(fs::exists(store.PhotoPath("s1", 0, "tif")));
  types.clear();
  for (const Event& e : s.Events().WaitAfter(before, std::chrono::milliseconds(0))) types.push_back(e.type);
  EXPECT_NE(std::find(types.begin(), types.end(), "photo_stored"), types.end());
}

}  // namespace
}  // namespace glint::glintd
