#!/usr/bin/env bash
# Lints the wire contract with buf (npm @bufbuild/buf, pinned below) under the STANDARD rules
# and the exceptions recorded, with their reasons, in proto/buf.yaml. Installs buf into
# build/tools/ (and Node.js from Debian when the machine has no npm).
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
version=1.76.0
tools="$root/build/tools"
if ! command -v npm >/dev/null 2>&1; then
  SUDO=""; [[ "$(id -u)" -ne 0 ]] && SUDO="sudo"
  $SUDO apt-get update -qq && $SUDO env DEBIAN_FRONTEND=noninteractive apt-get install -y -qq --no-install-recommends npm
fi
if [[ "$("$tools/node_modules/.bin/buf" --version 2>/dev/null)" != "$version" ]]; then
  mkdir -p "$tools"
  npm install --silent --prefix "$tools" "@bufbuild/buf@$version" >/dev/null
fi
cd "$root/proto"
"$tools/node_modules/.bin/buf" lint
echo "lint-proto: buf $version STANDARD lint clean"
