# Shipped tools that are not the service: the synthetic scene renderer (marrt-synth, also the
# client's `--source synthetic:` and the tests' ground truth) and the trajectory evaluator with
# its data-set loaders and tracker runs (marrt-eval, also marrt-bench and real_data_test).
add_subdirectory(synth)
add_subdirectory(eval)
