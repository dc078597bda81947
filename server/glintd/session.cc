#include "server/glintd/session.h"

#include <algorithm>
#include <chrono>
#include <filesystem>
#include <iostream>
#include <opencv2/imgcodecs.hpp>
#include <sstream>

#include "core/fit/sampler.h"
#include "core/gpu/gl_backend.h"
#include "server/glintd/align_service.h"
#include "core/mesh/mesh_io.h"
#include "core/util/error.h"
#include "proto/camera_json.h"
#include "proto/glintd_json.h"

namespace glint::glintd {

namespace fs = std::filesystem;
using proto::LightOrigin;

namespace {

// The fit's progress in a snapshot (the session answer adds the queue and the backend).
proto::FitProgress FitProgressOf(const FitSnapshot& s) {
  proto::FitProgress f;
  f.version = s.version;
  f.stage = SnapshotStageName(s.stage);
  f.num_photos = s.num_photos;
  f.rms_residual = s.rms_residual;
  f.last_photo_ms = s.last_photo_ms;
  f.plan_version = s.plan_version;
  f.queued_ms = s.last_photo_timing.queued;
  f.sample_ms = s.last_photo_timing.sample;
  f.refine_ms = s.last_photo_timing.refine;
  f.coverage_ms = s.last_photo_timing.coverage;
  f.plan_ms = s.last_photo_timing.plan;
  return f;
}

// A stored photo as cv::imread(IMREAD_UNCHANGED) reads it (glintd's own TIFFs without
// libtiff); empty when it cannot be decoded. StorageError when it cannot be read.
cv::Mat ReadStoredPhoto(const std::string& path) {
  const std::string bytes = ReadFileBytes(path);
  try {
    return DecodePhotoFile(bytes);
  } catch (const cv::Exception&) {
    return cv::Mat();
  }
}

}  // namespace

Session::Session(SessionStore* store, std::string id, SessionConfig config, Metrics* metrics)
    : store_(store), id_(std::move(id)), config_(std::move(config)), metrics_(metrics) {
  config_.live.Check();
  // The float backends' sample store spills past its RAM budget into the session
  // folder (an unlinked file: its space returns when the session closes).
  if (config_.live.fitter.store.spill_dir.empty()) config_.live.fitter.store.spill_dir = store_->SessionDir(id_);
  record_ = store_->ReadSessionRecord(id_);
  camera_ = store_->ReadCamera(id_);
  next_number_ = store_->NextPhotoNumber(id_);
  if (!record_.mesh_file.empty()) {
    MeshReport report;
    mesh_ = std::make_shared<const Mesh>(ReadMesh(store_->SessionDir(id_) + "/" + record_.mesh_file, &report));
  }
  calib_.Check();
  const std::string sphere_path = store_->SessionDir(id_) + "/sphere.json";
  if (fs::exists(sphere_path))
    sphere_ = proto::SphereRecordFromJson(proto::ParseJson(ReadFileBytes(sphere_path), sphere_path), sphere_path);
  const std::string adoption_path = store_->SessionDir(id_) + "/alignment.json";
  if (fs::exists(adoption_path)) adoption_ = proto::ParseJson(ReadFileBytes(adoption_path), adoption_path);
  std::vector<SessionStore::StoredPhoto> stored = store_->ReadPhotos(id_, &replay_problems_);
  std::sort(stored.begin(), stored.end(), [](const auto& a, const auto& b) { return a.record.number < b.record.number; });
  std::lock_guard<CountingMutex> lock(mu_);
  // Every stored photo is listed (record and bytes readable) from the start; the fit
  // takes them in the background.
  photos_ = stored;
  if (mesh_ && camera_) {
    StartFitLocked();
    replay_total_ = static_cast<int>(stored.size());
    replay_thread_ = std::thread([this, stored] { Replay(stored); });
  }
}

Session::~Session() {
  Close();
  if (replay_thread_.joinable()) replay_thread_.join();
  StopFit();
}

void Session::Close() {
  stop_ = true;
  events_.Close();
}

void Session::StartFitLocked() {
  LiveFit::BackendFactory factory;
  if (config_.backend != Backend::kCpu)
    factory = [b = config_.backend] {
      std::string note;
      return gpu::CreateBackend(b, &note);
    };
  StopFit();
  LiveFitOptions live = config_.live;
  if (record_.dome) {
    // A fixed dome: the planner suggests its lamps only (in lamp order, so a
    // suggestion's index is its lamp), each as its direction from the dome's origin;
    // near lamps are weighed per vertex (their direction from each vertex and falloff).
    live.planner.limits.reachable.clear();
    live.planner.limits.reachable_lamps.clear();
    for (const DomeLamp& l : record_.dome->dome.lamps) live.planner.limits.reachable.push_back(l.dir_rti);
    if (record_.dome->HasNearLamps() && camera_)
      for (int k = 1; k <= record_.dome->dome.NumLamps(); ++k) {
        const LightSpec lamp = record_.dome->Lamp(k, *camera_);
        if (lamp.IsNear())
          live.planner.limits.reachable_lamps.push_back({*lamp.position_world, lamp.reference_distance});
      }
    if (live.planner.limits.reachable_lamps.size() != live.planner.limits.reachable.size())
      live.planner.limits.reachable_lamps.clear();  // (a dome mixing kinds: all weighed as distant)
  }
  auto fit = std::make_unique<LiveFit>(*mesh_, *camera_, live, factory);
  fit->SetListener([this](const std::shared_ptr<const FitSnapshot>& s) { OnSnapshot(s); });
  fit->SetPreparer([this](const std::shared_ptr<const FitSnapshot>& s) { PrepareSnapshot(s); });
  std::lock_guard<std::mutex> lock(fit_mu_);
  fit_ = std::move(fit);
}

void Session::StopFit() {
  std::unique_ptr<LiveFit> old;
  {
    std::lock_guard<std::mutex> lock(fit_mu_);
    old = std::move(fit_);
  }
  old.reset();     // joins its worker: its listener has returned
  bodies_.Clear();  // built from its snapshots (a new fit counts its versions anew)
}

Photo Session::DecodeForFit(const cv::Mat& image, int bit_depth, const std::string& what) const {
  // Read where the fit samples it: the frame is not converted whole (see core/photo).
  return PhotoReadingFrame(image, config_.photo, what);
}

void Session::Replay(std::vector<SessionStore::StoredPhoto> photos) {
  auto listed = [&](int number) {  // mu_ held
    return std::any_of(photos_.begin(), photos_.end(), [&](const auto& p) { return p.record.number == number; });
  };
  for (auto& sp : photos) {
    if (stop_) return;
    const std::string what = sp.image_path;
    if (!sp.record.Fittable()) {  // flagged: listed, not fitted, until the user gives its direction
      ++replay_done_;
      continue;
    }
    {
      std::lock_guard<CountingMutex> lock(mu_);
      if (!listed(sp.record.number)) {  // removed meanwhile
        ++replay_done_;
        continue;
      }
    }
    try {
      cv::Mat image = ReadStoredPhoto(sp.image_path);
      GLINT_CHECK_INPUT(!image.empty(), what << ": cannot be decoded");
      GLINT_CHECK_INPUT(image.cols == camera_->width && image.rows == camera_->height,
                        what << ": " << image.cols << "x" << image.rows << " but the camera is " << camera_->width
                             << "x" << camera_->height);
      Photo photo = DecodeForFit(image, sp.record.bit_depth, what);
      std::shared_future<int> f;
      {
        std::lock_guard<CountingMutex> lock(mu_);
        // The photo may have gone (removed), or its record changed (a light override,
        // which also fits it) since the copy.
        auto cur = std::find_if(photos_.begin(), photos_.end(),
                                [&](const auto& p) { return p.record.number == sp.record.number; });
        if (cur == photos_.end() || !cur->record.Fittable() ||
            std::find(fit_order_.begin(), fit_order_.end(), sp.record.number) != fit_order_.end()) {
          ++replay_done_;
          continue;
        }
        f = fit_->AddPhoto(std::move(photo), FitLight(cur->record, sp.image_path)).share();
        fit_order_.push_back(sp.record.number);
        pending_adds_.push_back(f);
      }
      // One photo at a time: decoded photos are large, the fit takes them in order anyway.
      f.wait();
      try {
        f.get();
        ++metrics_->photos_replayed;
      } catch (const std::exception& e) {
        std::lock_guard<CountingMutex> lock(mu_);
        replay_problems_.push_back(what + ": the fit refused it: " + e.what());
        fit_order_.erase(std::find(fit_order_.begin(), fit_order_.end(), sp.record.number));
      }
    } catch (const std::exception& e) {
      std::lock_guard<CountingMutex> lock(mu_);
      // A photo removed while it was read (its file moved to removed/) is no problem.
      if (listed(sp.record.number)) replay_problems_.push_back(what + ": " + e.what() + " (kept on disk, not fitted)");
    }
    ++replay_done_;
  }
}

void Session::OnSnapshot(const std::shared_ptr<const FitSnapshot>& snap) {
  const FitSnapshot& s = *snap;
  events_.Publish("fit_updated", proto::FitProgressToJson(FitProgressOf(s)));
  if (s.stage == SnapshotStage::kIncremental && metrics_) metrics_->ObserveFitSeconds(s.last_photo_ms / 1000.0);
  bool changed = false;
  for (int c = 0; c < 4; ++c) changed |= std::abs(s.coverage.area_fraction[c] - last_coverage_[c]) > 1e-9;
  if (changed) {
    for (int c = 0; c < 4; ++c) last_coverage_[c] = s.coverage.area_fraction[c];
    events_.Publish("coverage_changed", proto::CoverageAnswerToJson(s.coverage, s.version, s.num_photos));
  }
}

void Session::PrepareSnapshot(const std::shared_ptr<const FitSnapshot>& snap) {
  // The read routes' bodies for this snapshot, before it is published (those read since
  // the last snapshot; the rest wait for a reader): its readers find them built.
  try {
    bodies_.Prebuild(snap);
  } catch (const std::exception& e) {
    std::cerr << "glintd: session " << id_ << ": answer bodies of fit version " << snap->version
              << " not built ahead: " << e.what() << "\n";
  }
}

proto::SessionRecord Session::Record() const { return CurrentView()->record; }

void Session::SetHdr(const HdrOptions& hdr) {
  hdr.Check();
  std::lock_guard<CountingMutex> lock(mu_);
  proto::SessionRecord rec = record_;
  rec.hdr = hdr;
  store_->WriteSessionRecord(rec);  // durable first
  record_ = rec;
  events_.Publish("hdr_set", proto::HdrOptionsToJson(hdr));
}

SessionState Session::State() const {
  const auto v = CurrentView();
  if (!v->camera) return SessionState::kAwaitingCamera;
  if (!v->mesh) return SessionState::kAwaitingMesh;
  if (replay_done_ < replay_total_) return SessionState::kReplaying;
  return SessionState::kReady;
}

std::optional<Camera> Session::GetCamera() const { return CurrentView()->camera; }

std::shared_ptr<const Mesh> Session::GetMesh() const { return CurrentView()->mesh; }

std::shared_ptr<const Session::View> Session::CurrentView() const {
  {
    std::lock_guard<std::mutex> lock(view_mu_);
    if (view_ && view_->changes == mu_.Changes()) return view_;
  }
  auto v = std::make_shared<View>();
  {
    ReadLock lock(mu_);
    v->changes = mu_.Changes();  // this lock's unlock does not count
    v->record = record_;
    v->camera = camera_;
    v->mesh = mesh_;
    v->sphere = sphere_;
    v->adoption = adoption_;
    v->replay_problems = replay_problems_;
    v->next_photo_number = next_number_;
    auto records = std::make_shared<std::vector<proto::PhotoRecord>>();
    records->reserve(photos_.size());
    for (const auto& p : photos_) {
      records->push_back(p.record);
      v->num_flagged += !p.record.Fittable();
    }
    v->photos = std::move(records);
  }
  std::lock_guard<std::mutex> lock(view_mu_);
  if (!view_ || view_->changes <= v->changes) view_ = v;
  return v;
}

std::shared_ptr<const std::vector<proto::PhotoRecord>> Session::PhotoRecords() const { return CurrentView()->photos; }

void Session::SetCamera(const Camera& camera) {
  camera.Check();
  std::lock_guard<CountingMutex> lock(mu_);
  if (!photos_.empty() || stores_in_flight_ > 0 || fit_)
    throw proto::CodedInputError("session_has_photos",
                                 "camera: session " + id_ + " already has " + (fit_ ? "a fit" : "photos") +
                                     "; the camera is fixed once capture starts (create a new session)");
  store_->WriteCamera(id_, camera);
  camera_ = camera;
  if (mesh_) StartFitLocked();
}

MeshReport Session::SetMesh(std::string_view bytes, const std::string& ext) {
  std::lock_guard<CountingMutex> lock(mu_);
  if (!photos_.empty() || stores_in_flight_ > 0 || (fit_ && fit_->Snapshot()->num_photos > 0))
    throw proto::CodedInputError("session_has_photos",
                                 "mesh: session " + id_ + " already has photos; the mesh is fixed once capture starts");
  const std::string name = "mesh." + ext;
  const std::string tmp_name = "mesh.upload." + ext;
  const std::string path = store_->WriteSessionFile(id_, tmp_name, bytes);
  MeshReport report;
  std::shared_ptr<const Mesh> mesh;
  try {
    mesh = std::make_shared<const Mesh>(ReadMesh(path, &report));
    int valid = 0;
    for (uint8_t v : mesh->valid) valid += v != 0;
    GLINT_CHECK_INPUT(mesh->NumFaces() > 0 && valid > 0,
                      "mesh: no usable face or vertex after cleaning (" << mesh->NumVertices() << " vertices, "
                                                                       << mesh->NumFaces() << " faces)");
  } catch (...) {
    store_->RemoveSessionFile(id_, tmp_name);
    throw;
  }
  // Commit: the checked file under its final name, then the record naming it.
  if (std::rename(path.c_str(), (store_->SessionDir(id_) + "/" + name).c_str()) != 0)
    throw StorageError(path + ": cannot rename to " + name);
  SyncDirectory(store_->SessionDir(id_));
  if (!record_.mesh_file.empty() && record_.mesh_file != name) store_->RemoveSessionFile(id_, record_.mesh_file);
  record_.mesh_file = name;
  store_->WriteSessionRecord(record_);
  mesh_ = mesh;
  StopFit();
  if (camera_) StartFitLocked();
  return report;
}

void Session::SetDome(const proto::SessionDome& dome) {
  std::lock_guard<CountingMutex> lock(mu_);
  if (!photos_.empty() || stores_in_flight_ > 0 || (fit_ && fit_->Snapshot()->num_photos > 0))
    throw proto::CodedInputError("session_has_photos", "dome: session " + id_ +
                                                           " already has photos; the dome is fixed once capture starts");
  proto::SessionRecord rec = record_;
  rec.dome = dome;
  store_->WriteSessionRecord(rec);  // durable first
  record_ = rec;
  if (fit_) StartFitLocked();  // the planner's candidates are the dome's lamps now
  events_.Publish("dome_set", proto::SessionDomeAnswerToJson(dome));
}

std::optional<proto::SessionDome> Session::GetDome() const { return CurrentView()->record.dome; }

LightSpec Session::LampLight(int number) const {
  const auto v = CurrentView();
  if (!v->record.dome)
    throw proto::CodedInputError("no_dome", "lamp: " + std::to_string(number) + " names a lamp, but session " + id_ +
                                                " has no dome (PUT .../dome, or \"dome\" when creating it)");
  if (!v->camera) throw proto::CodedInputError("session_not_ready", "session " + id_ + " has no camera yet");
  return v->record.dome->Lamp(number, *v->camera);
}

void Session::StoreSphereLocked(const proto::SphereRecord& rec) {
  store_->WriteSessionFile(id_, "sphere.json", proto::SphereRecordToJson(rec).dump(2) + "\n");
  sphere_ = rec;
  events_.Publish("sphere_set", proto::SphereRecordToJson(rec));
}

proto::SphereRecord Session::DetectSphere(const cv::Mat& image, const std::optional<cv::Rect>& region,
                                          const std::string& detected_from) {
  std::lock_guard<CountingMutex> lock(mu_);
  if (!camera_) throw proto::CodedInputError("session_not_ready", "session " + id_ + " has no camera yet");
  if (image.cols != camera_->width || image.rows != camera_->height)
    throw proto::CodedInputError("image_size_mismatch", "image: " + std::to_string(image.cols) + "x" +
                                                            std::to_string(image.rows) + " pixels, but the camera is " +
                                                            std::to_string(camera_->width) + "x" +
                                                            std::to_string(camera_->height));
  if (region) {
    const cv::Rect all(0, 0, image.cols, image.rows);
    if (region->width <= 0 || region->height <= 0 || (*region & all) != *region)
      throw proto::CodedInputError("region_outside_image",
                                   "region: [" + std::to_string(region->x) + ", " + std::to_string(region->y) + ", " +
                                       std::to_string(region->width) + ", " + std::to_string(region->height) +
                                       "] is not inside the " + std::to_string(image.cols) + "x" +
                                       std::to_string(image.rows) + " image");
  }
  const Photo photo = ConvertedPhoto(DecodeForFit(image, 0, "image"));
  ChromeSphereOptions opt = calib_.sphere;
  opt.region = region;
  const SphereSearch found = FindChromeSpheres(SphereDetectionImage({photo.rgb}), opt);
  if (found.spheres.empty())
    throw proto::CodedInputError("sphere_not_found", "no chrome sphere found in " + detected_from +
                                                         (region ? " inside the region" : "") + ": " + found.failure +
                                                         " (give a region around it, or the circle by hand)");
  proto::SphereRecord rec;
  rec.sphere = found.spheres.front();
  rec.detected_from = detected_from;
  rec.set_utc = UtcNow();
  StoreSphereLocked(rec);
  return rec;
}

proto::SphereRecord Session::SetManualSphere(const ImageCircle& circle) {
  std::lock_guard<CountingMutex> lock(mu_);
  if (!camera_) throw proto::CodedInputError("session_not_ready", "session " + id_ + " has no camera yet");
  const Eigen::Vector2d& c = circle.center_px;
  const double r = circle.radius_px;
  if (!std::isfinite(c.x()) || !std::isfinite(c.y()) || !std::isfinite(r) || r < 3 || c.x() - r < -0.5 ||
      c.y() - r < -0.5 || c.x() + r > camera_->width - 0.5 || c.y() + r > camera_->height - 0.5) {
    std::ostringstream ss;
    ss << "circle: centre (" << c.x() << ", " << c.y() << ") radius " << r
       << " px is not a circle of radius >= 3 px inside the " << camera_->width << "x" << camera_->height << " image";
    throw proto::CodedInputError("circle_outside_image", ss.str());
  }
  proto::SphereRecord rec;
  rec.sphere.circle = circle;
  rec.sphere.manual = true;
  rec.detected_from = "manual";
  rec.set_utc = UtcNow();
  StoreSphereLocked(rec);
  return rec;
}

std::optional<proto::SphereRecord> Session::Sphere() const { return CurrentView()->sphere; }

void Session::DetectLightLocked(const Photo& photo, const std::string& name, proto::PhotoRecord* rec) const {
  if (!sphere_)
    throw proto::CodedInputError("no_sphere", "light_dir_rti: not given, and session " + id_ +
                                                  " has no chrome sphere to detect it from (PUT .../sphere first)");
  const PhotoLightResult r = LightFromPhoto(photo, name, {sphere_->sphere}, calib_.view, &*camera_, calib_);
  proto::LightDetection d;
  if (!r.per_sphere.empty()) {
    const Highlight& h = r.per_sphere.front().highlight;
    d.status = HighlightStatusName(h.status);
    if (std::isfinite(h.center_px.x())) d.highlight_px = h.center_px;
    d.peak = h.peak;
    d.spot_pixels = h.spot_pixels;
    d.candidates = h.candidates;
    d.saturated_core = h.saturated_core;
    d.message = h.message;
  }
  d.light_dir_rti = r.light_dir_rti;
  rec->detection = d;
  rec->light_origin = LightOrigin::kDetected;
  if (r.usable && r.light_dir_rti) {
    rec->light_dir_rti = *r.light_dir_rti;
    rec->light_flag.clear();
  } else {
    rec->light_flag = r.flags.empty() ? std::string("no usable highlight") : r.flags;
  }
}

std::optional<proto::PhotoRecord> Session::OverrideLight(int number, const Eigen::Vector3d& light_dir_rti,
                                                        std::shared_future<int>* fit_future) {
  std::lock_guard<CountingMutex> lock(mu_);
  auto it = std::find_if(photos_.begin(), photos_.end(), [&](const auto& p) { return p.record.number == number; });
  if (it == photos_.end()) return std::nullopt;
  if (!fit_)
    throw proto::CodedInputError("session_not_ready", "session " + id_ + " has no fit yet (mesh and camera needed)");
  // Decode first: a stored image the fit cannot read leaves the record as it was.
  cv::Mat image = ReadStoredPhoto(it->image_path);
  if (image.empty()) throw StorageError(it->image_path + ": cannot be decoded");
  Photo photo = DecodeForFit(image, it->record.bit_depth, it->image_path);
  proto::PhotoRecord rec = it->record;
  rec.light_dir_rti = light_dir_rti.normalized();
  rec.light_origin = LightOrigin::kOverride;
  rec.light_flag.clear();
  rec.lamp.reset();  // the user's distant light replaces the lamp's
  rec.light_position_world.reset();
  rec.reference_distance = 1.0;
  store_->RewritePhotoRecord(id_, rec);
  it->record = rec;
  auto fo = std::find(fit_order_.begin(), fit_order_.end(), number);
  if (fo != fit_order_.end()) {  // already fitted under the detected direction: replace it there
    const int index = static_cast<int>(fo - fit_order_.begin());
    fit_order_.erase(fo);
    pending_removes_.push_back(fit_->RemovePhoto(index).share());
  }
  std::shared_future<int> f = fit_->AddPhoto(std::move(photo), FitLight(rec, it->image_path)).share();
  fit_order_.push_back(number);
  pending_adds_.push_back(f);
  if (fit_future) *fit_future = f;
  events_.Publish("photo_light_set", proto::PhotoEventToJson(rec, id_));
  return rec;
}

namespace {
using Clock = std::chrono::steady_clock;
double MsBetween(Clock::time_point a, Clock::time_point b) {
  return std::chrono::duration<double, std::milli>(b - a).count();
}
}  // namespace

proto::PhotoRecord Session::AddPhoto(const IncomingPhoto& in, std::shared_future<int>* fit_future,
                                     AddPhotoTiming* timing) {
  AddPhotoTiming t;
  PendingPhoto p = BeginPhoto(in, &t);
  try {
    StorePendingPhoto(in, &p, &t);
  } catch (...) {
    AbandonPhoto(p);
    throw;
  }
  CommitPhoto(p, fit_future);
  if (timing) *timing = t;
  return p.record;
}

Session::PendingPhoto Session::BeginPhoto(const IncomingPhoto& in, AddPhotoTiming* timing) {
  std::lock_guard<CountingMutex> lock(mu_);
  if (!camera_ || !mesh_ || !fit_)
    throw proto::CodedInputError("session_not_ready",
                                 "session " + id_ + " has no " + (camera_ ? "mesh" : "camera") +
                                     " yet: upload it before photos (PUT .../" + (camera_ ? "mesh" : "camera") + ")");
  if (in.image.cols != camera_->width || in.image.rows != camera_->height)
    throw proto::CodedInputError("image_size_mismatch", "image: " + std::to_string(in.image.cols) + "x" +
                                                            std::to_string(in.image.rows) + " pixels, but the camera is " +
                                                            std::to_string(camera_->width) + "x" +
                                                            std::to_string(camera_->height));
  PendingPhoto p;
  proto::PhotoRecord& rec = p.record;
  rec.number = next_number_;
  rec.source = in.source;
  if (in.light.light_dir_rti) rec.light_dir_rti = *in.light.light_dir_rti;
  rec.intensity = in.light.intensity;
  rec.color = in.light.color;
  if (in.light.lamp) {  // the dome's lamp, as the route resolved it (LampLight)
    GLINT_CHECK(in.lamp_light.has_value(), "BeginPhoto: lamp " << *in.light.lamp << " without its light");
    const LightSpec& l = *in.lamp_light;
    rec.lamp = in.light.lamp;
    rec.light_dir_rti = l.dir_rti;
    rec.intensity = l.intensity;
    rec.color = l.color;
    rec.light_position_world = l.position_world;
    rec.reference_distance = l.reference_distance;
  }
  rec.width = in.image.cols;
  rec.height = in.image.rows;
  rec.channels = in.image.channels();
  rec.bit_depth = in.bit_depth;
  rec.received_utc = UtcNow();
  rec.frame = in.frame;
  rec.bracket = in.bracket;
  // Decode for the fit before storing, so a photo the fit cannot read is refused whole.
  const auto t0 = Clock::now();
  Photo photo = DecodeForFit(in.image, in.bit_depth, "image");
  if (!in.light.light_dir_rti && !in.light.lamp) DetectLightLocked(ConvertedPhoto(photo), "photo " + std::to_string(rec.number), &rec);
  timing->prepare_ms = MsBetween(t0, Clock::now());
  p.ext = in.encode ? PhotoFileExt(*in.encode) : in.ext;
  p.image_path = store_->PhotoPath(id_, rec.number, p.ext);
  // Into the fit now, in the fit's order (fit_order_ is its index list): a flagged photo
  // waits for its direction.
  if (rec.Fittable()) {
    p.fit = fit_->AddPhoto(std::move(photo), FitLight(rec, p.image_path)).share();
    fit_order_.push_back(rec.number);
    pending_adds_.push_back(p.fit);
  }
  if (in.on_queued) in.on_queued();
  ++next_number_;
  ++stores_in_flight_;
  return p;
}

void Session::StorePendingPhoto(const IncomingPhoto& in, PendingPhoto* p, AddPhotoTiming* timing) {
  const auto t0 = Clock::now();
  FileParts encoded;
  std::vector<std::string_view> pieces{in.File()};
  if (in.encode) {
    encoded = EncodePhotoFileParts(in.image, *in.encode);
    pieces = encoded.Pieces();
    timing->encode_ms = MsBetween(t0, Clock::now());
  }
  StoreTiming st;
  if (!in.bracket_frames.empty()) {  // every frame of the bracket before the photo's record commits it
    GLINT_CHECK(p->record.bracket && p->record.bracket->frames.size() == in.bracket_frames.size());
    for (std::size_t i = 0; i < in.bracket_frames.size(); ++i) {
      const auto e0 = Clock::now();
      const FileParts frame = EncodePhotoFileParts(in.bracket_frames[i], PhotoFileFormat::kTiff);
      timing->encode_ms += MsBetween(e0, Clock::now());
      proto::BracketFrameRecord& fr = p->record.bracket->frames[i];
      fr.file = store_->StoreBracketFrame(id_, p->record.number, static_cast<int>(i), frame.Pieces(), &fr.bytes,
                                          &fr.sha256, &st);
    }
  }
  store_->StorePhoto(id_, pieces, p->ext, &p->record, &st, in.encode ? std::string_view() : std::string_view(in.sha256));
  timing->store_ms = MsBetween(t0, Clock::now());
  timing->sha256_ms = st.sha256_ms;
  timing->write_ms = st.write_ms;
  timing->fsync_ms = st.fsync_ms;
}

void Session::EndStoreLocked() {
  --stores_in_flight_;
  stores_cv_.notify_all();
}

void Session::CommitPhoto(const PendingPhoto& p, std::shared_future<int>* fit_future) {
  std::lock_guard<CountingMutex> lock(mu_);
  EndStoreLocked();
  // In number order (a later number can commit first when uploads overlap).
  const auto at = std::upper_bound(photos_.begin(), photos_.end(), p.record.number,
                                   [](int n, const SessionStore::StoredPhoto& sp) { return n < sp.record.number; });
  photos_.insert(at, SessionStore::StoredPhoto{p.record, p.image_path});
  ++metrics_->photos_stored;
  events_.Publish("photo_stored", proto::PhotoEventToJson(p.record, id_));
  if (fit_future && p.fit.valid()) *fit_future = p.fit;
}

void Session::AbandonPhoto(const PendingPhoto& p) {
  std::lock_guard<CountingMutex> lock(mu_);
  EndStoreLocked();
  // Nothing of it was acknowledged: its number is free again unless a later one is taken.
  if (next_number_ == p.record.number + 1) next_number_ = p.record.number;
  if (!p.fit.valid()) return;
  auto fo = std::find(fit_order_.begin(), fit_order_.end(), p.record.number);
  if (fo == fit_order_.end()) return;  // the fit was replaced meanwhile (not while stores are in flight)
  // Its index in the fit is its place in fit_order_ once the fit has taken it; a photo
  // the fit refused was never added there.
  p.fit.wait();
  bool added = true;
  try {
    p.fit.get();
  } catch (const std::exception&) {
    added = false;
  }
  const int index = static_cast<int>(fo - fit_order_.begin());
  fit_order_.erase(fo);
  if (added) pending_removes_.push_back(fit_->RemovePhoto(index).share());
}

std::shared_ptr<const Session::SamplePixels> Session::FitSamplePixels() const {
  std::optional<Camera> camera;
  std::shared_ptr<const Mesh> mesh;
  {
    std::lock_guard<CountingMutex> lock(mu_);
    camera = camera_;
    mesh = mesh_;
  }
  if (!camera || !mesh) return nullptr;
  std::lock_guard<std::mutex> lock(sample_pixels_mu_);
  const auto same = [](const Camera& a, const Camera& b) { return proto::CameraToJson(a) == proto::CameraToJson(b); };
  if (!sample_pixels_ || !sample_pixels_camera_ || !same(*sample_pixels_camera_, *camera)) {
    const VertexGeometry g = ComputeVertexGeometry(*mesh, *camera, config_.live.fitter.sampler);
    auto sp = std::make_shared<SamplePixels>();
    sp->pixel = g.pixel;
    sp->visible = g.visible;
    sample_pixels_ = sp;
    sample_pixels_camera_ = camera;
  }
  return sample_pixels_;
}

LightSpec Session::FitLight(const proto::PhotoRecord& rec, const std::string& image_path) {
  LightSpec light;
  light.photo_path = image_path;
  light.dir_rti = rec.light_dir_rti;
  light.intensity = rec.FitIntensity();
  light.color = rec.color;
  light.position_world = rec.light_position_world;
  light.reference_distance = rec.reference_distance;
  return light;
}

bool Session::RemovePhoto(int number, std::shared_future<void>* fit_future) {
  std::lock_guard<CountingMutex> lock(mu_);
  auto it = std::find_if(photos_.begin(), photos_.end(), [&](const auto& p) { return p.record.number == number; });
  if (it == photos_.end()) return false;
  if (!store_->RemovePhoto(id_, number)) return false;
  photos_.erase(it);
  ++metrics_->photos_removed;
  auto fo = std::find(fit_order_.begin(), fit_order_.end(), number);
  if (fo != fit_order_.end() && fit_) {
    const int index = static_cast<int>(fo - fit_order_.begin());
    fit_order_.erase(fo);
    std::shared_future<void> f = fit_->RemovePhoto(index).share();
    pending_removes_.push_back(f);
    if (fit_future) *fit_future = f;
  }
  events_.Publish("photo_removed", proto::PhotoRemovedEventToJson(id_, number));
  return true;
}

proto::Json Session::AdoptCamera(const Camera& camera, const proto::AdoptionProvenance& provenance) {
  camera.Check();
  std::unique_lock<CountingMutex> lock(mu_);
  // A photo being stored is in the fit about to be replaced: let it commit (and be
  // replayed into the new fit) or be abandoned first.
  stores_cv_.wait(lock, [&] { return stores_in_flight_ == 0; });
  if (!mesh_ || !camera_ || !fit_)
    throw proto::CodedInputError("session_not_ready", "session " + id_ + " has no mesh and camera to align");
  if (replay_done_ < replay_total_)
    throw proto::CodedInputError("session_not_ready", "session " + id_ + " is still replaying its photos (" +
                                                          std::to_string(replay_done_.load()) + " of " +
                                                          std::to_string(replay_total_.load()) + "); adopt once it is ready");
  if (camera.width != camera_->width || camera.height != camera_->height)
    throw proto::CodedInputError("camera_mismatch", "camera: " + std::to_string(camera.width) + "x" +
                                                        std::to_string(camera.height) + " but the session's photos are " +
                                                        std::to_string(camera_->width) + "x" +
                                                        std::to_string(camera_->height));
  // Durable first: the previous camera under a new name, then camera.json, then the record.
  int k = 1;
  while (fs::exists(store_->SessionDir(id_) + "/camera.before-align-" + std::to_string(k) + ".json")) ++k;
  const std::string previous = "camera.before-align-" + std::to_string(k) + ".json";
  store_->WriteSessionFile(id_, previous, proto::CameraToJson(*camera_).dump(2) + "\n");
  store_->WriteCamera(id_, camera);
  const proto::Json record = proto::AdoptionRecordToJson(provenance, UtcNow(), previous, camera);
  store_->WriteSessionFile(id_, "alignment.json", record.dump(2) + "\n");
  adoption_ = record;
  camera_ = camera;
  // Refit every stored photo with the new camera: a new fit, fed from disk.
  if (replay_thread_.joinable()) replay_thread_.join();  // finished: replay_done_ == replay_total_
  StopFit();
  pending_adds_.clear();
  pending_removes_.clear();
  fit_order_.clear();
  last_coverage_ = {-1, -1, -1, -1};
  StartFitLocked();
  std::vector<SessionStore::StoredPhoto> photos = photos_;
  replay_done_ = 0;
  replay_total_ = static_cast<int>(photos.size());
  replay_thread_ = std::thread([this, photos] { Replay(photos); });
  events_.Publish("camera_adopted", proto::CameraAdoptedEventToJson(record, id_));
  return record;
}

proto::Json Session::Adoption() const {
  ReadLock lock(mu_);
  return adoption_;
}

void Session::SetAlignment(std::shared_ptr<AlignJob> job) {
  std::lock_guard<CountingMutex> lock(mu_);
  alignment_ = std::move(job);
}

std::shared_ptr<AlignJob> Session::Alignment() const {
  ReadLock lock(mu_);
  return alignment_;
}

int Session::NextAlignmentId() {
  std::lock_guard<CountingMutex> lock(mu_);
  return next_alignment_id_++;
}

std::vector<SessionStore::StoredPhoto> Session::Photos() const {
  ReadLock lock(mu_);
  return photos_;
}

std::optional<SessionStore::StoredPhoto> Session::FindPhoto(int number) const {
  ReadLock lock(mu_);
  for (const auto& p : photos_)
    if (p.record.number == number) return p;
  return std::nullopt;
}

std::shared_ptr<const FitSnapshot> Session::Snapshot() const {
  std::lock_guard<std::mutex> lock(fit_mu_);
  return fit_ ? fit_->Snapshot() : nullptr;
}

bool Session::WaitForFit(std::chrono::milliseconds timeout) const {
  const auto deadline = std::chrono::steady_clock::now() + timeout;
  while (replay_done_ < replay_total_) {
    if (std::chrono::steady_clock::now() > deadline) return false;
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  std::vector<std::shared_future<int>> adds;
  std::vector<std::shared_future<void>> removes;
  {
    ReadLock lock(mu_);
    adds = pending_adds_;
    removes = pending_removes_;
  }
  for (auto& f : adds)
    if (f.wait_until(deadline) != std::future_status::ready) return false;
  for (auto& f : removes)
    if (f.wait_until(deadline) != std::future_status::ready) return false;
  return true;
}

int Session::FitQueueDepth() const {
  std::lock_guard<std::mutex> lock(fit_mu_);
  return fit_ ? fit_->QueueDepth() : 0;
}

std::shared_ptr<void> Session::HoldFitRounds() {
  std::lock_guard<std::mutex> lock(fit_mu_);
  if (!fit_) return nullptr;
  return std::make_shared<LiveFit::RoundHold>(fit_->HoldRounds());
}

std::string Session::FitBackendName() const {
  std::lock_guard<std::mutex> lock(fit_mu_);
  return fit_ ? fit_->BackendName() : "";
}

Session::FitReading Session::ReadFit() const {
  FitReading r;
  std::lock_guard<std::mutex> lock(fit_mu_);
  if (fit_) {
    r.snapshot = fit_->Snapshot();
    r.queue_depth = fit_->QueueDepth();
    r.backend = fit_->BackendName();
    r.rounds = fit_->Stats();
  }
  return r;
}

std::vector<std::string> Session::ReplayProblems() const {
  ReadLock lock(mu_);
  return replay_problems_;
}

proto::SessionAnswer Session::AnswerOf(const View& v, const FitReading& fit, int replay_done, int replay_total) {
  proto::SessionAnswer a;
  a.record = v.record;
  a.state = SessionStateName(!v.camera ? SessionState::kAwaitingCamera
                             : !v.mesh ? SessionState::kAwaitingMesh
                             : replay_done < replay_total ? SessionState::kReplaying
                                                          : SessionState::kReady);
  a.num_photos = v.photos->size();
  a.next_photo_number = v.next_photo_number;
  a.num_flagged = v.num_flagged;
  a.camera = v.camera;
  if (v.mesh) a.mesh = proto::SessionAnswer::MeshSummary{v.record.mesh_file, v.mesh->NumVertices(), v.mesh->NumFaces()};
  a.sphere = v.sphere;
  a.alignment = v.adoption;
  a.replay_done = replay_done;
  a.replay_total = replay_total;
  a.replay_problems = v.replay_problems;
  if (fit.snapshot) {
    a.fit = FitProgressOf(*fit.snapshot);
    a.fit->queue_depth = fit.queue_depth;
    a.fit->backend = fit.backend;
    a.fit->background_rounds = proto::BackgroundRounds{fit.rounds.rounds_finished, fit.rounds.rounds_interrupted};
    a.coverage = fit.snapshot->coverage;
  }
  return a;
}

proto::Json Session::ToJson() const {
  const int done = replay_done_, total = replay_total_;
  return proto::SessionToJson(AnswerOf(*CurrentView(), ReadFit(), done, total));
}

SnapshotBodyCache::Body Session::AnswerBody() const {
  AnswerKey key;
  key.replay_done = replay_done_;
  key.replay_total = replay_total_;
  key.view = CurrentView();
  key.fit = ReadFit();
  {
    std::lock_guard<std::mutex> lock(view_mu_);
    if (answer_body_ && answer_key_.view == key.view && answer_key_.fit.snapshot == key.fit.snapshot &&
        answer_key_.fit.queue_depth == key.fit.queue_depth && answer_key_.fit.backend == key.fit.backend &&
        answer_key_.fit.rounds.rounds_finished == key.fit.rounds.rounds_finished &&
        answer_key_.fit.rounds.rounds_interrupted == key.fit.rounds.rounds_interrupted &&
        answer_key_.replay_done == key.replay_done && answer_key_.replay_total == key.replay_total)
      return answer_body_;
  }
  // As SendJson writes an answer.
  auto body = std::make_shared<const std::string>(
      proto::DumpJson(proto::SessionToJson(AnswerOf(*key.view, key.fit, key.replay_done, key.replay_total)), 2) + "\n");
  std::lock_guard<std::mutex> lock(view_mu_);
  answer_key_ = std::move(key);
  answer_body_ = body;
  return body;
}

}  // namespace glint::glintd
