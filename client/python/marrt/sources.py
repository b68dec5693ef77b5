"""Where frames come from: a folder of images (sorted by name; JPEG and PNG files are sent as
they are), a video file, or a camera (`camera:N` or /dev/videoN, read live: the newest frame
wins). Each yields Frame objects; a folder and a file give no timestamps (index / fps is used)."""

import os
import re
from typing import Iterator, Optional

from marrt.frames import Frame

IMAGE_EXTENSIONS = (".png", ".jpg", ".jpeg", ".bmp", ".tif", ".tiff", ".pgm", ".ppm")
PASS_THROUGH = (".png", ".jpg", ".jpeg")


class SourceError(RuntimeError):
    """A source that cannot be opened or read, naming it."""


class Source:
    """An iterable of Frames; `live` sources drop frames the client could not send in time."""

    live = False

    def __iter__(self) -> Iterator[Frame]:
        raise NotImplementedError

    def close(self) -> None:
        pass


class FolderSource(Source):
    def __init__(self, folder: str, max_frames: int = 0):
        names = sorted(n for n in os.listdir(folder) if n.lower().endswith(IMAGE_EXTENSIONS))
        if not names:
            raise SourceError(f"source {folder}: no images ({', '.join(IMAGE_EXTENSIONS)}) in the folder")
        self.paths = [os.path.join(folder, n) for n in names][: max_frames or None]

    def __iter__(self) -> Iterator[Frame]:
        for index, path in enumerate(self.paths):
            if path.lower().endswith(PASS_THROUGH):
                with open(path, "rb") as f:
                    image = f.read()
            else:
                import cv2

                image = cv2.imread(path, cv2.IMREAD_UNCHANGED)
                if image is None:
                    raise SourceError(f"source {path}: not an image OpenCV can read")
            yield Frame(image=image, index=index)


class CaptureSource(Source):
    """A video file or a camera, through cv2.VideoCapture."""

    def __init__(self, spec: str, device: Optional[int], max_frames: int = 0):
        import cv2

        self.capture = cv2.VideoCapture(device if device is not None else spec)
        if not self.capture.isOpened():
            raise SourceError(f"source {spec}: OpenCV cannot open it")
        self.spec = spec
        self.live = device is not None
        self.max_frames = max_frames

    def __iter__(self) -> Iterator[Frame]:
        import cv2

        index = 0
        while not self.max_frames or index < self.max_frames:
            ok, image = self.capture.read()
            if not ok:
                return
            msec = self.capture.get(cv2.CAP_PROP_POS_MSEC)
            yield Frame(image=image, index=index, timestamp_s=msec / 1000.0 if self.live or msec > 0 else None)
            index += 1

    def close(self) -> None:
        self.capture.release()


def open_source(spec: str, max_frames: int = 0) -> Source:
    """A folder, a video file, `camera:N` or /dev/videoN."""
    device = None
    if m := re.fullmatch(r"camera:(\d+)", spec):
        device = int(m.group(1))
    elif m := re.fullmatch(r"/dev/video(\d+)", spec):
        device = int(m.group(1))
    if device is not None:
        return CaptureSource(spec, device, max_frames)
    if os.path.isdir(spec):
        return FolderSource(spec, max_frames)
    if os.path.isfile(spec):
        return CaptureSource(spec, None, max_frames)
    raise SourceError(f"source {spec}: no such folder or file (or camera:N, /dev/videoN)")
