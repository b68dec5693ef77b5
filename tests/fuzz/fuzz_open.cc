// libFuzzer target: an open message from the network (any bytes as a serialized SessionOpen)
// through the service's validation into a session configuration, as TrackReactor::HandleOpen
// does before anything is allocated. Must never crash, hang or allocate beyond the limits.
#include <cstddef>
#include <cstdint>

#include <google/protobuf/stubs/logging.h>

#include "marrt/v1/marrt.pb.h"
#include "server/service/calibration_store.h"
#include "server/service/session_config_proto.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  // protobuf logs every string field that is not UTF-8; at fuzzing rates that is most of the time.
  static const bool quiet = [] {
    google::protobuf::SetLogHandler(nullptr);
    return true;
  }();
  (void)quiet;
  static const marrt::PipelineOptions* defaults = new marrt::PipelineOptions();
  static marrt::CalibrationStore* store = [] {
    auto* s = new marrt::CalibrationStore();
    marrt::CameraIntrinsics cam;
    cam.width = 640;
    cam.height = 480;
    cam.fx = cam.fy = 500;
    cam.cx = 320;
    cam.cy = 240;
    s->Put("stored", cam);
    return s;
  }();
  marrt::OpenLimits limits;
  limits.image.max_width = 1024;
  limits.image.max_height = 1024;
  limits.max_models = 4;
  limits.max_mesh_bytes = 1 << 20;
  marrt::v1::SessionOpen open;
  if (!open.ParseFromArray(data, static_cast<int>(size))) return 0;
  (void)marrt::SessionConfigFromProto(open, *defaults, *store, limits);
  return 0;
}
