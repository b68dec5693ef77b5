"""The client's copy of a session's map (outputs.map): each TrackResponse.map delta applied in order
(removals, then additions and moves), as numpy arrays, and written as map.ply (binary PLY: x y z
float, red green blue uchar, observations uint), the same file marrt-client --map-every writes."""

from typing import Dict

import numpy as np

from marrt.v1 import marrt_pb2 as pb

PLY_VERTEX = np.dtype([("x", "<f4"), ("y", "<f4"), ("z", "<f4"), ("red", "u1"), ("green", "u1"), ("blue", "u1"),
                       ("observations", "<u4")])


class MapCopy:
    def __init__(self):
        self.points: Dict[int, pb.MapPoint] = {}
        self.keyframes: Dict[int, pb.Transform] = {}
        self.updates = 0
        self.server_total_points = 0

    def apply(self, update: pb.MapUpdate) -> None:
        for point_id in update.removed_point_ids:
            self.points.pop(point_id, None)
        for keyframe_id in update.removed_keyframe_ids:
            self.keyframes.pop(keyframe_id, None)
        for point in update.points:
            self.points[point.point_id] = point
        for keyframe in update.keyframes:
            self.keyframes[keyframe.keyframe_id] = keyframe.world_from_cam
        self.updates += 1
        self.server_total_points = update.total_points

    def vertices(self) -> np.ndarray:
        """The points, ordered by id, as PLY_VERTEX records."""
        out = np.zeros(len(self.points), dtype=PLY_VERTEX)
        for i, point_id in enumerate(sorted(self.points)):
            p = self.points[point_id]
            out[i] = (p.position.x, p.position.y, p.position.z, (p.rgb >> 16) & 255, (p.rgb >> 8) & 255, p.rgb & 255,
                      p.observations)
        return out

    def write_ply(self, path: str) -> None:
        vertices = self.vertices()
        header = ("ply\nformat binary_little_endian 1.0\ncomment marrt map points (outputs.map)\n"
                  f"element vertex {len(vertices)}\nproperty float x\nproperty float y\nproperty float z\n"
                  "property uchar red\nproperty uchar green\nproperty uchar blue\nproperty uint observations\n"
                  "end_header\n")
        with open(path, "wb") as f:
            f.write(header.encode())
            f.write(vertices.tobytes())
