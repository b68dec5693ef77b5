# Sourced by the opt-in container checks (container-test.sh, compose-test.sh): picks Docker when a
# daemon answers, else Podman (which needs no daemon), installing it when missing. Sets `engine`
# (an array: the command to run) and, for Podman on a machine without registry access, makes the
# debian:12 base image locally with debootstrap from the machine's apt mirror. `build_args` holds
# what `build` needs on this machine: where outgoing TLS passes a proxy whose CA only the host
# trusts (NODE_EXTRA_CA_CERTS set), the host's CA bundle is lent to the build's npm step.
#   with_compose=1 . deploy/container-engine.sh   also sets `compose` (docker compose / podman-compose)
SUDO=""; [[ "$(id -u)" -ne 0 ]] && SUDO="sudo"
if docker info >/dev/null 2>&1; then
  engine=(docker)
  compose=(docker compose)
else
  needed=(podman runc debootstrap uidmap slirp4netns fuse-overlayfs catatonit)  # catatonit: kube play's pause image
  # podman-compose, and the CNI plugin that lets its containers find each other by name
  [[ "${with_compose:-0}" == 1 ]] && needed+=(podman-compose golang-github-containernetworking-plugin-dnsname)
  missing=()
  for p in "${needed[@]}"; do dpkg -s "$p" >/dev/null 2>&1 || missing+=("$p"); done
  if [[ ${#missing[@]} -gt 0 ]]; then
    $SUDO apt-get update -qq
    $SUDO apt-get install -y -qq --no-install-recommends "${missing[@]}"
  fi
  # No default rlimits, and runc (crun refuses hybrid cgroups on some hosts).
  export CONTAINERS_CONF="$(mktemp)"
  printf '[containers]\ndefault_ulimits = []\n[engine]\nruntime = "runc"\n' >"$CONTAINERS_CONF"
  engine=(podman --runtime runc)
  compose=(podman-compose)
  if ! "${engine[@]}" image exists debian:12; then
    mirror=$(awk '/^URIs:/{print $2; exit}' /etc/apt/sources.list.d/debian.sources 2>/dev/null || true)
    mirror=${mirror:-http://deb.debian.org/debian}
    rootfs=$(mktemp -d)
    echo "container-engine: making a debian:12 base image from $mirror"
    $SUDO debootstrap --variant=minbase bookworm "$rootfs" "$mirror" >/dev/null
    $SUDO tar -C "$rootfs" -c . | "${engine[@]}" import - debian:12 >/dev/null
    $SUDO rm -rf "$rootfs"
  fi
fi
build_args=()
if [[ -n "${NODE_EXTRA_CA_CERTS:-}" && -f "$NODE_EXTRA_CA_CERTS" ]]; then
  build_args+=(--volume "$NODE_EXTRA_CA_CERTS:/run/host-ca.crt:ro" --env NODE_EXTRA_CA_CERTS=/run/host-ca.crt)
fi
