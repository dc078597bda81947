// Tests of core/fit/sample_store.h: the compact sample store in RAM and spilled to a
// file, chunked reads, the per-vertex gather against GatherVertexSamples, and what a
// failed spill write leaves behind (nothing lost).
#include "core/fit/sample_store.h"

#include <gtest/gtest.h>
#include <sys/stat.h>

#include <cerrno>
#include <string>

#include "core/fit/simd_fitter.h"
#include "core/sim/synthetic_samples.h"
#include "core/util/error.h"

namespace glint {
namespace {

// Synthetic photos, half-quantised as the store holds them, with a bad pixel.
SyntheticSamples Photos(int vertices, int photos) {
  SyntheticSamples s = MakeSyntheticSamples(vertices, photos, 7);
  for (std::size_t p = 0; p < s.photos.size(); ++p) {
    s.photos[p].name = "photo" + std::to_string(p);
    QuantizeSamplesToHalf(&s.photos[p]);
  }
  return s;
}

void ExpectSameSamples(const std::vector<VertexSample>& a, const std::vector<VertexSample>& b) {
  ASSERT_EQ(a.size(), b.size());
  for (std::size_t i = 0; i < a.size(); ++i) {
    EXPECT_EQ(a[i].rgb, b[i].rgb) << i;
    EXPECT_EQ(a[i].light, b[i].light) << i;
    EXPECT_EQ(a[i].n_dot_l, b[i].n_dot_l) << i;
    EXPECT_EQ(a[i].r_dot_e, b[i].r_dot_e) << i;
    EXPECT_EQ(a[i].flags, b[i].flags) << i;
    EXPECT_EQ(a[i].photo, b[i].photo) << i;
  }
}

// 3 photos of 100 vertices (14 blocks: padded to 112 = 7 x kMaxLanes vertices; 896
// bytes each) in RAM, the rest spilled.
SampleStoreOptions ThreeInRam() {
  SampleStoreOptions o;
  o.ram_budget_bytes = 3 * 14 * 64;
  o.chunk_bytes = 4 * 64 * 5;  // 4 batches of 5 spilled photos per chunk
  return o;
}

TEST(SampleStore, KeepsPhotosInRamWithinTheBudgetAndSpillsTheRest) {
  const SyntheticSamples s = Photos(100, 8);
  SampleStore store(ThreeInRam());
  store.Reset(100);
  for (const auto& p : s.photos) store.Append(p);
  EXPECT_EQ(store.NumPhotos(), 8);
  EXPECT_EQ(store.NumSpilled(), 5);
  EXPECT_EQ(store.RamSampleBytes(), 3u * 14 * 64);
  EXPECT_EQ(store.SpilledBytes(), 5u * 14 * 64);
  EXPECT_EQ(store.SpillFileBytes(), 5u * 14 * 64);
  ASSERT_FALSE(store.SpillPath().empty());
  struct stat st;
  EXPECT_NE(stat(store.SpillPath().c_str(), &st), 0) << "the spill file is unlinked at creation";
  EXPECT_EQ(store.ChunkBatches(), 4u);
  for (int p = 0; p < 8; ++p) {
    const PhotoSamples d = store.Decode(p);
    EXPECT_EQ(d.name, s.photos[p].name);
    EXPECT_EQ(d.light_dir_world, s.photos[p].light_dir_world);
    for (int v = 0; v < 100; ++v) {
      EXPECT_EQ(d.rgb[v], s.photos[p].rgb[v]) << p << " " << v;
      EXPECT_EQ(d.flags[v], s.photos[p].flags[v]) << p << " " << v;
    }
  }
}

TEST(SampleStore, ChunkedGatherEqualsGatherVertexSamples) {
  const SyntheticSamples s = Photos(100, 8);
  SampleStore store(ThreeInRam());
  store.Reset(100);
  for (const auto& p : s.photos) store.Append(p);
  std::vector<std::size_t> covered;
  std::vector<VertexSample> got, want;
  store.ForEachChunk(0, store.NumBatches(), [&](const StoreChunk& c) {
    EXPECT_LE(c.batch_end - c.batch_begin, 4u);
    covered.push_back(c.batch_begin);
    for (std::size_t v = c.batch_begin * simd::kSimdLanes; v < std::min<std::size_t>(c.batch_end * simd::kSimdLanes, 100);
         ++v) {
      store.GatherVertex(s.geometry, c, static_cast<int>(v), &got);
      GatherVertexSamples(s.geometry, s.photos, static_cast<int>(v), &want);
      ExpectSameSamples(got, want);
    }
  });
  EXPECT_EQ(covered, (std::vector<std::size_t>{0, 4, 8, 12}));
  // Through the SampleSet view, for a scattered vertex list, against the float photos.
  const std::vector<int> verts = {99, 3, 50, 51, 0, 77, 31};
  std::vector<std::vector<VertexSample>> from_store(verts.size()), from_floats(verts.size());
  SampleSet(store).ForEachVertex(s.geometry, &verts,
                                 [&](std::size_t i, const std::vector<VertexSample>& vs) { from_store[i] = vs; });
  SampleSet(s.photos).ForEachVertex(s.geometry, &verts,
                                    [&](std::size_t i, const std::vector<VertexSample>& vs) { from_floats[i] = vs; });
  for (std::size_t i = 0; i < verts.size(); ++i) ExpectSameSamples(from_store[i], from_floats[i]);
  EXPECT_EQ(SampleSet(store).size(), 8u);
  EXPECT_EQ(SampleSet(store).LightDirWorld(6), s.photos[6].light_dir_world);
}

TEST(SampleStore, NonFiniteColoursBecomeBadPixels) {
  SyntheticSamples s = Photos(20, 1);
  s.photos[0].rgb[5].y() = std::nanf("");
  SampleStore store;
  store.Reset(20);
  store.Append(s.photos[0]);
  const PhotoSamples d = store.Decode(0);
  EXPECT_EQ(d.rgb[5], Eigen::Vector3f::Zero());
  EXPECT_TRUE(d.flags[5] & kSampleBadPixel);
  PhotoSamples wrong = s.photos[0];
  wrong.rgb.pop_back();
  EXPECT_THROW(store.Append(wrong), InputError);
  EXPECT_EQ(store.NumPhotos(), 1);
}

TEST(SampleStore, AFailedSpillWriteNamesTheFileAndLosesNothing) {
  const SyntheticSamples s = Photos(100, 6);
  SampleStore store(ThreeInRam());
  store.Reset(100);
  for (int p = 0; p < 4; ++p) store.Append(s.photos[p]);  // 3 in RAM, 1 spilled
  // The disk fills half-way through the next photo.
  int calls = 0;
  store.SetWriteFunctionForTesting([&](int fd, const void* data, std::size_t bytes, off_t offset) -> ssize_t {
    if (++calls == 1) return pwrite(fd, data, bytes / 2, offset);
    errno = ENOSPC;
    return -1;
  });
  try {
    store.Append(s.photos[4]);
    ADD_FAILURE() << "no exception";
  } catch (const InputError& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find("ENOSPC"), std::string::npos) << what;
    EXPECT_NE(what.find(store.SpillPath()), std::string::npos) << what;
    EXPECT_NE(what.find("photo4"), std::string::npos) << what;
  }
  EXPECT_EQ(store.NumPhotos(), 4);
  EXPECT_EQ(store.SpillFileBytes(), 14u * 64);
  // An I/O error is reported the same way.
  store.SetWriteFunctionForTesting([](int, const void*, std::size_t, off_t) -> ssize_t {
    errno = EIO;
    return -1;
  });
  try {
    store.Append(s.photos[4]);
    ADD_FAILURE() << "no exception";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("EIO"), std::string::npos) << e.what();
  }
  // Space again: the next photos append, and every photo reads back intact.
  store.SetWriteFunctionForTesting(nullptr);
  store.Append(s.photos[4]);
  store.Append(s.photos[5]);
  ASSERT_EQ(store.NumPhotos(), 6);
  for (int p = 0; p < 6; ++p) {
    const PhotoSamples d = store.Decode(p);
    for (int v = 0; v < 100; ++v) ASSERT_EQ(d.rgb[v], s.photos[p].rgb[v]) << p << " " << v;
  }
}

TEST(SampleStore, AMissingSpillFolderIsAClearError) {
  const SyntheticSamples s = Photos(30, 2);
  SampleStoreOptions o;
  o.spill = SpillPolicy::kAlways;
  o.spill_dir = "/nonexistent/glint-spill";
  SampleStore store(o);
  store.Reset(30);
  try {
    store.Append(s.photos[0]);
    ADD_FAILURE() << "no exception";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("/nonexistent/glint-spill"), std::string::npos) << e.what();
  }
  EXPECT_EQ(store.NumPhotos(), 0);
}

TEST(SampleStore, RemoveDropsAPhotoInRamOrSpilled) {
  const SyntheticSamples s = Photos(100, 6);
  SampleStore store(ThreeInRam());
  store.Reset(100);
  for (const auto& p : s.photos) store.Append(p);
  store.Remove(4);  // spilled
  store.Remove(1);  // in RAM
  ASSERT_EQ(store.NumPhotos(), 4);
  EXPECT_EQ(store.RamSampleBytes(), 2u * 14 * 64);
  const int kept[4] = {0, 2, 3, 5};
  for (int p = 0; p < 4; ++p) {
    EXPECT_EQ(store.Info(p).name, s.photos[kept[p]].name);
    const PhotoSamples d = store.Decode(p);
    for (int v = 0; v < 100; ++v) ASSERT_EQ(d.rgb[v], s.photos[kept[p]].rgb[v]);
  }
}

TEST(SampleStoreOptions, DefaultsAndCheck) {
  SampleStoreOptions o;
  EXPECT_GT(o.RamBudgetBytes(), 0u);
  o.chunk_bytes = 8;
  EXPECT_THROW(o.Check(), InputError);
}

}  // namespace
}  // namespace glint
