#pragma once
// One capture session in the daemon: its stored files (SessionStore), its live fit
// (core/live LiveFit: one worker thread, immutable snapshots), its photo list and its
// event log. Photos are acknowledged once durably stored; the fit follows.
#include <atomic>
#include <condition_variable>
#include <functional>
#include <future>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <string_view>
#include <thread>
#include <vector>

#include <opencv2/core.hpp>

#include "core/calib/light_calibration.h"
#include "core/live/live_fit.h"
#include "core/photo/photo.h"
#include "core/util/enum_names.h"
#include "proto/api_json.h"
#include "proto/glintd_json.h"
#include "server/glintd/body_cache.h"
#include "server/glintd/counting_mutex.h"
#include "server/glintd/events.h"
#include "server/glintd/metrics.h"
#include "server/glintd/photo_file.h"
#include "server/glintd/shared_bytes.h"
#include "server/glintd/store.h"

namespace glint::glintd {

struct AlignJob;  // server/glintd/align_service.h

struct SessionConfig {
  LiveFitOptions live;          // the fit, the planner and the background convergence
  PhotoOptions photo;           // decoding of stored photos
  Backend backend = Backend::kCpu;  // made on the fit's worker thread
};

enum class SessionState {
  kAwaitingCamera,  // upload session without a camera (cannot happen through the API today)
  kAwaitingMesh,    // upload session whose mesh has not been uploaded yet
  kReplaying,       // reopened: stored photos are being fed into the fit
  kReady,
};
inline constexpr EnumName<SessionState> kSessionStateNames[] = {{SessionState::kAwaitingCamera, "awaiting_camera"},
                                                                {SessionState::kAwaitingMesh, "awaiting_mesh"},
                                                                {SessionState::kReplaying, "replaying"},
                                                                {SessionState::kReady, "ready"}};
inline const char* SessionStateName(SessionState s) { return NameOf(kSessionStateNames, s); }

// A photo ready to be stored: the exact bytes to keep and the decoded image.
struct IncomingPhoto {
  std::string bytes;            // the file as it will be stored (lossless); empty with `encode`
                                // or `shared_bytes`
  SharedBytes shared_bytes;     // or the file as the request's body (which `image` may share)
  std::string ext;              // "png", "tif" or "jpg"; unused with `encode`
  std::optional<PhotoFileFormat> encode;  // set (camera frames): `image` is stored in this format,
                                // encoded while the fit already samples it
  cv::Mat image;                // decoded (as cv::imdecode returns it)
  proto::LightRequest light;    // light_dir_rti unset: detected from the session's chrome sphere
  std::optional<LightSpec> lamp_light;  // with light.lamp: the lamp's light (Session::LampLight)
  proto::PhotoSource source = proto::PhotoSource::kUpload;
  std::optional<proto::FrameInfo> frame;
  int bit_depth = 0;            // of the file (8, 16, 32)
  // A capture with hdr on: what it did (the record's "bracket"), and, when it merged a
  // bracket, the frames themselves (in the order of bracket->frames), each stored in
  // brackets/ before the photo's record, so the answer waits for all of them.
  std::optional<proto::BracketRecord> bracket;
  std::vector<cv::Mat> bracket_frames;
  std::string sha256;           // of the file when already computed (while the decode ran); empty: the store's
  // Called once the photo is in the fit's queue (or known not to enter the fit), before
  // it is stored: an upload's hold on the fit's background rounds ends there.
  std::function<void()> on_queued;

  // The file to store: `bytes` or `shared_bytes` (empty with `encode`).
  std::string_view File() const { return shared_bytes.empty() ? std::string_view(bytes) : shared_bytes.View(); }
};

// Where AddPhoto's time went, in milliseconds (for the capture's answer and benchmarks).
struct AddPhotoTiming {
  double prepare_ms = 0;  // the frame as the fit's photo (linearised, flagged) and its light
  double store_ms = 0;    // encode and durable write (the fit runs meanwhile, unblocked)
  double encode_ms = 0;   // of store_ms: the frame encoded as its file (camera and raw frames)
  double sha256_ms = 0;   // of store_ms: the file's SHA-256
  double write_ms = 0;    // of store_ms: write(2) of the file and its record
  double fsync_ms = 0;    // of store_ms: fsync of both and of their folder
};

class Session {
 public:
  // Reads a stored session: every stored photo is listed (Photos, FindPhoto) at once;
  // when it has a mesh and a camera, starts its fit and replays the photos into it on
  // a background thread (state kReplaying; ToJson's "replay" says how far).
  Session(SessionStore* store, std::string id, SessionConfig config, Metrics* metrics);
  ~Session();  // stops the replay and the fit
  Session(const Session&) = delete;
  Session& operator=(const Session&) = delete;

  const std::string& Id() const { return id_; }
  proto::SessionRecord Record() const;
  // Replaces the session's exposure bracketing (its record's "hdr", stored durably first);
  // it applies to the captures that start after it. The photos already taken keep their
  // brackets (or none), each with its own exposures and scale, so the fit is unchanged.
  void SetHdr(const HdrOptions& hdr);
  SessionState State() const;
  std::optional<Camera> GetCamera() const;
  // The mesh the fit runs on (nullptr before one is stored). Immutable once set.
  std::shared_ptr<const Mesh> GetMesh() const;
  const SessionConfig& Config() const { return config_; }
  // Where the fit reads each vertex and whether it is seen (core/fit's VertexGeometry for
  // the session's mesh and camera, computed once per camera), for the clipping a capture
  // with hdr measures; nullptr before the session has both.
  struct SamplePixels {
    std::vector<Eigen::Vector2d> pixel;
    std::vector<uint8_t> visible;
  };
  std::shared_ptr<const SamplePixels> FitSamplePixels() const;

  // Before any photo: replace the camera / the mesh (CodedInputError "session_has_photos"
  // afterwards). The mesh is stored first, then read back (InputError for a bad mesh:
  // the file is removed again and nothing changes).
  void SetCamera(const Camera& camera);
  MeshReport SetMesh(std::string_view bytes, const std::string& ext);

  // The session's fixed dome: stored durably in its record (session.json), replacing a
  // previous one, before any photo (CodedInputError "session_has_photos" afterwards);
  // the planner's candidates become its lamps (the fit restarts, empty).
  void SetDome(const proto::SessionDome& dome);
  std::optional<proto::SessionDome> GetDome() const;
  // Lamp `number` (1-based) of the dome as a photo's light, placed with the session's
  // camera. CodedInputError "no_dome" without a dome, "invalid_lamp" for a number it
  // does not have, "session_not_ready" without a camera.
  LightSpec LampLight(int number) const;

  // Validates the photo against the camera (CodedInputError "image_size_mismatch",
  // "session_not_ready"), queues it into the fit, stores it durably (StorageFullError /
  // StorageError) and returns its record. `fit` (optional) receives the future of its
  // fit index. The photo enters the fit from memory first; the encode and the durable
  // write then run on the calling thread without the session's lock, so the fit, its
  // snapshot (suggestions, events) and every other request go on meanwhile. It returns
  // only once durable; the photo is listed (Photos, photo_stored) from then on, and
  // leaves the fit again when it cannot be stored.
  proto::PhotoRecord AddPhoto(const IncomingPhoto& photo, std::shared_future<int>* fit = nullptr,
                              AddPhotoTiming* timing = nullptr);
  // A photo without a light direction gets it from the session's chrome sphere
  // (CodedInputError "no_sphere" when none is set). When the highlight gives no usable
  // direction the photo is still stored, flagged (record.light_flag) and kept out of
  // the fit until OverrideLight gives its direction.

  // The chrome sphere: found in `image` (as imdecode returns it), optionally inside
  // `region` (CodedInputError "sphere_not_found" with the reason when none passes
  // validation), or a manual circle (CodedInputError "circle_outside_image").
  // Stored durably as sphere.json, replacing a previous one; photos already stored
  // keep their directions.
  proto::SphereRecord DetectSphere(const cv::Mat& image, const std::optional<cv::Rect>& region,
                                   const std::string& detected_from);
  proto::SphereRecord SetManualSphere(const ImageCircle& circle);
  std::optional<proto::SphereRecord> Sphere() const;
  // The user's direction for a photo (flagged, or detected wrongly): the record is
  // rewritten durably (light_origin "override", flag cleared) and the photo enters
  // the fit (replacing its previous direction there). nullopt when there is no such photo.
  std::optional<proto::PhotoRecord> OverrideLight(int number, const Eigen::Vector3d& light_dir_rti,
                                                  std::shared_future<int>* fit = nullptr);
  // Moves a photo into removed/ and refits without it. false when there is no such photo.
  bool RemovePhoto(int number, std::shared_future<void>* fit = nullptr);

  // Adopts an aligned camera (issue 9) as the session's camera, durably: the previous
  // camera is kept as camera.before-align-K.json, camera.json is replaced, `provenance`
  // (which alignment, its figures) is written to alignment.json; then every stored photo
  // is refitted with the new camera in the background (state kReplaying, as after a
  // restart, which reads the new camera.json). CodedInputError "session_not_ready"
  // without a mesh or while photos are being replayed, "camera_mismatch" for a camera
  // of another size. Returns the adoption record.
  proto::Json AdoptCamera(const Camera& camera, const proto::AdoptionProvenance& provenance);
  // The last adoption record (alignment.json), null when none.
  proto::Json Adoption() const;

  // The session's latest alignment job (server/glintd/align_service.h); not stored.
  void SetAlignment(std::shared_ptr<AlignJob> job);
  std::shared_ptr<AlignJob> Alignment() const;
  int NextAlignmentId();

  std::vector<SessionStore::StoredPhoto> Photos() const;
  // The committed photos' records, in number order, shared with every reader until the
  // session changes (never waits for a photo being prepared).
  std::shared_ptr<const std::vector<proto::PhotoRecord>> PhotoRecords() const;
  std::optional<SessionStore::StoredPhoto> FindPhoto(int number) const;

  // The latest fit snapshot; nullptr while the session has no fit (no mesh or camera).
  std::shared_ptr<const FitSnapshot> Snapshot() const;
  // Waits until every photo queued so far is in a published snapshot (and the
  // replay finished). false on timeout.
  bool WaitForFit(std::chrono::milliseconds timeout) const;
  int FitQueueDepth() const;
  std::string FitBackendName() const;
  // Holds the fit's background rounds (LiveFit::HoldRounds) while it lives, for a photo
  // on its way; nullptr while the session has no fit.
  std::shared_ptr<void> HoldFitRounds();
  std::vector<std::string> ReplayProblems() const;
  // Stored photos not yet fed back into the fit after a restart (0 once the replay is done).
  int ReplayPending() const { return replay_total_ - replay_done_; }

  EventLog& Events() { return events_; }
  // The read routes' bodies built from the latest snapshot, one per kind and snapshot.
  SnapshotBodyCache& Bodies() const { return bodies_; }
  // The session object of the API: record, state, mesh and camera summary, counts,
  // the fit's progress and error, and the coverage summary. Read from a copy of the
  // session's state (CurrentView) and the fit's latest snapshot: it does not wait for a
  // photo being prepared or stored, nor for the fit.
  proto::Json ToJson() const;
  // ToJson as GET .../sessions/{id} answers it (pretty-printed), serialised once per
  // change of the session or of its fit and shared by the reads in between.
  SnapshotBodyCache::Body AnswerBody() const;
  // Stops the replay, closes the event log (streams end).
  void Close();

 private:
  void StartFitLocked();  // mu_ held; mesh_ and camera_ set
  // Feeds stored photos, listed in photos_ already, into the fit in number order: one
  // removed meanwhile is skipped, one whose light was overridden meanwhile (and so
  // fitted) too.
  void Replay(std::vector<SessionStore::StoredPhoto> photos);
  void OnSnapshot(const std::shared_ptr<const FitSnapshot>& snap);
  void PrepareSnapshot(const std::shared_ptr<const FitSnapshot>& snap);  // before it is published
  // Takes the fit away (fit_mu_) and stops it; mu_ held, or the session closing.
  void StopFit();

  // What the read routes need of the state mu_ guards, copied under it and tagged with
  // mu_'s count of changes then: current while that count has not moved (CountingMutex).
  struct View {
    uint64_t changes = 0;
    proto::SessionRecord record;
    std::optional<Camera> camera;
    std::shared_ptr<const Mesh> mesh;
    std::optional<proto::SphereRecord> sphere;
    proto::Json adoption;
    std::vector<std::string> replay_problems;
    int next_photo_number = 0;
    int num_flagged = 0;
    std::shared_ptr<const std::vector<proto::PhotoRecord>> photos;
  };
  // The current view: the cached one while mu_ has not changed since it was copied
  // (then it does not take mu_), else a new copy.
  std::shared_ptr<const View> CurrentView() const;
  // The fit's part of the session answer, read without mu_ (fit_mu_).
  struct FitReading {
    std::shared_ptr<const FitSnapshot> snapshot;  // nullptr: no fit
    int queue_depth = 0;
    std::string backend;
    LiveFitStats rounds;  // background rounds finished and interrupted
  };
  FitReading ReadFit() const;
  static proto::SessionAnswer AnswerOf(const View& v, const FitReading& fit, int replay_done, int replay_total);
  void StoreSphereLocked(const proto::SphereRecord& rec);
  void DetectLightLocked(const Photo& photo, const std::string& name, proto::PhotoRecord* rec) const;
  Photo DecodeForFit(const cv::Mat& image, int bit_depth, const std::string& what) const;
  static LightSpec FitLight(const proto::PhotoRecord& rec, const std::string& image_path);
  // AddPhoto's three steps. Begin (takes mu_): checks, reserves the number, prepares
  // the photo and queues it into the fit. Store (no lock): encode and durable write.
  // Commit or Abandon (take mu_): list it, or take it out of the fit again.
  struct PendingPhoto {
    proto::PhotoRecord record;
    std::string ext, image_path;
    std::shared_future<int> fit;  // valid when it entered the fit
  };
  PendingPhoto BeginPhoto(const IncomingPhoto& in, AddPhotoTiming* timing);
  void StorePendingPhoto(const IncomingPhoto& in, PendingPhoto* p, AddPhotoTiming* timing);
  void CommitPhoto(const PendingPhoto& p, std::shared_future<int>* fit);
  void AbandonPhoto(const PendingPhoto& p);
  void EndStoreLocked();  // one store less in flight

  SessionStore* store_;
  std::string id_;
  SessionConfig config_;
  LightCalibrationOptions calib_;  // defaults: perspective view rays from the session camera
  Metrics* metrics_;
  EventLog events_{1000, EventLog::IdFromWallClock()};
  mutable SnapshotBodyCache bodies_;

  // The cached view and session answer (AnswerBody), with what the answer was built from.
  struct AnswerKey {
    std::shared_ptr<const View> view;
    FitReading fit;
    int replay_done = 0, replay_total = 0;
  };
  mutable std::mutex view_mu_;  // guards view_, answer_key_, answer_body_ (taken without mu_, or inside it)
  mutable std::shared_ptr<const View> view_;
  mutable AnswerKey answer_key_;
  mutable SnapshotBodyCache::Body answer_body_;

  mutable CountingMutex mu_;  // every counted unlock invalidates view_
  proto::SessionRecord record_;
  std::optional<Camera> camera_;
  std::shared_ptr<const Mesh> mesh_;
  std::optional<proto::SphereRecord> sphere_;
  std::vector<SessionStore::StoredPhoto> photos_;  // committed, in number order
  std::vector<int> fit_order_;                     // photo numbers in the fit's index order
  std::vector<std::shared_future<int>> pending_adds_;
  std::vector<std::shared_future<void>> pending_removes_;
  std::vector<std::string> replay_problems_;
  proto::Json adoption_;                           // alignment.json, null when none
  std::shared_ptr<AlignJob> alignment_;            // the latest alignment
  mutable std::mutex sample_pixels_mu_;            // guards sample_pixels_ (and its key)
  mutable std::shared_ptr<const SamplePixels> sample_pixels_;
  mutable std::optional<Camera> sample_pixels_camera_;  // the camera sample_pixels_ was computed for
  int next_alignment_id_ = 1;
  int next_number_ = 0;
  int stores_in_flight_ = 0;            // photos between BeginPhoto and Commit/Abandon
  std::condition_variable_any stores_cv_;  // with mu_: stores_in_flight_ went down
  std::atomic<int> replay_total_{0}, replay_done_{0};
  std::atomic<bool> stop_{false};
  std::array<double, 4> last_coverage_{-1, -1, -1, -1};
  uint64_t last_fit_photos_event_ = 0;

  // Declared after what its listener touches. Changed with mu_ and fit_mu_ both held:
  // read under either (fit_mu_: the read routes, without waiting for mu_).
  mutable std::mutex fit_mu_;
  std::unique_ptr<LiveFit> fit_;
  std::thread replay_thread_;
};

}  // namespace glint::glintd
