#!/usr/bin/env python3
"""A contact sheet of a run's composited frames: six of them, evenly spread over the frames
that carry a model (frames.jsonl's model_views), tiled 3 x 2 at half size with their numbers.

    python3 tools/contact_sheet.py RUN_DIR OUT.png     (RUN_DIR: marrt-client --out, with composite/)

Needs python3-opencv and python3-numpy (deploy/install-deps.sh). Exit status 1 when RUN_DIR has
no composited frames."""

import json
import os
import sys

import cv2
import numpy as np

TILES = 6
COLUMNS = 3


def frames_with_models(run_dir):
    path = os.path.join(run_dir, "frames.jsonl")
    if not os.path.isfile(path):
        return []
    with open(path) as f:
        return [int(r.get("frame_index", 0)) for r in map(json.loads, f) if r.get("model_views")]


def main(argv):
    if len(argv) != 3:
        print(__doc__.strip().split("\n\n")[1], file=sys.stderr)
        return 2
    run_dir, out = argv[1], argv[2]
    folder = os.path.join(run_dir, "composite")
    names = sorted(n for n in os.listdir(folder) if n.endswith(".jpg")) if os.path.isdir(folder) else []
    if not names:
        print(f"contact_sheet: no composited frames in {folder}", file=sys.stderr)
        return 1
    by_index = {int(os.path.splitext(n)[0]): n for n in names}
    candidates = [i for i in frames_with_models(run_dir) if i in by_index] or sorted(by_index)
    picks = [candidates[round(k * (len(candidates) - 1) / max(1, TILES - 1))] for k in range(min(TILES, len(candidates)))]
    tiles = []
    for index in picks:
        image = cv2.imread(os.path.join(folder, by_index[index]))
        image = cv2.resize(image, (image.shape[1] // 2, image.shape[0] // 2), interpolation=cv2.INTER_AREA)
        cv2.putText(image, f"frame {index}", (8, 22), cv2.FONT_HERSHEY_SIMPLEX, 0.6, (0, 0, 0), 3, cv2.LINE_AA)
        cv2.putText(image, f"frame {index}", (8, 22), cv2.FONT_HERSHEY_SIMPLEX, 0.6, (255, 255, 255), 1, cv2.LINE_AA)
        tiles.append(image)
    while len(tiles) % COLUMNS:
        tiles.append(np.zeros_like(tiles[0]))
    rows = [np.hstack(tiles[r:r + COLUMNS]) for r in range(0, len(tiles), COLUMNS)]
    if not cv2.imwrite(out, np.vstack(rows)):
        print(f"contact_sheet: cannot write {out}", file=sys.stderr)
        return 1
    print(f"contact_sheet: frames {', '.join(map(str, picks))} -> {out}")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
