"""What the client tests share (client/python/tests and client/web/tests): a rendered sequence with
exact ground truth, a live marrt-server on free loopback ports, and marrt-eval's trajectory
comparison. Plain functions and a class, so that each test folder's conftest.py builds its
fixtures from them."""

import json
import os
import re
import subprocess
import time

import pytest

FRAMES = 60
SIZE = "320x240"


def find_bin_dir():
    """MARRT_BIN (ctest sets it), else <repo>/build/bin; fails the test when marrt-server is not there."""
    path = os.environ.get("MARRT_BIN", os.path.join(os.path.dirname(__file__), "..", "..", "..", "build", "bin"))
    if not os.path.isfile(os.path.join(path, "marrt-server")):
        pytest.fail(f"no marrt-server in {path}: build first, or set MARRT_BIN")
    return path


def render_orbit(bin_dir, out, frames=FRAMES, size=SIZE):
    """marrt-synth's orbit into `out`: images/, groundtruth.tum, calibration.yaml."""
    subprocess.run([os.path.join(bin_dir, "marrt-synth"), "--out", str(out), "--scenario", "orbit",
                    "--frames", str(frames), "--size", size, "--seed", "1"], check=True, timeout=300,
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


def ate(bin_dir, groundtruth, estimate):
    """marrt-eval's comparison of two TUM trajectories (ATE after Sim(3) and the rest), as a dict."""
    out = subprocess.run([os.path.join(bin_dir, "marrt-eval"), "ate", "--gt", str(groundtruth), "--gt-format", "tum",
                          "--est", str(estimate)], check=True, capture_output=True, text=True, timeout=60)
    return json.loads(out.stdout)
