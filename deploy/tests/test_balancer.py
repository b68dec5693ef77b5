"""Scale-out behind a real gRPC load balancer (issue 17): two marrt-server replicas on loopback
behind Debian's nginx running deploy/compose/nginx.conf (only the addresses swapped for free
loopback ports). Sessions spread over both replicas; a second camera of a session reaches the
replica that holds it (it joins with JOIN_MODE_JOIN, which another replica would refuse with
NOT_FOUND); and when the replica holding a streaming marrt-client drains (SIGTERM), the client is
told, reconnects through the balancer and goes on on the other replica, every frame answered.

With MARRT_COMPOSE_PROJECT set (deploy/compose-test.sh), the same tests run against
deploy/compose.yaml brought up by podman-compose: the balancer at MARRT_BALANCER, the replicas
the compose services marrt-1 and marrt-2, a replica drained by stopping its container."""

import asyncio
import json
import os
import re
import shutil
import signal
import socket
import subprocess
import threading
import time

import grpc
import pytest
from harness import ServerProcess, find_bin_dir
from marrt.v1 import marrt_pb2 as pb
from marrt.v1 import marrt_pb2_grpc as pb_grpc

NGINX = shutil.which("nginx") or "/usr/sbin/nginx"
CONF = os.path.join(os.path.dirname(__file__), "..", "compose", "nginx.conf")


def free_port():
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


class Balancer:
    """nginx with deploy/compose/nginx.conf, its upstreams and listen port moved to loopback and
    its files into `folder`."""

    def __init__(self, folder, upstreams, http_upstreams):
        text = open(CONF).read()
        servers = re.findall(r"^\s*server marrt-\d:50051.*$", text, flags=re.M)
        assert len(servers) == 2, "deploy/compose/nginx.conf should list the replicas marrt-1 and marrt-2"
        for line, upstream in zip(servers, upstreams):
            text = text.replace(line, re.sub(r"marrt-\d:50051", upstream, line))
        http_servers = re.findall(r"^\s*server marrt-\d:8080.*$", text, flags=re.M)
        assert len(http_servers) == 2, "deploy/compose/nginx.conf should list the replicas' http ports"
        for line, upstream in zip(http_servers, http_upstreams):
            text = text.replace(line, re.sub(r"marrt-\d:8080", upstream, line))
        self.port = free_port()
        self.http_port = free_port()
        text = text.replace("listen 50051 http2;", f"listen 127.0.0.1:{self.port} http2;")
        text = text.replace("listen 8080;", f"listen 127.0.0.1:{self.http_port};")
        text = text.replace("/tmp/", f"{folder}/")
        text = text.replace("error_log /dev/stderr", f"error_log {folder}/error.log")
        text = text.replace("access_log /dev/stdout", f"access_log {folder}/access.log")
        if os.geteuid() == 0:  # workers would switch to nobody, who cannot write the test's folder
            text = "user root;\n" + text
        self.conf = folder / "nginx.conf"
        self.conf.write_text(text)
        self.folder = folder
        self.process = subprocess.Popen([NGINX, "-p", str(folder), "-c", str(self.conf), "-g", "daemon off;"],
                                        stdout=subprocess.DEVNULL, stderr=open(folder / "nginx.out", "w"))
        deadline = time.monotonic() + 10
        while time.monotonic() < deadline:
            with socket.socket() as s:
                if s.connect_ex(("127.0.0.1", self.port)) == 0:
                    return
            if self.process.poll() is not None:
                break
            time.sleep(0.05)
        self.process.kill()
        pytest.fail(f"nginx did not start: {(folder / 'nginx.out').read_text()}")

    @property
    def address(self):
        return f"127.0.0.1:{self.port}"

    def stop(self):
        self.process.terminate()
        self.process.wait(timeout=10)


class LocalDeployment:
    """Two marrt-server processes (server ids r1, r2) behind nginx, in `folder`."""

    def __init__(self, bin_dir, folder):
        if not os.path.exists(NGINX):
            pytest.fail("no nginx: deploy/install-deps.sh installs it")
        self.servers = {f"r{k}": ServerProcess(bin_dir, folder / f"r{k}.log", "--server-id", f"r{k}",
                                               "--shutdown-grace-s", "8") for k in (1, 2)}
        self.balancer = Balancer(folder, [s.grpc for s in self.servers.values()],
                                 [f"127.0.0.1:{s.http}" for s in self.servers.values()])
        self.address = self.balancer.address
        self.websocket_url = f"ws://127.0.0.1:{self.balancer.http_port}/v1/track"
        self.replicas = set(self.servers)
        self.drain_limit_s = 8.0

    def drain(self, replica):
        """SIGTERM to `replica`; its exit code once it has gone."""
        process = self.servers[replica].process
        process.send_signal(signal.SIGTERM)
        return process.wait(timeout=20)

    def close(self):
        self.balancer.stop()
        for s in self.servers.values():
            if s.process.poll() is None:
                s.stop()


class ComposeDeployment:
    """deploy/compose.yaml as deploy/compose-test.sh brought it up (project MARRT_COMPOSE_PROJECT)."""

    def __init__(self):
        self.project = os.environ["MARRT_COMPOSE_PROJECT"]
        self.address = os.environ.get("MARRT_BALANCER", "127.0.0.1:50051")
        self.websocket_url = f"ws://{os.environ.get('MARRT_BALANCER_HTTP', '127.0.0.1:8080')}/v1/track"
        self.replicas = {"marrt-1", "marrt-2"}
        self.drain_limit_s = 12.0  # the engine's own stop adds its overhead

    def drain(self, replica):
        """Stops the replica's container (SIGTERM, the compose file's stop_grace_period); its exit code."""
        compose = os.environ.get("MARRT_COMPOSE", "podman-compose").split()
        subprocess.run([*compose, "-p", self.project, "-f", os.path.join(os.path.dirname(__file__), "..",
                                                                          "compose.yaml"), "stop", replica],
                       check=True, timeout=60, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        engine = os.environ.get("MARRT_ENGINE", "podman").split()
        inspect = subprocess.run([*engine, "inspect", "--format", "{{.State.ExitCode}}",
                                  f"{self.project}_{replica}_1"], capture_output=True, text=True, timeout=30)
        return int(inspect.stdout.strip() or -1)

    def close(self):
        pass


@pytest.fixture
def bin_dir():
    return find_bin_dir()


@pytest.fixture
def deployment(bin_dir, tmp_path):
    d = ComposeDeployment() if os.environ.get("MARRT_COMPOSE_PROJECT") else LocalDeployment(bin_dir, tmp_path)
    yield d
    d.close()


def open_message(session_id, camera_id="cam0", join=pb.JOIN_MODE_CREATE_OR_JOIN):
    return pb.TrackRequest(open=pb.SessionOpen(
        session_id=session_id, camera_id=camera_id, join_mode=join,
        camera=pb.CameraModel(width=320, height=240, fx=277.0, fy=277.0, cx=160.0, cy=120.0)))


class OpenStream:
    """A Track stream through the balancer that sends its open message and holds the stream
    until close(); .started is the SessionStarted, or .error the gRPC error."""

    def __init__(self, channel, session_id, camera_id="cam0", join=pb.JOIN_MODE_CREATE_OR_JOIN, header=None):
        self._done = threading.Event()
        first = open_message(session_id, camera_id, join)

        def requests():
            yield first
            self._done.wait(30)

        self.call = pb_grpc.MarrtServiceStub(channel).Track(
            requests(), metadata=[("x-marrt-session", session_id if header is None else header)], timeout=60)
        self.started = self.error = None
        try:
            self.started = next(self.call).started
        except grpc.RpcError as e:
            self.error = e

    def close(self):
        self._done.set()
        try:
            for _ in self.call:
                pass
        except grpc.RpcError:
            pass


def test_sessions_spread_and_a_second_camera_reaches_its_session(deployment):
    with grpc.insecure_channel(deployment.address) as channel:
        streams, placed = [], {}
        for k in range(32):  # fresh ids until both replicas hold one (the hash spreads them)
            stream = OpenStream(channel, f"spread-{k}")
            assert stream.error is None, stream.error
            assert stream.started.created
            placed[stream.started.session_id] = stream.started.server_id
            streams.append(stream)
            if len(set(placed.values())) == 2 and k >= 3:
                break
        print(f"sessions by replica: {placed}")
        assert set(placed.values()) == deployment.replicas, placed
        # Every session's second camera joins it (another replica does not have it: NOT_FOUND).
        for session_id, server_id in placed.items():
            joiner = OpenStream(channel, session_id, camera_id="cam1", join=pb.JOIN_MODE_JOIN)
            assert joiner.error is None, f"{session_id}: {joiner.error}"
            assert joiner.started.server_id == server_id
            assert not joiner.started.created
            joiner.close()
        # A header that differs from open.session_id would split a session: refused, naming both.
        mismatch = OpenStream(channel, "spread-0", camera_id="cam2", header="another-session")
        assert mismatch.error is not None and mismatch.error.code() == grpc.StatusCode.INVALID_ARGUMENT
        assert "open.session_id" in mismatch.error.details() and "x-marrt-session" in mismatch.error.details()
        for stream in streams:
            stream.close()


def test_a_browsers_sockets_meet_their_session_on_one_replica(deployment):
    """WebSockets through the balancer's http port: a named session's sockets carry its id as the
    `session` query parameter, which the balancer hashes on, as the page does (client/web)."""
    websockets = pytest.importorskip("websockets", reason="python3-websockets (deploy/install-deps.sh)")

    async def open_socket(session_id, camera_id, join):
        ws = await websockets.connect(f"{deployment.websocket_url}?session={session_id}", subprotocols=["marrt.v1"])
        await ws.send(open_message(session_id, camera_id, join).SerializeToString())
        first = await ws.recv()
        assert not isinstance(first, str), f"{session_id}/{camera_id}: {first}"
        response = pb.TrackResponse()
        response.ParseFromString(first)
        return ws, response.started

    async def run():
        sockets, placed = [], {}
        for k in range(32):  # fresh ids until both replicas hold one
            ws, started = await open_socket(f"ws-spread-{k}", "phone-a", pb.JOIN_MODE_CREATE_OR_JOIN)
            assert started.created
            placed[started.session_id] = started.server_id
            sockets.append(ws)
            if len(set(placed.values())) == 2 and k >= 3:
                break
        joined = {}
        for session_id in placed:
            ws, started = await open_socket(session_id, "phone-b", pb.JOIN_MODE_JOIN)
            assert not started.created
            joined[session_id] = started.server_id
            sockets.append(ws)
        for ws in sockets:
            await ws.close()
        return placed, joined

    placed, joined = asyncio.run(asyncio.wait_for(run(), timeout=120))
    print(f"browser sessions by replica: {placed}")
    assert set(placed.values()) == deployment.replicas, placed
    assert joined == placed


def test_a_draining_replica_sends_its_camera_to_the_other(deployment, bin_dir, tmp_path):
    out = tmp_path / "run"
    frames = 150
    client = subprocess.Popen(
        [os.path.join(bin_dir, "marrt-client"), "--server", deployment.address, "--quiet", "--source",
         "synthetic:orbit", "--frames", str(frames), "--size", "320x240", "--fps", "15", "--out", str(out)],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    # Wait until the client streams, and find its replica.
    holder = None
    deadline = time.monotonic() + 60
    while holder is None and time.monotonic() < deadline:
        line = client.stderr.readline()
        if not line:
            break
        if m := re.search(r"on server (\S+)", line):
            holder = m.group(1)
    assert holder in deployment.replicas, f"the client never started a session on a replica ({holder})"
    stderr_lines = []
    reader = threading.Thread(target=lambda: stderr_lines.extend(client.stderr), daemon=True)
    reader.start()
    time.sleep(2.0)
    t_signal = time.monotonic()
    code = deployment.drain(holder)
    drained_after_s = time.monotonic() - t_signal
    assert code == 0
    stdout, _ = client.communicate(timeout=120)
    reader.join(timeout=10)
    stderr = "".join(stderr_lines)
    assert client.returncode == 0, stderr + stdout
    assert re.search(rf"server {holder} drains \(the server is shutting down \(SIGTERM\)\)", stderr), stderr
    (other,) = deployment.replicas - {holder}
    assert re.search(rf"on server {other}", stderr), stderr
    summary = json.loads((out / "summary.json").read_text())
    # Every frame of the source was sent once and answered, across the two sessions.
    assert summary["frames_sent"] == frames
    assert summary["frame_responses"] == frames
    assert len(summary["sessions"]) >= 2 and len(set(summary["sessions"])) == len(summary["sessions"])
    # The second session tracks: it initialised again on the other replica.
    later = (out / f"poses.session{len(summary['sessions'])}.tum").read_text().splitlines()[1:]
    assert len(later) >= 20, f"{len(later)} poses after the move"
    lines = [json.loads(line) for line in (out / "frames.jsonl").read_text().splitlines()]
    sequences = [line.get("client_sequence", "0") for line in lines]
    assert len(set(sequences)) == frames, "a frame was answered twice or not at all"
    print(f"drained replica {holder} exited {drained_after_s:.2f} s after SIGTERM; sessions {summary['sessions']}; "
          f"{len(later)} poses after the move")
    # The client moves at once, so the replica does not wait out its grace.
    assert drained_after_s < deployment.drain_limit_s, "the drained replica waited for its whole grace"
