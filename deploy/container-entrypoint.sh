#!/bin/sh
# marrt-server as the container runs it, configured by what is mounted into /etc/marrt:
#   /etc/marrt/tls/tls.crt, tls.key   serve TLS (--tls-cert, --tls-key)
#   /etc/marrt/tls/client-ca.crt      also require client certificates it signed (mutual TLS)
#   /etc/marrt/tokens                 require bearer tokens (--auth-tokens; one `token [principal]` a line)
# Metrics go to 0.0.0.0:9464 (/metrics); the browser page and its WebSocket to 0.0.0.0:8080 (over
# TLS too when the certificate is mounted: a phone gives the camera only to https://). Arguments are
# passed on to marrt-server
# (e.g. --max-sessions 8, --ingest-allow rtsp).
#   container-entrypoint.sh health    the HEALTHCHECK: exit 0 when the server answers SERVING
#                                     (with TLS it verifies the server with /etc/marrt/tls/ca.crt
#                                     and the name in $MARRT_TLS_SERVER_NAME, default localhost;
#                                     with mutual TLS it presents /etc/marrt/tls/health.crt, .key)
#   container-entrypoint.sh drain     the preStop hook: SIGTERM to the server (PID 1), which drains
#                                     (health NOT_SERVING, streams told, --shutdown-grace-s), then
#                                     waits for it to exit, at most $MARRT_DRAIN_WAIT_S (default 20) s
set -eu
tls=/etc/marrt/tls
if [ "${1:-}" = "drain" ]; then
  kill -TERM 1 2>/dev/null || exit 0
  waited=0
  while kill -0 1 2>/dev/null && [ "$waited" -lt "${MARRT_DRAIN_WAIT_S:-20}" ]; do
    sleep 1
    waited=$((waited + 1))
  done
  exit 0
fi
if [ "${1:-}" = "health" ]; then
  set -- --check-health --server 127.0.0.1:50051 --connect-timeout 2
  if [ -f "$tls/tls.crt" ]; then
    set -- "$@" --tls-ca "$tls/ca.crt" --tls-server-name "${MARRT_TLS_SERVER_NAME:-localhost}"
    if [ -f "$tls/client-ca.crt" ]; then set -- "$@" --tls-cert "$tls/health.crt" --tls-key "$tls/health.key"; fi
  fi
  exec marrt-client "$@"
fi
set -- --listen 0.0.0.0:50051 --metrics-listen 0.0.0.0:9464 --http-listen 0.0.0.0:8080 --max-cpu-load 0.9 "$@"
if [ -f "$tls/tls.crt" ] && [ -f "$tls/tls.key" ]; then
  set -- "$@" --tls-cert "$tls/tls.crt" --tls-key "$tls/tls.key"
  if [ -f "$tls/client-ca.crt" ]; then set -- "$@" --tls-client-ca "$tls/client-ca.crt"; fi
fi
if [ -f /etc/marrt/tokens ]; then set -- "$@" --auth-tokens /etc/marrt/tokens; fi
exec marrt-server "$@"
