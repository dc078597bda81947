#pragma once
// GigE Vision and USB3 Vision cameras through Aravis 0.8 (the Aravis headers stay
// in aravis_camera.cc). Not thread-safe (see CameraDevice): one owner thread.
//
// device_id: an Aravis device id ("Vendor-Model-Serial", as DiscoverCameras lists),
// a GigE camera's IP address (opened directly, no broadcast), or empty (the first
// camera found). A GigE camera named by its id is opened by the address discovery
// lists for it, so the stream arrives on the interface that routes to it (opened by
// id, Aravis used the interface the discovery answer came in on: for a camera on the
// loopback, eth0, where none of its packets arrived). packet_size 0 is negotiated for
// the path (the camera's test packets, else the route's MTU within GevSCPSPacketSize's
// range); the UDP socket buffer is sized to the payload. Capture fires one software trigger (CameraOptions::acquisition
// kTriggered; cameras without one fall back to SingleFrame), starts a SingleFrame
// acquisition, or returns the next complete free-running frame (kStreaming); the stream
// keeps a pool of stream_buffers buffers, and frames left from before a request
// are dropped.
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
