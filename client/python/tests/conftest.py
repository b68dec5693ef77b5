"""Shared by the Python client's tests: one rendered sequence (marrt-synth, exact ground truth)
and one live marrt-server on a free loopback port, for the whole run. MARRT_BIN names the folder
of the built binaries (ctest sets it, with PYTHONPATH=<build>/python)."""

import os
import re
import subprocess
import sys
import time

import pytest

try:
    import cv2  # noqa: F401
    import grpc  # noqa: F401
    import numpy  # noqa: F401
    from marrt.v1 import marrt_pb2  # noqa: F401
except ImportError as e:  # ctest reports exit code 77 as skipped
    print(f"SKIP: the Python client needs python3-grpcio, python3-numpy, python3-opencv and the generated "
          f"stubs on PYTHONPATH (deploy/install-deps.sh, then build): {e}", file=sys.stderr)
    sys.exit(77)

FRAMES = 60
SIZE = "320x240"


@pytest.fixture(scope="session")
def bin_dir():
    path = os.environ.get("MARRT_BIN", os.path.join(os.path.dirname(__file__), "..", "..", "..", "build", "bin"))
    if not os.path.isfile(os.path.join(path, "marrt-server")):
        pytest.fail(f"no marrt-server in {path}: build first, or set MARRT_BIN")
    return path


@pytest.fixture(scope="session")
def sequence(bin_dir, tmp_path_factory):
    """An orbit of FRAMES rendered frames: images/, groundtruth.tum, calibration.yaml."""
    out = tmp_path_factory.mktemp("orbit")
    subprocess.run([os.path.join(bin_dir, "marrt-synth"), "--out", str(out), "--scenario", "orbit",
                    "--frames", str(FRAMES), "--size", SIZE, "--seed", "1"], check=True, timeout=300,
                   stdout=subprocess.DEVNULL, stderr=subprocess.STDOUT)
    return out


@pytest.fixture(scope="session")
def server(bin_dir, tmp_path_factory):
    """The address of a marrt-server listening on a free loopback port."""
    log_path = tmp_path_factory.mktemp("server") / "server.log"
    log = open(log_path, "w")
    process = subprocess.Popen([os.path.join(bin_dir, "marrt-server"), "--listen", "127.0.0.1:0"],
                               stdout=subprocess.PIPE, stderr=log, text=True)
    address = None
    deadline = time.monotonic() + 30.0
    while address is None and time.monotonic() < deadline:
        line = process.stdout.readline()
        if not line:
            break
        if m := re.search(r"listening on (\S+)", line):
            address = m.group(1)
    if address is None:
        process.kill()
        pytest.fail(f"marrt-server did not start; see {log_path}")
    yield address
    process.terminate()
    try:
        process.wait(timeout=20)
    except subprocess.TimeoutExpired:
        process.kill()
        pytest.fail("marrt-server did not exit within 20 s of SIGTERM")
    log.close()


def ate(bin_dir, groundtruth, estimate):
    """marrt-eval's comparison of two TUM trajectories (ATE after Sim(3) and the rest), as a dict."""
    import json

    out = subprocess.run([os.path.join(bin_dir, "marrt-eval"), "ate", "--gt", str(groundtruth), "--gt-format", "tum",
                          "--est", str(estimate)], check=True, capture_output=True, text=True, timeout=60)
    return json.loads(out.stdout)
