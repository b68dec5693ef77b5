"""The browser client end to end, in real headless Chromium: a fake camera plays a rendered orbit
(exact ground truth), the page served by marrt-server opens a session over /v1/track by itself
(?autostart=1&fov=...), poses come back and match the truth, a tap places the anchor, and the
screenshot shows the model over the frame it belongs to."""

import base64
import json
import math
import os
import subprocess
import sys

import cv2
import numpy as np
import pytest

from harness import FRAMES, ate, camera_matrix, depth_ratio_spread

HERE = os.path.dirname(os.path.abspath(__file__))
Y4M_FPS = 15


def write_y4m(images, path, fps=Y4M_FPS):
    """The frames forth then back (the fake camera loops the file: no jump at its end), as I420."""
    order = list(range(len(images))) + list(range(len(images) - 2, 0, -1))
    h, w = images[0].shape[:2]
    with open(path, "wb") as out:
        out.write(f"YUV4MPEG2 W{w} H{h} F{fps}:1 Ip A1:1 C420jpeg\n".encode())
        for i in order:
            out.write(b"FRAME\n")
            out.write(cv2.cvtColor(images[i], cv2.COLOR_BGR2YUV_I420).tobytes())


def fov_deg(calibration):
    storage = cv2.FileStorage(str(calibration), cv2.FILE_STORAGE_READ)
    k, width = storage.getNode("camera_matrix").mat(), storage.getNode("image_width").real()
    return math.degrees(2 * math.atan(width / (2 * k[0, 0])))


def decode(b64):
    return cv2.imdecode(np.frombuffer(base64.b64decode(b64), np.uint8), cv2.IMREAD_COLOR)


def identify(frame, thumbnails):
    """The rendered frame a sent JPEG was grabbed from: the nearest thumbnail, and its margin."""
    thumb = cv2.resize(frame, (80, 60), interpolation=cv2.INTER_AREA).astype(np.float32)
    errors = [float(np.mean((thumb - t) ** 2)) for t in thumbnails]
    order = np.argsort(errors)
    return int(order[0]), errors[order[0]], errors[order[1]]


def model_share(screenshot, frame, bars):
    """The share of the stage where the screenshot differs from the frame under it (the models),
    leaving out the bars drawn over it; thin differences (resampled edges) are eroded away."""
    shot = cv2.imread(str(screenshot), cv2.IMREAD_COLOR)
    under = cv2.resize(frame, (shot.shape[1], shot.shape[0]), interpolation=cv2.INTER_LINEAR)
    differs = (np.max(cv2.absdiff(shot, under), axis=2) > 60).astype(np.uint8)
    differs = cv2.erode(differs, np.ones((3, 3), np.uint8))
    counted = np.ones_like(differs, dtype=bool)
    for left, top, right, bottom in bars:
        counted[max(top, 0):max(bottom, 0), max(left, 0):max(right, 0)] = False
    return float(np.mean(differs[counted]))


def check_map(record, sequence, last, thumbnails, view):
    points, totals = record["map"]["points"], record["map"]["totals"]
    assert len(points) == totals["points"] and len(record["map"]["keyframes"]) == totals["keyframes"]
    assert len(points) >= 50 and totals["keyframes"] >= 2
    index, _, _ = identify(decode(record["sent"][str(last["sequence"])]), thumbnails)
    depth, k = sequence / "depth" / f"{index:06d}.png", camera_matrix(sequence / "calibration.yaml")
    # The points live tracks follow (observations 0) are the ones the last pose was computed from.
    seen, spread = depth_ratio_spread([p[1:4] for p in points if p[5] == 0], last["pose"], depth, k)
    _, spread_all = depth_ratio_spread([p[1:4] for p in points], last["pose"], depth, k)
    print(f"page ({view}): map of {len(points)} points and {totals['keyframes']} keyframes; from the last posed frame "
          f"{seen} tracked points' depth within {100 * spread:.2f} % of the truth, all points' within "
          f"{100 * spread_all:.2f} % (medians)", file=sys.stderr)
    # How many points live tracks follow varies run to run (almost every frame of this orbit becomes a
    # keyframe); all points are held to 10 % (measured 1.4-3.4 %), the tracked ones, when enough, to 5 %.
    assert spread_all < 0.10
    if seen >= 10:
        assert spread < 0.05


@pytest.mark.parametrize("view", ["draw", "composite"])
def test_the_page_tracks_a_camera_and_shows_the_tapped_model(bin_dir, sequence, server_process, tmp_path, view):
    """view=draw: the page draws the models from model_views; composite: it shows the server's frames."""
    images = [cv2.imread(str(p)) for p in sorted((sequence / "images").glob("*.png"))]
    assert len(images) == FRAMES
    write_y4m(images, tmp_path / "camera.y4m")
    fov = fov_deg(sequence / "calibration.yaml")
    url = f"http://127.0.0.1:{server_process.http}/?autostart=1&fov={fov:.4f}&size=320x240&view={view}&debug=1"
    out = tmp_path / "page"
    run = subprocess.run(["node", os.path.join(HERE, "drive_page.mjs"), "--url", url, "--y4m", str(tmp_path / "camera.y4m"),
                          "--out", str(out), "--posed", "40", "--timeout-s", "150"],
                         capture_output=True, text=True, timeout=400)
    print(run.stderr, file=sys.stderr)
    record = json.loads((out / "page.json").read_text())
    print(json.dumps(record.get("status")), "\n".join(record.get("console", [])[-30:]), file=sys.stderr)
    assert run.returncode == 0, record.get("failure")
    assert record["ended"]["code"] == "OK", record["ended"]

    # Poses against the truth: each sent frame identified among the rendered ones.
    thumbnails = [cv2.resize(i, (80, 60), interpolation=cv2.INTER_AREA).astype(np.float32) for i in images]
    truth = [line.split() for line in (sequence / "groundtruth.tum").read_text().splitlines() if not line.startswith("#")]
    posed = [r for r in record["responses"] if r["hasPose"]]
    responses = record["responses"]
    assert len(posed) >= 40
    est_lines, gt_lines, margins = [], [], []
    for r in posed:
        index, best, second = identify(decode(record["sent"][str(r["sequence"])]), thumbnails)
        margins.append(second / max(best, 1e-6))
        t = f"{r['sequence']:.6f}"
        est_lines.append(" ".join([t] + [f"{x:.9f}" for x in r["pose"]]))
        gt_lines.append(" ".join([t] + truth[index][1:]))
    (tmp_path / "est.tum").write_text("\n".join(est_lines) + "\n")
    (tmp_path / "gt.tum").write_text("\n".join(gt_lines) + "\n")
    result = ate(bin_dir, tmp_path / "gt.tum", tmp_path / "est.tum")
    latencies = sorted(r["latencyMs"] for r in responses)
    print(f"page ({view}): {len(responses)} frames answered, {len(posed)} posed, ATE {result['ate_sim3_percent_of_path']:.3f} % "
          f"of a {result['path_length']:.2f} path, latency median {latencies[len(latencies) // 2]:.0f} ms, "
          f"identification margin median {np.median(margins):.1f}x", file=sys.stderr)
    assert np.median(margins) > 2.0  # the sent frames were told apart
    assert result["matched"] == len(posed)
    assert result["ate_sim3_percent_of_path"] <= 1.0

    # The tap placed the anchor and the model covers part of the frame it was drawn over.
    assert record["anchors"] and record["anchors"][0]["anchorId"] == "tap"
    shown, bars = record["status"]["shown"], record["status"]["bars"]
    before = model_share(out / "before_tap.png", decode(record["sent"][str(shown["before_tap"])]), bars)
    after = model_share(out / "after_tap.png", decode(record["sent"][str(shown["after_tap"])]), bars)
    print(f"page ({view}): model over {100 * after:.1f} % of the stage after the tap, {100 * before:.2f} % before", file=sys.stderr)
    assert before < 0.002  # without a model the stage is the frame itself
    assert after >= 0.01

    # The map (outputs.map deltas applied by the page) is the server's, and its geometry is the
    # scene's: seen from the last posed frame, every point's depth is the true depth times one scale.
    check_map(record, sequence, posed[-1], thumbnails, view)

    # A phone's width: the stage fills it and nothing scrolls sideways.
    layout = record["status"]["layout"]
    assert layout["stage"] <= layout["viewport"] and layout["scroll"] <= layout["viewport"]


@pytest.mark.parametrize("query, code, named", [
    ("readout_ms=300", "INVALID_ARGUMENT", "open.camera.readout_s"),
    ("readout_ms=fast", "CLIENT", "rolling-shutter readout"),
    ("calibration=nosuch", "INVALID_ARGUMENT", "no calibration is stored under 'nosuch'"),
    ("calibration=nosuch&readout_ms=20", "INVALID_ARGUMENT", "no calibration is stored under 'nosuch'"),
    # The session id rides on the socket's URL for balancers: one that is no id is refused there.
    ("session=no%20id&camera=phone-b", "INVALID_ARGUMENT", "query parameter session"),
])
def test_the_page_sends_the_rolling_shutter_readout_and_reports_a_bad_one(bin_dir, sequence, server_process, tmp_path,
                                                                          query, code, named):
    """The readout typed (&readout_ms=) reaches the server in the open: 300 ms, over its 250 ms bound,
    is refused there naming the field; what is not a number the page refuses before it opens. With a
    stored calibration's name the page sends the name alone (the calibration has its own readout):
    an unknown name is refused as unknown, not as a camera given twice."""
    images = [cv2.imread(str(p)) for p in sorted((sequence / "images").glob("*.png"))[:4]]
    write_y4m(images, tmp_path / "camera.y4m")
    url = f"http://127.0.0.1:{server_process.http}/?autostart=1&fov=60&size=320x240&{query}"
    out = tmp_path / "page"
    run = subprocess.run(["node", os.path.join(HERE, "drive_page.mjs"), "--url", url, "--y4m", str(tmp_path / "camera.y4m"),
                          "--out", str(out), "--expect-end", "--timeout-s", "60"],
                         capture_output=True, text=True, timeout=150)
    print(run.stderr, file=sys.stderr)
    record = json.loads((out / "page.json").read_text())
    assert run.returncode == 0, record.get("failure")
    print(f"{query}: ended {record['ended']}", file=sys.stderr)
    assert record["ended"]["code"] == code, record["ended"]
    assert named in record["ended"]["message"], record["ended"]
