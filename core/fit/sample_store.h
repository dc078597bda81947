#pragma once
// The compact store of vertex-photo samples the float backends read (cpu-simd and
// GL): 8 bytes per sample (RGB as IEEE half floats and the SampleFlag bits), laid out
// [photo][batch of simd::kSimdLanes vertices] as simd::SampleBlock; the angle terms
// are recomputed from the normal, the light and the view.
//
// Memory: photos stay in RAM while their blocks fit ram_budget_bytes; every later
// photo is encoded once and written to one spill file in spill_dir (created on the
// first spill and unlinked at once, so nothing is left behind if the process dies),
// then read back with explicit chunked reads: a fit walks the vertices in chunks of
// batches, and each chunk's share of every spilled photo (contiguous in the file) is
// read into one chunk buffer of at most chunk_bytes. RAM is therefore bounded by
// ram_budget_bytes + chunk_bytes whatever the photo count; the photo count is
// limited by the disk. Reads go through the page cache, so a spill file that fits the
// machine's free memory is read at memory speed; a larger one at disk speed.
//
// A failed spill write (ENOSPC, EIO, ...) throws InputError naming the file and the
// photo; the store is unchanged (the photo is not added, the file is cut back), so
// the fit keeps every photo it had. A failed read (the disk failing under a fit)
// throws std::runtime_error; the caller's model is unchanged.
//
// A near lamp's photo (PhotoSamples::near_lamp) keeps its lamp, not the per-vertex
// arrays: its direction and falloff at vertex v come from the store's vertex positions
// (SetVertexPositions) as the sampler computed them, bit for bit.
//
// Not thread-safe: one thread appends and reads (the chunk loop itself runs the
// caller's parallel work inside each chunk).
#include <sys/types.h>

#include <Eigen/Core>
#include <cstddef>
#include <cstdint>
#include <functional>
#include <optional>
#include <string>
#include <vector>

#include "core/fit/samples.h"
#include "core/fit/simd_kernel.h"

namespace glint {

enum class SpillPolicy {
  kBeyondBudget,  // photos past ram_budget_bytes go to the spill file
  kAlways,        // every photo goes to the spill file (tests, measuring the spilled path)
  kNever,         // every photo stays in RAM whatever the budget (RAM-limited, as before)
};

struct SampleStoreOptions {
  std::size_t ram_budget_bytes = 0;          // sample bytes kept in RAM; 0: a quarter of the physical memory
  SpillPolicy spill = SpillPolicy::kBeyondBudget;  // what happens past the budget
  std::string spill_dir;                     // where the spill file goes; empty: $TMPDIR, else /tmp
  std::size_t chunk_bytes = std::size_t{64} << 20;  // read buffer for one vertex chunk of the spilled photos
  void Check() const;
  // ram_budget_bytes with 0 resolved.
  std::size_t RamBudgetBytes() const;
};

// What the store keeps of a photo besides its samples.
struct StoredPhotoInfo {
  std::string name;                  // photo path or id, for messages
  Eigen::Vector3d light_dir_world;   // unit, towards the light (L)
  Eigen::Vector3d light_rgb;         // S
  std::optional<NearLamp> near_lamp; // a near lamp's photo: where the lamp is
  uint64_t serial = 0;               // unique within the store's lifetime (Append order)
};

// One chunk of consecutive batches: photos[p] points at photo p's block of
// batch_begin (then batch_begin + 1, ... up to batch_end).
struct StoreChunk {
  std::size_t batch_begin = 0, batch_end = 0;
  std::vector<const simd::SampleBlock*> photos;
};

class SampleStore {
 public:
  static constexpr int kBytesPerSample = 8;

  explicit SampleStore(SampleStoreOptions options = {});
  ~SampleStore();
  SampleStore(const SampleStore&) = delete;
  SampleStore& operator=(const SampleStore&) = delete;

  // Drops every photo (and the spill file) and sets the vertex count (the vertex
  // positions stay where the count is theirs).
  void Reset(int num_vertices);
  // Where the vertices are (world), for near lamps; a near lamp's photo is refused
  // (InputError) while the store has none.
  void SetVertexPositions(const std::vector<Eigen::Vector3d>& position_world);
  bool HasVertexPositions() const { return !positions_.empty(); }
  // Photo p's light at vertex v: a near lamp's own direction and falloff-scaled S
  // (as PhotoSamples::LightDirAt / LightRgbAt give them), else the photo's.
  Eigen::Vector3d LightDirAt(int p, int v) const;
  Eigen::Vector3d LightRgbAt(int p, int v) const;
  // True when some photo is a near lamp's.
  bool HasNearLamps() const;
  const SampleStoreOptions& Options() const { return options_; }

  int NumVertices() const { return num_vertices_; }
  std::size_t NumBatches() const { return num_batches_; }
  int NumPhotos() const { return static_cast<int>(info_.size()); }
  int NumSpilled() const;
  const StoredPhotoInfo& Info(int p) const { return info_[p]; }
  // Bytes of one photo's blocks (the padded vertex count times 8).
  std::size_t PhotoBytes() const { return num_batches_ * sizeof(simd::SampleBlock); }
  std::size_t RamSampleBytes() const { return ram_bytes_; }   // photos kept in RAM
  std::size_t SpilledBytes() const;                          // live bytes in the spill file
  std::size_t SpillFileBytes() const { return file_bytes_; }  // the file's size (removed photos included)
  // The spill file's path ("" before the first spill); it is unlinked at creation.
  const std::string& SpillPath() const { return spill_path_; }

  // Encodes and appends a photo (non-finite colours become 0 with kSampleBadPixel);
  // returns its index. InputError when its size is wrong or the spill write fails:
  // nothing is added then.
  int Append(const PhotoSamples& photo);
  // A fitter's own store: appends photos[first..]; with `restart` (the fitter read
  // another store since) it is emptied first and every photo appended. Returns the
  // index of the first photo appended.
  std::size_t AppendFrom(const std::vector<PhotoSamples>& photos, std::size_t first, bool restart);
  // Drops photo p (later photos move down by one). A spilled photo's bytes stay in
  // the file until Reset.
  void Remove(int p);

  // Batches per chunk: every batch when nothing is spilled, else what chunk_bytes
  // holds of the spilled photos (at least one).
  std::size_t ChunkBatches() const;
  // Calls fn for consecutive chunks covering batches [batch_begin, batch_end), reading
  // the spilled photos' share of each. fn may run parallel work; the chunk is valid
  // during the call only.
  void ForEachChunk(std::size_t batch_begin, std::size_t batch_end,
                    const std::function<void(const StoreChunk&)>& fn) const;
  // Vertex v's samples (v inside the chunk) as GatherVertexSamples gives them from the
  // half-rounded photos: all flags kept, in photo order.
  void GatherVertex(const VertexGeometry& geom, const StoreChunk& chunk, int v, std::vector<VertexSample>* out) const;
  // Copies photo p's blocks of batches [batch_begin, batch_end) to dst (reading the
  // spill file for a spilled photo; std::runtime_error when that fails).
  void ReadBlocks(int p, std::size_t batch_begin, std::size_t batch_end, simd::SampleBlock* dst) const;
  // Photo p's blocks when it is kept in RAM (valid until the store changes); nullptr
  // when it is spilled (read it with ReadBlocks).
  const simd::SampleBlock* RamBlocks(int p) const { return file_offset_[p] < 0 ? ram_[p].data() : nullptr; }
  // Photo p's flags at `vertices` (reading the spill file for a spilled photo).
  void Flags(int p, const std::vector<int>& vertices, std::vector<uint8_t>* out) const;
  // Photo p decoded (half-rounded float RGB and flags; a near lamp's per-vertex light).
  PhotoSamples Decode(int p) const;

  // Test seam: replaces pwrite for the spill file (e.g. to fail with ENOSPC).
  using WriteFn = std::function<ssize_t(int fd, const void* data, std::size_t bytes, off_t offset)>;
  void SetWriteFunctionForTesting(WriteFn fn) { write_fn_ = std::move(fn); }

 private:
  void OpenSpillFile();
  void WriteSpill(const std::vector<simd::SampleBlock>& blocks, const std::string& name);
  void CloseSpillFile();

  SampleStoreOptions options_;
  std::size_t budget_bytes_ = 0;
  int num_vertices_ = 0;
  std::size_t num_batches_ = 0;
  std::vector<StoredPhotoInfo> info_;
  std::vector<Eigen::Vector3d> positions_;  // [vertex] world; empty: none given
  uint64_t next_serial_ = 1;
  std::vector<std::vector<simd::SampleBlock>> ram_;  // [photo] blocks; empty when spilled
  std::vector<int64_t> file_offset_;                 // [photo] byte offset in the spill file; -1 in RAM
  std::size_t ram_bytes_ = 0;
  int fd_ = -1;
  std::string spill_path_;
  std::size_t file_bytes_ = 0;
  WriteFn write_fn_;
  mutable std::vector<simd::SampleBlock> chunk_buffer_;
};

}  // namespace glint
