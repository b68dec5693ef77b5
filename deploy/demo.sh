#!/usr/bin/env bash
# The README's main command: installs, builds the four programs it runs (Release), renders the
# built-in synthetic orbit once (cached in out/demo-frames/), starts marrt-server on loopback and
# streams the frames to it through marrt-client paced at 30 fps — a camera's pace, so the
# figures are the server's, not the renderer's — with a cube and axes placed by a tap. Prints
# frames/s, end-to-end latency, the share of frames posed and the accuracy against ground truth;
# writes the composited frames as ar.mp4 and a contact sheet. Results land in out/demo/.
#   deploy/demo.sh [extra marrt-client flags...]     e.g. deploy/demo.sh --max-rate
#   MARRT_DEMO_FRAMES=240 deploy/demo.sh             a longer orbit (default 120 frames, 640x480)
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
frames="${MARRT_DEMO_FRAMES:-120}"
"$root/deploy/install-deps.sh"
MARRT_BUILD_TARGETS="marrt-server marrt-client marrt-synth marrt-eval" "$root/deploy/build.sh" Release
bin="$root/build/bin"
# Debian's interpreter: python3-opencv and python3-numpy are its packages.
py=/usr/bin/python3
[[ -x "$py" ]] || py=python3
out="$root/out/demo"
rm -rf "$out"
mkdir -p "$out"

# The frames, rendered once per length and kept: later runs start streaming at once.
seq="$root/out/demo-frames/orbit-$frames"
if [[ ! -f "$seq/groundtruth.tum" ]]; then
  echo "demo: rendering $frames frames of the synthetic orbit (once; kept in $seq)"
  rm -rf "$seq"
  "$bin/marrt-synth" --out "$seq.partial" --scenario orbit --frames "$frames" --size 640x480 >"$out/synth.log" 2>&1 ||
    { cat "$out/synth.log"; echo "demo: marrt-synth failed" >&2; exit 1; }
  mv "$seq.partial" "$seq"
fi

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

# A cube and axes hang on the surface under the image centre, sized by the tap distance (the
# map is not metric); the composited frames (the models drawn in, hidden behind real surfaces)
# go to composite/ and ar.mp4, depth maps to depth/.
"$bin/marrt-client" --server "$address" --source "$seq/images" --calibration "$seq/calibration.yaml" --fps 30 \
  --out "$out" --model cube,axes --depth --composite-video "$out/ar.mp4" "$@" | tee "$out/client.txt"
cp "$seq/groundtruth.tum" "$out/groundtruth.tum"

echo
echo "== the service (client and server on this machine, frames paced at 30 fps) =="
"$py" - "$out/summary.json" <<'EOF'
import json, sys
s = json.load(open(sys.argv[1]))
answered = max(1, s["frame_responses"])
print("frames/s         %.1f answered (%d sent, %d answered)" % (s["fps"], s["frames_sent"], s["frame_responses"]))
print("latency          median %.1f ms, p99 %.1f ms (frame sent -> answer received)"
      % (s.get("latency_median_ms", 0.0), s.get("latency_p99_ms", 0.0)))
print("posed            %.1f %% of the frames live, %.1f %% with the revised poses"
      % (100.0 * s["with_pose"] / answered, 100.0 * s["with_any_pose"] / answered))
EOF

echo
echo "== accuracy against ground truth (marrt-eval, Sim(3)-aligned) =="
"$bin/marrt-eval" ate --gt "$out/groundtruth.tum" --gt-format tum --est "$out/poses.tum" | tee "$out/accuracy.json" |
  "$py" -c 'import json,sys; r=json.load(sys.stdin); f=lambda v,fmt: "n/a" if v is None else fmt % v
print("tracked frames   %d / %d (%s)" % (r["matched"], r["gt_frames"], f(100*r["tracked_fraction"], "%.1f%%")))
print("ATE (Sim3) RMSE  %s  = %s of the %s path" % (f(r["ate_sim3_rmse"], "%.4f"), f(r["ate_sim3_percent_of_path"], "%.2f%%"), f(r["path_length"], "%.2f m")))
print("RPE per frame    %s translation, %s rotation" % (f(r["rpe_translation_rmse"], "%.4f"), f(r["rpe_rotation_rmse_deg"], "%.3f deg")))'

kill -TERM $server_pid
wait $server_pid
trap - EXIT
"$py" "$root/tools/contact_sheet.py" "$out" "$out/contact_sheet.png"
echo
echo "demo: server stopped cleanly; results in $out:"
echo "  ar.mp4 and composite/NNNNNN.jpg: the frames with the virtual cube and axes; contact_sheet.png: six of them;"
echo "  poses.tum, frames.jsonl, groundtruth.tum, summary.json, accuracy.json; depth/NNNNNN.png: depth maps"
