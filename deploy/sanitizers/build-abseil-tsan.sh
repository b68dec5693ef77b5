#!/usr/bin/env bash
# Builds Debian's own abseil (the source of the installed libabsl, same version, same inline
# namespace) with ThreadSanitizer, as shared libraries with the system's sonames, and prints the
# folder they are in. deploy/sanitize.sh tsan puts that folder on LD_LIBRARY_PATH, so marrt and
# gRPC both load the instrumented copy: TSan then sees the ordering absl::Mutex gives, which it
# cannot in Debian's uninstrumented build (every absl::Mutex handover looked like a race).
#   deploy/sanitizers/build-abseil-tsan.sh OUT_DIR      (about a minute on 2 cores; cached in
#                                                        OUT_DIR by the package version)
# The source comes through apt from a deb-src list of its own (Dir::Etc::SourceParts), so the
# machine's apt configuration is left as it is.
set -euo pipefail
out="${1:?usage: build-abseil-tsan.sh OUT_DIR}"
mkdir -p "$out"
out="$(cd "$out" && pwd)"
package=$(dpkg-query -W -f='${binary:Package}\n' 'libabsl2*' 2>/dev/null | grep -v dev | head -n1 || true)
[[ -n "$package" ]] || { echo "build-abseil-tsan.sh: no libabsl runtime package is installed" >&2; exit 1; }
version=$(dpkg-query -W -f='${Version}' "$package")
lib="$out/lib"
if [[ -f "$out/version" && "$(cat "$out/version")" == "$version" && -n "$(ls "$lib"/libabsl_*.so.* 2>/dev/null)" ]]; then
  echo "$lib"
  exit 0
fi
rm -rf "$out/apt" "$out/src" "$out/build" "$lib" "$out/version"
mkdir -p "$out/apt/parts" "$out/apt/lists/partial" "$out/src" "$lib"
codename=$(. /etc/os-release && echo "$VERSION_CODENAME")
cat >"$out/apt/parts/abseil-src.sources" <<EOF
Types: deb-src
URIs: http://deb.debian.org/debian
Suites: $codename $codename-updates
Components: main
Signed-By: /usr/share/keyrings/debian-archive-keyring.gpg

Types: deb-src
URIs: http://deb.debian.org/debian-security
Suites: $codename-security
Components: main
Signed-By: /usr/share/keyrings/debian-archive-keyring.gpg
EOF
apt_own=(-o Dir::Etc::SourceList=/dev/null -o "Dir::Etc::SourceParts=$out/apt/parts"
         -o "Dir::State::Lists=$out/apt/lists" -o APT::Sandbox::User=root -q)
echo "build-abseil-tsan.sh: fetching the source of abseil $version" >&2
apt-get "${apt_own[@]}" update >&2
(cd "$out/src" && apt-get "${apt_own[@]}" source "abseil=$version" >&2)
src=$(find "$out/src" -mindepth 1 -maxdepth 1 -type d -name 'abseil-*' | head -n1)
[[ -n "$src" ]] || { echo "build-abseil-tsan.sh: apt-get source abseil=$version gave no source tree" >&2; exit 1; }
# The installed options.h (inline namespace, std:: replacements) decides the ABI: build with it.
cp /usr/include/absl/base/options.h "$src/absl/base/options.h"
flags="-O1 -g1 -fsanitize=thread"
cmake -S "$src" -B "$out/build" -G Ninja -DCMAKE_BUILD_TYPE=None -DCMAKE_CXX_COMPILER=clang++-14 \
  -DCMAKE_CXX_STANDARD=17 -DBUILD_SHARED_LIBS=ON -DBUILD_TESTING=OFF -DABSL_PROPAGATE_CXX_STD=ON \
  "-DCMAKE_CXX_FLAGS=$flags" "-DCMAKE_SHARED_LINKER_FLAGS=-fsanitize=thread" >&2
echo "build-abseil-tsan.sh: building" >&2
cmake --build "$out/build" -j "${MARRT_JOBS:-$(nproc)}" >&2
find "$out/build" -name 'libabsl_*.so*' -exec cp -P {} "$lib/" \;
# Every abseil library the system has must be here, or the loader would mix the two builds.
missing=0
for system_lib in /usr/lib/*/libabsl_*.so.*; do
  name=$(basename "$system_lib")
  [[ "$name" == *.so.*.*.* ]] && continue
  [[ -e "$lib/$name" ]] || { echo "build-abseil-tsan.sh: $name was not built" >&2; missing=1; }
done
[[ $missing == 0 ]] || exit 1
echo "$version" >"$out/version"
rm -rf "$out/build" "$out/src" "$out/apt"
echo "$lib"
