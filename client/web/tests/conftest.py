"""Fixtures of the browser client's test: Chromium and playwright-core must be there (else the test
is skipped, exit code 77, with the reason), a rendered orbit, and a live marrt-server serving the
page it ships (default --http-root). Helpers come from client/python/tests/harness.py."""

import os
import shutil
import sys

import pytest

CHROMIUM = os.environ.get("MARRT_CHROMIUM", "/usr/bin/chromium")
NODE_MODULES = os.environ.get("MARRT_NODE_MODULES", "")


def _skip(reason):  # ctest reports exit code 77 as skipped
    print(f"SKIP: {reason}", file=sys.stderr)
    sys.exit(77)


if not os.access(CHROMIUM, os.X_OK):
    _skip(f"no Chromium at {CHROMIUM} (Debian's chromium package; deploy/install-deps.sh installs it)")
if not shutil.which("node"):
    _skip("no node to run playwright-core (deploy/install-deps.sh installs nodejs)")
if not os.path.isfile(os.path.join(NODE_MODULES, "playwright-core", "package.json")):
    _skip(f"no playwright-core under MARRT_NODE_MODULES={NODE_MODULES!r} (the marrt_web target installs it)")
try:
    import cv2  # noqa: F401
    import numpy  # noqa: F401
except ImportError as e:
    _skip(f"the test needs python3-opencv and python3-numpy: {e}")

from harness import ServerProcess, find_bin_dir, render_orbit  # noqa: E402


@pytest.fixture(scope="session")
def bin_dir():
    return find_bin_dir()


@pytest.fixture(scope="session")
def sequence(bin_dir, tmp_path_factory):
    return render_orbit(bin_dir, tmp_path_factory.mktemp("orbit"))


@pytest.fixture(scope="session")
def server_process(bin_dir, tmp_path_factory):
    server = ServerProcess(bin_dir, tmp_path_factory.mktemp("server") / "server.log")
    yield server
    server.stop()
