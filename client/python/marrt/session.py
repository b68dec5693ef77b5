"""One camera's Track stream to marrt-server: the open message, then frames and controls from
the caller, responses back in order. A thin wrapper over the generated stub: grpcio runs the
stream; requests go through a queue that grpcio drains on its own thread.

    with Session("127.0.0.1:50051", camera=camera, composite=True) as session:
        for response in session.stream(frames, fps=30):
            ...

Behind a load balancer, give every camera of a session the same `session_id` (chosen by the
client, e.g. uuid4().hex): it also goes as the call metadata `x-marrt-session` that balancers hash
on. A server that drains sends one response with `draining` set, and ends the stream after
`draining.grace_s` with UNAVAILABLE: open a new Session then.

Errors: a stream the server ends with a status raises TrackError (the gRPC code's name and the
server's message, which names the field at fault); a frame the server cannot use is answered
with `response.error` and the stream goes on.
"""

import queue
import threading
import time
from typing import Dict, Iterable, Iterator, Optional, Sequence

import grpc

from marrt.camera import Camera
from marrt.frames import Frame, encode_frame
from marrt.recorder import is_frame_response
from marrt.v1 import marrt_pb2 as pb
from marrt.v1 import marrt_pb2_grpc as pb_grpc

JOIN_MODES = {"create": pb.JOIN_MODE_CREATE, "join": pb.JOIN_MODE_JOIN, "create_or_join": pb.JOIN_MODE_CREATE_OR_JOIN}
_END = object()


class TrackError(RuntimeError):
    """The stream ended with a gRPC status other than OK: `code` is its name (e.g.
    "INVALID_ARGUMENT"), `message` the server's text."""

    def __init__(self, code: str, message: str):
        super().__init__(f"{code}: {message}")
        self.code = code
        self.message = message


def _channel(target: str, tls_ca: Optional[str], tls_server_name: Optional[str], max_receive_mb: int) -> grpc.Channel:
    options = [("grpc.max_receive_message_length", max_receive_mb * 1024 * 1024)]
    if tls_server_name:
        options.append(("grpc.ssl_target_name_override", tls_server_name))
    if tls_ca is None:
        return grpc.insecure_channel(target, options=options)
    with open(tls_ca, "rb") as f:
        credentials = grpc.ssl_channel_credentials(root_certificates=f.read())
    return grpc.secure_channel(target, credentials, options=options)


class Session:
    def __init__(self, target: str, camera: Optional[Camera] = None, calibration_name: str = "",
                 session_id: str = "", camera_id: str = "cam0", join: str = "create_or_join",
                 depth: bool = False, composite: bool = False, composite_jpeg_quality: int = 0,
                 features: bool = False, models: Sequence[pb.VirtualModel] = (), map_every: int = 0,
                 open_overrides: Optional[pb.SessionOpen] = None, token: Optional[str] = None,
                 tls_ca: Optional[str] = None, tls_server_name: Optional[str] = None,
                 connect_timeout_s: float = 10.0, max_receive_mb: int = 64, encoding: str = "jpeg",
                 jpeg_quality: int = 95):
        if camera is None and not calibration_name:
            raise ValueError("a session needs a camera or the name of a calibration stored on the server")
        if join not in JOIN_MODES:
            raise ValueError(f"join '{join}' must be one of {', '.join(JOIN_MODES)}")
        if not 1 <= jpeg_quality <= 100:
            raise ValueError(f"jpeg_quality {jpeg_quality} must lie in [1, 100]")
        open_message = pb.SessionOpen(session_id=session_id, camera_id=camera_id, join_mode=JOIN_MODES[join],
                                      calibration_name=calibration_name)
        if camera is not None:
            camera.check()
            open_message.camera.CopyFrom(camera.to_proto())
        open_message.outputs.features = features
        if depth:
            open_message.outputs.depth.enabled = True
            open_message.outputs.depth_encoding = pb.DEPTH_ENCODING_PNG16_MM
        if composite:
            open_message.outputs.composite.enabled = True
            open_message.outputs.composite_jpeg_quality = composite_jpeg_quality
        if map_every < 0:
            raise ValueError(f"map_every {map_every} must be 0 (no map) or more")
        if map_every:
            open_message.outputs.map.enabled = True
            open_message.outputs.map.every_n_frames = map_every
        open_message.models.extend(models)
        if open_overrides is not None:
            open_message.MergeFrom(open_overrides)
        self.encoding, self.jpeg_quality = encoding, jpeg_quality
        self.target = target
        self._channel = _channel(target, tls_ca, tls_server_name, max_receive_mb)
        try:
            grpc.channel_ready_future(self._channel).result(timeout=connect_timeout_s)
        except grpc.FutureTimeoutError:
            self._channel.close()
            raise TrackError("UNAVAILABLE", f"marrt-server at {target} cannot be reached within "
                                            f"{connect_timeout_s:g} s") from None
        self._requests: "queue.Queue" = queue.Queue()
        self._requests.put(pb.TrackRequest(open=open_message))
        metadata = [("authorization", f"Bearer {token}")] if token else []
        if open_message.session_id:  # session affinity: balancers route a session's cameras by it
            metadata.append(("x-marrt-session", open_message.session_id))
        self._call = pb_grpc.MarrtServiceStub(self._channel).Track(self._drain_requests(), metadata=metadata or None)
        self._lock = threading.Condition()
        self._sent_at: Dict[int, float] = {}
        self._latency_ms: Dict[int, float] = {}
        self._answered = 0
        self._ended = False
        self._writes_done = False
        self.frames_sent = 0
        started = self._read()
        if started is None or not started.HasField("started"):
            self._channel.close()
            raise TrackError("UNKNOWN", "the server's first answer was not SessionStarted")
        self.started = started.started
        self.session_id = started.started.session_id
        self.camera_id = started.started.camera_id

    # The stream's requests, as grpcio asks for them.
    def _drain_requests(self) -> Iterator[pb.TrackRequest]:
        while True:
            request = self._requests.get()
            if request is _END:
                return
            yield request

    def _read(self) -> Optional[pb.TrackResponse]:
        """The next response; None at the stream's end (OK); TrackError for any other status."""
        try:
            response = next(self._call)
        except StopIteration:
            self._mark_ended()
            return None
        except grpc.RpcError as e:
            self._mark_ended()
            raise TrackError(e.code().name, e.details() or "") from None
        if is_frame_response(response):
            with self._lock:
                self._answered += 1
                sent = self._sent_at.pop(response.client_sequence, None)
                if sent is not None:
                    self._latency_ms[response.client_sequence] = 1000.0 * (time.monotonic() - sent)
                self._lock.notify_all()
        return response

    def _mark_ended(self) -> None:
        with self._lock:
            self._ended = True
            self._lock.notify_all()

    def latency_ms(self, response: pb.TrackResponse) -> Optional[float]:
        """From the write of the frame `response` answers to its arrival, milliseconds."""
        with self._lock:
            return self._latency_ms.pop(response.client_sequence, None)

    # Requests.
    def send(self, image, timestamp_s: float, sequence: Optional[int] = None) -> int:
        """Queues one frame (a numpy image or JPEG / PNG bytes); returns its client_sequence."""
        if self._writes_done:
            raise RuntimeError("the session is closed")
        sequence = self.frames_sent if sequence is None else sequence
        request = pb.TrackRequest(frame=encode_frame(image, timestamp_s, sequence, self.encoding, self.jpeg_quality))
        with self._lock:
            self._sent_at[sequence] = time.monotonic()
        self._requests.put(request)
        self.frames_sent += 1
        return sequence

    def place_anchor(self, anchor_id: str, u: float, v: float) -> None:
        """Asks for an anchor where the ray through pixel (u, v) meets the scene; answered by a
        response with control.anchor_placed (or an error naming control.place_anchor)."""
        self._control(pb.Control(place_anchor=pb.PlaceAnchor(anchor_id=anchor_id, u=u, v=v)))

    def set_scale(self, reference: pb.ScaleReference) -> None:
        self._control(pb.Control(set_scale=reference))

    def reset(self) -> None:
        self._control(pb.Control(reset=pb.Reset()))

    def _control(self, control: pb.Control) -> None:
        if self._writes_done:
            raise RuntimeError("the session is closed")
        self._requests.put(pb.TrackRequest(control=control))

    # Responses.
    def responses(self) -> Iterator[pb.TrackResponse]:
        """Every response until the stream ends."""
        while (response := self._read()) is not None:
            yield response

    def stream(self, frames: Iterable[Frame], fps: Optional[float] = 30.0, live: bool = False,
               close: bool = True) -> Iterator[pb.TrackResponse]:
        """Sends `frames` from a writer thread and yields every response as it arrives.
        fps: pace at this rate (timestamps index / fps where a frame has none); None: send each frame
        once the previous one is answered (one in flight). live: read a frame only when it is due,
        so the newest one goes out. close: end the session after the last frame."""
        if fps is not None and not fps > 0:
            raise ValueError(f"fps {fps} must be positive (or None: one frame in flight)")
        failure = []
        writer = threading.Thread(target=self._write_frames, args=(frames, fps, live, close, failure), daemon=True)
        writer.start()
        try:
            yield from self.responses()
        finally:
            with self._lock:
                self._ended = True
                self._lock.notify_all()
            writer.join(timeout=10.0)
        if failure:
            raise failure[0]

    def _write_frames(self, frames: Iterable[Frame], fps: Optional[float], live: bool, close: bool, failure) -> None:
        t0 = time.monotonic()
        rate = fps or 30.0
        iterator = iter(frames)
        try:
            sent = 0
            while True:
                if live and not self._wait_turn(t0, sent, fps):
                    return
                frame = next(iterator, None)
                if frame is None:
                    break
                if not live and not self._wait_turn(t0, sent, fps):
                    return
                timestamp = frame.timestamp_s if frame.timestamp_s is not None else frame.index / rate
                self.send(frame.image, timestamp, frame.index)
                sent += 1
        except Exception as e:  # the reader re-raises it in the caller's thread
            failure.append(e)
        if close:
            self.close_writes()

    def _wait_turn(self, t0: float, sent: int, fps: Optional[float]) -> bool:
        with self._lock:
            if fps is None:
                self._lock.wait_for(lambda: self._answered >= sent or self._ended)
            else:
                self._lock.wait_for(lambda: self._ended, timeout=max(0.0, t0 + sent / fps - time.monotonic()))
            return not self._ended

    def close_writes(self) -> None:
        """Sends Close and ends the requests; the server answers what is in flight, then ends."""
        if self._writes_done:
            return
        self._writes_done = True
        self._requests.put(pb.TrackRequest(control=pb.Control(close=pb.Close())))
        self._requests.put(_END)

    def close(self) -> None:
        """Ends the session and reads what is left of the stream."""
        self.close_writes()
        try:
            for _ in self.responses():
                pass
        finally:
            self._channel.close()

    def __enter__(self) -> "Session":
        return self

    def __exit__(self, kind, value, traceback) -> None:
        if kind is not None:
            self._call.cancel()
            self._channel.close()
            return
        self.close()
