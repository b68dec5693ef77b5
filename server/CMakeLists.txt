# The pipeline core (no gRPC, no protobuf, no GStreamer), the service and marrt-server (frame
# decoding and the GStreamer sources are media/'s, shared with marrt-client).
# Dependency rule, enforced here: util <- camera, preprocess <- track <- understand <- map,
# register <- pipeline <- service <- main.

marrt_add_library(marrt_core_util
  SRCS core/util/trajectory_io.cc core/util/timing.cc core/util/field_error.cc core/util/bounded_file.cc
       core/util/thread_priority.cc
  DEPS Eigen3::Eigen absl::status absl::statusor absl::strings absl::cord absl::synchronization glog::glog Threads::Threads)

marrt_add_library(marrt_core_camera
  SRCS core/camera/camera_intrinsics.cc core/camera/calibration_io.cc core/camera/point_rectifier.cc core/camera/rolling_shutter.cc
       core/camera/board_detector.cc core/camera/board_calibrator.cc core/camera/frame_rectifier.cc
  DEPS marrt_core_util opencv_core opencv_calib3d opencv_imgproc opencv_aruco yaml-cpp)



# Headless EGL + OpenGL ES context (Mesa surfaceless on CPUs, EGL device on NVIDIA): used by the
# Inserter (thesis 4.5.3) and by the synthetic scene renderer in tools/synth.
if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/core/register/egl_context.cc)
  marrt_add_library(marrt_core_egl
    SRCS core/register/egl_context.cc core/register/gl_util.cc
    DEPS marrt_core_util PkgConfig::EGL PkgConfig::GLES)
endif()

# The Inserter's side of the Register (thesis 4.5.3): MoViC's GL conventions (the OpenGL matrices
# of each model), meshes and their OBJ/PLY readers, the EGL renderer (occlusion by the real
# depth, composited over the frame) and JPEG encoding; used by the synthetic renderer too.
marrt_add_library(marrt_core_render
  SRCS core/register/model_view.cc core/register/mesh.cc core/register/obj_reader.cc core/register/ply_reader.cc core/register/inserter.cc core/register/jpeg_encoder.cc
  DEPS marrt_core_egl marrt_core_camera marrt_core_util opencv_core opencv_imgproc opencv_imgcodecs
       absl::status absl::statusor absl::strings absl::flat_hash_map)

marrt_add_library(marrt_core_track
  SRCS core/track/feature_extractor.cc core/track/feature_matcher.cc core/track/shi_tomasi.cc core/track/orb_describer.cc core/track/anchored_refiner.cc
  DEPS Eigen3::Eigen marrt_core_preprocess_modules opencv_core opencv_imgproc opencv_video opencv_features2d)

marrt_add_library(marrt_core_understand
  SRCS core/understand/triangulation.cc core/understand/relative_pose_refiner.cc core/understand/robust_estimation.cc core/understand/two_view_initializer.cc
       core/understand/pnp_estimator.cc core/understand/pure_rotation_estimator.cc
       core/understand/randomizer.cc core/understand/sampler.cc core/understand/valen_sampler.cc
       core/understand/hypothesis_evaluator.cc core/understand/robust_options.cc core/understand/robust_report.cc
       core/understand/preemption_schedule.cc core/understand/preemption_table.cc
       core/understand/ransac.cc core/understand/preemptive_ransac.cc
       core/understand/solvers/dlt.cc core/understand/solvers/essential_matrix.cc
       core/understand/solvers/essential_5pt.cc core/understand/solvers/fundamental_8pt.cc
       core/understand/solvers/homography_4pt.cc core/understand/solvers/p3p.cc
       core/understand/solvers/absolute_pose_refiner.cc
       core/understand/estimators/correspondence_check.cc core/understand/estimators/essential_estimator.cc
       core/understand/estimators/fundamental_estimator.cc core/understand/estimators/homography_estimator.cc
       core/understand/estimators/absolute_pose_estimator.cc core/understand/estimators/plane_estimator.cc
       core/understand/estimators/rotation_estimator.cc
       core/understand/dominant_planes.cc
       core/understand/pose/essential_decomposition.cc core/understand/pose/homography_decomposition.cc
       core/understand/pose/model_selection.cc core/understand/pose/pose_estimator.cc
  DEPS marrt_core_track marrt_core_camera opencv_calib3d Ceres::ceres)

# Register (thesis 4.5): DeEst, anchors and the virtual scene, with the Inserter's side above.
marrt_add_library(marrt_core_register
  SRCS core/register/depth_estimator.cc core/register/depth_reprojector.cc core/register/anchor_placer.cc
       core/register/depth_codec.cc core/register/virtual_scene.cc
  DEPS marrt_core_render marrt_core_understand marrt_core_camera opencv_calib3d opencv_imgproc opencv_imgcodecs)

# The map (thesis 4.4.7): points, keyframes with their descriptors, scale state and ids in one
# Map, and the algorithms on it: relocalisation, culling, local bundle adjustment, the archive of
# maps left at shot boundaries, the snapshot joining cameras share, loop closure (place index,
# detection, pose graph, closing, its thread).
marrt_add_library(marrt_core_map
  SRCS core/map/map.cc core/map/map_point_culler.cc core/map/map_archive.cc core/map/relocalizer.cc
       core/map/local_bundle_adjuster.cc core/map/map_delta.cc core/map/place_index.cc
       core/map/loop_detector.cc core/map/pose_graph.cc core/map/loop_closure.cc core/map/loop_closer.cc
  DEPS marrt_core_understand marrt_core_track marrt_core_camera absl::synchronization Ceres::ceres)

marrt_add_library(marrt_core_pipeline
  SRCS core/pipeline/pipeline_options.cc core/pipeline/frame_preprocessor.cc core/pipeline/tracker_phase.cc
       core/pipeline/tracking_pipeline.cc core/pipeline/scale_calibrator.cc core/pipeline/depth_mapper.cc
       core/pipeline/ar_register.cc core/pipeline/session.cc core/pipeline/pose_history.cc core/pipeline/window_reviser.cc
  DEPS marrt_core_map marrt_core_understand marrt_core_register marrt_core_preprocess_modules)


# The gRPC service: reactors, sessions, proto <-> core conversion.
marrt_add_library(marrt_service
  SRCS service/service_metrics.cc service/session_registry.cc service/session_config_proto.cc service/frame_proto.cc
       service/response_proto.cc
       service/session_worker.cc service/track_reactor.cc service/calibrate_reactor.cc service/ingest_reactor.cc
       service/marrt_service.cc service/auth_tokens.cc service/grpc_server.cc service/metrics_exporter.cc service/server_config.cc
       service/log_setup.cc service/cpu_load.cc service/capacity_guard.cc service/session_affinity.cc
       service/tracking_executor.cc
  DEPS marrt_core_pipeline marrt_media marrt_media_gst marrt_proto marrt_version gRPC::grpc++_reflection
       prometheus-cpp::pull yaml-cpp absl::synchronization)

# The WebSocket side (--http-listen): /v1/track bridged to the service's own Track stream, and
# the web page's files; civetweb is Debian's (libcivetweb-dev, which prometheus-cpp-dev pulls in).
# TLS: civetweb loads OpenSSL by the names libssl.so / libcrypto.so and needs one function OpenSSL
# 3 dropped; these two libraries (service/civetweb_openssl3/) carry those sonames and are loaded
# from <bin>/../lib/marrt before civetweb starts TLS.
find_package(civetweb CONFIG REQUIRED)
find_package(OpenSSL REQUIRED)
add_library(marrt_civetweb_ssl SHARED service/civetweb_openssl3/ssl_compat.c)
add_library(marrt_civetweb_crypto SHARED service/civetweb_openssl3/crypto_compat.c)
target_link_libraries(marrt_civetweb_ssl PRIVATE OpenSSL::SSL)
target_link_libraries(marrt_civetweb_crypto PRIVATE OpenSSL::Crypto)
foreach(compat marrt_civetweb_ssl marrt_civetweb_crypto)
  set_target_properties(${compat} PROPERTIES LIBRARY_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/lib/marrt NO_SONAME ON)
endforeach()
target_link_options(marrt_civetweb_ssl PRIVATE -Wl,-soname,libssl.so -Wl,--no-as-needed)
target_link_options(marrt_civetweb_crypto PRIVATE -Wl,-soname,libcrypto.so -Wl,--no-as-needed)
marrt_add_library(marrt_websocket
  SRCS service/websocket_gateway.cc
  DEPS marrt_service marrt_proto marrt_core_util civetweb::civetweb OpenSSL::SSL absl::synchronization absl::strings glog::glog
       ${CMAKE_DL_LIBS})
add_dependencies(marrt_websocket marrt_civetweb_ssl marrt_civetweb_crypto)

marrt_add_executable(marrt-server
  SRCS main.cc thread_stack_floor.cc
  DEPS marrt_service marrt_websocket absl::flags absl::flags_parse absl::flags_usage ${CMAKE_DL_LIBS})

# Pre-processor modules (thesis 4.2): ViDein, HEqual, ICon, IGraC, ShaCal, DiEst, ShoBouD, FraDe.
marrt_add_library(marrt_core_preprocess_modules
  SRCS core/preprocess/deinterlacer.cc core/preprocess/histogram_equalizer.cc core/preprocess/image_convolver.cc
       core/preprocess/gradient_calculator.cc core/preprocess/sharpness.cc core/preprocess/disparity_estimator.cc
       core/preprocess/shot_boundary_detector.cc core/preprocess/frame_decimator.cc
  DEPS marrt_core_util opencv_core opencv_imgproc absl::str_format glog::glog)


