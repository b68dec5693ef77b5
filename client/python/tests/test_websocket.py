"""marrt-server --http-listen: Track's messages over a WebSocket (/v1/track), as a browser sends
them — poses against the renderer's ground truth, the final status as text with a close code,
transport faults closed with theirs, and tokens from the query or a subprotocol."""

import asyncio
import json
import math
import os
import re
import subprocess
import time
import urllib.request

import pytest

websockets = pytest.importorskip("websockets", reason="python3-websockets (deploy/install-deps.sh)")

import marrt  # noqa: E402
from marrt.v1 import marrt_pb2 as pb  # noqa: E402

from harness import FRAMES, ServerProcess, ate  # noqa: E402

TOKEN = "websocket-test-token-0123456789"


def open_request(sequence, **camera_fields):
    camera = marrt.Camera.from_yaml(str(sequence / "calibration.yaml")).to_proto()
    for name, value in camera_fields.items():
        setattr(camera, name, value)
    return pb.TrackRequest(open=pb.SessionOpen(camera=camera)).SerializeToString()


def frame_request(data, index):
    return pb.TrackRequest(frame=marrt.encode_frame(data, index / 30.0, index)).SerializeToString()


async def finish(ws):
    """Reads to the end: (responses, final status as a dict, close code)."""
    responses, status = [], None
    try:
        async for message in ws:
            if isinstance(message, str):
                status = json.loads(message)
            else:
                response = pb.TrackResponse()
                response.ParseFromString(message)
                responses.append(response)
    except websockets.ConnectionClosed:
        pass
    return responses, status, ws.close_code


def run(coroutine):
    return asyncio.run(asyncio.wait_for(coroutine, timeout=240))


def test_a_websocket_session_tracks_as_grpc_does(websocket_url, sequence, bin_dir, tmp_path):
    async def session():
        recorder = marrt.Recorder(str(tmp_path))
        async with websockets.connect(websocket_url, subprotocols=["marrt.v1"], max_size=64 << 20) as ws:
            assert ws.subprotocol == "marrt.v1"
            await ws.send(open_request(sequence))
            started = pb.TrackResponse()
            started.ParseFromString(await ws.recv())
            assert started.HasField("started") and started.started.session_id
            for index, name in enumerate(sorted(os.listdir(sequence / "images"))):
                await ws.send(frame_request((sequence / "images" / name).read_bytes(), index))
                while True:  # one frame in flight
                    response = pb.TrackResponse()
                    response.ParseFromString(await ws.recv())
                    recorder.record(response)
                    if response.client_sequence == index and marrt.recorder.is_frame_response(response):
                        break
            await ws.send(pb.TrackRequest(control=pb.Control(close=pb.Close())).SerializeToString())
            responses, status, code = await finish(ws)
        for response in responses:
            recorder.record(response)
        recorder.finish(FRAMES, 1.0)
        return recorder, status, code

    recorder, status, code = run(session())
    assert recorder.frame_responses == FRAMES
    assert len(recorder.poses) == FRAMES
    assert status == {"code": "OK", "message": ""}
    assert code == 1000
    assert ate(bin_dir, sequence / "groundtruth.tum", tmp_path / "poses.tum")["ate_sim3_percent_of_path"] <= 1.0


def test_a_bad_open_ends_with_the_status_as_text_and_4000_plus_its_code(websocket_url, sequence):
    async def session():
        async with websockets.connect(websocket_url) as ws:
            await ws.send(open_request(sequence, fx=math.nan))
            return await finish(ws)

    responses, status, code = run(session())
    assert responses == []
    assert status["code"] == "INVALID_ARGUMENT"
    assert "fx" in status["message"]
    assert code == 4000 + 3


@pytest.mark.parametrize("message,code", [("a text message", 1003), (b"\xff\xff\xff\xff", 1007),
                                          (b"\x00" * ((32 << 20) + 1), 1009)])
def test_transport_faults_close_the_socket_with_their_code(websocket_url, message, code):
    async def session():
        async with websockets.connect(websocket_url, max_size=None) as ws:
            await ws.send(message)
            return await finish(ws)

    assert run(session())[2] == code


def test_one_slot_a_second_socket_is_refused_and_a_vanished_browser_frees_it(bin_dir, sequence, tmp_path):
    small = ServerProcess(bin_dir, tmp_path / "server.log", "--max-sessions", "1")
    camera = marrt.Camera.from_yaml(str(sequence / "calibration.yaml"))

    async def hold_then_vanish():
        ws = await websockets.connect(small.websocket_url)
        await ws.send(open_request(sequence))
        started = pb.TrackResponse()
        started.ParseFromString(await ws.recv())
        assert started.HasField("started")
        # The one session is taken: over gRPC RESOURCE_EXHAUSTED, a second socket gets 1013.
        with pytest.raises(marrt.TrackError) as error:
            marrt.Session(small.grpc, camera=camera)
        assert error.value.code == "RESOURCE_EXHAUSTED"
        async with websockets.connect(small.websocket_url) as second:
            refused = await finish(second)
        ws.transport.abort()  # no close frame: the phone's network went away
        return refused

    try:
        assert run(hold_then_vanish())[2] == 1013
        # The vanished socket's stream is cancelled and its slot freed within a few seconds.
        deadline = time.monotonic() + 10.0
        while True:
            try:
                with marrt.Session(small.grpc, camera=camera) as session:
                    assert session.session_id
                break
            except marrt.TrackError as e:
                assert e.code == "RESOURCE_EXHAUSTED" and time.monotonic() < deadline, e
                time.sleep(0.2)
    finally:
        small.stop()


def scrape(port):
    """The server's Prometheus samples: {(name, labels text): value}."""
    text = urllib.request.urlopen(f"http://127.0.0.1:{port}/metrics", timeout=10).read().decode()
    return {(m.group(1), m.group(2) or ""): float(m.group(3))
            for m in re.finditer(r"^(\w+)(?:{([^}]*)})? (\S+)$", text, re.M)}


def test_every_close_the_gateway_makes_itself_is_counted_by_its_reason(bin_dir, sequence, tmp_path):
    server = ServerProcess(bin_dir, tmp_path / "server.log", "--max-sessions", "1", "--metrics-listen", "127.0.0.1:0")

    async def faults():
        codes = {}
        for reason, message in [("text_message", "a text message"), ("not_a_track_request", b"\xff\xff\xff\xff"),
                                ("message_too_big", b"\x00" * ((32 << 20) + 1))]:
            async with websockets.connect(server.websocket_url, max_size=None) as ws:
                await ws.send(message)
                codes[reason] = (await finish(ws))[2]
        async with websockets.connect(server.websocket_url + "?session=a%20b") as ws:
            codes["session_query"] = (await finish(ws))[2]
        async with websockets.connect(server.websocket_url) as held:
            await held.send(open_request(sequence))
            await held.recv()  # started: the one slot is taken
            async with websockets.connect(server.websocket_url) as second:
                codes["socket_limit"] = (await finish(second))[2]
            await held.send(pb.TrackRequest(control=pb.Control(close=pb.Close())).SerializeToString())
            codes["closed"] = (await finish(held))[2]
        return codes

    try:
        before = scrape(server.metrics)
        codes = run(faults())
        after = scrape(server.metrics)
    finally:
        server.stop()
    assert codes == {"text_message": 1003, "not_a_track_request": 1007, "message_too_big": 1009,
                     "session_query": 4003, "socket_limit": 1013, "closed": 1000}
    for reason in ["text_message", "not_a_track_request", "message_too_big", "session_query", "socket_limit"]:
        assert after[("marrt_websocket_closes_total", f'reason="{reason}"')] == 1, reason
    assert not any(name == "marrt_websocket_closes_total" for name, _ in before)
    # The two refused before a stream was opened count as refused streams; the bad query as its field.
    assert after[("marrt_streams_total", 'outcome="refused"')] == 2
    assert after[("marrt_rejections_total", 'field="query parameter session"')] == 1
    assert after[("marrt_streams_total", 'outcome="opened"')] == 1
    assert "websocket_closed[socket_limit]=1" in open(server.log_path).read()


@pytest.mark.parametrize("query,open_id,expected", [
    ("?session=ws-affinity-1", "", "ws-affinity-1"),  # the query's id opens the session
    ("?session=ws-affinity-2", "ws-affinity-2", "ws-affinity-2"),
    ("", "ws-affinity-3", "ws-affinity-3"),
    ("?session=ws-affinity-4", "another-id", "open.session_id"),  # would route one session apart
    ("?session=a%20b", "", "query parameter session"),  # not an id
    ("?session=" + "x" * 200, "", "query parameter session"),
])
def test_the_session_query_parameter_routes_like_the_affinity_header(websocket_url, sequence, query, open_id,
                                                                      expected):
    async def session():
        async with websockets.connect(websocket_url + query, subprotocols=["marrt.v1"]) as ws:
            request = pb.TrackRequest()
            request.ParseFromString(open_request(sequence))
            request.open.session_id = open_id
            try:
                await ws.send(request.SerializeToString())
            except websockets.ConnectionClosed:
                pass  # a refused query can end the socket before the open is read
            first = await ws.recv()
            if isinstance(first, str):
                return json.loads(first), None, ws
            started = pb.TrackResponse()
            started.ParseFromString(first)
            await ws.send(pb.TrackRequest(control=pb.Control(close=pb.Close())).SerializeToString())
            await finish(ws)
            return None, started, ws

    status, started, ws = run(session())
    if expected.startswith("ws-affinity"):
        assert started is not None and started.started.session_id == expected, status
    else:
        assert started is None and status["code"] == "INVALID_ARGUMENT", status
        assert expected in status["message"], status
        assert ws.close_code == 4000 + 3


@pytest.fixture(scope="module")
def token_server(bin_dir, tmp_path_factory):
    folder = tmp_path_factory.mktemp("tokens")
    (folder / "tokens").write_text(f"{TOKEN} phone\n")
    server = ServerProcess(bin_dir, folder / "server.log", "--auth-tokens", str(folder / "tokens"))
    yield server.websocket_url
    server.stop()


@pytest.mark.parametrize("how", ["none", "query", "subprotocol", "wrong"])
def test_tokens_come_from_the_query_or_a_subprotocol(token_server, sequence, how):
    url, subprotocols = token_server, ["marrt.v1"]
    if how == "query":
        url += f"?access_token={TOKEN}"
    elif how == "subprotocol":
        subprotocols.append(f"access_token.{TOKEN}")
    elif how == "wrong":
        url += "?access_token=not-the-token-at-all-000"

    async def session():
        async with websockets.connect(url, subprotocols=subprotocols) as ws:
            try:
                await ws.send(open_request(sequence))
            except websockets.ConnectionClosed:
                pass  # a refused token can end the stream before the open is read
            first = await ws.recv()
            if isinstance(first, str):
                return json.loads(first), None
            started = pb.TrackResponse()
            started.ParseFromString(first)
            return None, started

    status, started = run(session())
    if how in ("query", "subprotocol"):
        assert started is not None and started.HasField("started")
    else:
        assert status["code"] == "UNAUTHENTICATED", status
        assert "token" in status["message"]


def test_the_page_folder_is_served_as_files_and_nothing_runs(bin_dir, tmp_path):
    import urllib.error
    import urllib.request

    root = tmp_path / "www"
    (root / "sub").mkdir(parents=True)
    (root / "index.html").write_text("<html>marrt</html>")
    (root / "app.mjs").write_text("export const x = 1;")
    (root / "run.cgi").write_text("#!/bin/sh\necho executed\n")
    (root / "run.cgi").chmod(0o755)
    server = ServerProcess(bin_dir, tmp_path / "server.log", "--http-root", str(root))
    base = f"http://127.0.0.1:{server.http}"
    try:
        with urllib.request.urlopen(base + "/", timeout=10) as r:
            assert r.read() == b"<html>marrt</html>"
        with urllib.request.urlopen(base + "/app.mjs", timeout=10) as r:
            assert r.headers["Content-Type"].startswith("text/javascript")  # ES modules load
        with urllib.request.urlopen(base + "/run.cgi", timeout=10) as r:
            assert b"echo executed" in r.read()  # sent as it is, never run
        for path in ("/sub/", "/nothing.html"):
            with pytest.raises(urllib.error.HTTPError) as error:
                urllib.request.urlopen(base + path, timeout=10)
            assert error.value.code in (403, 404), path  # no directory listing
    finally:
        server.stop()


def test_with_tls_the_page_and_the_socket_are_https_and_wss(bin_dir, sequence, tmp_path):
    import ssl
    import urllib.request

    cert, key = tmp_path / "cert.pem", tmp_path / "key.pem"
    subprocess.run(["openssl", "req", "-x509", "-newkey", "rsa:2048", "-nodes", "-keyout", str(key), "-out",
                    str(cert), "-days", "2", "-subj", "/CN=localhost", "-addext",
                    "subjectAltName=IP:127.0.0.1,DNS:localhost"], check=True, capture_output=True, timeout=60)
    (tmp_path / "www").mkdir()
    (tmp_path / "www" / "index.html").write_text("<html>over tls</html>")
    server = ServerProcess(bin_dir, tmp_path / "server.log", "--tls-cert", str(cert), "--tls-key", str(key),
                           "--http-root", str(tmp_path / "www"))
    context = ssl.create_default_context(cafile=str(cert))
    try:
        with urllib.request.urlopen(f"https://127.0.0.1:{server.http}/", context=context, timeout=10) as r:
            assert r.read() == b"<html>over tls</html>"

        async def session():
            async with websockets.connect(f"wss://127.0.0.1:{server.http}/v1/track", ssl=context) as ws:
                await ws.send(open_request(sequence))
                started = pb.TrackResponse()
                started.ParseFromString(await ws.recv())
                return started

        assert run(session()).HasField("started")
    finally:
        server.stop()
