// libFuzzer target: an OpenCV calibration YAML (what marrt-client --calibration and the server's
// tools read) through ParseCalibrationYaml. Must never crash or allocate by what the file claims.
#include <cstddef>
#include <cstdint>
#include <string>

#include "server/core/camera/calibration_io.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  (void)marrt::ParseCalibrationYaml(text, "fuzz.yaml", 640, 480);
  return 0;
}
