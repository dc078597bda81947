// Photo decoding as glintd and `glint fit` read photos: cv::imdecode (PNG, TIFF, JPEG
// and whatever else OpenCV sniffs), then the conversion to linear RGB with its masks.
// Run with OPENCV_IO_MAX_IMAGE_PIXELS=4000000 (scripts/fuzz.sh and the corpus test set
// it; OpenCV reads it when it loads): a hostile header then cannot allocate gigabytes.
#include <opencv2/imgcodecs.hpp>

#include "core/photo/photo.h"
#include "tests/fuzz/fuzz_target.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  cv::Mat decoded;
  try {
    decoded = cv::imdecode(cv::Mat(1, static_cast<int>(size), CV_8U, const_cast<uint8_t*>(data)), cv::IMREAD_UNCHANGED);
  } catch (const cv::Exception&) {
    return 0;  // glintd answers 400 corrupt_image
  }
  if (decoded.empty()) return 0;
  glint::fuzz::ExpectOnlyInputErrors("photo_decode", [&] {
    glint::PhotoOptions options;
    options.max_pixels = 4'000'000;
    const glint::Photo photo = glint::PhotoFromImage(decoded, options, "photo");
    GLINT_CHECK(photo.rgb.type() == CV_32FC3 && photo.rgb.size() == decoded.size());
    GLINT_CHECK(photo.unusable.empty() || photo.unusable.size() == decoded.size());
  });
  return 0;
}
