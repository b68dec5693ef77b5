#!/usr/bin/env bash
# Installs every Debian 12 package that building, testing and running marrt need.
# Idempotent: packages already present are skipped; uses sudo when not root.
# Used by deploy/demo.sh, deploy/test.sh, .ci/run and deploy/Dockerfile — the one list.
#
#   deploy/install-deps.sh            build + test + demo dependencies
#   deploy/install-deps.sh --runtime  only what the server needs at run time (container image)
#   deploy/install-deps.sh --image-build   what building the image needs: no browser for the tests
set -euo pipefail

build_pkgs=(
  build-essential cmake ninja-build pkg-config git ca-certificates
  # wire contract and service
  libgrpc++-dev libprotobuf-dev protobuf-compiler protobuf-compiler-grpc libabsl-dev
  # vision and estimation
  libopencv-dev libeigen3-dev libceres-dev libopengv-dev libgoogle-glog-dev libgflags-dev
  # headless rendering (Mesa surfaceless EGL + OpenGL ES)
  libegl-dev libgles-dev libegl-mesa0 libgl1-mesa-dri libgbm1
  # ingest (server Ingest and marrt-client --source URI). plugins-base: uridecodebin, videotestsrc,
  # videoconvert; plugins-good: v4l2src, rtspsrc, souphttpsrc for http(s):// (libsoup comes with
  # it as a hard dependency), jpegenc/jpegdec, avimux/avidemux used by the tests
  libgstreamer1.0-dev libgstreamer-plugins-base1.0-dev libgstrtspserver-1.0-dev
  gstreamer1.0-plugins-base gstreamer1.0-plugins-good gstreamer1.0-tools
  # plugins-bad: openh264enc for marrt-client --composite-video FILE.mp4
  gstreamer1.0-plugins-bad
  # libav: the decoders for the video files users have (MPEG-4 Part 2, H.264) behind uridecodebin
  gstreamer1.0-libav
  libturbojpeg0-dev libpng-dev
  # service edge: Prometheus metrics (prometheus-cpp, civetweb inside), YAML configuration, TLS
  prometheus-cpp-dev libyaml-cpp-dev openssl
  # libFuzzer targets (deploy/fuzz.sh): clang with its sanitizer and fuzzer runtimes;
  # clang-format (deploy/lint-format.sh checks the C++ style in CI)
  clang-14 libclang-rt-14-dev clang-format-14
  # tests and benchmarks; prometheus for promtool, which checks the metrics page's format
  libgtest-dev libgmock-dev libbenchmark-dev python3 prometheus
  # the Python client (client/python; stubs from protoc and grpc_python_plugin) and its pytest run
  python3-grpcio python3-protobuf python3-numpy python3-opencv python3-pytest
  # the WebSocket side's tests (marrt-server --http-listen, client/python/tests/test_websocket.py);
  # civetweb itself comes with prometheus-cpp-dev (libcivetweb-dev)
  python3-websockets libcivetweb-dev
  # the browser client's test (client/web/tests): Debian's Chromium, driven by playwright-core from npm
  chromium
  # the deployment tests (deploy/tests): nginx as the gRPC balancer of deploy/compose/nginx.conf in
  # front of two servers; python3-yaml reads the Kubernetes and compose manifests
  nginx python3-yaml
)
# The browser client's libraries come from npm (client/web/package-lock.json): Debian's node and npm
# unless a node with its npm is already installed.
if ! command -v npm >/dev/null 2>&1; then build_pkgs+=(nodejs npm); fi

runtime_pkgs=(
  ca-certificates
  libgrpc++1.51 libprotobuf32 libgrpc29
  libopencv-core406 libopencv-imgproc406 libopencv-imgcodecs406 libopencv-video406
  libopencv-calib3d406 libopencv-features2d406 libopencv-videoio406 libopencv-contrib406
  libceres3 libegl1 libgles2 libegl-mesa0 libgl1-mesa-dri libgbm1
  libgstreamer1.0-0 libgstreamer-plugins-base1.0-0 libgstrtspserver-1.0-0
  gstreamer1.0-plugins-base gstreamer1.0-plugins-good gstreamer1.0-plugins-bad libturbojpeg0 libpng16-16
  libopencv-highgui406
  libopengv1 libgoogle-glog0v6 libabsl20220623
  gstreamer1.0-libav libprometheus-cpp-core1.0 libprometheus-cpp-pull1.0 libyaml-cpp0.7
  # --http-listen (WebSocket /v1/track, static files)
  libcivetweb1
)

pkgs=("${build_pkgs[@]}")
case "${1:-}" in
  --runtime) pkgs=("${runtime_pkgs[@]}") ;;
  --image-build)
    pkgs=()
    for p in "${build_pkgs[@]}"; do [[ "$p" == chromium ]] || pkgs+=("$p"); done
    ;;
  "") ;;
  *) echo "install-deps: unknown option $1 (--runtime, --image-build)" >&2; exit 2 ;;
esac

missing=()
for p in "${pkgs[@]}"; do
  if ! dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed"; then
    missing+=("$p")
  fi
done

if [[ ${#missing[@]} -eq 0 ]]; then
  echo "install-deps: all ${#pkgs[@]} packages present"
  exit 0
fi

SUDO=""
if [[ "$(id -u)" -ne 0 ]]; then SUDO="sudo"; fi
echo "install-deps: installing ${#missing[@]} packages: ${missing[*]}"
export DEBIAN_FRONTEND=noninteractive
$SUDO apt-get update -qq
$SUDO apt-get install -y -qq --no-install-recommends "${missing[@]}"
echo "install-deps: done"
