# buf lint (npm @bufbuild/buf; `deploy/lint-proto.sh`): the STANDARD rules, on marrt's own API.
version: v2
modules:
  - path: .
    # Upstream gRPC protos, copied as they are (their names are gRPC's, not ours to change).
    excludes:
      - grpc
lint:
  use:
    - STANDARD
  ignore_only:
    # Ingest streams exactly the per-frame answers Track streams (same fields, same meaning), so
    # a client handles both with one code path; an IngestResponse wrapping a TrackResponse would
    # only add a level of nesting. The one deliberate exception.
    RPC_REQUEST_RESPONSE_UNIQUE:
      - marrt/v1/marrt.proto
    RPC_RESPONSE_STANDARD_NAME:
      - marrt/v1/marrt.proto
