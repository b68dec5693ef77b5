# Unit tests of server/core, one test per core unit, mirroring the source tree.

marrt_add_test(trajectory_io_test
  SRCS util/trajectory_io_test.cc
  DEPS marrt_core_util
  LABELS unit TIMEOUT 30)

marrt_add_test(calibration_io_test
  SRCS camera/calibration_io_test.cc
  DEPS marrt_core_camera
  LABELS unit TIMEOUT 30)


marrt_add_test(understand_test
  SRCS understand/understand_test.cc
  DEPS marrt_core_understand
  LABELS unit TIMEOUT 60)

# The pure-rotation estimator and its robust facade (the tracker's ROTATION_ONLY poses).
marrt_add_test(rotation_estimator_test
  SRCS understand/rotation_estimator_test.cc
  DEPS marrt_core_understand
  LABELS unit TIMEOUT 30)

marrt_add_test(motion_model_test
  SRCS pipeline/motion_model_test.cc
  DEPS marrt_core_util
  LABELS unit TIMEOUT 30)

marrt_add_test(thread_priority_test
  SRCS util/thread_priority_test.cc
  DEPS marrt_core_util
  LABELS threads TIMEOUT 30)

marrt_add_test(latest_mailbox_test
  SRCS util/latest_mailbox_test.cc
  DEPS marrt_core_util
  LABELS unit TIMEOUT 30)

# The core on rendered sequences (renders with EGL; a few seconds).
marrt_add_test(tracking_pipeline_test
  SRCS pipeline/tracking_pipeline_test.cc
  DEPS marrt_core_pipeline marrt_synth marrt_eval
  LABELS unit TIMEOUT 300)

# The core on the rendered drive: forward motion, a turn, features leaving the view (renders once).
marrt_add_test(drive_test
  SRCS pipeline/drive_test.cc
  DEPS marrt_core_pipeline marrt_synth marrt_eval
  LABELS unit TIMEOUT 300)

# Loop closure in the pipeline on the rendered loop, with and without (renders once).
marrt_add_test(loop_test
  SRCS pipeline/loop_test.cc
  DEPS marrt_core_pipeline marrt_synth marrt_eval
  LABELS unit TIMEOUT 300)

# FeEx (Shi-Tomasi, FAST, ORB) and FeaM (KLT with forward-backward and ZMCC checks) on rendered frames.
marrt_add_test(feature_tracking_test
  SRCS track/feature_tracking_test.cc
  DEPS marrt_core_track marrt_synth
  LABELS unit TIMEOUT 60)

# Tracks aligned against their birth patches: exact under known affine warps and an exposure
# change, no drift over a 1.5x zoom where KLT alone drifts, occlusions refused.
marrt_add_test(anchored_refiner_test
  SRCS track/anchored_refiner_test.cc
  DEPS marrt_core_track marrt_synth
  LABELS unit TIMEOUT 60)

# The map: keyframe retention, released points, covisibility, rescaling, described copies, ids.
marrt_add_test(map_test
  SRCS map/map_test.cc
  DEPS marrt_core_map
  LABELS unit TIMEOUT 30)

# outputs.map's deltas: whole map once, then changes; colours; the per-update cap.
marrt_add_test(map_delta_test
  SRCS map/map_delta_test.cc
  DEPS marrt_core_map
  LABELS unit TIMEOUT 30)

marrt_add_test(map_point_culler_test
  SRCS map/map_point_culler_test.cc
  DEPS marrt_core_map
  LABELS unit TIMEOUT 30)

# Local bundle adjustment on a window with exact ground truth.
marrt_add_test(local_bundle_adjuster_test
  SRCS map/local_bundle_adjuster_test.cc
  DEPS marrt_core_map
  LABELS threads TIMEOUT 60)

# The core Session: a joiner waits across a reset, anchors outside the image, bad options.
marrt_add_test(session_test
  SRCS pipeline/session_test.cc
  DEPS marrt_core_pipeline
  LABELS unit TIMEOUT 60)

# The poses kept for re-expression when the map's unit changes.
marrt_add_test(pose_history_test
  SRCS pipeline/pose_history_test.cc
  DEPS marrt_core_pipeline
  LABELS unit TIMEOUT 30)

# The tracker's phases: every transition of the table in tracker_phase.h.
marrt_add_test(tracker_phase_test
  SRCS pipeline/tracker_phase_test.cc
  DEPS marrt_core_pipeline
  LABELS unit TIMEOUT 30)

# FeEx's Shi-Tomasi on the frame's shared derivatives against cv::goodFeaturesToTrack, on rendered frames.
marrt_add_test(shi_tomasi_test
  SRCS track/shi_tomasi_test.cc
  DEPS marrt_core_track marrt_synth
  LABELS unit TIMEOUT 120)

# SCal: metric scale from a board, a known distance, the camera height (no rendering).
marrt_add_test(scale_calibrator_test
  SRCS pipeline/scale_calibrator_test.cc
  DEPS marrt_core_pipeline
  LABELS unit TIMEOUT 60)

marrt_add_test(board_calibrator_test
  SRCS camera/board_calibrator_test.cc
  DEPS marrt_core_camera opencv_imgcodecs
  LABELS unit TIMEOUT 60)

# Scene Understander robust-estimation framework: Randomizer, samplers (uniform, weighted,
# VALEN), the preemption schedule of tables D.1–D.3, and the schemes on a toy estimator.
marrt_add_test(randomizer_test
  SRCS understand/randomizer_test.cc
  DEPS marrt_core_understand
  LABELS unit TIMEOUT 30)

marrt_add_test(sampler_test
  SRCS understand/sampler_test.cc
  DEPS marrt_core_understand
  LABELS unit TIMEOUT 30)

marrt_add_test(preemption_test
  SRCS understand/preemption_test.cc
  DEPS marrt_core_understand
  LABELS unit TIMEOUT 30)

marrt_add_test(robust_schemes_test
  SRCS understand/robust_schemes_test.cc
  DEPS marrt_core_understand
  LABELS unit TIMEOUT 60)

# Pre-processor modules (thesis 4.2): ViDein, HEqual, ICon, IGraC, ShaCal, DiEst, ShoBouD, FraDe.
marrt_add_test(deinterlacer_test
  SRCS preprocess/deinterlacer_test.cc
  DEPS marrt_core_preprocess_modules marrt_synth
  LABELS unit TIMEOUT 60)

marrt_add_test(histogram_equalizer_test
  SRCS preprocess/histogram_equalizer_test.cc
  DEPS marrt_core_preprocess_modules marrt_synth opencv_features2d
  LABELS unit TIMEOUT 60)

marrt_add_test(image_convolver_test
  SRCS preprocess/image_convolver_test.cc
  DEPS marrt_core_preprocess_modules
  LABELS unit TIMEOUT 30)

marrt_add_test(gradient_calculator_test
  SRCS preprocess/gradient_calculator_test.cc
  DEPS marrt_core_preprocess_modules
  LABELS unit TIMEOUT 30)

marrt_add_test(sharpness_test
  SRCS preprocess/sharpness_test.cc
  DEPS marrt_core_preprocess_modules marrt_synth
  LABELS unit TIMEOUT 60)

marrt_add_test(disparity_estimator_test
  SRCS preprocess/disparity_estimator_test.cc
  DEPS marrt_core_preprocess_modules marrt_synth
  LABELS unit TIMEOUT 60)

marrt_add_test(shot_boundary_detector_test
  SRCS preprocess/shot_boundary_detector_test.cc
  DEPS marrt_core_preprocess_modules marrt_synth opencv_videoio
  LABELS unit TIMEOUT 60)

marrt_add_test(frame_decimator_test
  SRCS preprocess/frame_decimator_test.cc
  DEPS marrt_core_preprocess_modules marrt_synth
  LABELS unit TIMEOUT 60)

# Scene Understander solvers, estimator adapters and Pose Estimator (thesis 4.4.3–4.4.6).
marrt_add_test(solvers_test
  SRCS understand/solvers_test.cc
  DEPS marrt_core_understand
  LABELS unit TIMEOUT 60)

marrt_add_test(estimators_test
  SRCS understand/estimators_test.cc
  DEPS marrt_core_understand
  LABELS unit TIMEOUT 60)

marrt_add_test(pose_estimator_test
  SRCS understand/pose_estimator_test.cc
  DEPS marrt_core_understand
  LABELS unit TIMEOUT 60)

marrt_add_test(rolling_shutter_test
  SRCS camera/rolling_shutter_test.cc
  DEPS marrt_core_camera
  LABELS unit TIMEOUT 30)

marrt_add_test(rectifier_test
  SRCS camera/rectifier_test.cc
  DEPS marrt_core_camera opencv_imgcodecs
  LABELS unit TIMEOUT 30)

# RaR per session: whole-frame undistortion in the Pre-processor, and tracking through a known
# lens (rendered frames distorted with tools/synth/lens_distortion.h).
marrt_add_test(frame_preprocessor_test
  SRCS pipeline/frame_preprocessor_test.cc
  DEPS marrt_core_pipeline marrt_synth opencv_calib3d
  LABELS unit TIMEOUT 60)

marrt_add_test(distorted_tracking_test
  SRCS pipeline/distorted_tracking_test.cc
  DEPS marrt_core_pipeline marrt_synth marrt_eval_tracking marrt_eval
  LABELS unit TIMEOUT 300)

# DeEst against the rendered scene's exact depth (renders with EGL).
marrt_add_test(depth_estimator_test
  SRCS register/depth_estimator_test.cc
  DEPS marrt_core_register marrt_synth
  LABELS unit TIMEOUT 120)

# DeEst's matcher on the Middlebury stereo pairs in ../shared/data (skips when absent).
marrt_add_test(depth_real_data_test
  SRCS register/depth_real_data_test.cc
  DEPS marrt_core_register
  LABELS realdata TIMEOUT 60)

# Anchors: plane and depth hits against exact geometry.
marrt_add_test(anchor_placer_test
  SRCS register/anchor_placer_test.cc
  DEPS marrt_core_register
  LABELS unit TIMEOUT 30)

# The session's depth keyframes with the tracker's poses on a rendered orbit (renders with EGL).
marrt_add_test(depth_mapper_test
  SRCS pipeline/depth_mapper_test.cc
  DEPS marrt_core_pipeline marrt_synth
  LABELS threads TIMEOUT 180)

# Register (thesis 4.5): MoViC's conventions, meshes, and the Inserter on a real EGL context
# (Mesa's llvmpipe on CI: a missing context fails the test, it does not skip).
marrt_add_test(model_view_test
  SRCS register/model_view_test.cc
  DEPS marrt_core_render
  LABELS unit TIMEOUT 30)

marrt_add_test(mesh_test
  SRCS register/mesh_test.cc
  DEPS marrt_core_render
  LABELS unit TIMEOUT 30)

marrt_add_test(virtual_scene_test
  SRCS register/virtual_scene_test.cc
  DEPS marrt_core_register
  LABELS unit TIMEOUT 30)

marrt_add_test(inserter_test
  SRCS register/inserter_test.cc
  DEPS marrt_core_render marrt_synth
  LABELS unit TIMEOUT 120)

# Depth maps on the wire (PNG16 / float32).
marrt_add_test(depth_codec_test
  SRCS register/depth_codec_test.cc
  DEPS marrt_core_register
  LABELS unit TIMEOUT 30)

# Shot boundaries with archived maps: a cut to another scene starts a new map, a cut back
# relocalises into the first one (renders with EGL at 320x240; ~20 s).
marrt_add_test(cut_relocalization_test
  SRCS pipeline/cut_relocalization_test.cc
  DEPS marrt_core_pipeline marrt_synth marrt_eval
  LABELS unit TIMEOUT 120)

# A second camera joining a session's map from views far from the creator's newest keyframes
# (renders with EGL at 320x240 and 640x480; ~30 s).
marrt_add_test(join_range_test
  SRCS pipeline/join_range_test.cc
  DEPS marrt_core_pipeline marrt_synth
  LABELS unit TIMEOUT 180)

# Place recognition: the vocabulary tree and the inverted index on descriptors with known places.
marrt_add_test(place_index_test
  SRCS map/place_index_test.cc
  DEPS marrt_core_map
  LABELS unit TIMEOUT 60)

# Loop closure on a map with exact ground truth and injected drift: the pose graph, detection
# with the place index, closing (merged points, global BA), the closer's thread.
marrt_add_test(loop_closure_test
  SRCS map/loop_closure_test.cc
  DEPS marrt_core_map
  LABELS threads TIMEOUT 120)
