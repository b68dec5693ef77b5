# The synthetic scene renderer (headless OpenGL ES 3 via marrt_core_egl), its CLI marrt-synth and
# its tests. Used by the evaluator, the end-to-end tests, the benchmarks and the demo.

marrt_add_library(marrt_synth
  SRCS procedural_texture.cc scene.cc scenario.cc gl_scene_renderer.cc image_degradation.cc lens_distortion.cc
       synthetic_sequence.cc sequence_writer.cc
  DEPS marrt_core_egl marrt_core_render marrt_core_camera marrt_core_util opencv_core opencv_imgproc opencv_imgcodecs opencv_calib3d
       absl::status absl::statusor absl::strings)

marrt_add_executable(marrt-synth SRCS synth_main.cc DEPS marrt_synth marrt_version)

if(MARRT_BUILD_TESTS)
  marrt_add_test(synth_test SRCS synth_test.cc DEPS marrt_synth LABELS unit TIMEOUT 120)
endif()
