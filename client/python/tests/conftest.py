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


class ServerProcess:
    """marrt-server on free loopback ports, with `extra` flags: .grpc (HOST:PORT), .http (PORT of
    --http-listen). stop() ends it with SIGTERM and checks that it exits."""

    def __init__(self, bin_dir, log_path, *extra):
        self.log = open(log_path, "w")
        self.log_path = log_path
        self.process = subprocess.Popen([os.path.join(bin_dir, "marrt-server"), "--listen", "127.0.0.1:0",
                                         "--http-listen", "127.0.0.1:0", *extra],
                                        stdout=subprocess.PIPE, stderr=self.log, text=True)
        self.grpc = self.http = None
        deadline = time.monotonic() + 30.0
        while self.grpc is None and time.monotonic() < deadline:
            line = self.process.stdout.readline()
            if not line:
                break
            if m := re.search(r"http on \S+:(\d+)", line):
                self.http = int(m.group(1))
            if m := re.search(r"listening on (\S+)", line):
                self.grpc = m.group(1)
        if self.grpc is None or self.http is None:
            self.process.kill()
            pytest.fail(f"marrt-server did not start; see {log_path}")
        self.websocket_url = f"ws://127.0.0.1:{self.http}/v1/track"

    def stop(self):
        self.process.terminate()
        try:
            self.process.wait(timeout=20)
        except subprocess.TimeoutExpired:
            self.process.kill()
            pytest.fail("marrt-server did not exit within 20 s of SIGTERM")
        finally:
            self.log.close()


@pytest.fixture(scope="session")
def server_process(bin_dir, tmp_path_factory):
    server = ServerProcess(bin_dir, tmp_path_factory.mktemp("server") / "server.log")
    yield server
    server.stop()


@pytest.fixture(scope="session")
def server(server_process):
    """The address of the live marrt-server's gRPC side."""
    return server_process.grpc


@pytest.fixture(scope="session")
def websocket_url(server_process):
    """Its WebSocket endpoint (marrt-server --http-listen)."""
    return server_process.websocket_url


def ate(bin_dir, groundtruth, estimate):
    """marrt-eval's comparison of two TUM trajectories (ATE after Sim(3) and the rest), as a dict."""
    import json

    out = subprocess.run([os.path.join(bin_dir, "marrt-eval"), "ate", "--gt", str(groundtruth), "--gt-format", "tum",
                          "--est", str(estimate)], check=True, capture_output=True, text=True, timeout=60)
    return json.loads(out.stdout)
