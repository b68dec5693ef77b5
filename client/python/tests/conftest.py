"""Fixtures of the Python client's tests: one rendered sequence (marrt-synth, exact ground truth)
and one live marrt-server on a free loopback port, for the whole run (helpers in harness.py).
MARRT_BIN names the folder of the built binaries (ctest sets it, with PYTHONPATH=<build>/python)."""

import sys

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

from harness import ServerProcess, find_bin_dir, render_orbit  # noqa: E402


@pytest.fixture(scope="session")
def bin_dir():
    return find_bin_dir()


@pytest.fixture(scope="session")
def sequence(bin_dir, tmp_path_factory):
    """An orbit of harness.FRAMES rendered frames: images/, groundtruth.tum, calibration.yaml."""
    return render_orbit(bin_dir, tmp_path_factory.mktemp("orbit"))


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
