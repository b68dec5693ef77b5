#!/usr/bin/env bash
# Builds the libFuzzer targets (tests/fuzz: open message, frames, meshes, calibration YAML, the
# server's configuration) with clang-14, AddressSanitizer and UBSan into build-fuzz/ — only those
# targets (and what they link) — and runs each for a bounded time on its seed corpus. Exits non-zero on the first
# crash, leak, UB report or timeout, naming the input saved under build-fuzz/artifacts/.
#   deploy/fuzz.sh                      every target, MARRT_FUZZ_SECONDS (default 60) each
#   deploy/fuzz.sh --seconds 3600 open  one target for an hour
# .ci/run runs it after the tests with 45 s a target.
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
seconds="${MARRT_FUZZ_SECONDS:-60}"
targets=()
while [[ $# -gt 0 ]]; do
  case "$1" in
    --seconds) seconds="$2"; shift 2 ;;
    open|frame|mesh|calibration|config) targets+=("$1"); shift ;;
    *) echo "fuzz.sh: unknown argument '$1' (targets: open frame mesh calibration config)" >&2; exit 2 ;;
  esac
done
[[ ${#targets[@]} -eq 0 ]] && targets=(open frame mesh calibration config)

"$root/deploy/install-deps.sh"
start=$(date +%s)
# The tree deploy/sanitize.sh asan builds its tests in too (same configuration: nothing rebuilt).
source "$root/deploy/sanitizers/configure.sh"
build="$(configure_sanitized_tree asan "$root")"
cmake --build "$build" -j "${MARRT_JOBS:-$(nproc)}" --target "${targets[@]/#/fuzz_}"
echo "fuzz.sh: built in $(( $(date +%s) - start )) s"

# Seed corpora: the committed seeds, the open message's encoded from text format, frames made
# from the repository's chessboard images and a rendered-like raw frame.
seeds="$build/seeds"
rm -rf "$seeds" && mkdir -p "$seeds"
for t in mesh calibration config; do cp -r "$root/tests/fuzz/corpus/$t" "$seeds/$t"; done
mkdir -p "$seeds/open" "$seeds/frame"
for f in "$root"/tests/fuzz/corpus/open/*.txtpb; do
  protoc -I "$root/proto" --encode=marrt.v1.SessionOpen marrt/v1/marrt.proto <"$f" >"$seeds/open/$(basename "$f" .txtpb).bin"
done
jpeg="$root/tests/data/calib_chessboard/left01.jpg"
{ printf '\001'; cat "$jpeg"; } >"$seeds/frame/jpeg.bin"
python3 - "$seeds/frame" <<'PY'
import sys, struct, zlib
out = sys.argv[1]
# A 320x240 GRAY8 frame as a v1::Frame: timestamp_s (1, double), raw (3) {format (1) = GRAY8,
# width (2), height (3), data (5)}.
def varint(n):
    b = bytearray()
    while True:
        x = n & 0x7f; n >>= 7
        b.append(x | (0x80 if n else 0))
        if not n: return bytes(b)
def field(num, wire, payload):
    return varint(num << 3 | wire) + payload
pixels = bytes((x * 7 + y * 3) & 0xff for y in range(240) for x in range(320))
raw = field(1, 0, varint(1)) + field(2, 0, varint(320)) + field(3, 0, varint(240)) + field(5, 2, varint(len(pixels)) + pixels)
frame = field(1, 1, struct.pack('<d', 0.5)) + field(3, 2, varint(len(raw)) + raw)
open(out + '/frame_raw.bin', 'wb').write(b'\x00' + frame)
# An 8x8 grey PNG for the PNG path, and a raw NV12 header + pixels for the raw path.
def png(w, h):
    rows = b''.join(b'\x00' + bytes((x * 30 + y) & 0xff for x in range(w)) for y in range(h))
    def chunk(t, d): return struct.pack('>I', len(d)) + t + d + struct.pack('>I', zlib.crc32(t + d))
    return b'\x89PNG\r\n\x1a\n' + chunk(b'IHDR', struct.pack('>IIBBBBB', w, h, 8, 0, 0, 0, 0)) + \
        chunk(b'IDAT', zlib.compress(rows)) + chunk(b'IEND', b'')
open(out + '/png.bin', 'wb').write(b'\x02' + png(8, 8))
open(out + '/nv12.bin', 'wb').write(b'\x03' + bytes([3, 16, 0, 8, 0, 16, 0]) + bytes(range(192)))
PY

status=0
for t in "${targets[@]}"; do
  corpus="$build/corpus/$t"
  artifacts="$build/artifacts/$t/"
  mkdir -p "$corpus" "$artifacts"
  echo "fuzz.sh: fuzz_$t for ${seconds} s"
  if ! "$build/fuzz/fuzz_$t" -max_total_time="$seconds" -timeout=10 -rss_limit_mb=2048 -max_len=1048576 \
      -print_final_stats=1 -artifact_prefix="$artifacts" "$corpus" "$seeds/$t" >"$build/fuzz_$t.log" 2>&1; then
    echo "fuzz.sh: fuzz_$t FAILED; input in $artifacts, log $build/fuzz_$t.log" >&2
    grep -E "ERROR|SUMMARY|runtime error" "$build/fuzz_$t.log" | head -20 >&2 || true
    status=1
  else
    grep -E "stat::number_of_executed_units|stat::peak_rss_mb" "$build/fuzz_$t.log" | tr '\n' ' '
    echo "corpus $(ls "$corpus" | wc -l) inputs"
  fi
done
echo "fuzz.sh: done in $(( $(date +%s) - start )) s"
exit $status
