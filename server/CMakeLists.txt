# The pipeline core (no gRPC, no protobuf, no GStreamer), ingest, the service and marrt-server.
# Dependency rule, enforced here: util <- camera, preprocess <- track <- understand <- register
# <- pipeline <- service <- main.

marrt_add_library(marrt_core_util
  SRCS core/util/trajectory_io.cc core/util/timing.cc core/util/field_error.cc
  DEPS Eigen3::Eigen absl::status absl::statusor absl::strings absl::cord absl::synchronization glog::glog Threads::Threads)

marrt_add_library(marrt_core_camera
  SRCS core/camera/camera_intrinsics.cc core/camera/calibration_io.cc core/camera/point_rectifier.cc
       core/camera/board_calibrator.cc
  DEPS marrt_core_util opencv_core opencv_calib3d opencv_imgproc opencv_aruco)



# Headless EGL + OpenGL ES context (Mesa surfaceless on CPUs, EGL device on NVIDIA): used by the
# Inserter (thesis 4.5.3) and by the synthetic scene renderer in tests/synth.
if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/core/register/egl_context.cc)
  marrt_add_library(marrt_core_egl
    SRCS core/register/egl_context.cc
    DEPS marrt_core_util PkgConfig::EGL PkgConfig::GLES)
endif()

marrt_add_library(marrt_core_preprocess
  SRCS core/preprocess/pixel_format.cc
  DEPS marrt_core_util opencv_core opencv_imgproc)

marrt_add_library(marrt_core_track
  SRCS core/track/feature_extractor.cc core/track/feature_matcher.cc
  DEPS marrt_core_preprocess opencv_core opencv_imgproc opencv_video)

marrt_add_library(marrt_core_understand
  SRCS core/understand/triangulation.cc core/understand/relative_pose_refiner.cc core/understand/two_view_initializer.cc
       core/understand/pnp_estimator.cc
       core/understand/randomizer.cc core/understand/sampler.cc core/understand/valen_sampler.cc
       core/understand/hypothesis_evaluator.cc core/understand/robust_options.cc core/understand/robust_report.cc
       core/understand/preemption_schedule.cc core/understand/preemption_table.cc
       core/understand/ransac.cc core/understand/preemptive_ransac.cc
  DEPS marrt_core_track marrt_core_camera opencv_calib3d Ceres::ceres)

marrt_add_library(marrt_core_pipeline
  SRCS core/pipeline/pipeline_options.cc core/pipeline/tracking_pipeline.cc
  DEPS marrt_core_understand)

# Ingest: decoders for client-pushed frames (and, with the FraGra issue, GStreamer sources).
marrt_add_library(marrt_ingest
  SRCS ingest/image_decoder.cc
  DEPS marrt_core_preprocess PkgConfig::TURBOJPEG opencv_imgcodecs)

# The gRPC service: reactors, sessions, proto <-> core conversion.
marrt_add_library(marrt_service
  SRCS service/service_metrics.cc service/session_registry.cc service/proto_conversion.cc
       service/session_worker.cc service/track_reactor.cc service/calibrate_reactor.cc service/marrt_service.cc
  DEPS marrt_core_pipeline marrt_ingest marrt_proto absl::synchronization)
target_compile_definitions(marrt_service PUBLIC MARRT_VERSION="${PROJECT_VERSION}")

marrt_add_executable(marrt-server
  SRCS main.cc
  DEPS marrt_service gRPC::grpc++_reflection absl::flags absl::flags_parse absl::flags_usage)
