#!/usr/bin/env bash
# The README's main command: installs, builds (Release), starts marrt-server on loopback,
# streams the built-in synthetic orbit through marrt-client, and prints the accuracy against
# ground truth and the per-stage timings. Results land in out/demo/.
#   deploy/demo.sh [extra marrt-client flags...]     e.g. deploy/demo.sh --source synthetic:handheld
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
"$root/deploy/install-deps.sh"
"$root/deploy/build.sh" Release
bin="$root/build/bin"
out="$root/out/demo"
rm -rf "$out"
mkdir -p "$out"

log="$out/server.log"
"$bin/marrt-server" --listen 127.0.0.1:0 >"$out/server.out" 2>"$log" &
server_pid=$!
trap 'kill -TERM $server_pid 2>/dev/null || true' EXIT
for _ in $(seq 100); do
  grep -q "listening on" "$out/server.out" 2>/dev/null && break
  kill -0 $server_pid 2>/dev/null || { cat "$log"; echo "demo: marrt-server did not start" >&2; exit 1; }
  sleep 0.1
done
address=$(sed -n 's/.*listening on //p' "$out/server.out")
echo "demo: marrt-server on $address (log: $log)"

# A cube and axes hang on the surface under the image centre; the composited frames (the
# models drawn in, hidden behind real surfaces) go to composite/ and ar.avi, depth maps to depth/.
"$bin/marrt-client" --server "$address" --source synthetic:orbit --out "$out" --model cube,axes --depth \
  --composite-video "$out/ar.avi" "$@" | tee "$out/client.txt"

echo
echo "== accuracy against ground truth (marrt-eval, Sim(3)-aligned) =="
"$bin/marrt-eval" ate --gt "$out/groundtruth.tum" --gt-format tum --est "$out/poses.tum" | tee "$out/accuracy.json" |
  python3 -c 'import json,sys; r=json.load(sys.stdin); f=lambda v,fmt: "n/a" if v is None else fmt % v
print("tracked frames   %d / %d (%s)" % (r["matched"], r["gt_frames"], f(100*r["tracked_fraction"], "%.1f%%")))
print("ATE (Sim3) RMSE  %s  = %s of the %s path" % (f(r["ate_sim3_rmse"], "%.4f"), f(r["ate_sim3_percent_of_path"], "%.2f%%"), f(r["path_length"], "%.2f m")))
print("RPE per frame    %s translation, %s rotation" % (f(r["rpe_translation_rmse"], "%.4f"), f(r["rpe_rotation_rmse_deg"], "%.3f deg")))'

kill -TERM $server_pid
wait $server_pid
trap - EXIT
echo
echo "demo: server stopped cleanly; results in $out (poses.tum, frames.jsonl, groundtruth.tum, summary.json, accuracy.json,"
echo "  composite/NNNNNN.jpg and ar.avi: the frames with the virtual cube and axes; depth/NNNNNN.png: depth maps)"
