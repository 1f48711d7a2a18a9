#!/usr/bin/env bash
# GPU benchmark of the dam break: the paper's case (Δp = 0.0125 m, 12 800 particles, to 1.6 s)
# for sph, mls-corr and mls, and SPH at 200 000 and 1 000 000 particles (smaller Δp, h = 1.6 Δp),
# on whatever adapter wgpu picks. Prints a table of wall time, particle-steps/s and the
# per-pipeline split (timestamp queries).
#
#   experiments/gpu_bench.sh            # full cases on a real GPU; short ones on a software device
#   FULL=1 experiments/gpu_bench.sh     # full cases even on a software device (hours)
#   OUT=dir BATCH=256 T_LARGE=0.02 ...  # output folder, steps per submission, large-case t_end
#
# Targets on an H100-class GPU: paper case in ≤ 3 s (sph), ≤ 5 s (mls-corr); ≥ 5e8
# particle-steps/s for sph at 1e6 particles. On a software device (llvmpipe) the runs are cut
# short (T_PAPER, T_LARGE) and the table is that device's, not a GPU's.
set -euo pipefail
cd "$(dirname "$0")/.."
OUT=${OUT:-results/gpu_bench}
BATCH=${BATCH:-256}
TARGET=${CARGO_TARGET_DIR:-target}
cargo build --release --bin dam_break
BIN="$TARGET/release/dam_break"
mkdir -p "$OUT"

# Which adapter? A tiny run tells.
"$BIN" --gpu --quick --t-end 0.0005 --no-progress --out "$OUT/probe" >/dev/null 2>"$OUT/probe.log" || {
  cat "$OUT/probe.log" >&2
  exit 1
}
read -r ADAPTER SOFTWARE < <(python3 - "$OUT/probe/sph/gpu.json" <<'PY'
import json, sys
g = json.load(open(sys.argv[1]))
soft = g["device_type"] == "Cpu" or any(k in g["adapter"].lower() for k in ("llvmpipe", "lavapipe", "swiftshader"))
print(g["adapter"].replace(" ", "_"), int(soft))
PY
)
if [[ "$SOFTWARE" == 1 && "${FULL:-0}" != 1 ]]; then
  T_PAPER=${T_PAPER:-0.01}
  T_LARGE=${T_LARGE:-0.00005}
  echo "software device ${ADAPTER//_/ }: short runs (paper case to ${T_PAPER} s, large cases to ${T_LARGE} s); FULL=1 for the full cases" >&2
else
  T_PAPER=${T_PAPER:-1.6}
  T_LARGE=${T_LARGE:-0.02}
fi

run() { # name, args...
  local name=$1
  shift
  echo "== $name: $*" >&2
  "$BIN" --gpu --gpu-batch "$BATCH" --no-progress --out "$OUT/$name" "$@" >"$OUT/$name.log" 2>&1 ||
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
        if not os.path.exists(os.path.join(d, "gpu.json")):
            continue
        g = json.load(open(os.path.join(d, "gpu.json")))
        s = json.load(open(os.path.join(d, "summary.json")))
        t = g["timings_s"]
        steps = max(g["steps"], 1)
        tot = max(t["neighbors"] + t["forces"] + t["integrate"], 1e-30)
        rows.append((case, m, g["n_fluid"], g["steps"], s["t_reached"], s["status"], s["wall_s"],
                     g["compute_s"], g["particle_steps_per_s_compute"],
                     1e3 * t["neighbors"] / steps, 1e3 * t["forces"] / steps, 1e3 * t["integrate"] / steps,
                     100 * t["neighbors"] / tot, 100 * t["forces"] / tot, 100 * t["integrate"] / tot, g["adapter"]))
if not rows:
    sys.exit("no results")
print(f"adapter: {rows[0][-1]}")
print("| case | method | particles | steps | t reached (s) | status | wall (s) | compute (s) | particle-steps/s | neighbours ms/step | forces ms/step | integration ms/step | split n/f/i (%) |")
print("|---|---|---|---|---|---|---|---|---|---|---|---|---|")
for r in rows:
    print(f"| {r[0]} | {r[1]} | {r[2]} | {r[3]} | {r[4]:.4g} | {r[5]} | {r[6]:.2f} | {r[7]:.2f} | {r[8]:.3e} | {r[9]:.3f} | {r[10]:.3f} | {r[11]:.3f} | {r[12]:.0f}/{r[13]:.0f}/{r[14]:.0f} |")
print("\nwall: the whole run with diagnostics every batch; compute: the batches from submission to readback;")
print("particle-steps/s from compute; ms/step and split from timestamp queries (two cell sorts, two force")
print("evaluations, Δt/predictor/corrector per step).")
PY
