"""Fixtures of the deployment tests: the client tests' harness (a live marrt-server on free
loopback ports, a rendered sequence), and nginx, Debian's, as the gRPC load balancer of
deploy/compose/nginx.conf. MARRT_BIN names the folder of the built binaries (ctest sets it)."""

import os
import sys

sys.path.insert(0, os.path.join(os.path.dirname(__file__), "..", "..", "client", "python", "tests"))

try:
    import grpc  # noqa: F401
    import yaml  # noqa: F401
    from marrt.v1 import marrt_pb2  # noqa: F401
except ImportError as e:  # ctest reports exit code 77 as skipped
    print(f"SKIP: the deployment tests need python3-grpcio, python3-yaml and the generated stubs on PYTHONPATH "
          f"(deploy/install-deps.sh, then build): {e}", file=sys.stderr)
    sys.exit(77)
