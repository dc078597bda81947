#include "core/fit/sample_store.h"

#include <fcntl.h>
#include <unistd.h>

#include <Eigen/Core>
#include <algorithm>
#include <cerrno>
#include <cstdlib>
#include <cstring>
#include <numeric>
#include <sstream>
#include <stdexcept>

#include "core/model/phong.h"
#include "core/util/error.h"
#include "core/util/parallel.h"

namespace glint {
namespace {

constexpr int W = simd::kSimdLanes;
constexpr std::size_t kBlockBytes = sizeof(simd::SampleBlock);

uint16_t HalfBits(float v) { return Eigen::numext::bit_cast<uint16_t>(Eigen::half(v)); }
float FromHalfBits(uint16_t h) { return static_cast<float>(Eigen::numext::bit_cast<Eigen::half>(h)); }

std::string ErrnoText(int err) {
  const char* name = err == ENOSPC   ? "ENOSPC"
                     : err == EIO    ? "EIO"
                     : err == EDQUOT ? "EDQUOT"
                     : err == EROFS  ? "EROFS"
                     : err == EACCES ? "EACCES"
                     : err == ENOENT ? "ENOENT"
                     : err == EFBIG  ? "EFBIG"
                                     : nullptr;
  std::string s = std::strerror(err);
  if (name) s += std::string(" (") + name + ")";
  return s;
}

// Reads exactly `bytes` at `offset`; false (errno set, 0 for a short file) otherwise.
bool ReadFull(int fd, void* dst, std::size_t bytes, off_t offset) {
  char* p = static_cast<char*>(dst);
  while (bytes > 0) {
    const ssize_t r = pread(fd, p, bytes, offset);
    if (r < 0 && errno == EINTR) continue;
    if (r <= 0) {
      if (r == 0) errno = 0;
      return false;
    }
    p += r;
    bytes -= static_cast<std::size_t>(r);
    offset += r;
  }
  return true;
}

}  // namespace

void SampleStoreOptions::Check() const {
  GLINT_CHECK_INPUT(chunk_bytes >= kBlockBytes, "sample store: chunk_bytes must be at least " << kBlockBytes);
}

std::size_t SampleStoreOptions::RamBudgetBytes() const {
  if (ram_budget_bytes > 0) return ram_budget_bytes;
  const long pages = sysconf(_SC_PHYS_PAGES), page = sysconf(_SC_PAGE_SIZE);
  if (pages <= 0 || page <= 0) return std::size_t{1} << 30;
  return static_cast<std::size_t>(pages) * static_cast<std::size_t>(page) / 4;
}

SampleStore::SampleStore(SampleStoreOptions options) : options_(std::move(options)) {
  options_.Check();
  budget_bytes_ = options_.RamBudgetBytes();
}

SampleStore::~SampleStore() { CloseSpillFile(); }

void SampleStore::CloseSpillFile() {
  if (fd_ >= 0) close(fd_);
  fd_ = -1;
  file_bytes_ = 0;
  spill_path_.clear();
}

void SampleStore::Reset(int num_vertices) {
  GLINT_CHECK(num_vertices >= 0);
  num_vertices_ = num_vertices;
  // Blocks of W vertices, padded to simd::kMaxLanes so that every kernel's batches
  // (one block, or two for the 16-lane AVX-512 kernel) tile the store and its chunks.
  constexpr std::size_t kPad = simd::kMaxLanes;
  num_batches_ = (static_cast<std::size_t>(num_vertices) + kPad - 1) / kPad * (kPad / W);
  if (positions_.size() != static_cast<std::size_t>(num_vertices)) positions_.clear();
  info_.clear();
  ram_.clear();
  file_offset_.clear();
  ram_bytes_ = 0;
  chunk_buffer_ = {};
  CloseSpillFile();
}

void SampleStore::SetVertexPositions(const std::vector<Eigen::Vector3d>& position_world) {
  GLINT_CHECK_INPUT(position_world.empty() || static_cast<int>(position_world.size()) == num_vertices_,
                    "sample store: " << position_world.size() << " vertex positions for " << num_vertices_
                                     << " vertices");
  GLINT_CHECK(!HasNearLamps() || !position_world.empty());
  positions_ = position_world;
}

bool SampleStore::HasNearLamps() const {
  return std::any_of(info_.begin(), info_.end(), [](const StoredPhotoInfo& i) { return i.near_lamp.has_value(); });
}

Eigen::Vector3d SampleStore::LightDirAt(int p, int v) const {
  const StoredPhotoInfo& ph = info_[p];
  if (!ph.near_lamp) return ph.light_dir_world;
  Eigen::Vector3f dir;
  float falloff;
  NearLightAt(*ph.near_lamp, ph.light_dir_world, positions_[v], &dir, &falloff);
  return dir.cast<double>();
}

Eigen::Vector3d SampleStore::LightRgbAt(int p, int v) const {
  const StoredPhotoInfo& ph = info_[p];
  if (!ph.near_lamp) return ph.light_rgb;
  Eigen::Vector3f dir;
  float falloff;
  NearLightAt(*ph.near_lamp, ph.light_dir_world, positions_[v], &dir, &falloff);
  return falloff * ph.light_rgb;
}

int SampleStore::NumSpilled() const {
  return static_cast<int>(std::count_if(file_offset_.begin(), file_offset_.end(), [](int64_t o) { return o >= 0; }));
}

std::size_t SampleStore::SpilledBytes() const { return NumSpilled() * PhotoBytes(); }

void SampleStore::OpenSpillFile() {
  std::string dir = options_.spill_dir;
  if (dir.empty()) {
    const char* tmp = std::getenv("TMPDIR");
    dir = tmp && *tmp ? tmp : "/tmp";
  }
  std::string path = dir + "/glint-samples-XXXXXX";
  std::vector<char> buf(path.begin(), path.end());
  buf.push_back('\0');
  const int fd = mkstemp(buf.data());
  if (fd < 0) {
    const int err = errno;
    GLINT_THROW_INPUT("sample store: cannot create a spill file in '" << dir << "': " << ErrnoText(err));
  }
  // Unlinked at once: the space returns to the disk when the store closes, even
  // after a crash.
  unlink(buf.data());
  fd_ = fd;
  spill_path_ = buf.data();
  file_bytes_ = 0;
}

void SampleStore::WriteSpill(const std::vector<simd::SampleBlock>& blocks, const std::string& name) {
  if (fd_ < 0) OpenSpillFile();
  const char* p = reinterpret_cast<const char*>(blocks.data());
  std::size_t left = blocks.size() * kBlockBytes;
  off_t offset = static_cast<off_t>(file_bytes_);
  while (left > 0) {
    const ssize_t w = write_fn_ ? write_fn_(fd_, p, left, offset) : pwrite(fd_, p, left, offset);
    if (w < 0 && errno == EINTR) continue;
    if (w <= 0) {
      const int err = w < 0 ? errno : ENOSPC;
      // Cut the partial photo off again: the file holds exactly the photos in the store.
      const int cut = ftruncate(fd_, static_cast<off_t>(file_bytes_));
      (void)cut;  // should that fail too, the next photo's write starts at the same offset anyway
      GLINT_THROW_INPUT("sample store: cannot write photo '" << name << "' (" << blocks.size() * kBlockBytes
                                                             << " bytes) to the spill file " << spill_path_
                                                             << " (unlinked): " << ErrnoText(err) << "; the fit keeps its "
                                                             << NumPhotos() << " photos");
    }
    p += w;
    left -= static_cast<std::size_t>(w);
    offset += w;
  }
  file_bytes_ = static_cast<std::size_t>(offset);
}

std::size_t SampleStore::AppendFrom(const std::vector<PhotoSamples>& photos, std::size_t first, bool restart) {
  if (restart) {
    Reset(num_vertices_);
    first = 0;
  }
  GLINT_CHECK(first == static_cast<std::size_t>(NumPhotos()));
  for (std::size_t p = first; p < photos.size(); ++p) Append(photos[p]);
  return first;
}

int SampleStore::Append(const PhotoSamples& ps) {
  GLINT_CHECK_INPUT(static_cast<int>(ps.rgb.size()) == num_vertices_ && ps.flags.size() == ps.rgb.size(),
                    "sample store: photo '" << ps.name << "' has " << ps.rgb.size() << " colours and " << ps.flags.size()
                                            << " flags for " << num_vertices_ << " vertices");
  // A near lamp is kept as its position: its per-vertex light comes from the vertex positions.
  GLINT_CHECK_INPUT(!ps.IsNear() || ps.near_lamp.has_value(),
                    "sample store: photo '" << ps.name << "' is lit by a near lamp but its samples do not say where");
  GLINT_CHECK_INPUT(!ps.IsNear() || !positions_.empty(),
                    "sample store: photo '" << ps.name
                                            << "' is lit by a near lamp, but the store has no vertex positions to "
                                               "evaluate it at");
  std::vector<simd::SampleBlock> blocks(num_batches_);
  ParallelFor(num_batches_, [&](std::size_t b, std::size_t e) {
    for (std::size_t i = b; i < e; ++i) {
      simd::SampleBlock& blk = blocks[i];
      for (int l = 0; l < W; ++l) {
        const std::size_t v = i * W + l;
        if (v < static_cast<std::size_t>(num_vertices_)) {
          const Eigen::Vector3f& c = ps.rgb[v];
          const bool finite = c.allFinite();
          blk.r[l] = HalfBits(finite ? c.x() : 0.f);
          blk.g[l] = HalfBits(finite ? c.y() : 0.f);
          blk.b[l] = HalfBits(finite ? c.z() : 0.f);
          blk.flags[l] = static_cast<uint16_t>(ps.flags[v] | (finite ? 0 : kSampleBadPixel));
        } else {
          blk.r[l] = blk.g[l] = blk.b[l] = 0;
          blk.flags[l] = kSampleHidden;
        }
      }
    }
  }, 64);
  const std::size_t bytes = PhotoBytes();
  const bool in_ram = options_.spill == SpillPolicy::kNever ||
                      (options_.spill == SpillPolicy::kBeyondBudget && ram_bytes_ + bytes <= budget_bytes_);
  if (in_ram) {
    ram_.push_back(std::move(blocks));
    file_offset_.push_back(-1);
    ram_bytes_ += bytes;
  } else {
    const std::size_t offset = fd_ >= 0 ? file_bytes_ : 0;
    WriteSpill(blocks, ps.name);  // throws with the store unchanged
    ram_.emplace_back();
    file_offset_.push_back(static_cast<int64_t>(offset));
  }
  info_.push_back(
      {ps.name, ps.light_dir_world, ps.light_rgb, ps.IsNear() ? ps.near_lamp : std::nullopt, next_serial_++});
  return NumPhotos() - 1;
}

void SampleStore::Remove(int p) {
  GLINT_CHECK(p >= 0 && p < NumPhotos());
  if (file_offset_[p] < 0) ram_bytes_ -= PhotoBytes();
  info_.erase(info_.begin() + p);
  ram_.erase(ram_.begin() + p);
  file_offset_.erase(file_offset_.begin() + p);
}

std::size_t SampleStore::ChunkBatches() const {
  const int spilled = NumSpilled();
  if (spilled == 0 || num_batches_ == 0) return std::max<std::size_t>(num_batches_, 1);
  const std::size_t per_batch = static_cast<std::size_t>(spilled) * kBlockBytes;
  // A whole number of kMaxLanes-vertex groups (num_batches_ is one too).
  constexpr std::size_t kGroup = simd::kMaxLanes / W;
  const std::size_t fit = options_.chunk_bytes / per_batch / kGroup * kGroup;
  return std::clamp<std::size_t>(fit, kGroup, num_batches_);
}

void SampleStore::ForEachChunk(std::size_t batch_begin, std::size_t batch_end,
                               const std::function<void(const StoreChunk&)>& fn) const {
  GLINT_CHECK(batch_end <= num_batches_);
  const std::size_t step = ChunkBatches();
  std::vector<int> spilled;
  for (int p = 0; p < NumPhotos(); ++p)
    if (file_offset_[p] >= 0) spilled.push_back(p);
  if (!spilled.empty() && chunk_buffer_.size() < spilled.size() * step) {
    chunk_buffer_ = {};
    chunk_buffer_.resize(spilled.size() * step);
  }
  StoreChunk c;
  c.photos.resize(NumPhotos());
  for (std::size_t b0 = batch_begin; b0 < batch_end; b0 += step) {
    const std::size_t b1 = std::min(b0 + step, batch_end), nb = b1 - b0;
    for (int p = 0; p < NumPhotos(); ++p)
      if (file_offset_[p] < 0) c.photos[p] = ram_[p].data() + b0;
    // Each spilled photo's share of the chunk is contiguous in the file: one read
    // each, spread over the threads (pread is safe to call concurrently).
    std::vector<int> failed(spilled.size(), -1);
    ParallelFor(spilled.size(), [&](std::size_t b, std::size_t e) {
      for (std::size_t s = b; s < e; ++s) {
        simd::SampleBlock* dst = chunk_buffer_.data() + s * nb;
        const off_t off = static_cast<off_t>(file_offset_[spilled[s]] + b0 * kBlockBytes);
        if (!ReadFull(fd_, dst, nb * kBlockBytes, off)) failed[s] = errno;
        c.photos[spilled[s]] = dst;
      }
    }, 1);
    for (std::size_t s = 0; s < spilled.size(); ++s) {
      if (failed[s] < 0) continue;
      std::ostringstream msg;
      msg << "sample store: cannot read photo '" << info_[spilled[s]].name << "' back from the spill file "
          << spill_path_ << ": " << (failed[s] ? ErrnoText(failed[s]) : std::string("the file is shorter than written"));
      throw std::runtime_error(msg.str());
    }
    // Ask the kernel to start reading the next chunk while this one is used.
    if (b1 < batch_end)
      for (int p : spilled)
        posix_fadvise(fd_, static_cast<off_t>(file_offset_[p] + b1 * kBlockBytes),
                      static_cast<off_t>(std::min(step, batch_end - b1) * kBlockBytes), POSIX_FADV_WILLNEED);
    c.batch_begin = b0;
    c.batch_end = b1;
    fn(c);
  }
}

void SampleStore::GatherVertex(const VertexGeometry& geom, const StoreChunk& chunk, int v,
                               std::vector<VertexSample>* out) const {
  GLINT_CHECK(static_cast<std::size_t>(v) >= chunk.batch_begin * W && static_cast<std::size_t>(v) < chunk.batch_end * W);
  out->clear();
  out->reserve(info_.size());
  const Eigen::Vector3d& n = geom.normal_world[v];
  const Eigen::Vector3d& e = geom.view_dir_world[v];
  const std::size_t bi = static_cast<std::size_t>(v) / W - chunk.batch_begin;
  const int l = v % W;
  for (std::size_t p = 0; p < info_.size(); ++p) {
    const simd::SampleBlock& blk = chunk.photos[p][bi];
    const StoredPhotoInfo& ph = info_[p];
    VertexSample s;
    s.rgb = Eigen::Vector3f(FromHalfBits(blk.r[l]), FromHalfBits(blk.g[l]), FromHalfBits(blk.b[l])).cast<double>();
    s.light = ph.light_rgb;
    s.light_dir = ph.light_dir_world;
    if (ph.near_lamp) {  // as GatherVertexSamples reads a float photo's near_dir_world and near_falloff
      Eigen::Vector3f dir;
      float falloff;
      NearLightAt(*ph.near_lamp, ph.light_dir_world, positions_[v], &dir, &falloff);
      s.light_dir = dir.cast<double>();
      s.light = falloff * ph.light_rgb;
    }
    s.n_dot_l = n.dot(s.light_dir);
    s.r_dot_e = Reflect(s.light_dir, n).dot(e);
    s.flags = static_cast<uint8_t>(blk.flags[l]);
    s.photo = static_cast<int>(p);
    out->push_back(s);
  }
}

void SampleStore::ReadBlocks(int p, std::size_t batch_begin, std::size_t batch_end, simd::SampleBlock* dst) const {
  GLINT_CHECK(p >= 0 && p < NumPhotos() && batch_begin <= batch_end && batch_end <= num_batches_);
  const std::size_t bytes = (batch_end - batch_begin) * kBlockBytes;
  if (file_offset_[p] < 0) {
    std::memcpy(dst, ram_[p].data() + batch_begin, bytes);
    return;
  }
  if (!ReadFull(fd_, dst, bytes, static_cast<off_t>(file_offset_[p] + batch_begin * kBlockBytes))) {
    const int err = errno;
    throw std::runtime_error("sample store: cannot read photo '" + info_[p].name + "' back from the spill file " +
                             spill_path_ + ": " + (err ? ErrnoText(err) : "the file is shorter than written"));
  }
}

PhotoSamples SampleStore::Decode(int p) const {
  GLINT_CHECK(p >= 0 && p < NumPhotos());
  std::vector<simd::SampleBlock> read;
  const simd::SampleBlock* blocks = ram_[p].data();
  if (file_offset_[p] >= 0) {
    read.resize(num_batches_);
    ReadBlocks(p, 0, num_batches_, read.data());
    blocks = read.data();
  }
  PhotoSamples out;
  out.name = info_[p].name;
  out.light_dir_world = info_[p].light_dir_world;
  out.light_rgb = info_[p].light_rgb;
  if (info_[p].near_lamp) {
    out.near_lamp = info_[p].near_lamp;
    out.near_dir_world.resize(num_vertices_);
    out.near_falloff.resize(num_vertices_);
    for (int v = 0; v < num_vertices_; ++v)
      NearLightAt(*out.near_lamp, out.light_dir_world, positions_[v], &out.near_dir_world[v], &out.near_falloff[v]);
  }
  out.rgb.resize(num_vertices_);
  out.flags.resize(num_vertices_);
  for (int v = 0; v < num_vertices_; ++v) {
    const simd::SampleBlock& blk = blocks[v / W];
    const int l = v % W;
    out.rgb[v] = Eigen::Vector3f(FromHalfBits(blk.r[l]), FromHalfBits(blk.g[l]), FromHalfBits(blk.b[l]));
    out.flags[v] = static_cast<uint8_t>(blk.flags[l]);
  }
  return out;
}

void SampleStore::Flags(int p, const std::vector<int>& vertices, std::vector<uint8_t>* out) const {
  GLINT_CHECK(p >= 0 && p < NumPhotos());
  out->resize(vertices.size());
  const simd::SampleBlock* blocks = ram_[p].empty() ? nullptr : ram_[p].data();
  std::vector<simd::SampleBlock> read;
  if (!blocks) {
    read.resize(num_batches_);
    ReadBlocks(p, 0, num_batches_, read.data());
    blocks = read.data();
  }
  for (std::size_t i = 0; i < vertices.size(); ++i) {
    const int v = vertices[i];
    GLINT_CHECK(v >= 0 && v < num_vertices_);
    (*out)[i] = static_cast<uint8_t>(blocks[v / W].flags[v % W]);
  }
}

// SampleSet (declared in samples.h).

uint64_t SampleSet::PhotoId(std::size_t p) const {
  return photos_ ? reinterpret_cast<uintptr_t>((*photos_)[p].flags.data()) : store_->Info(static_cast<int>(p)).serial;
}

void SampleSet::Flags(std::size_t p, const std::vector<int>& vertices, std::vector<uint8_t>* out) const {
  if (!photos_) {
    store_->Flags(static_cast<int>(p), vertices, out);
    return;
  }
  const std::vector<uint8_t>& f = (*photos_)[p].flags;
  out->resize(vertices.size());
  for (std::size_t i = 0; i < vertices.size(); ++i) (*out)[i] = f[vertices[i]];
}

std::size_t SampleSet::size() const {
  return photos_ ? photos_->size() : static_cast<std::size_t>(store_->NumPhotos());
}

const Eigen::Vector3d& SampleSet::LightDirWorld(std::size_t p) const {
  return photos_ ? (*photos_)[p].light_dir_world : store_->Info(static_cast<int>(p)).light_dir_world;
}

Eigen::Vector3d SampleSet::LightDirAt(std::size_t p, int v) const {
  return photos_ ? (*photos_)[p].LightDirAt(v) : store_->LightDirAt(static_cast<int>(p), v);
}

Eigen::Vector3d SampleSet::LightRgbAt(std::size_t p, int v) const {
  return photos_ ? (*photos_)[p].LightRgbAt(v) : store_->LightRgbAt(static_cast<int>(p), v);
}

const Eigen::Vector3d& SampleSet::LightRgb(std::size_t p) const {
  return photos_ ? (*photos_)[p].light_rgb : store_->Info(static_cast<int>(p)).light_rgb;
}

void SampleSet::ForEachVertex(const VertexGeometry& geom, const std::vector<int>* vertices,
                              const std::function<void(std::size_t, const std::vector<VertexSample>&)>& fn) const {
  const std::size_t count = vertices ? vertices->size() : static_cast<std::size_t>(geom.NumVertices());
  if (photos_) {
    ParallelFor(count, [&](std::size_t b, std::size_t e) {
      std::vector<VertexSample> vs;
      for (std::size_t i = b; i < e; ++i) {
        GatherVertexSamples(geom, *photos_, vertices ? (*vertices)[i] : static_cast<int>(i), &vs);
        fn(i, vs);
      }
    }, 64);
    return;
  }
  const SampleStore& st = *store_;
  GLINT_CHECK(st.NumVertices() == geom.NumVertices());
  if (!vertices) {
    st.ForEachChunk(0, st.NumBatches(), [&](const StoreChunk& c) {
      const std::size_t v0 = c.batch_begin * W, v1 = std::min(c.batch_end * W, count);
      ParallelFor(v1 - v0, [&](std::size_t b, std::size_t e) {
        std::vector<VertexSample> vs;
        for (std::size_t i = v0 + b; i < v0 + e; ++i) {
          st.GatherVertex(geom, c, static_cast<int>(i), &vs);
          fn(i, vs);
        }
      }, 64);
    });
    return;
  }
  // The listed vertices in vertex order, one chunk read for each chunk holding any.
  std::vector<std::size_t> order(count);
  std::iota(order.begin(), order.end(), 0);
  std::sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) { return (*vertices)[a] < (*vertices)[b]; });
  const std::size_t step = st.ChunkBatches();
  std::size_t pos = 0;
  while (pos < count) {
    const std::size_t k = static_cast<std::size_t>((*vertices)[order[pos]]) / W / step;
    const std::size_t b0 = k * step, b1 = std::min(b0 + step, st.NumBatches());
    std::size_t end = pos;
    while (end < count && static_cast<std::size_t>((*vertices)[order[end]]) < b1 * W) ++end;
    st.ForEachChunk(b0, b1, [&](const StoreChunk& c) {
      ParallelFor(end - pos, [&](std::size_t b, std::size_t e) {
        std::vector<VertexSample> vs;
        for (std::size_t j = pos + b; j < pos + e; ++j) {
          st.GatherVertex(geom, c, (*vertices)[order[j]], &vs);
          fn(order[j], vs);
        }
      }, 16);
    });
    pos = end;
  }
}

}  // namespace glint
