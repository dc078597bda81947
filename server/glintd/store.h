#pragma once
// glintd's data directory: plain files a person can read and copy.
//
//   DATA/sessions/<id>/session.json        the session record (proto::SessionRecord)
//   DATA/sessions/<id>/camera.json         camera model and pose (docs/model-and-fit.md, "Inputs and outputs")
//   DATA/sessions/<id>/mesh.ply|mesh.obj   the mesh, as uploaded (or the demo scene's)
//   DATA/sessions/<id>/scene.json          demo sessions: the scene the simulated camera renders
//   DATA/sessions/<id>/sphere.json         the chrome sphere (proto::SphereRecord), once set
//   DATA/sessions/<id>/alignment.json      the last adopted alignment (Session::AdoptCamera)
//   DATA/sessions/<id>/camera.before-align-K.json   the camera each adoption replaced
//   DATA/sessions/<id>/photos/0007.png     a photo, lossless (the uploaded bytes, or the camera's
//                                          frame as 8/16-bit PNG)
//   DATA/sessions/<id>/photos/0007.json    its record (proto::PhotoRecord); written last, so a
//                                          photo exists exactly when its .json does
//   DATA/sessions/<id>/brackets/0007-1.tif  the frames of photo 7's exposure bracket (its record lists
//                                          them); written before the photo's record
//   DATA/sessions/<id>/removed/            photos marked bad: moved here, never deleted (their
//                                          bracket frames into removed/brackets/)
//   DATA/trash/<id>.<utc>/                 deleted sessions: moved here, never deleted
//   DATA/tmp/                              scratch (exports being written); emptied at start
//
// Every file is written durably before it counts: a temporary file in the same
// folder, write, fsync, rename over the name, fsync the folder. A crash leaves either
// the old state or the new one, plus at most a stray *.tmp that the next open removes.
#include <cstdint>
#include <filesystem>
#include <functional>
#include <optional>
#include <stdexcept>
#include <string>
#include <string_view>
#include <sys/types.h>
#include <vector>

#include "core/camera/camera.h"
#include "proto/api_json.h"

namespace glint::glintd {

// The disk is full (ENOSPC, EDQUOT, or less free than StoreOptions::min_free_bytes):
// the daemon answers 507 and keeps everything already stored.
class StorageFullError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};
// Any other failure to store (EIO, permissions): answered 500 with the message.
class StorageError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

// The write(2) seam: tests inject ENOSPC here. Same contract as write(2).
using WriteFn = std::function<ssize_t(int fd, const void* data, size_t size)>;

struct StoreOptions {
  std::string data_dir;                       // required; created when missing
  uint64_t min_free_bytes = 64ull << 20;      // refuse a new photo when less than this would stay free
  WriteFn write;                              // empty: ::write
  void Check() const;                         // InputError naming the bad field
};

// Where a durable store's time went, in milliseconds (added to, over several files).
struct StoreTiming {
  double sha256_ms = 0;  // the digest of the bytes (OpenSSL's SHA-256)
  double write_ms = 0;   // write(2) of the bytes into the page cache
  double fsync_ms = 0;   // fsync of the files and their folder (the disk's part)
};

// Writes `bytes` to `path` durably (see above). StorageFullError / StorageError.
void WriteFileDurably(const std::string& path, const std::string& bytes, const WriteFn& write = {});
// The same for a file given as pieces written one after the other (a header and a
// frame's pixels, without joining them first). `timing` (optional) is added to.
void WriteFileDurably(const std::string& path, const std::vector<std::string_view>& pieces, const WriteFn& write,
                      StoreTiming* timing = nullptr);
// fsync of a folder (after a rename or a new entry in it).
void SyncDirectory(const std::string& dir);
std::string ReadFileBytes(const std::string& path);  // StorageError when it cannot be read
std::string Sha256Hex(const std::string& bytes);
std::string Sha256Hex(const std::vector<std::string_view>& pieces);  // of the pieces one after the other
std::string UtcNow();                                  // ISO 8601, seconds

class SessionStore {
 public:
  explicit SessionStore(StoreOptions options);

  const StoreOptions& Options() const { return options_; }
  // Ids of the stored sessions (folders holding a session.json), sorted.
  std::vector<std::string> ListSessions() const;
  bool Exists(const std::string& id) const;
  // The folder of a session; the id must be valid (asserted: callers validate first).
  std::string SessionDir(const std::string& id) const;

  // Creates the session's folders (removing what an interrupted creation left: a
  // folder without session.json). CodedInputError "session_exists" when the id is
  // taken. The session exists once WriteSessionRecord has committed its record, so
  // write camera, mesh and scene files first.
  void BeginSession(const std::string& id);
  void WriteSessionRecord(const proto::SessionRecord& record);
  proto::SessionRecord ReadSessionRecord(const std::string& id) const;
  void WriteCamera(const std::string& id, const Camera& camera);
  std::optional<Camera> ReadCamera(const std::string& id) const;
  // Stores a session file (mesh.ply, scene.json, ...) durably; returns its path.
  std::string WriteSessionFile(const std::string& id, const std::string& name, std::string_view bytes);
  void RemoveSessionFile(const std::string& id, const std::string& name);

  // The next unused photo number (over photos/ and removed/).
  int NextPhotoNumber(const std::string& id) const;
  // Where photo `number` of a session is (or will be) stored, with this extension.
  std::string PhotoPath(const std::string& id, int number, const std::string& ext) const;
  // Stores the image (ext "png", "tif", "jpg") and then its record; fills file, bytes
  // and sha256 of *record. Returns the image's path. StorageFullError when the disk
  // has less than min_free_bytes left (checked first) or fills up while writing:
  // then nothing of this photo remains.
  std::string StorePhoto(const std::string& id, const std::string& image_bytes, const std::string& ext,
                         proto::PhotoRecord* record);
  // The same with the image as pieces (FileParts::Pieces); `timing` (optional) is added to.
  // `known_sha256`: the pieces' SHA-256 (hex) when the caller has it already; empty: computed here.
  std::string StorePhoto(const std::string& id, const std::vector<std::string_view>& image_pieces,
                         const std::string& ext, proto::PhotoRecord* record, StoreTiming* timing = nullptr,
                         std::string_view known_sha256 = {});
  // Stores frame `index` of photo `number`'s exposure bracket durably (before the photo's
  // record): brackets/NNNN-K.tif. Returns that name (relative to the session folder) and
  // fills *bytes and *sha256. StorageFullError / StorageError as StorePhoto.
  std::string StoreBracketFrame(const std::string& id, int number, int index,
                                const std::vector<std::string_view>& pieces, uint64_t* bytes, std::string* sha256,
                                StoreTiming* timing = nullptr);
  // Rewrites a committed photo's record (the light given after detection failed),
  // durably; the image is untouched. StorageError when the photo is absent.
  void RewritePhotoRecord(const std::string& id, const proto::PhotoRecord& record);
  // Committed photos in number order, each with the path of its image. Removes stray
  // temporaries and images without a record (an interrupted store: never acknowledged);
  // a record that cannot be read is reported in *problems and skipped, never deleted.
  struct StoredPhoto {
    proto::PhotoRecord record;
    std::string image_path;
  };
  std::vector<StoredPhoto> ReadPhotos(const std::string& id, std::vector<std::string>* problems = nullptr) const;
  // Moves a photo's image and record into removed/ (record first). false when absent.
  bool RemovePhoto(const std::string& id, int number);
  // Moves the session folder into DATA/trash/.
  void DeleteSession(const std::string& id);

  uint64_t FreeBytes() const;
  // A scratch path in DATA/tmp/ (emptied when the store opens) for files built
  // before they are copied into place (exports, the demo mesh).
  std::string TmpPath(const std::string& name) const;  // free to unprivileged users on the data folder's disk

 private:
  std::string PhotosDir(const std::string& id) const;
  static void MoveBracketFrames(const std::filesystem::path& from, const std::filesystem::path& to,
                                const std::string& base);
  StoreOptions options_;
};

}  // namespace glint::glintd
