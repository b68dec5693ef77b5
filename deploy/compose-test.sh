#!/usr/bin/env bash
# Opt-in check of deploy/compose.yaml (not part of deploy/test.sh: building the images takes
# minutes): builds the marrt and balancer images, brings the file up with podman-compose (or
# docker compose), and runs deploy/tests/test_balancer.py against it from the host — sessions
# spread over the two replicas, a second camera reaches its session's replica, and stopping the
# replica a streaming marrt-client is on moves the client to the other one.
#   deploy/compose-test.sh [--build]   after a build (it uses build/bin/marrt-client and build/python);
#                                      --build rebuilds marrt:dev even when it exists
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$root"
with_compose=1
. deploy/container-engine.sh

project="marrt-compose-test-$$"
export MARRT_COMPOSE_PROJECT="$project" MARRT_BALANCER=127.0.0.1:50051
export MARRT_COMPOSE="${compose[*]}" MARRT_ENGINE="${engine[0]}"
if [[ "${1:-}" == --build ]] || ! "${engine[@]}" image exists marrt:dev; then
  echo "compose-test: building marrt:dev with ${engine[0]}"
  "${engine[@]}" build "${build_args[@]}" --pull=never --network host -t marrt:dev -f deploy/Dockerfile .
fi
"${engine[@]}" build "${build_args[@]}" --pull=never --network host -t marrt-balancer:dev -f deploy/compose/balancer.Dockerfile .
trap '"${compose[@]}" -p "$project" -f deploy/compose.yaml down -t 15 >/dev/null 2>&1 || true' EXIT
# The replicas and the balancer (not the demo client: podman-compose 1.0 ignores `profiles`).
"${compose[@]}" -p "$project" -f deploy/compose.yaml up -d --no-build marrt-1 marrt-2 balancer
for _ in $(seq 60); do
  if build/bin/marrt-client --check-health --server "$MARRT_BALANCER" --connect-timeout 1 >/dev/null 2>&1; then
    break
  fi
  sleep 1
done
echo "compose-test: the balancer answers on $MARRT_BALANCER; running deploy/tests/test_balancer.py"
python=python3
[[ -x /usr/bin/python3 ]] && python=/usr/bin/python3  # Debian's, with python3-grpcio and pytest
PYTHONPATH="$root/build/python" MARRT_BIN="$root/build/bin" \
  "$python" -m pytest -q -s -p no:cacheprovider deploy/tests/test_balancer.py
