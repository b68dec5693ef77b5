#!/usr/bin/env bash
# The README's test command: installs the dependencies (Debian 12), builds, runs every test.
#   deploy/test.sh [ctest args...]       e.g. deploy/test.sh -L unit
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
start=$(date +%s)
"$root/deploy/install-deps.sh"
"$root/deploy/build.sh" Release
cd "$root/build"
ctest --output-on-failure --timeout 600 -j "${MARRT_TEST_JOBS:-2}" "$@"
echo "deploy/test.sh: done in $(( $(date +%s) - start )) s"
