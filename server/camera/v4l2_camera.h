#pragma once
// Video4Linux2 cameras (USB webcams, capture cards) with mmap streaming. Every
// system call goes through V4l2Io, so the negotiation and buffer logic is tested
// against a scripted device (tests/server/camera/v4l2_camera_test.cc); the real
// implementation calls ::open/::ioctl/::mmap/::poll. Not thread-safe (see CameraDevice).
//
// Format negotiation: the formats the device enumerates (VIDIOC_ENUM_FMT) that Glint
// decodes are ranked (Y16 > colour uncompressed YUYV/RGB24/BGR24 > MJPEG > GREY,
// the way kAuto is defined: more bits first, colour over mono, lossless over JPEG);
// a requested pixel_format restricts them to those that deliver it (Mono16: Y16;
// Mono8: GREY, else a colour format converted; RGB8: the colour ones). The frame
// size is roi.width x roi.height when the device offers it, else its largest
// (VIDIOC_ENUM_FRAMESIZES); VIDIOC_S_FMT then G_FMT read back what the driver took.
// roi offsets (and a size smaller than the frame) crop in software.
// Controls: exposure (V4L2_CID_EXPOSURE_ABSOLUTE, 100 us units, auto exposure set
// to manual) and gain (V4L2_CID_GAIN, device units: CameraInfo::gain_unit "raw")
// where the device has them; options for a control the device lacks are ignored
// at open, and Apply refuses them (InputError).
#include <sys/types.h>

#include <cstddef>
#include <memory>
#include <string>
#include <vector>

#include "server/camera/camera_device.h"

namespace glint {

// The system calls the V4L2 driver makes. Each returns 0 (or a descriptor, a
// pointer, a poll count) on success and reports failures by errno value.
class V4l2Io {
 public:
  virtual ~V4l2Io() = default;
  // A descriptor >= 0, or -errno.
  virtual int Open(const std::string& path) = 0;
  virtual void Close(int fd) = 0;
  // 0 or an errno value (EINVAL ends an enumeration; EAGAIN: no buffer ready).
  virtual int Ioctl(int fd, unsigned long request, void* arg) = 0;
  // nullptr on failure.
  virtual void* Mmap(int fd, size_t length, off_t offset) = 0;
  virtual void Munmap(void* address, size_t length) = 0;
  // > 0: a frame is ready; 0: timeout; -errno on failure (POLLERR/POLLHUP: -ENODEV).
  virtual int Poll(int fd, int timeout_ms) = 0;
};

// The real system calls.
std::unique_ptr<V4l2Io> MakeSystemV4l2Io();

// /dev/video* nodes that are capture devices (empty where there are none).
std::vector<CameraInfo> DiscoverV4l2Cameras();
std::vector<CameraInfo> DiscoverV4l2Cameras(V4l2Io* io, const std::vector<std::string>& paths);

std::unique_ptr<CameraDevice> OpenV4l2Camera(const CameraOptions& options);
std::unique_ptr<CameraDevice> OpenV4l2Camera(const CameraOptions& options, std::unique_ptr<V4l2Io> io);

// Decodes one V4L2 frame (fourcc V4L2_PIX_FMT_*) into a Frame image: YUYV, RGB24,
// BGR24 -> CV_8UC3 BGR; MJPEG (cv::imdecode) -> CV_8UC3; GREY -> CV_8UC1;
// Y16 -> CV_16UC1. CameraError naming `device` for a short or undecodable frame.
cv::Mat DecodeV4l2Frame(uint32_t fourcc, const void* data, size_t bytes_used, int width, int height,
                        size_t bytes_per_line, const std::string& device);

std::string FourccName(uint32_t fourcc);  // "YUYV"

}  // namespace glint
