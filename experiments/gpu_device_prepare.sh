#!/usr/bin/env bash
# Builds here (Rust toolchain, package registry) what experiments/gpu_device_check.sh needs on a
# GPU machine that has neither, and gathers it in one folder to carry there with the working
# tree:
#   DIR/bin/dam_break, paper_report, convergence   the release binaries
#   DIR/bin/gpu_tests                              the GPU test binary (tests/gpu.rs), found from
#                                                  cargo test --release --no-run --message-format=json
#   DIR/vulkan/libvulkan1_*.deb                    the Vulkan loader (apt-get download), unpacked
#                                                  there only if the machine lacks libvulkan.so.1
#   DIR/MANIFEST                                   commit, rustc, glibc, and each file's size and sha256
# About 30 MB. The binaries need a glibc at least as new as this machine's (MANIFEST says which).
#
# Usage: experiments/gpu_device_prepare.sh [--out DIR] [--no-vulkan]   (default DIR: target/gpu-carry)
# Then, on the GPU machine (the device tool: carry ["target/gpu-carry"]):
#   experiments/gpu_device_check.sh --out "$OUT/gpu"
set -euo pipefail
cd "$(dirname "$0")/.."
dir=target/gpu-carry
vulkan=1
while [[ $# -gt 0 ]]; do
  case "$1" in
    --out) dir=$2; shift 2 ;;
    --no-vulkan) vulkan=0; shift ;;
    -h | --help) sed -n '2,/^set -euo/p' "$0" | sed '$d; s/^# \{0,1\}//'; exit 0 ;;
    *) echo "gpu_device_prepare: unknown option $1 (see --help)" >&2; exit 2 ;;
  esac
done

cargo build --release --bins
json=$(cargo test --release --test gpu --no-run --message-format=json)
# The executable of the test target named "gpu".
gpu_tests=$(printf '%s\n' "$json" | grep '"reason":"compiler-artifact"' | grep '"name":"gpu"' |
  grep '"test":true' | sed -n 's/.*"executable":"\([^"]*\)".*/\1/p' | tail -n 1)
if [[ -z "$gpu_tests" || ! -x "$gpu_tests" ]]; then
  echo "gpu_device_prepare: cargo named no executable for tests/gpu.rs" >&2
  exit 1
fi
target=${CARGO_TARGET_DIR:-target}

rm -rf "$dir"
mkdir -p "$dir/bin"
for b in dam_break paper_report convergence; do
  cp "$target/release/$b" "$dir/bin/$b"
done
cp "$gpu_tests" "$dir/bin/gpu_tests"

if [[ $vulkan == 1 ]]; then
  mkdir -p "$dir/vulkan"
  if command -v apt-get >/dev/null && (cd "$dir/vulkan" && apt-get download libvulkan1 >/dev/null); then
    echo "gpu_device_prepare: $(ls "$dir/vulkan")" >&2
  else
    rmdir "$dir/vulkan" 2>/dev/null || true
    echo "gpu_device_prepare: no libvulkan1 .deb (apt-get download failed): the GPU machine must have libvulkan.so.1" >&2
  fi
fi

commit=$(git rev-parse HEAD 2>/dev/null || echo unknown)
if [[ -n "$(git status --porcelain --untracked-files=no 2>/dev/null)" ]]; then commit="$commit+dirty"; fi
{
  echo "commit: $commit"
  echo "built: $(date -u +%Y-%m-%dT%H:%M:%SZ) on $(uname -srm)"
  echo "rustc: $(rustc --version)"
  echo "glibc: $(ldd --version 2>/dev/null | head -n 1)"
  echo "gpu_tests: from $gpu_tests"
  (cd "$dir" && find bin vulkan -type f 2>/dev/null | sort | while read -r f; do
    echo "file: $f $(stat -c %s "$f") $(sha256sum "$f" | cut -d' ' -f1)"
  done)
} >"$dir/MANIFEST"
cat "$dir/MANIFEST" >&2
echo "gpu_device_prepare: $(du -sh "$dir" | cut -f1) in $dir; carry it, then run experiments/gpu_device_check.sh --out \"\$OUT/gpu\" there" >&2
