"""python3 -m marrt.track: stream a folder, a video or a camera to marrt-server and save what
comes back, as marrt-client does (same flag names, same --out layout: poses.tum, frames.jsonl,
summary.json, composite/, depth/). Exit status 0 when the stream ended OK, 1 when it failed,
2 on a bad flag."""

import argparse
import os
import sys
import time

from marrt.camera import Camera, CameraError
from marrt.frames import ENCODINGS, image_size
from marrt.recorder import Recorder, is_frame_response
from marrt.session import JOIN_MODES, Session, TrackError
from marrt.sources import SourceError, open_source
from marrt.v1 import marrt_pb2 as pb

PRIMITIVES = {"cube": pb.PRIMITIVE_CUBE, "axes": pb.PRIMITIVE_AXES, "grid": pb.PRIMITIVE_GRID}


def parse_args(argv):
    p = argparse.ArgumentParser(prog="python3 -m marrt.track", description=__doc__.split("\n\n")[0])
    p.add_argument("--server", default="127.0.0.1:50051", help="marrt-server address HOST:PORT")
    p.add_argument("--source", required=True, help="a folder of images, a video file, camera:N or /dev/videoN")
    camera = p.add_mutually_exclusive_group(required=True)
    camera.add_argument("--calibration", help="OpenCV YAML with camera_matrix and distortion_coefficients")
    camera.add_argument("--intrinsics", help="fx,fy,cx,cy (no distortion)")
    camera.add_argument("--fov", type=float, help="horizontal field of view, degrees: an estimate of the intrinsics")
    camera.add_argument("--calibration-name", help="a calibration stored on the server (Calibrate store_as)")
    p.add_argument("--out", default="", help="folder for poses.tum, frames.jsonl, summary.json (empty: save nothing)")
    p.add_argument("--fps", type=float, default=30.0, help="pacing, and timestamps index/fps for sources without times")
    p.add_argument("--max-rate", action="store_true", help="send each frame as soon as the previous one is answered")
    p.add_argument("--max-frames", type=int, default=0, help="stop after this many frames (0: all)")
    p.add_argument("--encoding", default="jpeg", choices=ENCODINGS, help="how decoded frames travel")
    p.add_argument("--jpeg-quality", type=int, default=95, help="JPEG quality 1..100")
    p.add_argument("--session", default="", help="session id to create or join (empty: the server picks one)")
    p.add_argument("--join", default="create_or_join", choices=sorted(JOIN_MODES))
    p.add_argument("--camera-id", default="cam0", help="this camera's id in the session")
    p.add_argument("--features", action="store_true", help="ask for the tracked 2-D features in every response")
    p.add_argument("--depth", action="store_true", help="ask for depth maps (saved as depth/NNNNNN.png, 16-bit mm)")
    p.add_argument("--composite", action="store_true", help="ask for composited frames (composite/NNNNNN.jpg)")
    p.add_argument("--map-every", type=int, default=0,
                   help="ask for the map's changes every N frames and save the map as map.ply (0: no map)")
    p.add_argument("--model", default="", help="virtual models on the tap anchor: cube, axes, grid (comma-separated)")
    p.add_argument("--model-scale", type=float, default=0.3,
                   help="size of the models: a fraction of the tap distance while the map is not metric, metres once it is")
    p.add_argument("--tap", default="", help="U,V: place the anchor 'tap' at this pixel once posed")
    p.add_argument("--token-file", default="", help="file holding the bearer token the server requires")
    p.add_argument("--tls-ca", default=None, help="PEM CA that signed the server's certificate: connect with TLS")
    p.add_argument("--tls-server-name", default=None, help="name to check in the server's certificate")
    p.add_argument("--connect-timeout", type=float, default=10.0, help="seconds to wait for the server")
    p.add_argument("--quiet", action="store_true", help="no progress line")
    args = p.parse_args(argv)
    if not args.fps > 0:
        p.error(f"--fps {args.fps} must be positive")
    if not 1 <= args.jpeg_quality <= 100:
        p.error(f"--jpeg-quality {args.jpeg_quality} must lie in [1, 100]")
    if args.max_frames < 0:
        p.error(f"--max-frames {args.max_frames} must not be negative")
    if args.tap:
        try:
            args.tap = tuple(float(x) for x in args.tap.split(","))
            assert len(args.tap) == 2
        except (ValueError, AssertionError):
            p.error(f"--tap '{args.tap}' must be U,V in pixels")
    args.models = [m for m in args.model.split(",") if m]
    for m in args.models:
        if m not in PRIMITIVES:
            p.error(f"--model '{m}' must be one of {', '.join(PRIMITIVES)}")
    if args.models and not args.tap:
        p.error("--model needs --tap (the models hang on the anchor the tap places)")
    return args


def camera_for(args, first_image):
    if args.calibration_name:
        return None
    if args.calibration:
        return Camera.from_yaml(args.calibration)
    width, height = image_size(first_image)
    if args.intrinsics:
        return Camera.from_intrinsics(args.intrinsics, width, height)
    return Camera.from_fov(args.fov, width, height)


def with_first(first, rest):
    yield first
    yield from rest


class TapPlacer:
    """Places the anchor 'tap' once a pose comes with a depth map (or after ten posed frames);
    a miss is retried ten posed frames later, three times at most."""

    def __init__(self, tap, wants_depth):
        self.tap, self.wants_depth = tap, wants_depth
        self.posed = self.tries = self.due = 0
        self.placed = self.in_flight = False

    def on_response(self, session, response):
        if not self.tap or self.placed:
            return
        if response.control.HasField("anchor_placed"):
            self.placed = True
        elif self.in_flight and response.HasField("error") and response.error.field.startswith("control.place_anchor"):
            self.in_flight, self.due = False, self.posed + 10
        elif not self.in_flight and self.tries < 3 and response.has_pose:
            self.posed += 1
            if self.posed >= self.due and (response.HasField("depth") or self.posed >= 10 or not self.wants_depth):
                session.place_anchor("tap", *self.tap)
                self.in_flight, self.tries = True, self.tries + 1


def models_for(args):
    models = []
    for name in args.models:
        model = pb.VirtualModel(model_id=name, primitive=PRIMITIVES[name], anchor_id="tap", scale=args.model_scale)
        model.anchor_from_model.rotation.w = 1.0
        models.append(model)
    return models


def run(args) -> int:
    token = None
    if args.token_file:
        with open(args.token_file) as f:
            token = f.read().strip()
    source = open_source(args.source, args.max_frames)
    frames = iter(source)
    first = next(frames, None)
    if first is None:
        print(f"marrt.track: source {args.source} gave no frames", file=sys.stderr)
        return 1
    camera = camera_for(args, first.image)
    recorder = Recorder(args.out or None)
    tap = TapPlacer(args.tap, args.depth)
    start = time.monotonic()
    session = Session(args.server, camera=camera, calibration_name=args.calibration_name or "",
                      session_id=args.session, camera_id=args.camera_id, join=args.join, depth=args.depth,
                      composite=args.composite or bool(args.models), features=args.features,
                      models=models_for(args), map_every=args.map_every, token=token, tls_ca=args.tls_ca, tls_server_name=args.tls_server_name,
                      connect_timeout_s=args.connect_timeout, encoding=args.encoding, jpeg_quality=args.jpeg_quality)
    print(f"session {session.session_id} camera {session.camera_id} (server {session.started.server_version})")
    try:
        for response in session.stream(with_first(first, frames), fps=None if args.max_rate else args.fps,
                                       live=source.live):
            tap.on_response(session, response)
            if response.HasField("error"):
                print(f"frame {response.client_sequence}: {pb.ErrorCode.Name(response.error.code)} "
                      f"{response.error.field}: {response.error.message}", file=sys.stderr)
            if response.control.HasField("anchor_placed"):
                print(f"anchor {response.control.anchor_placed.anchor_id} placed")
            recorder.record(response, session.latency_ms(response) if is_frame_response(response) else None)
            if not args.quiet and is_frame_response(response) and recorder.frame_responses % 30 == 0:
                print(f"\r{recorder.frame_responses} answered, {recorder.with_pose} posed", end="", file=sys.stderr,
                      flush=True)
    finally:
        source.close()
    if not args.quiet:
        print(file=sys.stderr)
    wall = time.monotonic() - start
    recorder.finish(session.frames_sent, wall)
    print(recorder.summary_text(session.frames_sent, wall))
    if args.out:
        print(f"wrote {args.out}/{{poses.tum,frames.jsonl,summary.json}}")
        if recorder.map.updates:
            print(f"wrote {args.out}/map.ply ({len(recorder.map.points)} points, {len(recorder.map.keyframes)} keyframes "
                  f"from {recorder.map.updates} map updates)")
    return 0


def main(argv=None) -> int:
    args = parse_args(sys.argv[1:] if argv is None else argv)
    try:
        return run(args)
    except (TrackError, CameraError, SourceError, ValueError, OSError) as e:
        print(f"marrt.track: {e}", file=sys.stderr)
        return 1


if __name__ == "__main__":
    sys.exit(main())
