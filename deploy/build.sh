#!/usr/bin/env bash
# Configures and builds marrt into build/ (executables in build/bin/). Used by demo.sh and
# test.sh, which run deploy/install-deps.sh first.
#   deploy/build.sh [Release|Debug|RelWithDebInfo] [extra cmake args...]
#   MARRT_BUILD_TARGETS="marrt-server marrt-client" deploy/build.sh   only those targets (the demo)
# Warnings are errors when CI=true.
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
build_type="${1:-Release}"
shift || true
werror=OFF
if [[ "${CI:-}" == "true" ]]; then werror=ON; fi
cmake -S "$root" -B "$root/build" -G Ninja -DCMAKE_BUILD_TYPE="$build_type" -DMARRT_WERROR="$werror" "$@"
targets=()
for target in ${MARRT_BUILD_TARGETS:-}; do targets+=(--target "$target"); done
cmake --build "$root/build" -j "${MARRT_JOBS:-$(nproc)}" "${targets[@]}"
