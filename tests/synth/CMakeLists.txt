# The synthetic scene renderer (tools/synth): ground-truth geometry, determinism, degradations.
marrt_add_test(synth_test SRCS synth_test.cc DEPS marrt_synth LABELS unit TIMEOUT 120)
