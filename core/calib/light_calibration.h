#pragma once
// Light directions for a set of photos from the chrome sphere(s) in them: the
// sphere(s) found once (fixed camera) from all photos together, then one highlight
// per photo and sphere.
#include <Eigen/Core>
#include <optional>
#include <string>
#include <vector>

#include "core/calib/chrome_sphere.h"
#include "core/calib/highlight.h"
#include "core/calib/light_direction.h"
#include "core/camera/camera.h"
#include "core/photo/photo.h"

namespace glint {

struct LightCalibrationOptions {
  ChromeSphereOptions sphere;             // detection (region, radii, validation)
  HighlightOptions highlight;             // per-photo highlight search
  ViewRayModel view = ViewRayModel::kPerspective;  // kPerspective needs a pinhole camera; else kOrthographic
  std::vector<ImageCircle> manual_spheres;  // when given, used instead of detection (the user clicked them)
  double max_disagreement_deg = 3.0;      // several spheres: flag a photo whose directions differ more
  void Check() const;  // InputError naming the field
};

struct SphereLight {
  Highlight highlight;
  std::optional<Eigen::Vector3d> light_dir_rti;  // nullopt when the highlight gave none
};

struct PhotoLightResult {
  std::string photo;                     // as given
  std::vector<SphereLight> per_sphere;   // one per sphere, in the spheres' order
  std::optional<Eigen::Vector3d> light_dir_rti;  // combined over the spheres that gave one
  double disagreement_deg = 0;           // largest angle between the spheres' directions (0 with one)
  bool usable = false;                   // a direction from highlights without any flag
  std::string flags;                     // the reasons it is not (empty when usable)
};

struct LightCalibration {
  std::vector<DetectedSphere> spheres;
  ViewRayModel view = ViewRayModel::kOrthographic;  // the model actually used
  std::vector<PhotoLightResult> photos;
};

// Finds the sphere(s) in the photos (or takes options.manual_spheres) and a light
// direction per photo. `camera` may be null (then the orthographic model is used).
// nullopt with *failure set when no sphere is found. Throws InputError for bad input
// (no photos, photos of different sizes, a camera of another size).
std::optional<LightCalibration> CalibrateLights(const std::vector<Photo>& photos, const std::vector<std::string>& names,
                                                const Camera* camera, const LightCalibrationOptions& options,
                                                std::string* failure);

// The light of one photo with spheres already known (the daemon's per-photo call).
PhotoLightResult LightFromPhoto(const Photo& photo, const std::string& name, const std::vector<DetectedSphere>& spheres,
                                ViewRayModel view, const Camera* camera, const LightCalibrationOptions& options);

// A table (markdown) of the per-photo results: photo, direction, azimuth/elevation,
// sphere disagreement, flags; with `reference` (same order) the angular error too.
// The user types a photo's direction (a flagged photo, or one the sphere got wrong):
// it replaces the detected one and the photo becomes usable, flagged "given". The photo
// is matched by its name or the name's last path component; InputError when none or
// several match, or the direction is not a unit-able vector above the horizon.
void OverrideLightDirection(LightCalibration* calibration, const std::string& photo,
                            const Eigen::Vector3d& light_dir_rti);

// Reads reference directions: an RTI .lp file (by extension) or a plain list (first
// line N, then N lines `x y z`, as photometric-stereo data sets ship them). Directions
// are normalised; InputError names the file and line at fault.
std::vector<Eigen::Vector3d> ReadDirectionList(const std::string& path);

std::string FormatLightTable(const LightCalibration& calibration,
                             const std::vector<Eigen::Vector3d>* reference = nullptr);

}  // namespace glint
