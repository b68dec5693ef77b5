# The synthetic scene renderer (headless OpenGL ES 3 via marrt_core_egl) and its CLI marrt-synth.
# Used by the client (--source synthetic:...), the evaluator, the tests, the benchmarks and the demo.

marrt_add_library(marrt_synth
  SRCS procedural_texture.cc scene.cc street_scene.cc scenario.cc gl_scene_renderer.cc image_degradation.cc camera_shutter.cc lens_distortion.cc
       synthetic_sequence.cc sequence_writer.cc
  DEPS marrt_core_egl marrt_core_render marrt_core_camera marrt_core_util opencv_core opencv_imgproc opencv_imgcodecs opencv_calib3d
       absl::status absl::statusor absl::strings)

marrt_add_executable(marrt-synth SRCS synth_main.cc DEPS marrt_synth marrt_version)
