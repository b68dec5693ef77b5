#!/usr/bin/env bash
# Opt-in check of deploy/Dockerfile (not part of deploy/test.sh: it takes minutes). Builds the
# image and runs it with its own entrypoint, TLS and a token mounted as a deployment would, then
# from the host: health over TLS, a stream without the token refused, one with it tracked.
# Uses Docker when a daemon answers, else Podman (deploy/container-engine.sh).
#   deploy/container-test.sh            build + run + health check
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$root"
tag=marrt:dev

. deploy/container-engine.sh

echo "container-test: building $tag with ${engine[0]}"
"${engine[@]}" build "${build_args[@]}" --pull=never --network host -t "$tag" -f deploy/Dockerfile .

port=$((20000 + RANDOM % 20000))
name="marrt-test-$$"
# The image's own entrypoint, configured as a deployment would be: TLS and tokens mounted into
# /etc/marrt (throwaway certificate and token, made here).
secrets="$(mktemp -d)"
mkdir -p "$secrets/tls"
openssl req -x509 -newkey ec -pkeyopt ec_paramgen_curve:prime256v1 -nodes -days 1 -keyout "$secrets/ca.key" \
  -out "$secrets/tls/ca.crt" -subj '/CN=container-test CA' 2>/dev/null
openssl req -newkey ec -pkeyopt ec_paramgen_curve:prime256v1 -nodes -keyout "$secrets/tls/tls.key" \
  -out "$secrets/server.csr" -subj '/CN=localhost' 2>/dev/null
printf 'subjectAltName=DNS:localhost,IP:127.0.0.1\n' >"$secrets/san.ext"
openssl x509 -req -in "$secrets/server.csr" -CA "$secrets/tls/ca.crt" -CAkey "$secrets/ca.key" -CAcreateserial -days 1 \
  -extfile "$secrets/san.ext" -out "$secrets/tls/tls.crt" 2>/dev/null
token="container-test-$(openssl rand -hex 12)"
printf '%s container-test\n' "$token" >"$secrets/tokens"
printf '%s\n' "$token" >"$secrets/client.token"
chmod -R a+rX "$secrets"
"${engine[@]}" run -d --rm --name "$name" --network host -v "$secrets/tls:/etc/marrt/tls:ro" \
  -v "$secrets/tokens:/etc/marrt/tokens:ro" "$tag" --listen "127.0.0.1:$port" --metrics-listen 127.0.0.1:0 >/dev/null
trap '"${engine[@]}" stop -t 5 "$name" >/dev/null 2>&1 || true; rm -rf "$secrets"' EXIT
client=("$root/build/bin/marrt-client" --server "127.0.0.1:$port" --tls-ca "$secrets/tls/ca.crt")
for _ in $(seq 50); do
  if "${client[@]}" --check-health --connect-timeout 1 >/dev/null 2>&1; then
    echo "container-test: marrt-server in the image answers SERVING over TLS on 127.0.0.1:$port"
    if "${client[@]}" --source synthetic:orbit --frames 30 --size 320x240 --max-rate --quiet >/dev/null 2>&1; then
      echo "container-test: a stream without the token was accepted" >&2
      exit 1
    fi
    "${client[@]}" --token-file "$secrets/client.token" --source synthetic:orbit --frames 30 --size 320x240 \
      --max-rate --quiet | head -3
    echo "container-test: a stream without the token was refused; with it, tracked"
    exit 0
  fi
  sleep 0.5
done
echo "container-test: the server in the image never became healthy" >&2
"${engine[@]}" logs "$name" >&2 || true
exit 1
