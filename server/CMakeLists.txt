# The pipeline core (no gRPC, no protobuf, no GStreamer), ingest, the service and marrt-server.
# Dependency rule, enforced here: util <- camera, preprocess <- track <- understand <- register
# <- pipeline <- service <- main.

marrt_add_library(marrt_core_util
  SRCS core/util/trajectory_io.cc core/util/timing.cc
  DEPS Eigen3::Eigen absl::status absl::statusor absl::strings absl::synchronization glog::glog Threads::Threads)

marrt_add_library(marrt_core_camera
  SRCS core/camera/camera_intrinsics.cc core/camera/calibration_io.cc
  DEPS marrt_core_util opencv_core)



# Headless EGL + OpenGL ES context (Mesa surfaceless on CPUs, EGL device on NVIDIA): used by the
# Inserter (thesis 4.5.3) and by the synthetic scene renderer in tests/synth.
marrt_add_library(marrt_core_egl
  SRCS core/register/egl_context.cc
  DEPS marrt_core_util PkgConfig::EGL PkgConfig::GLES)
