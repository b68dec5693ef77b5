// libFuzzer target: a frame from the network. The first byte chooses the path: a serialized
// v1::Frame through the service's header checks and decode (TrackReactor::HandleFrame, then the
// worker), or the bytes as JPEG / PNG data straight into the decoder, or a raw image whose
// format, size and stride come from the next bytes. Must never crash, hang or allocate beyond
// the limits (512 x 512).
#include <cstddef>
#include <cstdint>

#include <google/protobuf/stubs/logging.h>

#include "marrt/v1/marrt.pb.h"
#include "media/image_decoder.h"
#include "media/pixel_format.h"
#include "server/service/frame_proto.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  // protobuf logs every string field that is not UTF-8; at fuzzing rates that is most of the time.
  static const bool quiet = [] {
    google::protobuf::SetLogHandler(nullptr);
    return true;
  }();
  (void)quiet;
  if (size < 1) return 0;
  marrt::ImageLimits limits;
  limits.max_width = 512;
  limits.max_height = 512;
  const uint8_t mode = data[0] % 4;
  ++data;
  --size;
  switch (mode) {
    case 0: {
      marrt::v1::Frame frame;
      if (!frame.ParseFromArray(data, static_cast<int>(size))) return 0;
      marrt::CameraIntrinsics camera;
      camera.width = 320;
      camera.height = 240;
      camera.fx = camera.fy = 277;
      camera.cx = 160;
      camera.cy = 120;
      marrt::OpenLimits open_limits;
      open_limits.image = limits;
      open_limits.max_frame_bytes = 1 << 20;
      if (!marrt::ValidateFrame(frame, camera, open_limits).ok()) return 0;
      (void)marrt::FrameToImage(frame, limits, marrt::DecodeTarget::kGray);
      (void)marrt::FrameToImage(frame, limits, marrt::DecodeTarget::kBgr);
      return 0;
    }
    case 1:
    case 2: {
      const marrt::ImageCodec codec = mode == 1 ? marrt::ImageCodec::kJpeg : marrt::ImageCodec::kPng;
      if (!marrt::PeekImageHeader(codec, data, size, "frame").ok()) return 0;
      (void)marrt::DecodeImage(codec, data, size, marrt::DecodeTarget::kGray, limits, "frame");
      (void)marrt::DecodeImage(codec, data, size, marrt::DecodeTarget::kBgr, limits, "frame");
      return 0;
    }
    default: {
      if (size < 7) return 0;
      marrt::RawImageView view;
      view.format = static_cast<marrt::PixelFormat>(data[0] % 9);
      view.width = data[1] | (data[2] << 8);
      view.height = data[3] | (data[4] << 8);
      view.stride = data[5] | (data[6] << 8);
      view.data = data + 7;
      view.size = size - 7;
      (void)marrt::ConvertToGray(view, limits, "frame.raw");
      (void)marrt::ConvertToBgr(view, limits, "frame.raw");
      return 0;
    }
  }
}
