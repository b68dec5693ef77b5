#!/usr/bin/env bash
# The service tests and the tests of the worker-thread classes (labels service and threads:
# real gRPC on loopback, SessionWorker, LocalBundleAdjuster, DepthMapper, the GStreamer sources)
# under the sanitizers, built with clang-14 — only those test targets and what they link:
#   deploy/sanitize.sh asan   AddressSanitizer + UBSan (leaks included), in build-fuzz/ (the
#                             fuzz targets' tree, deploy/fuzz.sh)
#   deploy/sanitize.sh tsan   ThreadSanitizer, in build-tsan/, against Debian's abseil rebuilt
#                             with TSan (sanitizers/build-abseil-tsan.sh) and OpenCV run serial
#                             (tests/support/tsan_serial_opencv.cc); tsan.supp says what in
#                             gRPC and GStreamer stays unseen and why
#   deploy/sanitize.sh asan --labels 'unit|service'   any label set (the whole unit suite
#                             takes about three times as long: not in CI)
# Extra arguments go to ctest (e.g. -R edge). A report fails the test that made it (UBSan does
# not recover; ASan and TSan exit non-zero). .ci/run runs both.
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
kind="${1:-}"
[[ "$kind" == asan || "$kind" == tsan ]] || { echo "sanitize.sh: first argument must be asan or tsan" >&2; exit 2; }
shift
labels="service|threads"
if [[ "${1:-}" == "--labels" ]]; then labels="$2"; shift 2; fi
start=$(date +%s)
"$root/deploy/install-deps.sh"
source "$root/deploy/sanitizers/configure.sh"
build="$(configure_sanitized_tree "$kind" "$root")"
IFS='|' read -r -a names <<<"$labels"
cmake --build "$build" -j "${MARRT_JOBS:-$(nproc)}" --target "${names[@]/#/marrt_tests_}"
if [[ "$kind" == tsan ]]; then
  absl_lib="$("$root/deploy/sanitizers/build-abseil-tsan.sh" "$build/abseil")"
  export LD_LIBRARY_PATH="$absl_lib${LD_LIBRARY_PATH:+:$LD_LIBRARY_PATH}"
fi
echo "sanitize.sh $kind: built in $(( $(date +%s) - start )) s"
# allocator_may_return_null: an open asking for 40 GB must get an error (edge_test), as it does
# without ASan, not an abort.
export ASAN_OPTIONS="detect_leaks=1:halt_on_error=1:allocator_may_return_null=1:detect_stack_use_after_return=0"
export LSAN_OPTIONS="suppressions=$root/deploy/sanitizers/lsan.supp:print_suppressions=0"
export UBSAN_OPTIONS="print_stacktrace=1:halt_on_error=1"
# ignore_noninstrumented_modules: memcpy, sendmsg and the like called from inside gRPC, GLib or
# Mesa (not instrumented) are theirs to order; marrt's own accesses are all checked.
export TSAN_OPTIONS="halt_on_error=1:allocator_may_return_null=1:ignore_noninstrumented_modules=1:second_deadlock_stack=1:suppressions=$root/deploy/sanitizers/tsan.supp"
if [[ "$kind" == asan ]]; then
  # Mesa's driver is loaded for good, so that LeakSanitizer can name its frames (lsan.supp).
  swrast=/usr/lib/x86_64-linux-gnu/dri/swrast_dri.so
  [[ -f "$swrast" ]] && export LD_PRELOAD="$swrast"
fi
# The metrics page is served by civetweb (prometheus-cpp), whose threads have a small fixed
# stack that an ASan-instrumented vsnprintf overflows inside civetweb: under ASan that test runs
# only in deploy/test.sh.
exclude=()
[[ "$kind" == asan ]] && exclude=(-E 'PrometheusMetricsCountWhatWasSent')
cd "$build"
ctest --output-on-failure --timeout 900 -j "${MARRT_TEST_JOBS:-2}" -L "^($labels)\$" "${exclude[@]}" "$@"
echo "sanitize.sh $kind: done in $(( $(date +%s) - start )) s"
