"""marrt-load, the service benchmark, against a live marrt-server of its own: every session's
frames are answered, the counts add up and agree with the server's own counters, the poses match
the rendered clip's ground truth, the server's CPU and memory are read, and bad flags are refused
naming the flag."""

import json
import os
import re
import subprocess
import urllib.request

import pytest

from harness import ServerProcess

FPS = 10
SECONDS = 6
WARMUP = 2


@pytest.fixture()
def load_server(bin_dir, tmp_path):
    server = ServerProcess(bin_dir, tmp_path / "server.log", "--metrics-listen", "127.0.0.1:0")
    yield server
    server.stop()


def scrape(port, name):
    """The sum of a Prometheus family's samples."""
    text = urllib.request.urlopen(f"http://127.0.0.1:{port}/metrics", timeout=10).read().decode()
    return sum(float(m.group(1)) for m in re.finditer(rf"^{name}(?:{{[^}}]*}})? (\S+)$", text, re.M))


def test_concurrent_sessions_are_measured_against_the_truth_and_the_server_agrees(bin_dir, load_server, tmp_path):
    out = tmp_path / "load.json"
    result = subprocess.run([os.path.join(bin_dir, "marrt-load"), "--server", load_server.grpc, "--sessions", "1,2",
                             "--fps", str(FPS), "--seconds", str(SECONDS), "--warmup", str(WARMUP), "--pause", "1",
                             "--size", "320x240", "--clip-frames", "40", "--target-fps", "9",
                             "--target-p99-ms", "1000", "--server-pid", str(load_server.process.pid),
                             "--json", str(out)], capture_output=True, text=True, timeout=120)
    assert result.returncode == 0, result.stderr
    assert "capacity:" in result.stdout and "posed fps/session" in result.stdout, result.stdout
    report = json.loads(out.read_text())
    assert [step["sessions"] for step in report["steps"]] == [1, 2]
    sent = 0
    for step in report["steps"]:
        assert len(step["per_session"]) == step["sessions"]
        ids = {s["session_id"] for s in step["per_session"]}
        assert len(ids) == step["sessions"] and "" not in ids  # one fresh session each
        for s in step["per_session"]:
            assert s["error"] == ""
            assert s["sent"] == FPS * SECONDS and s["answered"] == s["sent"]  # every frame answered
            assert s["measured"] == FPS * (SECONDS - WARMUP)
            assert s["posed"] + s["superseded"] + s["dropped_other"] + s["lost"] + s["not_posed_other"] == s["measured"]
            assert s["posed"] >= 0.5 * s["measured"], s
            assert s["posed_fps"] == pytest.approx(s["posed"] / (SECONDS - WARMUP), rel=1e-6)
            assert 0 < s["latency_p50_ms"] <= s["latency_p99_ms"]
            assert s["ate_percent"] <= 1.0, s  # the live poses against the rendered clip's truth
            sent += s["sent"]
        assert step["min_posed_fps"] == min(s["posed_fps"] for s in step["per_session"])
        assert 0.05 < step["server_cores"] <= os.cpu_count() + 0.5
        assert step["server_rss_mib"] > 20
        assert step["met"] == all(s["posed_fps"] >= 9 and s["latency_p99_ms"] <= 1000 for s in step["per_session"])
    # What the server counted: every frame marrt-load sent arrived.
    assert scrape(load_server.metrics, "marrt_frames_received_total") == sent


@pytest.mark.parametrize("flags, named", [(["--sessions", "3-1"], "--sessions"), (["--sessions", "0"], "--sessions"),
                                          (["--fps", "nan"], "--fps"), (["--warmup", "30"], "--warmup"),
                                          (["--size", "9x9"], "--size")])
def test_bad_flags_exit_2_naming_the_flag(bin_dir, flags, named):
    result = subprocess.run([os.path.join(bin_dir, "marrt-load"), *flags], capture_output=True, text=True, timeout=30)
    assert result.returncode == 2 and named in result.stderr, result.stderr


def test_an_unreachable_server_is_a_clear_error(bin_dir):
    result = subprocess.run([os.path.join(bin_dir, "marrt-load"), "--server", "127.0.0.1:1", "--seconds", "2",
                             "--warmup", "1", "--size", "64x48", "--clip-frames", "2"],
                            capture_output=True, text=True, timeout=60)
    assert result.returncode == 1 and "cannot connect" in result.stderr, result.stderr


def test_past_its_cpu_load_the_server_refuses_new_sessions_and_marrt_load_counts_them(bin_dir, tmp_path):
    server = ServerProcess(bin_dir, tmp_path / "server.log", "--max-cpu-load", "0.005")
    try:
        out = tmp_path / "load.json"
        result = subprocess.run([os.path.join(bin_dir, "marrt-load"), "--server", server.grpc, "--sessions", "3",
                                 "--ramp", "2", "--fps", "15", "--seconds", "8", "--warmup", "1", "--size", "320x240",
                                 "--clip-frames", "30", "--target-fps", "10", "--target-p99-ms", "1000",
                                 "--json", str(out)], capture_output=True, text=True, timeout=120)
    finally:
        server.stop()
    assert result.returncode == 0, result.stderr
    step = json.loads(out.read_text())["steps"][0]
    first, *later = step["per_session"]
    assert not first["refused"] and first["error"] == "" and first["posed"] > 0  # nothing ran: admitted
    assert all(s["refused"] and "--max-cpu-load" in s["error"] for s in later), later
    assert step["refused"] == 2
    assert "2 refused" in result.stdout, result.stdout
    assert "was refused" in result.stderr
