"""The camera a session opens with: pinhole intrinsics, distortion and image size, from an
OpenCV calibration YAML (what marrt-client --calibration and marrt-synth write), from
fx,fy,cx,cy, or estimated from a horizontal field of view (a phone without a calibration)."""

import math
from dataclasses import dataclass, field
from typing import Sequence

from marrt.v1 import marrt_pb2 as pb


class CameraError(ValueError):
    """A camera that cannot be used, naming the field that is wrong."""


@dataclass
class Camera:
    width: int
    height: int
    fx: float
    fy: float
    cx: float
    cy: float
    distortion: Sequence[float] = field(default_factory=tuple)  # k1 k2 p1 p2 [k3 ...]
    readout_s: float = 0.0  # rolling shutter: seconds to read the rows top to bottom (0: global shutter)

    def check(self) -> None:
        if self.width <= 0 or self.height <= 0:
            raise CameraError(f"camera size {self.width}x{self.height} must be positive")
        for name in ("fx", "fy", "cx", "cy"):
            value = getattr(self, name)
            if not math.isfinite(value):
                raise CameraError(f"camera {name} is {value}: it must be finite")
        if self.fx <= 0 or self.fy <= 0:
            raise CameraError(f"camera fx, fy ({self.fx}, {self.fy}) must be positive")
        if not all(math.isfinite(d) for d in self.distortion):
            raise CameraError("camera distortion has a value that is not finite")
        if not (math.isfinite(self.readout_s) and 0.0 <= self.readout_s <= 0.25):
            raise CameraError(f"camera readout_s {self.readout_s} must lie in [0, 0.25] seconds")

    def to_proto(self) -> pb.CameraModel:
        model = pb.CameraModel(width=self.width, height=self.height, fx=self.fx, fy=self.fy, cx=self.cx, cy=self.cy,
                               readout_s=self.readout_s)
        if len(self.distortion) > 0:
            model.distortion_model = pb.DISTORTION_MODEL_RADIAL_TANGENTIAL
            model.distortion.extend(float(d) for d in self.distortion)
        return model

    @staticmethod
    def from_intrinsics(text: str, width: int, height: int) -> "Camera":
        """`fx,fy,cx,cy` (no distortion) for an image of width x height."""
        parts = text.split(",")
        try:
            fx, fy, cx, cy = (float(p) for p in parts)
        except ValueError:
            raise CameraError(f"intrinsics '{text}' must be four numbers fx,fy,cx,cy") from None
        return Camera(width, height, fx, fy, cx, cy)

    @staticmethod
    def from_fov(horizontal_fov_deg: float, width: int, height: int) -> "Camera":
        """Square pixels, principal point at the centre, focal length from the horizontal field of
        view: an estimate good enough to track with, not a calibration."""
        if not 10.0 <= horizontal_fov_deg <= 170.0:
            raise CameraError(f"field of view {horizontal_fov_deg} degrees must lie in [10, 170]")
        f = 0.5 * width / math.tan(math.radians(horizontal_fov_deg) / 2.0)
        return Camera(width, height, f, f, width / 2.0, height / 2.0)

    @staticmethod
    def from_yaml(path: str, width: int = 0, height: int = 0) -> "Camera":
        """An OpenCV FileStorage YAML with camera_matrix, distortion_coefficients and, when present,
        image_width / image_height (else `width` x `height`)."""
        import cv2  # only this reader needs OpenCV

        storage = cv2.FileStorage(str(path), cv2.FILE_STORAGE_READ)
        if not storage.isOpened():
            raise CameraError(f"calibration {path}: cannot be read as OpenCV YAML")
        try:
            matrix = storage.getNode("camera_matrix").mat()
            if matrix is None or matrix.shape != (3, 3):
                raise CameraError(f"calibration {path}: camera_matrix must be a 3x3 matrix")
            node = storage.getNode("distortion_coefficients")
            distortion = () if node.empty() else tuple(float(d) for d in node.mat().ravel())
            w = int(storage.getNode("image_width").real() or width)
            h = int(storage.getNode("image_height").real() or height)
            readout_s = float(storage.getNode("rolling_shutter_readout_s").real() or 0.0)
        finally:
            storage.release()
        camera = Camera(w, h, float(matrix[0, 0]), float(matrix[1, 1]), float(matrix[0, 2]), float(matrix[1, 2]),
                        distortion, readout_s)
        try:
            camera.check()
        except CameraError as e:
            raise CameraError(f"calibration {path}: {e}") from None
        return camera
