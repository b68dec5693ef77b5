#!/usr/bin/env bash
# clang-tidy-14 with the checks in .clang-tidy (bug-prone patterns, needless copies, concurrency)
# over every C++ source of server/, client/ and tools/, their headers included; any finding fails.
# Needs a built tree for compile_commands.json and the generated protobuf headers: by default
# build-fuzz/ (the clang tree deploy/sanitize.sh asan and deploy/fuzz.sh build), else build/.
#   deploy/lint-tidy.sh [build-dir] [file...]
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$root"
build="${1:-}"
[[ $# -gt 0 ]] && shift
if [[ -z "$build" ]]; then
  for b in build-fuzz build; do [[ -f "$b/compile_commands.json" ]] && { build="$b"; break; }; done
fi
if [[ -z "$build" || ! -f "$build/compile_commands.json" ]]; then
  echo "lint-tidy: no compile_commands.json (configure a build first: deploy/build.sh or deploy/sanitize.sh asan)" >&2
  exit 2
fi
if [[ $# -gt 0 ]]; then files=("$@"); else mapfile -t files < <(git ls-files 'server/*.cc' 'media/*.cc' 'client/*.cc' 'tools/*.cc'); fi
start=$(date +%s)
jobs="${MARRT_JOBS:-$(nproc)}"
log="$(mktemp)"
trap 'rm -f "$log"' EXIT
# One clang-tidy per file, `jobs` at a time; findings are errors (WarningsAsErrors in .clang-tidy).
printf '%s\n' "${files[@]}" | xargs -P "$jobs" -I{} sh -c \
  'clang-tidy-14 --quiet -p "$0" "$1" >"$2.$$" 2>&1 || { cat "$2.$$"; echo "lint-tidy: FAILED $1"; }; rm -f "$2.$$"' \
  "$build" {} "$log" >"$log" 2>&1 || true
if grep -q "^lint-tidy: FAILED" "$log"; then
  grep -E "(warning|error): " "$log" | grep -v "warnings generated" | sort -u | head -100 >&2
  echo "lint-tidy: $(grep -c '^lint-tidy: FAILED' "$log") of ${#files[@]} files have findings" >&2
  exit 1
fi
echo "lint-tidy: ${#files[@]} files clean in $(( $(date +%s) - start )) s ($build)"
