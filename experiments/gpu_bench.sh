#!/usr/bin/env bash
# GPU benchmark of the dam break: the paper's case (Δp = 0.0125 m, 12 800 particles, to 1.6 s)
# for sph, mls-corr and mls, and SPH at 200 000 and 1 000 000 particles (smaller Δp, h = 1.6 Δp),
# on whatever adapter wgpu picks. Prints a table of wall time, particle-steps/s and the
# per-pipeline split (timestamp queries).
#
#   experiments/gpu_bench.sh                 # full cases on a real GPU
#   experiments/gpu_bench.sh --gpu-software  # on a software device (llvmpipe) too: short runs
#   FULL=1 experiments/gpu_bench.sh ...      # full cases even without a GPU (hours)
#   OUT=dir BATCH=256 T_LARGE=0.02 ...       # output folder, steps per submission, large-case t_end
#
# Targets on an H100-class GPU: paper case in ≤ 3 s (sph), ≤ 5 s (mls-corr); ≥ 5e8
# particle-steps/s for sph at 1e6 particles. Without a GPU (no adapter, or a software one:
# llvmpipe, lavapipe, SwiftShader, device type Cpu, from `dam_break --gpu-info`) the cases run
# on the CPU (no --gpu) and it says why, unless --gpu-software; off a GPU the runs are cut short
# (T_PAPER, T_LARGE) and the table is that device's or the CPU's, not a GPU's.
set -euo pipefail
cd "$(dirname "$0")/.."
GPU_SOFTWARE=0
for a in "$@"; do
  case "$a" in
    --gpu-software) GPU_SOFTWARE=1 ;;
    *) echo "gpu_bench: unknown option $a (--gpu-software)" >&2; exit 2 ;;
  esac
done
OUT=${OUT:-results/gpu_bench}
BATCH=${BATCH:-256}
TARGET=${CARGO_TARGET_DIR:-target}
cargo build --release --bin dam_break
BIN="$TARGET/release/dam_break"
mkdir -p "$OUT"

# Which adapter? dam_break --gpu-info tells (saved in $OUT/adapter.txt).
INFO=$("$BIN" --gpu-info 2>"$OUT/probe.log") || INFO=
printf '%s\n' "$INFO" >"$OUT/adapter.txt"
ADAPTER=$(sed -n 's/^adapter: //p' <<<"$INFO")
SOFTWARE=0
grep -q '^software: yes' <<<"$INFO" && SOFTWARE=1
GPU=(--gpu --gpu-batch "$BATCH")
if [[ -z "$INFO" ]]; then
  echo "gpu_bench: no GPU adapter ($(grep -v XDG_RUNTIME_DIR "$OUT/probe.log" | tail -n 1)): the cases run on the CPU" >&2
  GPU=()
elif [[ "$SOFTWARE" == 1 && "$GPU_SOFTWARE" == 0 ]]; then
  echo "gpu_bench: '$ADAPTER' ($(sed -n 's/^device_type: //p' <<<"$INFO")) is a software device, not a GPU:" \
    "the cases run on the CPU; --gpu-software to run them on it" >&2
  GPU=()
fi
if [[ (${#GPU[@]} == 0 || "$SOFTWARE" == 1) && "${FULL:-0}" != 1 ]]; then
  T_PAPER=${T_PAPER:-0.01}
  T_LARGE=${T_LARGE:-0.00005}
  echo "gpu_bench: $([[ ${#GPU[@]} == 0 ]] && echo 'on the CPU' || echo "on the software device '$ADAPTER'"):" \
    "short runs (paper case to ${T_PAPER} s, large cases to ${T_LARGE} s); FULL=1 for the full cases" >&2
else
  T_PAPER=${T_PAPER:-1.6}
  T_LARGE=${T_LARGE:-0.02}
fi

run() { # name, args...
  local name=$1
  shift
  echo "== $name: $*" >&2
  "$BIN" "${GPU[@]}" --no-progress --out "$OUT/$name" "$@" >"$OUT/$name.log" 2>&1 ||
    echo "   (failed: see $OUT/$name.log)" >&2
}
run paper --method sph --t-end "$T_PAPER"
run paper --method mls-corr --solver auto --epsilon 1e-2 --t-end "$T_PAPER"
run paper --method mls --solver auto --epsilon 1e-2 --t-end "$T_PAPER"
# n = 2 m² / Δp²: 200 000 and 1 000 000 particles.
run n200k --method sph --dp 0.0031623 --t-end "$T_LARGE"
run n1m --method sph --dp 0.0014142 --t-end "$T_LARGE"

python3 - "$OUT" <<'PY'
import json, os, sys
out = sys.argv[1]
rows = []
for case in ("paper", "n200k", "n1m"):
    for m in ("sph", "mls-corr", "mls"):
        d = os.path.join(out, case, m)
        if not os.path.exists(os.path.join(d, "summary.json")):
            continue
        s = json.load(open(os.path.join(d, "summary.json")))
        if s["backend"] == "gpu":
            g = json.load(open(os.path.join(d, "gpu.json")))
            compute, rate, device = g["compute_s"], g["particle_steps_per_s_compute"], g["adapter"]
        else:  # the CPU: no separate compute time (the whole run, diagnostics included)
            compute, rate, device = s["wall_s"], s["particle_steps_per_s"], f"CPU ({s['precision']})"
        t = s["timings_s"]
        steps = max(s["steps"], 1)
        tot = max(t["neighbors"] + t["forces"] + t["integrate"], 1e-30)
        rows.append((case, m, s["n_fluid"], s["steps"], s["t_reached"], s["status"], s["wall_s"],
                     compute, rate,
                     1e3 * t["neighbors"] / steps, 1e3 * t["forces"] / steps, 1e3 * t["integrate"] / steps,
                     100 * t["neighbors"] / tot, 100 * t["forces"] / tot, 100 * t["integrate"] / tot, device))
if not rows:
    sys.exit("no results")
print(f"device: {rows[0][-1]}")
print("| case | method | particles | steps | t reached (s) | status | wall (s) | compute (s) | particle-steps/s | neighbours ms/step | forces ms/step | integration ms/step | split n/f/i (%) |")
print("|---|---|---|---|---|---|---|---|---|---|---|---|---|")
for r in rows:
    print(f"| {r[0]} | {r[1]} | {r[2]} | {r[3]} | {r[4]:.4g} | {r[5]} | {r[6]:.2f} | {r[7]:.2f} | {r[8]:.3e} | {r[9]:.3f} | {r[10]:.3f} | {r[11]:.3f} | {r[12]:.0f}/{r[13]:.0f}/{r[14]:.0f} |")
print("\nwall: the whole run with diagnostics every batch; compute: the batches from submission to readback;")
print("particle-steps/s from compute; ms/step and split from timestamp queries (two cell sorts, two force")
print("evaluations, Δt/predictor/corrector per step); on the CPU compute is the wall time and the split")
print("the CPU's phase timers.")
PY
