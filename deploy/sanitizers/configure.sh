# Sourced by deploy/sanitize.sh and deploy/fuzz.sh: configures a clang-14 tree for a sanitizer
# and prints its path. asan: build-fuzz/ (ASan + UBSan with libFuzzer's coverage hooks; the fuzz
# targets and the sanitized tests share it); tsan: build-tsan/. -O1 -g1: quick to build and
# run, with frames and lines in reports.
configure_sanitized_tree() {
  local kind="$1" root="$2" build flag
  case "$kind" in
    asan) build="$root/build-fuzz"; flag=-DMARRT_FUZZ=ON ;;
    tsan) build="$root/build-tsan"; flag=-DMARRT_TSAN=ON ;;
    *) echo "configure_sanitized_tree: asan or tsan, not '$kind'" >&2; return 2 ;;
  esac
  cmake -S "$root" -B "$build" -G Ninja -DCMAKE_BUILD_TYPE=None -DCMAKE_C_COMPILER=clang-14 \
    -DCMAKE_CXX_COMPILER=clang++-14 -DCMAKE_C_FLAGS="-O1 -g1" -DCMAKE_CXX_FLAGS="-O1 -g1" "$flag" \
    -DMARRT_BUILD_TESTS=ON -DMARRT_BUILD_BENCHMARKS=OFF -DMARRT_WERROR=OFF >/dev/null
  echo "$build"
}
