# marrt-bench: one executable, one file per subcommand (see bench_command.h). Subcommand files
# are linked whole so their static registrations run.
set(MARRT_BENCH_COMMAND_SRCS)
foreach(cmd preemption solvers ransac tracking register)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${cmd}_bench.cc)
    list(APPEND MARRT_BENCH_COMMAND_SRCS ${cmd}_bench.cc)
  endif()
endforeach()

# OpenGV (Debian's libopengv-dev) and OpenCV are the baselines `marrt-bench solvers` times ours against;
# `marrt-bench tracking` runs the whole pipeline on rendered sequences (marrt_synth) against the
# OpenCV-only VO of marrt_eval_tracking.
find_package(opengv REQUIRED)

marrt_add_executable(marrt-bench
  SRCS bench_main.cc ${MARRT_BENCH_COMMAND_SRCS}
  DEPS marrt_version marrt_core_understand marrt_core_register marrt_core_render marrt_eval_tracking marrt_eval marrt_synth absl::strings absl::str_format opengv opencv_core opencv_imgproc opencv_calib3d)
