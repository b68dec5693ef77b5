"""Frames as they travel: a numpy image (H x W grey or H x W x 3 BGR, uint8) is JPEG- or
PNG-encoded, or sent raw (GRAY8 / BGR8); bytes that already hold a JPEG or a PNG are sent as they
are (a folder of JPEGs is never decoded on the client)."""

from dataclasses import dataclass
from typing import Optional, Union

import numpy as np

from marrt.v1 import marrt_pb2 as pb

ENCODINGS = ("jpeg", "png", "gray", "bgr")
Image = Union[np.ndarray, bytes]


@dataclass
class Frame:
    """One frame of a source: the image, its capture time (None: index / fps) and its index."""

    image: Image
    index: int
    timestamp_s: Optional[float] = None


def image_size(image: Image) -> tuple:
    """(width, height) of a numpy image or of encoded JPEG / PNG bytes."""
    if isinstance(image, np.ndarray):
        return image.shape[1], image.shape[0]
    import cv2

    decoded = cv2.imdecode(np.frombuffer(image, np.uint8), cv2.IMREAD_UNCHANGED)
    if decoded is None:
        raise ValueError("the image bytes are neither a JPEG nor a PNG that decodes")
    return decoded.shape[1], decoded.shape[0]


def _encoded_kind(data: bytes) -> Optional[int]:
    if data[:3] == b"\xff\xd8\xff":
        return pb.IMAGE_ENCODING_JPEG
    if data[:8] == b"\x89PNG\r\n\x1a\n":
        return pb.IMAGE_ENCODING_PNG
    return None


def encode_frame(image: Image, timestamp_s: float, sequence: int, encoding: str = "jpeg",
                 jpeg_quality: int = 95) -> pb.Frame:
    """The Frame message carrying `image`; `encoding` applies to numpy images."""
    frame = pb.Frame(timestamp_s=timestamp_s, client_sequence=sequence)
    if isinstance(image, (bytes, bytearray, memoryview)):
        data = bytes(image)
        kind = _encoded_kind(data)
        if kind is None:
            raise ValueError("image bytes must hold a JPEG or a PNG (send raw pixels as a numpy array)")
        frame.encoded.encoding = kind
        frame.encoded.data = data
        return frame
    if not isinstance(image, np.ndarray) or image.dtype != np.uint8:
        raise ValueError("an image must be encoded bytes or a uint8 numpy array")
    if image.ndim == 3 and image.shape[2] == 1:
        image = image[:, :, 0]
    if not (image.ndim == 2 or (image.ndim == 3 and image.shape[2] == 3)):
        raise ValueError(f"an image array must be H x W (grey) or H x W x 3 (BGR), not {image.shape}")
    if encoding not in ENCODINGS:
        raise ValueError(f"encoding '{encoding}' must be one of {', '.join(ENCODINGS)}")
    if encoding in ("jpeg", "png"):
        import cv2

        ext, params = (".jpg", [cv2.IMWRITE_JPEG_QUALITY, jpeg_quality]) if encoding == "jpeg" else (".png", [])
        ok, data = cv2.imencode(ext, image, params)
        if not ok:
            raise ValueError(f"OpenCV could not encode a {image.shape} image as {encoding}")
        frame.encoded.encoding = pb.IMAGE_ENCODING_JPEG if encoding == "jpeg" else pb.IMAGE_ENCODING_PNG
        frame.encoded.data = data.tobytes()
        return frame
    if encoding == "gray" and image.ndim == 3:
        import cv2

        image = cv2.cvtColor(image, cv2.COLOR_BGR2GRAY)
    if encoding == "bgr" and image.ndim == 2:
        image = np.repeat(image[:, :, None], 3, axis=2)
    image = np.ascontiguousarray(image)
    frame.raw.format = pb.PIXEL_FORMAT_GRAY8 if image.ndim == 2 else pb.PIXEL_FORMAT_BGR8
    frame.raw.width = image.shape[1]
    frame.raw.height = image.shape[0]
    frame.raw.stride = image.strides[0]
    frame.raw.data = image.tobytes()
    return frame
