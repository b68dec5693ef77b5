"""marrt: a thin Python client of marrt-server's Track stream (proto/marrt/v1/marrt.proto).

    import marrt
    camera = marrt.Camera.from_yaml("calibration.yaml")
    with marrt.Session("127.0.0.1:50051", camera=camera) as session:
        for response in session.stream(marrt.open_source("frames/")):
            if response.has_pose:
                print(response.frame_index, marrt.pose_of(response.world_from_cam))

The messages are the generated ones (marrt.v1.marrt_pb2, built from proto/ with the server);
this package only packs images into Frame messages, runs the stream and writes what comes back.
`python3 -m marrt.track --help` is the command-line client.
"""

from marrt.camera import Camera, CameraError
from marrt.frames import Frame, encode_frame
from marrt.map_copy import MapCopy
from marrt.recorder import Recorder, pose_of
from marrt.session import Session, TrackError
from marrt.sources import SourceError, open_source

__all__ = [
    "Camera",
    "CameraError",
    "Frame",
    "MapCopy",
    "Recorder",
    "Session",
    "SourceError",
    "TrackError",
    "encode_frame",
    "open_source",
    "pose_of",
]
