// Tests of server/camera/v4l2_camera.h against a scripted V4L2 device behind the
// V4l2Io seam (there is no /dev/video on the build machines): format negotiation
// from what the device enumerates, the driver's G_FMT answer, the mmap buffer cycle
// (REQBUFS/QUERYBUF/mmap/QBUF/STREAMON, DQBUF/QBUF per frame, teardown), controls,
// conversions of YUYV/MJPEG/GREY/Y16, timeouts, corrupt frames and unplugging.
#include "server/camera/v4l2_camera.h"

#include <linux/videodev2.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <cerrno>
#include <cstring>
#include <deque>
#include <functional>
#include <map>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "core/util/error.h"

namespace glint {
namespace {

constexpr const char* kPath = "/dev/video7";
constexpr int kFd = 42;
constexpr off_t kOffsetStep = 1 << 20;

struct FormatSpec {
  uint32_t fourcc;
  std::vector<std::pair<int, int>> sizes;  // discrete frame sizes
};

// The scripted device: what it offers, its state, and a log of the calls made.
struct FakeDevice {
  uint32_t caps = V4L2_CAP_VIDEO_CAPTURE | V4L2_CAP_STREAMING;
  std::vector<FormatSpec> formats;
  std::map<uint32_t, v4l2_queryctrl> controls;
  std::map<uint32_t, int32_t> control_values;
  uint32_t max_buffers = 8;
  uint32_t substitute_fourcc = 0;  // a driver that sets another format than asked
  bool present = true;             // plugged in
  bool stall = false;              // no frames arrive
  bool corrupt_next = false;       // the next frame carries V4L2_BUF_FLAG_ERROR
  size_t truncate_next = 0;        // the next frame's bytesused, when non-zero
  // Frame bytes for (fourcc, width, height, sequence).
  std::function<std::vector<uint8_t>(uint32_t, int, int, uint32_t)> frame_bytes;

  // State.
  bool open = false, streaming = false;
  v4l2_pix_format fmt{};
  std::vector<std::vector<uint8_t>> buffers;
  std::deque<uint32_t> queued, done;
  std::map<uint32_t, uint32_t> bytes_used, flags;
  uint32_t sequence = 0;
  int mapped = 0;
  std::vector<std::string> log;

  static int Bpp(uint32_t f) {
    return f == V4L2_PIX_FMT_GREY ? 1 : f == V4L2_PIX_FMT_RGB24 || f == V4L2_PIX_FMT_BGR24 ? 3 : 2;
  }
  void SetFormat(uint32_t fourcc, int w, int h) {
    fmt = {};
    fmt.pixelformat = fourcc;
    fmt.width = w;
    fmt.height = h;
    fmt.field = V4L2_FIELD_NONE;
    fmt.bytesperline = fourcc == V4L2_PIX_FMT_MJPEG ? 0 : w * Bpp(fourcc);
    fmt.sizeimage = w * h * Bpp(fourcc);
  }
};

std::string Name(uint32_t fourcc) { return FourccName(fourcc); }

class ScriptedIo : public V4l2Io {
 public:
  explicit ScriptedIo(std::shared_ptr<FakeDevice> d) : d_(std::move(d)) {}

  int Open(const std::string& path) override {
    if (path != kPath || !d_->present) return -ENOENT;
    d_->open = true;
    d_->log.push_back("open");
    return kFd;
  }
  void Close(int fd) override {
    EXPECT_EQ(fd, kFd);
    // As the kernel does on the last close: streaming stops, the queues empty.
    d_->open = false;
    d_->streaming = false;
    d_->queued.clear();
    d_->done.clear();
    d_->log.push_back("close");
  }
  void* Mmap(int fd, size_t length, off_t offset) override {
    const size_t i = static_cast<size_t>(offset / kOffsetStep);
    if (fd != kFd || i >= d_->buffers.size() || length != d_->buffers[i].size()) return nullptr;
    ++d_->mapped;
    d_->log.push_back("mmap " + std::to_string(i));
    return d_->buffers[i].data();
  }
  void Munmap(void*, size_t) override {
    --d_->mapped;
    d_->log.push_back("munmap");
  }
  int Poll(int fd, int) override {
    if (!d_->present) return -ENODEV;
    if (!d_->done.empty()) return 1;
    if (d_->stall || !d_->streaming || d_->queued.empty()) return 0;
    const uint32_t i = d_->queued.front();
    d_->queued.pop_front();
    std::vector<uint8_t> bytes = d_->frame_bytes(d_->fmt.pixelformat, d_->fmt.width, d_->fmt.height, d_->sequence);
    std::vector<uint8_t>& buf = d_->buffers[i];
    const size_t n = std::min(bytes.size(), buf.size());
    std::memcpy(buf.data(), bytes.data(), n);
    d_->bytes_used[i] = d_->truncate_next ? d_->truncate_next : n;
    d_->flags[i] = d_->corrupt_next ? V4L2_BUF_FLAG_ERROR : 0;
    d_->truncate_next = 0;
    d_->corrupt_next = false;
    d_->done.push_back(i);
    return 1;
  }

  int Ioctl(int fd, unsigned long request, void* arg) override {
    if (fd != kFd || !d_->open) return EBADF;
    if (!d_->present) return ENODEV;
    FakeDevice& d = *d_;
    switch (request) {
      case VIDIOC_QUERYCAP: {
        auto* c = static_cast<v4l2_capability*>(arg);
        std::strcpy(reinterpret_cast<char*>(c->driver), "scripted");
        std::strcpy(reinterpret_cast<char*>(c->card), "Scripted Cam");
        std::strcpy(reinterpret_cast<char*>(c->bus_info), "usb-test-1");
        c->capabilities = d.caps | V4L2_CAP_DEVICE_CAPS;
        c->device_caps = d.caps;
        return 0;
      }
      case VIDIOC_ENUM_FMT: {
        auto* f = static_cast<v4l2_fmtdesc*>(arg);
        if (f->type != V4L2_BUF_TYPE_VIDEO_CAPTURE || f->index >= d.formats.size()) return EINVAL;
        f->pixelformat = d.formats[f->index].fourcc;
        return 0;
      }
      case VIDIOC_ENUM_FRAMESIZES: {
        auto* s = static_cast<v4l2_frmsizeenum*>(arg);
        for (const FormatSpec& f : d.formats)
          if (f.fourcc == s->pixel_format) {
            if (s->index >= f.sizes.size()) return EINVAL;
            s->type = V4L2_FRMSIZE_TYPE_DISCRETE;
            s->discrete.width = f.sizes[s->index].first;
            s->discrete.height = f.sizes[s->index].second;
            return 0;
          }
        return EINVAL;
      }
      case VIDIOC_S_FMT: {
        auto* f = static_cast<v4l2_format*>(arg);
        if (d.streaming) return EBUSY;
        // Like real drivers: an unknown size becomes the format's first size.
        uint32_t fourcc = d.substitute_fourcc ? d.substitute_fourcc : f->fmt.pix.pixelformat;
        const FormatSpec* spec = nullptr;
        for (const FormatSpec& s : d.formats)
          if (s.fourcc == fourcc) spec = &s;
        if (!spec) spec = &d.formats.front();
        int w = f->fmt.pix.width, h = f->fmt.pix.height;
        if (!spec->sizes.empty() &&
            std::find(spec->sizes.begin(), spec->sizes.end(), std::make_pair(w, h)) == spec->sizes.end())
          std::tie(w, h) = spec->sizes.front();
        d.SetFormat(spec->fourcc, w, h);
        f->fmt.pix = d.fmt;
        d.log.push_back("S_FMT " + Name(f->fmt.pix.pixelformat) + " " + std::to_string(w) + "x" + std::to_string(h));
        return 0;
      }
      case VIDIOC_G_FMT: static_cast<v4l2_format*>(arg)->fmt.pix = d.fmt; return 0;
      case VIDIOC_QUERYCTRL: {
        auto* q = static_cast<v4l2_queryctrl*>(arg);
        const auto it = d.controls.find(q->id);
        if (it == d.controls.end()) return EINVAL;
        *q = it->second;
        return 0;
      }
      case VIDIOC_S_CTRL: {
        auto* c = static_cast<v4l2_control*>(arg);
        const auto it = d.controls.find(c->id);
        if (it == d.controls.end()) return EINVAL;
        if (c->value < it->second.minimum || c->value > it->second.maximum) return ERANGE;
        d.control_values[c->id] = c->value;
        d.log.push_back("S_CTRL " + std::string(reinterpret_cast<const char*>(it->second.name)) + "=" +
                        std::to_string(c->value));
        return 0;
      }
      case VIDIOC_G_CTRL: {
        auto* c = static_cast<v4l2_control*>(arg);
        if (!d.control_values.count(c->id)) return EINVAL;
        c->value = d.control_values[c->id];
        return 0;
      }
      case VIDIOC_REQBUFS: {
        auto* r = static_cast<v4l2_requestbuffers*>(arg);
        if (r->memory != V4L2_MEMORY_MMAP || d.streaming || d.mapped > 0) return EBUSY;
        r->count = std::min(r->count, d.max_buffers);
        const size_t size = d.fmt.pixelformat == V4L2_PIX_FMT_MJPEG ? d.fmt.width * d.fmt.height * 2 : d.fmt.sizeimage;
        d.buffers.assign(r->count, std::vector<uint8_t>(size));
        d.queued.clear();
        d.done.clear();
        d.log.push_back("REQBUFS " + std::to_string(r->count));
        return 0;
      }
      case VIDIOC_QUERYBUF: {
        auto* b = static_cast<v4l2_buffer*>(arg);
        if (b->index >= d.buffers.size()) return EINVAL;
        b->length = static_cast<uint32_t>(d.buffers[b->index].size());
        b->m.offset = static_cast<uint32_t>(b->index * kOffsetStep);
        d.log.push_back("QUERYBUF " + std::to_string(b->index));
        return 0;
      }
      case VIDIOC_QBUF: {
        auto* b = static_cast<v4l2_buffer*>(arg);
        if (b->index >= d.buffers.size() ||
            std::find(d.queued.begin(), d.queued.end(), b->index) != d.queued.end() ||
            std::find(d.done.begin(), d.done.end(), b->index) != d.done.end())
          return EINVAL;
        d.queued.push_back(b->index);
        if (!d.streaming) d.log.push_back("QBUF " + std::to_string(b->index));
        return 0;
      }
      case VIDIOC_DQBUF: {
        auto* b = static_cast<v4l2_buffer*>(arg);
        if (d.done.empty()) return EAGAIN;
        b->index = d.done.front();
        d.done.pop_front();
        b->bytesused = d.bytes_used[b->index];
        b->flags = d.flags[b->index];
        b->sequence = d.sequence++;
        b->timestamp.tv_sec = 100 + b->sequence;
        b->timestamp.tv_usec = 5;
        return 0;
      }
      case VIDIOC_STREAMON: d.streaming = true; d.log.push_back("STREAMON"); return 0;
      case VIDIOC_STREAMOFF:
        d.streaming = false;
        d.queued.clear();
        d.done.clear();
        d.log.push_back("STREAMOFF");
        return 0;
      default: return ENOTTY;
    }
  }

 private:
  std::shared_ptr<FakeDevice> d_;
};

// Frame content: GREY x + 2y; Y16 x * 300 + y; YUYV a uniform grey of luma 100 (U = V = 128);
// RGB24 (10, 20, 30); MJPEG a JPEG of a uniform BGR (40, 90, 200).
std::vector<uint8_t> Pattern(uint32_t fourcc, int w, int h, uint32_t) {
  std::vector<uint8_t> out;
  switch (fourcc) {
    case V4L2_PIX_FMT_GREY:
      for (int y = 0; y < h; ++y)
        for (int x = 0; x < w; ++x) out.push_back(static_cast<uint8_t>(x + 2 * y));
      return out;
    case V4L2_PIX_FMT_Y16:
      for (int y = 0; y < h; ++y)
        for (int x = 0; x < w; ++x) {
          const uint16_t v = static_cast<uint16_t>(x * 300 + y);
          out.push_back(v & 0xff);
          out.push_back(v >> 8);
        }
      return out;
    case V4L2_PIX_FMT_YUYV:
      for (int i = 0; i < w * h / 2; ++i) out.insert(out.end(), {100, 128, 100, 128});
      return out;
    case V4L2_PIX_FMT_RGB24:
      for (int i = 0; i < w * h; ++i) out.insert(out.end(), {10, 20, 30});
      return out;
    case V4L2_PIX_FMT_MJPEG: {
      const cv::Mat img(h, w, CV_8UC3, cv::Scalar(40, 90, 200));
      cv::imencode(".jpg", img, out, {cv::IMWRITE_JPEG_QUALITY, 100});
      return out;
    }
    default: return out;
  }
}

std::shared_ptr<FakeDevice> Webcam() {
  auto d = std::make_shared<FakeDevice>();
  d->formats = {{V4L2_PIX_FMT_MJPEG, {{1920, 1080}, {640, 480}}},
                {V4L2_PIX_FMT_YUYV, {{320, 240}, {640, 480}, {160, 120}}},
                {V4L2_PIX_FMT_GREY, {{640, 480}}}};
  d->frame_bytes = Pattern;
  d->SetFormat(V4L2_PIX_FMT_MJPEG, 1920, 1080);
  return d;
}

v4l2_queryctrl Control(uint32_t id, const char* name, int min, int max, int step = 1) {
  v4l2_queryctrl q{};
  q.id = id;
  std::strcpy(reinterpret_cast<char*>(q.name), name);
  q.minimum = min;
  q.maximum = max;
  q.step = step;
  q.type = V4L2_CTRL_TYPE_INTEGER;
  return q;
}

CameraOptions Options() {
  CameraOptions o;
  o.driver = CameraDriver::kV4l2;
  o.device_id = kPath;
  o.frame_timeout_ms = 50;
  o.reconnect_attempts = 1;
  return o;
}

std::unique_ptr<CameraDevice> Open(const std::shared_ptr<FakeDevice>& d, const CameraOptions& o = Options()) {
  return OpenV4l2Camera(o, std::make_unique<ScriptedIo>(d));
}

bool Logged(const FakeDevice& d, const std::string& line) {
  return std::find(d.log.begin(), d.log.end(), line) != d.log.end();
}

TEST(V4l2Camera, PicksTheBestEnumeratedFormatAtItsLargestSize) {
  auto d = Webcam();
  auto cam = Open(d);
  // Uncompressed colour (YUYV) beats MJPEG and GREY; its largest size is 640x480.
  EXPECT_TRUE(Logged(*d, "S_FMT YUYV 640x480"));
  const CameraInfo info = cam->Info();
  EXPECT_EQ(info.width, 640);
  EXPECT_EQ(info.height, 480);
  EXPECT_EQ(info.pixel_format, PixelFormat::kRgb8);
  EXPECT_EQ(info.model, "Scripted Cam");
  EXPECT_EQ(info.id, kPath);
  const Frame f = cam->Capture({});
  ASSERT_EQ(f.image.type(), CV_8UC3);
  // BT.601 limited range, no chroma: 1.164 * (100 - 16) = 97.8.
  const cv::Vec3b px = f.image.at<cv::Vec3b>(100, 100);
  for (int c = 0; c < 3; ++c) EXPECT_NEAR(px[c], 98, 1) << c;
}

TEST(V4l2Camera, SixteenBitMonoWinsWhenOffered) {
  auto d = Webcam();
  d->formats.push_back({V4L2_PIX_FMT_Y16, {{256, 128}}});
  auto cam = Open(d);
  EXPECT_TRUE(Logged(*d, "S_FMT Y16  256x128"));
  const Frame f = cam->Capture({});
  ASSERT_EQ(f.image.type(), CV_16UC1);
  EXPECT_EQ(f.bit_depth, 16);
  EXPECT_EQ(f.image.at<uint16_t>(7, 100), 100 * 300 + 7);
}

TEST(V4l2Camera, RequestedFormatsRestrictTheChoice) {
  auto d = Webcam();
  CameraOptions o = Options();
  o.pixel_format = PixelFormat::kMono8;
  {
    auto cam = Open(d, o);
    EXPECT_TRUE(Logged(*d, "S_FMT GREY 640x480"));
    const Frame f = cam->Capture({});
    ASSERT_EQ(f.image.type(), CV_8UC1);
    EXPECT_EQ(f.image.at<uint8_t>(10, 20), 20 + 2 * 10);
  }
  o.pixel_format = PixelFormat::kMono16;  // no Y16 on this device
  try {
    Open(d, o);
    FAIL() << "no error";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("Mono16"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("YUYV"), std::string::npos) << "lists what is offered: " << e.what();
  }
  o.pixel_format = PixelFormat::kBayerRg8;
  EXPECT_THROW(Open(d, o), InputError);
}

TEST(V4l2Camera, MjpegIsDecoded) {
  auto d = Webcam();
  d->formats = {{V4L2_PIX_FMT_MJPEG, {{320, 240}}}};
  auto cam = Open(d);
  const Frame f = cam->Capture({});
  ASSERT_EQ(f.image.type(), CV_8UC3);
  ASSERT_EQ(f.image.size(), cv::Size(320, 240));
  const cv::Vec3b px = f.image.at<cv::Vec3b>(120, 160);
  EXPECT_NEAR(px[0], 40, 3);
  EXPECT_NEAR(px[1], 90, 3);
  EXPECT_NEAR(px[2], 200, 3);
}

TEST(V4l2Camera, RoiSizeSelectsAFrameSizeAndOffsetsCrop) {
  auto d = Webcam();
  CameraOptions o = Options();
  o.pixel_format = PixelFormat::kMono8;
  d->formats = {{V4L2_PIX_FMT_GREY, {{640, 480}, {320, 240}}}};
  o.roi = {0, 0, 320, 240};
  {
    auto cam = Open(d, o);
    EXPECT_TRUE(Logged(*d, "S_FMT GREY 320x240"));
  }
  o.roi = {16, 8, 100, 50};  // not a frame size: the largest, cropped in software
  auto cam = Open(d, o);
  EXPECT_TRUE(Logged(*d, "S_FMT GREY 640x480"));
  EXPECT_EQ(cam->Info().width, 100);
  const Frame f = cam->Capture({});
  ASSERT_EQ(f.image.size(), cv::Size(100, 50));
  EXPECT_EQ(f.image.at<uint8_t>(0, 0), 16 + 2 * 8);
  EXPECT_EQ(f.image.at<uint8_t>(49, 99), static_cast<uint8_t>(115 + 2 * 57));
  cam.reset();
  o.roi = {600, 0, 100, 0};
  EXPECT_THROW(Open(d, o), InputError);
  EXPECT_FALSE(d->open);
}

TEST(V4l2Camera, WhatTheDriverSetIsWhatIsUsed) {
  auto d = Webcam();
  d->formats = {{V4L2_PIX_FMT_GREY, {}}};  // no size enumeration: the current size is kept
  d->SetFormat(V4L2_PIX_FMT_GREY, 80, 60);
  auto cam = Open(d);
  EXPECT_TRUE(Logged(*d, "S_FMT GREY 80x60"));
  EXPECT_EQ(cam->Capture({}).image.size(), cv::Size(80, 60));
  cam.reset();
  auto e = Webcam();
  e->substitute_fourcc = V4L2_PIX_FMT_MJPEG;  // a driver that ignores the requested format
  try {
    Open(e);
    FAIL() << "no error";
  } catch (const CameraError& err) {
    EXPECT_NE(std::string(err.what()).find("MJPG"), std::string::npos) << err.what();
    EXPECT_NE(std::string(err.what()).find(kPath), std::string::npos) << err.what();
  }
  EXPECT_FALSE(e->open) << "the device is closed after a failed open";
  EXPECT_EQ(e->mapped, 0);
}

TEST(V4l2Camera, MmapBufferCycle) {
  auto d = Webcam();
  d->max_buffers = 3;  // asks for 4 (stream_buffers), is granted 3
  auto cam = Open(d);
  const std::vector<std::string> setup = {"REQBUFS 3", "QUERYBUF 0", "mmap 0", "QUERYBUF 1", "mmap 1", "QUERYBUF 2",
                                          "mmap 2", "QBUF 0", "QBUF 1", "QBUF 2", "STREAMON"};
  auto start = std::find(d->log.begin(), d->log.end(), "REQBUFS 3");
  ASSERT_NE(start, d->log.end());
  EXPECT_EQ(std::vector<std::string>(start, start + setup.size()), setup);
  uint64_t last = 0;
  for (int i = 0; i < 10; ++i) {  // more frames than buffers: each goes back to the driver
    const Frame f = cam->Capture({});
    if (i > 0) {
      EXPECT_GT(f.frame_id, last);
    }
    last = f.frame_id;
    EXPECT_EQ(d->queued.size() + d->done.size(), 3u);
  }
  EXPECT_EQ(cam->Stats().frames, 10u);
  cam.reset();
  EXPECT_TRUE(Logged(*d, "STREAMOFF"));
  EXPECT_TRUE(Logged(*d, "REQBUFS 0"));
  EXPECT_EQ(d->mapped, 0);
  EXPECT_FALSE(d->open);
}

TEST(V4l2Camera, ExposureAndGainControls) {
  auto d = Webcam();
  d->controls[V4L2_CID_EXPOSURE_AUTO] = Control(V4L2_CID_EXPOSURE_AUTO, "Auto Exposure", 0, 3);
  d->controls[V4L2_CID_EXPOSURE_ABSOLUTE] = Control(V4L2_CID_EXPOSURE_ABSOLUTE, "Exposure", 1, 5000);
  d->controls[V4L2_CID_GAIN] = Control(V4L2_CID_GAIN, "Gain", 0, 100);
  CameraOptions o = Options();
  o.exposure_us = 20000;
  o.gain_db = 12;
  auto cam = Open(d, o);
  EXPECT_TRUE(Logged(*d, "S_CTRL Auto Exposure=" + std::to_string(V4L2_EXPOSURE_MANUAL)));
  EXPECT_TRUE(Logged(*d, "S_CTRL Exposure=200"));  // 100 us units
  EXPECT_TRUE(Logged(*d, "S_CTRL Gain=12"));
  Frame f = cam->Capture({});
  EXPECT_DOUBLE_EQ(f.exposure_us, 20000);
  EXPECT_DOUBLE_EQ(f.gain_db, 12);
  EXPECT_EQ(cam->Info().gain_unit, "raw");
  cam->Apply({5000.0, 40.0});
  f = cam->Capture({});
  EXPECT_DOUBLE_EQ(f.exposure_us, 5000);
  EXPECT_DOUBLE_EQ(f.gain_db, 40);
  try {
    cam->Apply({600000.0, std::nullopt});  // 6000 > 5000 units
    FAIL() << "no error";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("exposure_us"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("500000"), std::string::npos) << "names the range: " << e.what();
  }
  EXPECT_THROW(cam->Apply({1000.0, 101.0}), InputError);
  EXPECT_DOUBLE_EQ(cam->Capture({}).exposure_us, 5000) << "a refused Apply changes nothing";
}

TEST(V4l2Camera, MissingControlsAreRefusedOnlyWhenAskedFor) {
  auto d = Webcam();  // no controls at all
  auto cam = Open(d);
  EXPECT_NO_THROW(cam->Capture({}));
  EXPECT_THROW(cam->Apply({1000.0, std::nullopt}), InputError);
  EXPECT_THROW(cam->Apply({std::nullopt, 1.0}), InputError);
  EXPECT_NO_THROW(cam->Apply({}));
}

TEST(V4l2Camera, TimeoutCorruptAndShortFramesAreCameraErrors) {
  auto d = Webcam();
  auto cam = Open(d);
  d->stall = true;
  try {
    cam->Capture({});
    FAIL() << "no error";
  } catch (const CameraError& e) {
    EXPECT_NE(std::string(e.what()).find("frame_timeout_ms"), std::string::npos) << e.what();
  }
  EXPECT_TRUE(cam->Info().connected) << "a timeout is not a disconnect";
  d->stall = false;
  d->corrupt_next = true;
  EXPECT_THROW(cam->Capture({}), CameraError);
  d->truncate_next = 100;
  EXPECT_THROW(cam->Capture({}), CameraError);
  EXPECT_NO_THROW(cam->Capture({}));
  const CameraStats s = cam->Stats();
  EXPECT_EQ(s.errors, 3u);
  EXPECT_EQ(s.incomplete_frames, 2u);
  EXPECT_EQ(s.frames, 1u);
  EXPECT_NE(s.last_error.find(kPath), std::string::npos) << s.last_error;
}

TEST(V4l2Camera, UnpluggedThenReconnected) {
  auto d = Webcam();
  auto cam = Open(d);
  ASSERT_NO_THROW(cam->Capture({}));
  d->present = false;
  EXPECT_THROW(cam->Capture({}), CameraError);
  EXPECT_FALSE(cam->Info().connected);
  EXPECT_EQ(d->mapped, 0) << "buffers are released when the device goes";
  EXPECT_THROW(cam->Capture({}), CameraError);  // reconnect fails while it is gone
  EXPECT_THROW(cam->Reconnect(), CameraError);
  d->present = true;
  const Frame f = cam->Capture({});  // re-opens by itself
  EXPECT_FALSE(f.image.empty());
  EXPECT_TRUE(cam->Info().connected);
  EXPECT_EQ(cam->Stats().reconnects, 1u);
  cam->Reconnect();
  EXPECT_EQ(cam->Stats().reconnects, 2u);
  EXPECT_NO_THROW(cam->Capture({}));
}

TEST(V4l2Camera, RefusesDevicesThatCannotStream) {
  auto d = Webcam();
  d->caps = V4L2_CAP_VIDEO_CAPTURE | V4L2_CAP_READWRITE;
  EXPECT_THROW(Open(d), CameraError);
  d->caps = V4L2_CAP_VIDEO_OUTPUT | V4L2_CAP_STREAMING;
  EXPECT_THROW(Open(d), CameraError);
  d->present = false;
  EXPECT_THROW(Open(d), CameraError);
}

TEST(V4l2Discovery, ListsCaptureDevices) {
  auto d = Webcam();
  ScriptedIo io(d);
  const auto found = DiscoverV4l2Cameras(&io, {"/dev/video0", kPath});
  ASSERT_EQ(found.size(), 1u);
  EXPECT_EQ(found[0].id, kPath);
  EXPECT_EQ(found[0].driver, CameraDriver::kV4l2);
  EXPECT_EQ(found[0].model, "Scripted Cam");
  EXPECT_FALSE(d->open);
}

TEST(DecodeV4l2Frame, ConversionsAndErrors) {
  const std::vector<uint8_t> yuyv = {16, 128, 235, 128};  // black and white
  const cv::Mat m = DecodeV4l2Frame(V4L2_PIX_FMT_YUYV, yuyv.data(), yuyv.size(), 2, 1, 0, "dev");
  EXPECT_LE(m.at<cv::Vec3b>(0, 0)[0], 20);
  EXPECT_GE(m.at<cv::Vec3b>(0, 1)[0], 230);
  const std::vector<uint8_t> y16 = {0x34, 0x12};
  EXPECT_EQ(DecodeV4l2Frame(V4L2_PIX_FMT_Y16, y16.data(), 2, 1, 1, 0, "dev").at<uint16_t>(0, 0), 0x1234);
  const std::vector<uint8_t> junk(100, 7);
  EXPECT_THROW(DecodeV4l2Frame(V4L2_PIX_FMT_MJPEG, junk.data(), junk.size(), 4, 4, 0, "dev"), CameraError);
  EXPECT_THROW(DecodeV4l2Frame(V4L2_PIX_FMT_GREY, junk.data(), 10, 4, 4, 0, "dev"), CameraError);
  EXPECT_THROW(DecodeV4l2Frame(V4L2_PIX_FMT_NV12, junk.data(), junk.size(), 4, 4, 0, "dev"), CameraError);
  EXPECT_EQ(FourccName(V4L2_PIX_FMT_YUYV), "YUYV");
}

}  // namespace
}  // namespace glint
