"""The Python client against a live marrt-server: poses against the renderer's ground truth, the
command line's outputs, anchors and composites, and errors that name what is wrong."""

import json
import math
import os
import subprocess
import sys

import cv2
import numpy as np
import pytest

import marrt
from marrt.v1 import marrt_pb2 as pb

from harness import FRAMES, ate, camera_matrix, depth_ratio_spread


def camera_of(sequence):
    return marrt.Camera.from_yaml(str(sequence / "calibration.yaml"))


def test_a_stream_of_image_files_gives_poses_that_match_the_ground_truth(server, sequence, bin_dir, tmp_path):
    recorder = marrt.Recorder(str(tmp_path))
    with marrt.Session(server, camera=camera_of(sequence)) as session:
        assert session.session_id
        for response in session.stream(marrt.open_source(str(sequence / "images")), fps=None):
            assert not response.HasField("error"), response.error
            recorder.record(response, session.latency_ms(response))
        sent = session.frames_sent
    recorder.finish(sent, 1.0)
    assert sent == FRAMES
    assert recorder.frame_responses == FRAMES  # every frame answered once
    assert len(recorder.poses) == FRAMES  # live or revised
    result = ate(bin_dir, sequence / "groundtruth.tum", tmp_path / "poses.tum")
    assert result["matched"] == FRAMES
    assert result["ate_sim3_percent_of_path"] <= 1.0, result


@pytest.mark.parametrize("encoding", ["jpeg", "png", "gray", "bgr"])
def test_numpy_frames_travel_in_every_encoding(server, sequence, encoding):
    images = [cv2.imread(str(p)) for p in sorted((sequence / "images").iterdir())[:20]]
    frames = [marrt.Frame(image=image, index=i) for i, image in enumerate(images)]
    posed = answered = 0
    with marrt.Session(server, camera=camera_of(sequence), encoding=encoding) as session:
        for response in session.stream(frames, fps=None):
            assert not response.HasField("error"), response.error
            if marrt.recorder.is_frame_response(response):
                answered += 1
                posed += response.has_pose
    assert answered == 20
    assert posed >= 15


def test_the_command_line_writes_what_marrt_client_writes(server, sequence, bin_dir, tmp_path):
    out = tmp_path / "run"
    result = subprocess.run([sys.executable, "-m", "marrt.track", "--server", server, "--source",
                             str(sequence / "images"), "--calibration", str(sequence / "calibration.yaml"),
                             "--out", str(out), "--fps", "30", "--quiet"],
                            capture_output=True, text=True, timeout=300)
    assert result.returncode == 0, result.stderr
    assert f"frames sent {FRAMES}, answered {FRAMES}" in result.stdout
    lines = (out / "frames.jsonl").read_text().splitlines()
    assert len(lines) == FRAMES
    first = json.loads(lines[0])
    assert first["state"].startswith("TRACKING_STATE_") and "world_from_cam" in first
    summary = json.loads((out / "summary.json").read_text())
    # Paced at a camera's rate, a frame the server could not reach in time is answered DROPPED
    # (superseded) without a pose; every other frame has one.
    assert summary["frame_responses"] == FRAMES
    assert summary["with_any_pose"] >= FRAMES - summary["states"].get("DROPPED", 0)
    assert summary["with_any_pose"] >= FRAMES // 2
    assert 0 < summary["latency_median_ms"] <= summary["latency_p99_ms"]
    assert ate(bin_dir, sequence / "groundtruth.tum", out / "poses.tum")["ate_sim3_percent_of_path"] <= 1.0


def test_a_tap_places_an_anchor_and_composites_show_the_model(server, sequence, tmp_path):
    out = tmp_path / "ar"
    result = subprocess.run([sys.executable, "-m", "marrt.track", "--server", server, "--source",
                             str(sequence / "images"), "--calibration", str(sequence / "calibration.yaml"),
                             "--out", str(out), "--max-rate", "--tap", "160,150", "--model", "cube",
                             "--quiet"], capture_output=True, text=True, timeout=300)
    assert result.returncode == 0, result.stderr
    assert "anchor tap placed" in result.stdout
    composites = sorted((out / "composite").iterdir())
    assert len(composites) >= FRAMES // 2
    image = cv2.imread(str(composites[-1]))
    assert image is not None and image.shape == (240, 320, 3)
    model_views = [json.loads(line).get("model_views", []) for line in (out / "frames.jsonl").read_text().splitlines()]
    assert any(views and views[0]["model_id"] == "cube" for views in model_views)


def test_a_truncated_jpeg_is_answered_with_an_error_and_the_stream_goes_on(server, sequence):
    good = [(sequence / "images" / name).read_bytes() for name in sorted(os.listdir(sequence / "images"))[:6]]
    _, jpeg = cv2.imencode(".jpg", cv2.imread(str(sequence / "images" / "000006.png")))
    truncated = jpeg.tobytes()[: len(jpeg) // 3]
    frames = [marrt.Frame(image=data, index=i) for i, data in enumerate(good)]
    frames.append(marrt.Frame(image=truncated, index=6))
    frames.append(marrt.Frame(image=(sequence / "images" / "000007.png").read_bytes(), index=7))
    answers = {}
    with marrt.Session(server, camera=camera_of(sequence)) as session:
        for response in session.stream(frames, fps=None):
            if marrt.recorder.is_frame_response(response) or response.HasField("error"):
                answers[response.client_sequence] = response
    assert answers[6].HasField("error")
    assert answers[6].error.field.startswith("frame"), answers[6].error
    assert answers[6].state == pb.TRACKING_STATE_REJECTED
    assert not answers[7].HasField("error") and answers[7].state != pb.TRACKING_STATE_REJECTED


def test_nan_intrinsics_are_refused_naming_the_field(server, sequence):
    camera = camera_of(sequence)
    camera.fx = math.nan
    with pytest.raises(marrt.CameraError, match="fx"):
        marrt.Session(server, camera=camera)
    # The server checks too (a client that skips the check): the stream ends INVALID_ARGUMENT.
    overrides = pb.SessionOpen()
    overrides.camera.fx = math.nan
    with pytest.raises(marrt.TrackError) as error:
        marrt.Session(server, camera=camera_of(sequence), open_overrides=overrides)
    assert error.value.code == "INVALID_ARGUMENT"
    assert "fx" in error.value.message


def test_the_rolling_shutter_readout_is_sent_and_checked(server, sequence, tmp_path):
    camera = camera_of(sequence)
    camera.readout_s = 0.02
    assert camera.to_proto().readout_s == 0.02
    camera.readout_s = 2.0
    with pytest.raises(marrt.CameraError, match="readout_s"):
        marrt.Session(server, camera=camera)
    # Read from a calibration file, as marrt-client and the server read it.
    text = (sequence / "calibration.yaml").read_text()
    path = tmp_path / "phone.yaml"
    path.write_text(text + "rolling_shutter_readout_s: 0.025\n")
    assert marrt.Camera.from_yaml(str(path)).readout_s == 0.025
    # The server checks too: the stream ends INVALID_ARGUMENT naming the field.
    overrides = pb.SessionOpen()
    overrides.camera.readout_s = 1.0
    with pytest.raises(marrt.TrackError) as error:
        marrt.Session(server, camera=camera_of(sequence), open_overrides=overrides)
    assert error.value.code == "INVALID_ARGUMENT"
    assert "open.camera.readout_s" in error.value.message


def test_an_unreachable_server_is_a_clear_error():
    with pytest.raises(marrt.TrackError, match="cannot be reached") as error:
        marrt.Session("127.0.0.1:1", camera=marrt.Camera.from_fov(60, 320, 240), connect_timeout_s=1.0)
    assert error.value.code == "UNAVAILABLE"


def test_bad_flags_exit_2_and_say_why(sequence):
    result = subprocess.run([sys.executable, "-m", "marrt.track", "--source", str(sequence / "images"), "--fov", "60",
                             "--fps", "0"], capture_output=True, text=True, timeout=60)
    assert result.returncode == 2
    assert "--fps 0.0 must be positive" in result.stderr


def test_pose_of_turns_a_transform_into_a_rigid_matrix():
    transform = pb.Transform()
    angle = 0.3
    transform.rotation.w, transform.rotation.z = math.cos(angle / 2), math.sin(angle / 2)
    transform.translation.x = 2.0
    m = marrt.pose_of(transform)
    assert np.allclose(m[:3, :3] @ m[:3, :3].T, np.eye(3))
    assert np.allclose(m[:3, 3], [2.0, 0.0, 0.0])
    assert math.isclose(m[1, 0], math.sin(angle))


@pytest.mark.parametrize("client", ["marrt-client", "python"])
def test_the_clients_save_the_map_as_ply_and_its_points_lie_on_the_scene(bin_dir, server, sequence, tmp_path, client):
    """outputs.map end to end: the C++ and the Python client apply every delta and write map.ply;
    seen from the last frame's pose, the points' depths are the rendered depths times one scale."""
    out = tmp_path / "map"
    program = [os.path.join(bin_dir, "marrt-client")] if client == "marrt-client" else [sys.executable, "-m", "marrt.track"]
    result = subprocess.run(program + ["--server", server, "--source", str(sequence / "images"),
                                       "--calibration", str(sequence / "calibration.yaml"), "--out", str(out),
                                       "--max-rate", "--map-every", "5", "--quiet"],
                            capture_output=True, text=True, timeout=300)
    assert result.returncode == 0, result.stderr
    assert "map.ply" in result.stdout
    data = (out / "map.ply").read_bytes()
    header, body = data.split(b"end_header\n", 1)
    count = int(header.split(b"element vertex ")[1].split(b"\n")[0])
    points = np.frombuffer(body, dtype=np.dtype([("x", "<f4"), ("y", "<f4"), ("z", "<f4"), ("r", "u1"), ("g", "u1"),
                                                 ("b", "u1"), ("observations", "<u4")]), count=count)
    summary = json.loads((out / "summary.json").read_text())
    assert summary["map_points"] == count >= 50 and summary["map_keyframes"] >= 2
    assert len(body) == count * 19
    assert (points["observations"] > 0).any()
    # coloured from the frames (in colour: the session decodes colour when the map is asked for)
    grey = (points["r"] == 128) & (points["g"] == 128) & (points["b"] == 128)
    assert np.mean(grey) < 0.5
    assert np.mean((points["r"] != points["g"]) | (points["g"] != points["b"])) > 0.5
    last = [line.split() for line in (out / "poses.tum").read_text().splitlines() if not line.startswith("#")][-1]
    last_index = int(round(float(last[0]) * 30))  # the folder source's timestamps: index / 30 fps
    xyz = np.stack([points["x"], points["y"], points["z"]], axis=1)
    pose, depth = [float(v) for v in last[1:]], sequence / "depth" / f"{last_index:06d}.png"
    k = camera_matrix(sequence / "calibration.yaml")
    # The points live tracks follow (observations 0) are the ones the last pose was computed from.
    tracked = points["observations"] == 0
    seen, spread = depth_ratio_spread(xyz[tracked], pose, depth, k)
    _, spread_all = depth_ratio_spread(xyz, pose, depth, k)
    print(f"{client} map.ply: {count} points, {summary['map_keyframes']} keyframes; from frame {last_index}: {seen} "
          f"tracked points' depth within {100 * spread:.2f} % of the truth, all points' within "
          f"{100 * spread_all:.2f} % (medians)", file=sys.stderr)
    assert seen >= 30 and spread < 0.05
