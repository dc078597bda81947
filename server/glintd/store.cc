#include "server/glintd/store.h"

#include <algorithm>
#include <atomic>
#include <chrono>
#include <memory>
#include <cerrno>
#include <cstring>
#include <ctime>
#include <fcntl.h>
#include <filesystem>
#include <fstream>
#include <iomanip>
#include <openssl/evp.h>
#include <sstream>
#include <sys/stat.h>
#include <sys/statvfs.h>
#include <unistd.h>

#include "core/util/error.h"
#include "proto/camera_json.h"

namespace glint::glintd {

namespace fs = std::filesystem;

namespace {

[[noreturn]] void ThrowErrno(int err, const std::string& what) {
  const std::string msg = what + ": " + std::strerror(err);
  if (err == ENOSPC || err == EDQUOT) throw StorageFullError("disk full: " + msg);
  throw StorageError(msg);
}

// An fd closed on scope exit.
struct Fd {
  int fd = -1;
  ~Fd() {
    if (fd >= 0) ::close(fd);
  }
};

std::string PhotoBase(int number) {
  std::ostringstream ss;
  ss << std::setw(4) << std::setfill('0') << number;
  return ss.str();
}

}  // namespace

void StoreOptions::Check() const {
  GLINT_CHECK_INPUT(!data_dir.empty(), "data_dir: required");
}

void SyncDirectory(const std::string& dir) {
  Fd d{::open(dir.c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC)};
  if (d.fd < 0) ThrowErrno(errno, "open folder " + dir);
  if (::fsync(d.fd) != 0) ThrowErrno(errno, "fsync folder " + dir);
}

void WriteFileDurably(const std::string& path, const std::string& bytes, const WriteFn& write) {
  WriteFileDurably(path, std::vector<std::string_view>{bytes}, write);
}

void WriteFileDurably(const std::string& path, const std::vector<std::string_view>& pieces, const WriteFn& write,
                      StoreTiming* timing) {
  using Clock = std::chrono::steady_clock;
  const auto ms_since = [](Clock::time_point t) {
    return std::chrono::duration<double, std::milli>(Clock::now() - t).count();
  };
  const std::string tmp = path + ".tmp";
  const std::string dir = fs::path(path).parent_path().string();
  double write_ms = 0, fsync_ms = 0;
  {
    Fd f{::open(tmp.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644)};
    if (f.fd < 0) ThrowErrno(errno, "create " + tmp);
    const auto w0 = Clock::now();
    for (std::string_view piece : pieces) {
      std::size_t done = 0;
      while (done < piece.size()) {
        const ssize_t n = write ? write(f.fd, piece.data() + done, piece.size() - done)
                                : ::write(f.fd, piece.data() + done, piece.size() - done);
        if (n < 0) {
          if (errno == EINTR) continue;
          const int err = errno;
          ::unlink(tmp.c_str());
          ThrowErrno(err, "write " + path);
        }
        if (n == 0) {
          ::unlink(tmp.c_str());
          ThrowErrno(EIO, "write " + path + " (no progress)");
        }
        done += static_cast<std::size_t>(n);
      }
    }
    write_ms = ms_since(w0);
    const auto s0 = Clock::now();
    if (::fsync(f.fd) != 0) {
      const int err = errno;
      ::unlink(tmp.c_str());
      ThrowErrno(err, "fsync " + path);
    }
    fsync_ms = ms_since(s0);
    const int fd = f.fd;
    f.fd = -1;
    if (::close(fd) != 0) {
      const int err = errno;
      ::unlink(tmp.c_str());
      ThrowErrno(err, "close " + path);
    }
  }
  if (::rename(tmp.c_str(), path.c_str()) != 0) {
    const int err = errno;
    ::unlink(tmp.c_str());
    ThrowErrno(err, "rename " + tmp + " to " + path);
  }
  const auto d0 = Clock::now();
  SyncDirectory(dir.empty() ? "." : dir);
  fsync_ms += ms_since(d0);
  if (timing) {
    timing->write_ms += write_ms;
    timing->fsync_ms += fsync_ms;
  }
}

std::string ReadFileBytes(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw StorageError(path + ": cannot open");
  std::ostringstream ss;
  ss << in.rdbuf();
  if (in.bad()) throw StorageError(path + ": read failed");
  return ss.str();
}

std::string Sha256Hex(const std::string& bytes) { return Sha256Hex(std::vector<std::string_view>{bytes}); }

std::string Sha256Hex(const std::vector<std::string_view>& pieces) {
  unsigned char md[EVP_MAX_MD_SIZE];
  unsigned int len = 0;
  std::unique_ptr<EVP_MD_CTX, void (*)(EVP_MD_CTX*)> ctx(EVP_MD_CTX_new(), EVP_MD_CTX_free);
  if (!ctx || EVP_DigestInit_ex(ctx.get(), EVP_sha256(), nullptr) != 1) throw StorageError("SHA-256: OpenSSL failed");
  for (std::string_view p : pieces)
    if (EVP_DigestUpdate(ctx.get(), p.data(), p.size()) != 1) throw StorageError("SHA-256: OpenSSL failed");
  if (EVP_DigestFinal_ex(ctx.get(), md, &len) != 1) throw StorageError("SHA-256: OpenSSL failed");
  std::ostringstream ss;
  for (unsigned int i = 0; i < len; ++i) ss << std::hex << std::setw(2) << std::setfill('0') << int(md[i]);
  return ss.str();
}

std::string UtcNow() {
  const std::time_t t = std::time(nullptr);
  std::tm tm{};
  gmtime_r(&t, &tm);
  char buf[32];
  std::strftime(buf, sizeof buf, "%Y-%m-%dT%H:%M:%SZ", &tm);
  return buf;
}

SessionStore::SessionStore(StoreOptions options) : options_(std::move(options)) {
  options_.Check();
  std::error_code ec;
  fs::create_directories(fs::path(options_.data_dir) / "sessions", ec);
  if (ec) throw StorageError(options_.data_dir + ": cannot create the data folder: " + ec.message());
  fs::create_directories(fs::path(options_.data_dir) / "trash", ec);
  if (ec) throw StorageError(options_.data_dir + ": cannot create trash/: " + ec.message());
  fs::remove_all(fs::path(options_.data_dir) / "tmp", ec);
  fs::create_directories(fs::path(options_.data_dir) / "tmp", ec);
  if (ec) throw StorageError(options_.data_dir + ": cannot create tmp/: " + ec.message());
}

std::string SessionStore::SessionDir(const std::string& id) const {
  GLINT_CHECK(proto::IsValidSessionId(id));
  return (fs::path(options_.data_dir) / "sessions" / id).string();
}

std::string SessionStore::PhotosDir(const std::string& id) const { return SessionDir(id) + "/photos"; }

std::vector<std::string> SessionStore::ListSessions() const {
  std::vector<std::string> ids;
  for (const auto& e : fs::directory_iterator(fs::path(options_.data_dir) / "sessions")) {
    const std::string name = e.path().filename().string();
    if (e.is_directory() && proto::IsValidSessionId(name) && fs::exists(e.path() / "session.json")) ids.push_back(name);
  }
  std::sort(ids.begin(), ids.end());
  return ids;
}

bool SessionStore::Exists(const std::string& id) const {
  return proto::IsValidSessionId(id) && fs::exists(fs::path(SessionDir(id)) / "session.json");
}

void SessionStore::BeginSession(const std::string& id) {
  const std::string dir = SessionDir(id);
  if (fs::exists(fs::path(dir) / "session.json"))
    throw proto::CodedInputError("session_exists", "id: a session \"" + id + "\" already exists");
  std::error_code ec;
  if (fs::exists(dir)) fs::remove_all(dir, ec);  // an interrupted creation: nothing was acknowledged
  fs::create_directories(dir + "/photos", ec);
  if (!ec) fs::create_directories(dir + "/removed", ec);
  if (ec) throw StorageError(dir + ": " + ec.message());
  SyncDirectory(dir);
  SyncDirectory((fs::path(options_.data_dir) / "sessions").string());
}

void SessionStore::WriteSessionRecord(const proto::SessionRecord& record) {
  WriteFileDurably(SessionDir(record.id) + "/session.json", proto::SessionRecordToJson(record).dump(2) + "\n",
                   options_.write);
}

proto::SessionRecord SessionStore::ReadSessionRecord(const std::string& id) const {
  const std::string path = SessionDir(id) + "/session.json";
  return proto::SessionRecordFromJson(proto::ParseJson(ReadFileBytes(path), path), path);
}

void SessionStore::WriteCamera(const std::string& id, const Camera& camera) {
  WriteFileDurably(SessionDir(id) + "/camera.json", proto::CameraToJson(camera).dump(2) + "\n", options_.write);
}

std::optional<Camera> SessionStore::ReadCamera(const std::string& id) const {
  const std::string path = SessionDir(id) + "/camera.json";
  if (!fs::exists(path)) return std::nullopt;
  return proto::CameraFromJson(proto::ParseJson(ReadFileBytes(path), path), path);
}

std::string SessionStore::WriteSessionFile(const std::string& id, const std::string& name, std::string_view bytes) {
  GLINT_CHECK(name.find('/') == std::string::npos);
  const std::string path = SessionDir(id) + "/" + name;
  WriteFileDurably(path, std::vector<std::string_view>{bytes}, options_.write);
  return path;
}

void SessionStore::RemoveSessionFile(const std::string& id, const std::string& name) {
  std::error_code ec;
  fs::remove(SessionDir(id) + "/" + name, ec);
  SyncDirectory(SessionDir(id));
}

int SessionStore::NextPhotoNumber(const std::string& id) const {
  int next = 0;
  for (const char* sub : {"/photos", "/removed"}) {
    const fs::path dir = SessionDir(id) + sub;
    if (!fs::exists(dir)) continue;
    for (const auto& e : fs::directory_iterator(dir)) {
      const std::string name = e.path().filename().string();
      std::size_t k = 0;
      while (k < name.size() && std::isdigit(static_cast<unsigned char>(name[k]))) ++k;
      if (k > 0 && k < 10) next = std::max(next, std::stoi(name.substr(0, k)) + 1);
    }
  }
  return next;
}

std::string SessionStore::TmpPath(const std::string& name) const {
  static std::atomic<uint64_t> counter{0};
  return (fs::path(options_.data_dir) / "tmp" / (std::to_string(::getpid()) + "-" + std::to_string(counter++) + "-" + name))
      .string();
}

uint64_t SessionStore::FreeBytes() const {
  struct statvfs s {};
  if (::statvfs(options_.data_dir.c_str(), &s) != 0) ThrowErrno(errno, "statvfs " + options_.data_dir);
  return static_cast<uint64_t>(s.f_bavail) * s.f_frsize;
}

std::string SessionStore::PhotoPath(const std::string& id, int number, const std::string& ext) const {
  return PhotosDir(id) + "/" + PhotoBase(number) + "." + ext;
}

std::string SessionStore::StorePhoto(const std::string& id, const std::string& image_bytes, const std::string& ext,
                                     proto::PhotoRecord* record) {
  return StorePhoto(id, std::vector<std::string_view>{image_bytes}, ext, record);
}

std::string SessionStore::StorePhoto(const std::string& id, const std::vector<std::string_view>& image_pieces,
                                     const std::string& ext, proto::PhotoRecord* record, StoreTiming* timing,
                                     std::string_view known_sha256) {
  GLINT_CHECK(ext == "png" || ext == "tif" || ext == "jpg");
  uint64_t image_size = 0;
  for (std::string_view p : image_pieces) image_size += p.size();
  const uint64_t free_bytes = FreeBytes();
  if (free_bytes < options_.min_free_bytes + image_size + 4096) {
    std::ostringstream ss;
    ss << "disk full: " << options_.data_dir << " has " << free_bytes / (1 << 20) << " MiB free, "
       << "and the daemon keeps at least " << options_.min_free_bytes / (1 << 20)
       << " MiB (min_free_mb) free; nothing of this photo was stored";
    throw StorageFullError(ss.str());
  }
  const std::string base = PhotoBase(record->number);
  const std::string dir = PhotosDir(id);
  const std::string image_path = PhotoPath(id, record->number, ext);
  const std::string json_path = dir + "/" + base + ".json";
  if (fs::exists(image_path) || fs::exists(json_path))
    throw StorageError(image_path + ": photo number " + std::to_string(record->number) + " is already taken");
  record->file = base + "." + ext;
  record->bytes = image_size;
  const auto h0 = std::chrono::steady_clock::now();
  record->sha256 = known_sha256.empty() ? Sha256Hex(image_pieces) : std::string(known_sha256);
  if (timing) timing->sha256_ms += std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - h0).count();
  WriteFileDurably(image_path, image_pieces, options_.write, timing);
  try {
    const std::string json = proto::PhotoRecordToJson(*record).dump(2) + "\n";
    WriteFileDurably(json_path, std::vector<std::string_view>{json}, options_.write, timing);
  } catch (...) {
    ::unlink(image_path.c_str());  // not committed: leave no half photo behind
    throw;
  }
  return image_path;
}

std::string SessionStore::StoreBracketFrame(const std::string& id, int number, int index,
                                            const std::vector<std::string_view>& pieces, uint64_t* bytes,
                                            std::string* sha256, StoreTiming* timing) {
  uint64_t size = 0;
  for (std::string_view p : pieces) size += p.size();
  const uint64_t free_bytes = FreeBytes();
  if (free_bytes < options_.min_free_bytes + size + 4096) {
    std::ostringstream ss;
    ss << "disk full: " << options_.data_dir << " has " << free_bytes / (1 << 20) << " MiB free, "
       << "and the daemon keeps at least " << options_.min_free_bytes / (1 << 20)
       << " MiB (min_free_mb) free; the bracket of photo " << number << " was not stored";
    throw StorageFullError(ss.str());
  }
  const std::string dir = SessionDir(id) + "/brackets";
  std::error_code ec;
  if (!fs::exists(dir)) {
    fs::create_directories(dir, ec);
    if (ec) throw StorageError(dir + ": cannot create: " + ec.message());
    SyncDirectory(SessionDir(id));
  }
  const std::string name = "brackets/" + PhotoBase(number) + "-" + std::to_string(index) + ".tif";
  const auto h0 = std::chrono::steady_clock::now();
  *sha256 = Sha256Hex(pieces);
  if (timing) timing->sha256_ms += std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - h0).count();
  *bytes = size;
  WriteFileDurably(SessionDir(id) + "/" + name, pieces, options_.write, timing);
  return name;
}

void SessionStore::RewritePhotoRecord(const std::string& id, const proto::PhotoRecord& record) {
  const std::string json_path = PhotosDir(id) + "/" + PhotoBase(record.number) + ".json";
  if (!fs::exists(json_path)) throw StorageError(json_path + ": no such photo record");
  WriteFileDurably(json_path, proto::PhotoRecordToJson(record).dump(2) + "\n", options_.write);
}

std::vector<SessionStore::StoredPhoto> SessionStore::ReadPhotos(const std::string& id,
                                                                std::vector<std::string>* problems) const {
  const fs::path dir = PhotosDir(id);
  std::vector<StoredPhoto> out;
  if (!fs::exists(dir)) return out;
  std::vector<fs::path> entries;
  for (const auto& e : fs::directory_iterator(dir)) entries.push_back(e.path());
  std::sort(entries.begin(), entries.end());
  bool cleaned = false;
  for (const auto& p : entries) {
    const std::string name = p.filename().string();
    if (p.extension() == ".tmp") {  // an interrupted write: never acknowledged
      fs::remove(p);
      cleaned = true;
      continue;
    }
    if (p.extension() == ".json") continue;
    fs::path json = p;
    json.replace_extension(".json");
    if (!fs::exists(json)) {  // image stored, record not: the photo was never acknowledged
      fs::remove(p);
      cleaned = true;
      continue;
    }
    try {
      StoredPhoto sp;
      sp.record = proto::PhotoRecordFromJson(proto::ParseJson(ReadFileBytes(json.string()), json.string()), json.string());
      GLINT_CHECK_INPUT(sp.record.file == name, json.string() << ": file is \"" << sp.record.file << "\", expected \""
                                                              << name << "\"");
      sp.image_path = p.string();
      out.push_back(std::move(sp));
    } catch (const std::exception& e) {
      if (problems) problems->push_back(e.what());
    }
  }
  for (const auto& p : entries) {  // records whose image is missing
    if (p.extension() != ".json") continue;
    bool found = false;
    for (const auto& sp : out) found |= fs::path(sp.image_path).stem() == p.stem();
    if (!found && problems) {
      bool has_image = false;
      for (const auto& q : entries) has_image |= q != p && q.stem() == p.stem() && q.extension() != ".tmp";
      if (!has_image) problems->push_back(p.string() + ": record without its image; skipped");
    }
  }
  if (cleaned) SyncDirectory(dir.string());
  std::sort(out.begin(), out.end(), [](const StoredPhoto& a, const StoredPhoto& b) {
    return a.record.number < b.record.number;
  });
  return out;
}

bool SessionStore::RemovePhoto(const std::string& id, int number) {
  const std::string base = PhotoBase(number);
  const fs::path dir = PhotosDir(id);
  const fs::path removed = SessionDir(id) + "/removed";
  const fs::path json = dir / (base + ".json");
  if (!fs::exists(json)) return false;
  std::error_code ec;
  fs::create_directories(removed, ec);
  // The record first: once it has gone the photo no longer exists for a restart.
  if (::rename(json.c_str(), (removed / json.filename()).c_str()) != 0) ThrowErrno(errno, "move " + json.string());
  for (const auto& e : fs::directory_iterator(dir)) {
    if (e.path().stem() == base && e.path().extension() != ".tmp")
      if (::rename(e.path().c_str(), (removed / e.path().filename()).c_str()) != 0)
        ThrowErrno(errno, "move " + e.path().string());
  }
  SyncDirectory(dir.string());
  MoveBracketFrames(SessionDir(id) + "/brackets", removed / "brackets", base);
  SyncDirectory(removed.string());
  return true;
}

// A removed photo's bracket frames (brackets/NNNN-K.tif) go with it into removed/brackets/, so
// brackets/ holds only the frames of photos that exist.
void SessionStore::MoveBracketFrames(const fs::path& from, const fs::path& to, const std::string& base) {
  if (!fs::exists(from)) return;
  const std::string prefix = base + "-";
  bool moved = false;
  for (const auto& e : fs::directory_iterator(from)) {
    const std::string name = e.path().filename().string();
    if (name.compare(0, prefix.size(), prefix) != 0 || e.path().extension() == ".tmp") continue;
    if (!moved) {
      std::error_code ec;
      fs::create_directories(to, ec);
      if (ec) throw StorageError(to.string() + ": cannot create: " + ec.message());
      moved = true;
    }
    if (::rename(e.path().c_str(), (to / name).c_str()) != 0) ThrowErrno(errno, "move " + e.path().string());
  }
  if (!moved) return;
  SyncDirectory(from.string());
  SyncDirectory(to.string());
}

void SessionStore::DeleteSession(const std::string& id) {
  const std::string from = SessionDir(id);
  std::string stamp = UtcNow();
  std::replace(stamp.begin(), stamp.end(), ':', '-');
  fs::path to = fs::path(options_.data_dir) / "trash" / (id + "." + stamp);
  for (int k = 1; fs::exists(to); ++k) to = fs::path(options_.data_dir) / "trash" / (id + "." + stamp + "." + std::to_string(k));
  if (::rename(from.c_str(), to.c_str()) != 0) ThrowErrno(errno, "move " + from + " to " + to.string());
  SyncDirectory((fs::path(options_.data_dir) / "sessions").string());
  SyncDirectory((fs::path(options_.data_dir) / "trash").string());
}

}  // namespace glint::glintd
