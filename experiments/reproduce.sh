#!/usr/bin/env bash
# Reproduces the paper's claims and regenerates paper/README.md with its figures:
#   1. the convergence study (results/convergence),
#   2. the dam break at the paper's resolution for sph, mls-corr and mls (results/dam_break),
#      on the GPU when a hardware adapter is present, else on the CPU, the three interleaved
#      (dam_break --interleave; it says which and why:
#      a software adapter such as llvmpipe, device type Cpu, counts as none),
#   3. the report generator (paper/).
# Usage: experiments/reproduce.sh [--quick] [--gpu-software]
#   --quick         reduced study and the coarse dam break
#   --gpu-software  the dam break on a software adapter too (slow; its timings are a CPU's)
set -euo pipefail
cd "$(dirname "$0")/.."
quick=()
conv_args=()
gpu_software=0
for a in "$@"; do
  case "$a" in
    --quick) quick=(--quick); conv_args=(--quick) ;;
    --gpu-software) gpu_software=1 ;;
    *) echo "reproduce: unknown option $a (--quick, --gpu-software)" >&2; exit 2 ;;
  esac
done

cargo build --release --bins
conv_cmd="target/release/convergence ${conv_args[*]:+${conv_args[*]} }--out results/convergence"
target/release/convergence "${conv_args[@]}" --out results/convergence

# The adapter (dam_break --gpu-info: name, device type, software yes/no), then a tiny run on it.
backend=()
info=$(target/release/dam_break --gpu-info 2>/dev/null) || info=
adapter=$(sed -n 's/^adapter: //p' <<<"$info")
if [[ -z "$info" ]]; then
  echo "reproduce: no GPU adapter: the dam break runs on the CPU"
elif grep -q '^software: yes' <<<"$info" && [[ $gpu_software == 0 ]]; then
  echo "reproduce: '$adapter' ($(sed -n 's/^device_type: //p' <<<"$info")) is a software device, not a GPU:" \
    "the dam break runs on the CPU (--gpu-software to run it there anyway)"
elif ! target/release/dam_break --gpu --method sph --t-end 0.001 --out /tmp/mlsph-probe --no-progress \
  >/tmp/mlsph-probe.log 2>&1; then
  echo "reproduce: the GPU '$adapter' failed a tiny run (/tmp/mlsph-probe.log): the dam break runs on the CPU"
else
  kind=GPU
  grep -q '^software: yes' <<<"$info" && kind="software device (--gpu-software)"
  echo "reproduce: the $kind '$adapter' is present: the dam break runs on it (--gpu)"
  backend=(--gpu)
fi
# On the CPU the three methods advance in turn in simulated time (--interleave), so that the
# machine's drift does not enter Claim 4's per-step ratios.
if [[ ${#backend[@]} -eq 0 ]]; then backend=(--interleave); fi
db_cmd="target/release/dam_break --method all ${quick[*]:+${quick[*]} }${backend[*]} --out results/dam_break"
# A method that blows up still writes its outputs; the report says so.
target/release/dam_break --method all "${quick[@]}" "${backend[@]}" --out results/dam_break --no-progress || true

target/release/paper_report --convergence results/convergence --dam-break results/dam_break --out paper \
  --convergence-command "$conv_cmd" --dam-break-command "$db_cmd"
