#!/usr/bin/env bash
# The cost of TLS on a paced session, plaintext and TLS in the same run: marrt-server twice on
# loopback (plaintext, then TLS with a throwaway certificate), the same pre-rendered 640x480
# orbit streamed by marrt-client at 30 frames/s as JPEG, alternating, `rounds` times each.
# Prints frames/s, the share of frames with a pose and the end-to-end latency (frame sent ->
# answer received) of every run, and the medians and their ratio.
#   tests/bench/tls_cost.sh [build dir] [frames] [rounds]
set -euo pipefail
build="$(cd "${1:-build}" && pwd)"
frames="${2:-300}"
rounds="${3:-3}"
work="$(mktemp -d)"
trap 'kill $(jobs -p) 2>/dev/null || true; rm -rf "$work"' EXIT
"$build/bin/marrt-synth" --scenario orbit --frames "$frames" --size 640x480 --out "$work/seq" >/dev/null
cd "$work"
openssl req -x509 -newkey ec -pkeyopt ec_paramgen_curve:prime256v1 -nodes -days 1 -keyout ca.key -out ca.pem \
  -subj '/CN=bench CA' 2>/dev/null
openssl req -newkey ec -pkeyopt ec_paramgen_curve:prime256v1 -nodes -keyout server.key -out server.csr \
  -subj '/CN=localhost' 2>/dev/null
printf 'subjectAltName=IP:127.0.0.1\n' >san.ext
openssl x509 -req -in server.csr -CA ca.pem -CAkey ca.key -CAcreateserial -days 1 -extfile san.ext -out server.pem 2>/dev/null

start_server() {  # name, extra flags...
  local name=$1; shift
  "$build/bin/marrt-server" --listen 127.0.0.1:0 "$@" >"$name.out" 2>"$name.log" &
  for _ in $(seq 100); do grep -q "listening on" "$name.out" 2>/dev/null && break; sleep 0.1; done
  sed -n 's/.*listening on //p' "$name.out"
}
plain=$(start_server plain)
tls=$(start_server tls --tls-cert server.pem --tls-key server.key)

run() {  # label, address, extra client flags...
  local label=$1 address=$2; shift 2
  "$build/bin/marrt-client" --server "$address" --source "$work/seq/images" --calibration "$work/seq/calibration.yaml" \
    --fps 30 --quiet --out "$work/$label" "$@" >/dev/null
  python3 - "$work/$label/summary.json" "$label" <<'PY'
import json, sys
s = json.load(open(sys.argv[1]))
print(f"{sys.argv[2]:10s} {s['fps']:6.2f} fps  posed {100.0 * s['with_pose'] / max(1, s['frame_responses']):5.1f} %  "
      f"latency median {s['latency_median_ms']:6.2f} ms  p99 {s['latency_p99_ms']:6.2f} ms")
PY
}
echo "frames $frames at 30 fps, 640x480 JPEG, $rounds rounds each, alternating"
for r in $(seq "$rounds"); do
  run "plain_$r" "$plain"
  run "tls_$r" "$tls" --tls-ca ca.pem
done
python3 - "$work" "$rounds" <<'PY'
import json, statistics, sys
work, rounds = sys.argv[1], int(sys.argv[2])
def med(kind, key):
    return statistics.median(json.load(open(f"{work}/{kind}_{r}/summary.json"))[key] for r in range(1, rounds + 1))
for key in ("fps", "latency_median_ms", "latency_p99_ms"):
    p, t = med("plain", key), med("tls", key)
    print(f"median {key:18s} plaintext {p:7.2f}  TLS {t:7.2f}  TLS/plaintext {t / p:5.3f}")
PY
