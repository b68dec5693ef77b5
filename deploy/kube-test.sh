#!/usr/bin/env bash
# Opt-in check of deploy/k8s/deployment.yaml without a cluster: `podman kube play` runs the
# Deployment's pod from the image (its args with the pod name, the non-root user, the read-only
# root with its emptyDir /tmp), then from the host: what its probes ask (gRPC health "" and
# "liveness" on the grpc port), a stream tracked on the replica named after the pod, and the
# preStop hook (`marrt-entrypoint drain`, run as the kubelet would) draining a streaming client —
# told, readiness NOT_SERVING, liveness still SERVING — and the server exiting 0.
# Podman 4.3 runs neither gRPC probes nor preStop hooks itself, hence the host's part.
#   deploy/kube-test.sh [--build]   after a build (it uses build/bin/marrt-client); --build rebuilds
#                                   marrt:dev even when it exists
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$root"
. deploy/container-engine.sh
if [[ "${engine[0]}" != podman ]]; then echo "kube-test: needs podman (kube play)" >&2; exit 2; fi
[[ "${1:-}" != --build ]] && "${engine[@]}" image exists marrt:dev || "${engine[@]}" build "${build_args[@]}" --pull=never --network host -t marrt:dev -f deploy/Dockerfile .

work="$(mktemp -d)"
trap '"${engine[@]}" kube down "$work/deployment.yaml" >/dev/null 2>&1 || true; rm -rf "$work"' EXIT
# One replica: podman makes a pod per replica and publishes every containerPort on the host, so a
# second pod could not bind them. On podman's bridge network (host networking refuses the ports
# the Deployment declares); the host reaches the pod at its address there.
sed 's/^  replicas: [0-9]*/  replicas: 1/' deploy/k8s/deployment.yaml >"$work/deployment.yaml"
"${engine[@]}" kube play --replace "$work/deployment.yaml" >/dev/null
pod=$("${engine[@]}" pod ps --filter label=app.kubernetes.io/name=marrt-server --format '{{.Name}}' | head -1)
pod=${pod:-$("${engine[@]}" pod ps --format '{{.Name}}' | grep marrt-server | head -1)}
container=$("${engine[@]}" ps --filter "pod=$pod" --format '{{.Names}}' | grep -v infra | head -1)
address=$("${engine[@]}" inspect --format '{{range .NetworkSettings.Networks}}{{.IPAddress}}{{end}}' "$container")
client=(build/bin/marrt-client --server "$address:50051")
echo "kube-test: pod $pod, container $container at $address"

fail() { echo "kube-test: FAILED: $*" >&2; "${engine[@]}" logs "$container" 2>&1 | tail -20 >&2; exit 1; }
health() { "${client[@]}" --check-health --connect-timeout 2 "$@" 2>/dev/null | tail -1 || true; }
for _ in $(seq 60); do [[ "$(health)" == SERVING ]] && break; sleep 1; done
[[ "$(health)" == SERVING ]] || fail "readiness (health \"\") never SERVING"
[[ "$(health --health-service liveness)" == SERVING ]] || fail "liveness not SERVING"
echo "kube-test: readiness and liveness SERVING on the grpc port"
inside=$("${engine[@]}" exec "$container" sh -c 'id -u; touch /tmp/ok && echo tmp-writable; touch /usr/x 2>/dev/null || echo root-read-only')
[[ "$inside" == *10001*tmp-writable*root-read-only* ]] || fail "user, /tmp or the root filesystem: $inside"
echo "kube-test: runs as uid 10001, /tmp writable, the root filesystem read-only"

"${client[@]}" --source synthetic:orbit --frames 60 --size 320x240 --max-rate --out "$work/run" >"$work/run.out" 2>"$work/run.err" ||
  fail "a stream: $(cat "$work/run.err")"
server_id=$(grep -o "on server [^ ]*" "$work/run.err" | head -1 | cut -d' ' -f3)
[[ "$server_id" == "$pod" ]] || fail "the replica calls itself '$server_id', not the pod's name '$pod'"
echo "kube-test: a stream tracked on server $server_id: $(grep -m1 'frames sent' "$work/run.out")"

# The preStop hook with a client streaming that stays (--reconnect 0): it is told, and readiness is
# NOT_SERVING while liveness holds until the grace ends its stream; the server stops cleanly (the
# kubelet would then restart or remove the container; podman restarts it).
"${client[@]}" --source synthetic:orbit --frames 300 --size 320x240 --fps 10 --reconnect 0 --quiet \
  >"$work/slow.out" 2>"$work/slow.err" &
slow=$!
sleep 4
"${engine[@]}" exec "$container" marrt-entrypoint drain &
hook=$!
during=""
for _ in $(seq 50); do
  during="$(health) $(health --health-service liveness)"
  [[ "$during" == "NOT_SERVING SERVING" ]] && break
  sleep 0.1
done
wait "$hook" || true
wait "$slow" || true
[[ "$during" == "NOT_SERVING SERVING" ]] || fail "during the drain readiness/liveness were: $during"
grep -q "the server drains (the server is shutting down (SIGTERM))" "$work/slow.err" ||
  fail "no drain notice: $(cat "$work/slow.err")"
"${engine[@]}" logs "$container" 2>&1 | grep -q '"msg":"stopped: ' || fail "the server did not stop cleanly"
echo "kube-test: the preStop hook drained the server: the client was told, readiness NOT_SERVING and liveness" \
  "SERVING meanwhile, then a clean stop"
