#!/usr/bin/env bash
# Sensitivity runs of the dam break, one setting changed at a time, for the reproduction report
# (paper_report reads results/variants/<run>/<method>/summary.json):
#   coarse-defaults          the three methods at dp = 0.025 (--quick) with the shipped settings
#   coarse-diffusion-toggled the same with the density diffusion toggled: on (fourtakas) for sph
#                            and mls-corr, off for mls
#   coarse-molteni           direct MLS with plain Molteni-Colagrossi diffusion
#   coarse-free-slip         the three methods with free-slip ghosts
#   coarse-mls-visc-K        direct MLS with K times the paper's MLS viscosity alpha c_s h
#                            (K = 1: the literal reading of the paper; the default is 1/8)
#   paper-mls-visc-1         (with --full) direct MLS at the paper's resolution with K = 1
#   paper-mls-corr-fourtakas (with --full) MLS-corrected SPH at the paper's resolution with the
#                            hydrostatically consistent density diffusion
#   paper-free-slip          (with --full) direct MLS at the paper's resolution, free-slip, to 1.6 s
# Each run's configuration is written beside it as config.toml. About 8 minutes on 2 cores
# (--full: add 10 to 40, with the machine's speed: 15 minutes in all on a fast day).
set -euo pipefail
cd "$(dirname "$0")/.."
cargo build --release --bin dam_break
root=results/variants
mkdir -p "$root"

# run NAME METHOD [KEY=VALUE ...]: the default config with the keys replaced in place (every key
# appears once in experiments/dam_break.toml, under its table).
run() {
  local name=$1 method=$2; shift 2
  local dir="$root/$name" cfg
  mkdir -p "$dir"
  cfg="$dir/config.toml"
  cp experiments/dam_break.toml "$cfg"
  for kv in "$@"; do
    local k=${kv%%=*}
    k=${k%% *}
    grep -q "^$k *=" "$cfg" || { echo "variants: no key $k in experiments/dam_break.toml" >&2; exit 2; }
    sed -i "s|^$k *=.*|$kv|" "$cfg"
  done
  echo "variants: $name / $method"
  # A run that blows up still writes its outputs (status "failed"); keep going.
  target/release/dam_break --config "$cfg" --method "$method" $QUICK --out "$dir" --no-progress \
    | grep -E 'steps in|blew up' || true
}

QUICK=--quick
for m in sph mls-corr mls; do run coarse-defaults "$m"; done
run coarse-diffusion-toggled sph 'density_diffusion = "fourtakas"'
run coarse-diffusion-toggled mls-corr 'density_diffusion = "fourtakas"'
run coarse-diffusion-toggled mls 'density_diffusion = "none"'
run coarse-molteni mls 'density_diffusion = "molteni"'
for m in sph mls-corr mls; do run coarse-free-slip "$m" 'wall_slip = "free-slip"'; done
for k in 1 0.5 0.25; do run "coarse-mls-visc-$k" mls "mls_visc_factor = $k"; done
if [[ "${1:-}" == "--full" ]]; then
  QUICK=
  run paper-mls-visc-1 mls 'mls_visc_factor = 1'
  run paper-mls-corr-fourtakas mls-corr 'density_diffusion = "fourtakas"'
  run paper-free-slip mls 'wall_slip = "free-slip"'
fi
