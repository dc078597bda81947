#include "server/glintd/shared_bytes.h"

#include <algorithm>
#include <climits>
#include <cstring>

#include "core/util/error.h"

namespace glint::glintd {
namespace {

// The buffer is a 2-D matrix of this width, so that a body above 2 GiB (more than an
// int's columns) still fits in one continuous allocation.
constexpr int kRowBytes = 1 << 16;

uint64_t Capacity(const cv::Mat& m) { return uint64_t(m.rows) * uint64_t(m.cols); }

cv::Mat Allocate(uint64_t capacity) {
  const uint64_t rows = std::max<uint64_t>(1, (capacity + kRowBytes - 1) / kRowBytes);
  GLINT_CHECK(rows <= uint64_t(INT_MAX), "SharedBytes: " << capacity << " bytes is too large a buffer");
  return cv::Mat(static_cast<int>(rows), kRowBytes, CV_8U);
}

}  // namespace

void SharedBytes::Reserve(uint64_t capacity) {
  if (capacity <= Capacity(buffer_)) return;
  cv::Mat bigger = Allocate(capacity);
  if (size_ > 0) std::memcpy(bigger.data, buffer_.data, size_);
  buffer_ = bigger;  // images taken from the old buffer keep it
}

void SharedBytes::Append(const char* data, std::size_t n) {
  if (n == 0) return;
  if (size_ + n > Capacity(buffer_)) Reserve(std::max<uint64_t>(size_ + n, 2 * Capacity(buffer_)));
  std::memcpy(buffer_.data + size_, data, n);
  size_ += n;
}

std::optional<cv::Mat> SharedBytes::ImageAt(uint64_t offset, int rows, int cols, int type) const {
  if (rows <= 0 || cols <= 0 || buffer_.empty()) return std::nullopt;
  const uint64_t bytes = uint64_t(rows) * uint64_t(cols) * CV_ELEM_SIZE(type);
  const uintptr_t at = reinterpret_cast<uintptr_t>(buffer_.data) + offset;
  if (offset > size_ || bytes > size_ - offset || at % CV_ELEM_SIZE1(type) != 0) return std::nullopt;
  cv::Mat image(rows, cols, type, buffer_.data + offset);  // a header over the bytes, owning nothing yet
  // ... that now holds a reference to buffer_'s allocation, as a copy of buffer_ does:
  // the allocation is freed when the last of them (and their copies) is released.
  image.u = buffer_.u;
  image.addref();
  return image;
}

}  // namespace glint::glintd
