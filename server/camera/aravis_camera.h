#pragma once
// GigE Vision and USB3 Vision cameras through Aravis 0.8 (the Aravis headers stay
// in aravis_camera.cc). Not thread-safe (see CameraDevice): one owner thread.
//
// device_id: an Aravis device id ("Vendor-Model-Serial", as DiscoverCameras lists),
// a GigE camera's IP address (opened directly, no broadcast), or empty (the first
// camera found). Capture arms a software trigger per call (or, with
// CameraOptions::streaming or on a camera without a software trigger, returns the
// next free-running frame); the stream keeps a pool of stream_buffers buffers.
// A camera that stops answering (control lost, trigger or frame timeout with a
// failing register read) is marked disconnected; the next Capture re-opens it
// (reconnect_attempts times) by the same id.
#include <memory>
#include <string>
#include <vector>

#include "server/camera/camera_device.h"

namespace glint {

// Every Aravis camera on every interface (GigE discovery broadcasts on all of them).
std::vector<CameraInfo> DiscoverAravisCameras();

// Asks the GigE Vision cameras at these IP addresses directly (unicast, no
// broadcast); those that answer are listed, with `id` the address.
std::vector<CameraInfo> DiscoverAravisCameras(const std::vector<std::string>& addresses);

std::unique_ptr<CameraDevice> OpenAravisCamera(const CameraOptions& options);

}  // namespace glint
