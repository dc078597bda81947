#pragma once
// Bytes in one reference-counted OpenCV buffer: a request body read once, which the
// frame read from it (a raw frame, an uncompressed TIFF's strips), the file stored from
// it and the fit then share without a copy. The buffer lives as long as any of them.
#include <cstddef>
#include <cstdint>
#include <optional>
#include <string_view>
#include <utility>

#include <opencv2/core.hpp>

namespace glint::glintd {

class SharedBytes {
 public:
  SharedBytes() = default;
  // Moves only: two owners appending to one buffer would write over each other.
  SharedBytes(SharedBytes&& o) noexcept : buffer_(std::move(o.buffer_)), size_(std::exchange(o.size_, 0)) {}
  SharedBytes& operator=(SharedBytes&& o) noexcept {
    buffer_ = std::move(o.buffer_);
    size_ = std::exchange(o.size_, 0);
    return *this;
  }
  SharedBytes(const SharedBytes&) = delete;
  SharedBytes& operator=(const SharedBytes&) = delete;
  // Room for `capacity` bytes in one allocation (a body's Content-Length), so that
  // Append does not move what came before.
  void Reserve(uint64_t capacity);
  // Grows the buffer (doubling) past what was reserved.
  void Append(const char* data, std::size_t n);

  uint64_t size() const { return size_; }
  bool empty() const { return size_ == 0; }
  std::string_view View() const {
    return {reinterpret_cast<const char*>(buffer_.data), static_cast<std::size_t>(size_)};
  }

  // An image of rows x cols of OpenCV `type` (continuous rows) whose pixels are these
  // bytes from `offset` on, sharing the buffer (not a copy: never write to it); nullopt
  // when they do not fit in size() or `offset` is not aligned for the type's samples.
  std::optional<cv::Mat> ImageAt(uint64_t offset, int rows, int cols, int type) const;

 private:
  cv::Mat buffer_;  // kRowBytes wide, CV_8U, continuous; empty until the first Reserve/Append
  uint64_t size_ = 0;
};

}  // namespace glint::glintd
