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
    --http-listen), .metrics (PORT of --metrics-listen when `extra` asks for it, else None).
    stop() ends it with SIGTERM and checks that it exits."""

    def __init__(self, bin_dir, log_path, *extra):
        self.log = open(log_path, "w")
        self.log_path = log_path
        self.process = subprocess.Popen([os.path.join(bin_dir, "marrt-server"), "--listen", "127.0.0.1:0",
                                         "--http-listen", "127.0.0.1:0", *extra],
                                        stdout=subprocess.PIPE, stderr=self.log, text=True)
        self.grpc = self.http = self.metrics = None
        deadline = time.monotonic() + 30.0
        while self.grpc is None and time.monotonic() < deadline:
            line = self.process.stdout.readline()
            if not line:
                break
            if m := re.search(r"metrics on \S+:(\d+)/metrics", line):
                self.metrics = int(m.group(1))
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


def depth_ratio_spread(points_world, world_from_cam, depth_png, camera_matrix):
    """Map points against a rendered depth map: each point seen from a frame's estimated pose
    (world_from_cam = tx ty tz qx qy qz qw) has depth z; where it lands, the truth has depth d.
    A right map has d / z equal to one scale for all: returns how many points landed and the
    median relative deviation of d / z from its median."""
    import cv2
    import numpy as np

    depth = cv2.imread(str(depth_png), cv2.IMREAD_UNCHANGED).astype(np.float64) / 1000.0  # millimetres
    t = np.array(world_from_cam[:3], dtype=np.float64)
    x, y, z, w = world_from_cam[3:7]
    r = np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
                  [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
                  [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]])
    cam = (np.asarray(points_world, dtype=np.float64) - t) @ r  # rows: R^T (p - t)
    cam = cam[cam[:, 2] > 0]
    pixels = (cam / cam[:, 2:3]) @ np.asarray(camera_matrix, dtype=np.float64).T
    u, v = np.rint(pixels[:, 0]).astype(int), np.rint(pixels[:, 1]).astype(int)
    inside = (u >= 0) & (v >= 0) & (u < depth.shape[1]) & (v < depth.shape[0])
    d = np.zeros(len(cam))
    d[inside] = depth[v[inside], u[inside]]
    keep = d > 0
    if not keep.any():
        return 0, float("inf")
    ratios = d[keep] / cam[keep, 2]
    return int(keep.sum()), float(np.median(np.abs(ratios / np.median(ratios) - 1)))


def camera_matrix(calibration_yaml):
    import cv2

    storage = cv2.FileStorage(str(calibration_yaml), cv2.FILE_STORAGE_READ)
    return storage.getNode("camera_matrix").mat()
