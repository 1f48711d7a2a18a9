#!/usr/bin/env bash
# Reproduces the paper's claims and regenerates paper/README.md with its figures:
#   1. the convergence study (results/convergence),
#   2. the dam break at the paper's resolution for sph, mls-corr and mls (results/dam_break),
#      on the GPU when an adapter is present, else on the CPU (it says which),
#   3. the report generator (paper/).
# Usage: experiments/reproduce.sh [--quick]   (--quick: reduced study and the coarse dam break)
set -euo pipefail
cd "$(dirname "$0")/.."
quick=()
conv_args=()
if [[ "${1:-}" == "--quick" ]]; then quick=(--quick); conv_args=(--quick); fi

cargo build --release --bins
conv_cmd="target/release/convergence ${conv_args[*]} --out results/convergence"
target/release/convergence "${conv_args[@]}" --out results/convergence

backend=()
if target/release/dam_break --help 2>/dev/null | grep -q -- '--gpu' \
   && target/release/dam_break --gpu --method sph --t-end 0.001 --out /tmp/mlsph-probe --no-progress >/dev/null 2>&1; then
  echo "reproduce: a GPU adapter is present: the dam break runs on the GPU"
  backend=(--gpu)
else
  echo "reproduce: no GPU adapter (or no --gpu support): the dam break runs on the CPU"
fi
db_cmd="target/release/dam_break --method all ${quick[*]} ${backend[*]} --out results/dam_break"
# A method that blows up still writes its outputs; the report says so.
target/release/dam_break --method all "${quick[@]}" "${backend[@]}" --out results/dam_break --no-progress || true

target/release/paper_report --convergence results/convergence --dam-break results/dam_break --out paper \
  --convergence-command "$conv_cmd" --dam-break-command "$db_cmd"
