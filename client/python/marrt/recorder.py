"""What a run leaves behind, in marrt-client's layout (--out DIR): poses.tum (the newest pose of
every frame, live or revised, world_from_cam), frames.jsonl (every frame response as proto JSON,
images and the map left out), summary.json, and composite/NNNNNN.jpg, depth/NNNNNN.png and map.ply
when asked for."""

import json
import os
from typing import Dict, List, Optional, Tuple

import numpy as np
from google.protobuf import json_format

from marrt.map_copy import MapCopy
from marrt.v1 import marrt_pb2 as pb


def pose_of(transform: pb.Transform) -> np.ndarray:
    """A Transform as a 4 x 4 matrix (for world_from_cam: camera to world)."""
    q, t = transform.rotation, transform.translation
    w, x, y, z = q.w, q.x, q.y, q.z
    n = w * w + x * x + y * y + z * z
    s = 2.0 / n if n > 0 else 0.0
    m = np.eye(4)
    m[:3, :3] = [
        [1 - s * (y * y + z * z), s * (x * y - z * w), s * (x * z + y * w)],
        [s * (x * y + z * w), 1 - s * (x * x + z * z), s * (y * z - x * w)],
        [s * (x * z - y * w), s * (y * z + x * w), 1 - s * (x * x + y * y)],
    ]
    m[:3, 3] = [t.x, t.y, t.z]
    return m


def is_frame_response(response: pb.TrackResponse) -> bool:
    return response.state != pb.TRACKING_STATE_UNSPECIFIED and not response.HasField("started") \
        and not response.HasField("control")


def _percentile(values: List[float], q: float) -> float:
    return float(np.percentile(values, q * 100.0, method="nearest")) if values else 0.0


class Recorder:
    def __init__(self, out_dir: Optional[str] = None):
        self.out_dir = out_dir
        self.poses: Dict[int, Tuple[float, pb.Transform]] = {}
        self.revised: set = set()
        self.states: Dict[str, int] = {}
        self.frame_responses = 0
        self.with_pose = 0
        self.latency_ms: List[float] = []
        self._frames = None
        self.map = MapCopy()
        if out_dir:
            os.makedirs(out_dir, exist_ok=True)
            self._frames = open(os.path.join(out_dir, "frames.jsonl"), "w")

    def record(self, response: pb.TrackResponse, latency_ms: Optional[float] = None) -> None:
        if response.HasField("map"):  # on any response: the server may move a delta onto the next one
            self.map.apply(response.map)
        if not is_frame_response(response):
            return
        self.frame_responses += 1
        state = pb.TrackingState.Name(response.state).removeprefix("TRACKING_STATE_")
        self.states[state] = self.states.get(state, 0) + 1
        if latency_ms is not None:
            self.latency_ms.append(latency_ms)
        if response.has_pose:
            self.with_pose += 1
            self.poses[response.frame_index] = (response.timestamp_s, response.world_from_cam)
        for revised in response.revised_poses:
            self.poses[revised.frame_index] = (revised.timestamp_s, revised.world_from_cam)
            self.revised.add(revised.frame_index)
        if not self.out_dir:
            return
        if response.HasField("composite"):
            self._save("composite", response.frame_index, "jpg", response.composite.data)
        if response.HasField("depth"):
            png = response.depth.encoding == pb.DEPTH_ENCODING_PNG16_MM
            self._save("depth", response.frame_index, "png" if png else "f32", response.depth.data)
        copy = pb.TrackResponse()
        copy.CopyFrom(response)
        copy.ClearField("composite")
        copy.ClearField("depth")
        copy.ClearField("map")  # the map goes to map.ply
        text = json_format.MessageToJson(copy, preserving_proto_field_name=True, including_default_value_fields=True,
                                         indent=None)
        self._frames.write(text + "\n")

    def _save(self, folder: str, index: int, ext: str, data: bytes) -> None:
        os.makedirs(os.path.join(self.out_dir, folder), exist_ok=True)
        with open(os.path.join(self.out_dir, folder, f"{index:06d}.{ext}"), "wb") as f:
            f.write(data)

    def summary(self, frames_sent: int, wall_s: float) -> dict:
        return {
            "frames_sent": frames_sent,
            "frame_responses": self.frame_responses,
            "with_pose": self.with_pose,
            "revised_poses": len(self.revised),
            "with_any_pose": len(self.poses),
            "wall_s": wall_s,
            "fps": self.frame_responses / wall_s if wall_s > 0 else 0.0,
            "states": self.states,
            "latency_median_ms": _percentile(self.latency_ms, 0.5),
            "latency_p99_ms": _percentile(self.latency_ms, 0.99),
            **({"map_updates": self.map.updates, "map_points": len(self.map.points),
                "map_keyframes": len(self.map.keyframes)} if self.map.updates else {}),
        }

    def summary_text(self, frames_sent: int, wall_s: float) -> str:
        s = self.summary(frames_sent, wall_s)
        answered = max(1, s["frame_responses"])
        lines = [
            f"frames sent {frames_sent}, answered {s['frame_responses']}, with a pose {s['with_pose']} live "
            f"({100.0 * s['with_pose'] / answered:.1f}%), {s['with_any_pose']} with the revised poses "
            f"({100.0 * s['with_any_pose'] / answered:.1f}%), {s['fps']:.1f} frames/s",
            "states: " + " ".join(f"{k}={v}" for k, v in sorted(s["states"].items())),
        ]
        if self.latency_ms:
            lines.append(f"end-to-end latency (frame sent -> answer received): median {s['latency_median_ms']:.1f} ms, "
                         f"p99 {s['latency_p99_ms']:.1f} ms")
        return "\n".join(lines)

    def finish(self, frames_sent: int, wall_s: float) -> None:
        if not self.out_dir:
            return
        self._frames.close()
        with open(os.path.join(self.out_dir, "poses.tum"), "w") as f:
            f.write("# timestamp tx ty tz qx qy qz qw (world_from_cam; the newest pose of each frame)\n")
            for index in sorted(self.poses):
                t, pose = self.poses[index]
                q, p = pose.rotation, pose.translation
                f.write(f"{t:.6f} {p.x:.9f} {p.y:.9f} {p.z:.9f} {q.x:.9f} {q.y:.9f} {q.z:.9f} {q.w:.9f}\n")
        if self.map.updates:
            self.map.write_ply(os.path.join(self.out_dir, "map.ply"))
        with open(os.path.join(self.out_dir, "summary.json"), "w") as f:
            json.dump(self.summary(frames_sent, wall_s), f, indent=1)
