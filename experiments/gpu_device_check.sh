#!/usr/bin/env bash
# The hardware figures on a real GPU machine, from prebuilt binaries (no Rust toolchain, no
# package registry there): experiments/gpu_device_prepare.sh builds them here and gathers them
# in target/gpu-carry/ (bin/, vulkan/*.deb, MANIFEST); carry that folder with the working tree.
#
# In this order, each stage timed:
#   1. adapter   `dam_break --gpu-info` (adapter.txt); with no Vulkan loader on the machine, the
#                carried libvulkan1 .deb is unpacked into a scratch folder (dpkg-deb -x) and put
#                on LD_LIBRARY_PATH; with an NVIDIA driver but no Vulkan ICD file, one is written
#                for libGLX_nvidia.so.0 (environment.txt says what was done). A software adapter
#                (llvmpipe, lavapipe, SwiftShader, device type Cpu) stops the full check here.
#   2. tests     the GPU test binary (tests/gpu.rs) with MLSPH_REQUIRE_GPU=1 (gpu_tests.log)
#   3. paper     the paper's case (12 800 particles to t = 1.6 s) with --gpu for sph, mls-corr
#                and mls (runs/paper/<method>/, default --gpu-batch)
#   4. large     sph at about 1 M particles (Δp = 0.0014142 m, as gpu_bench.sh) for about
#                --steps steps (t_end = steps · cfl h / c_s, the acoustic step; gpu.json has the
#                count), --gpu-batch 256 (runs/large/sph/)
#   5. report    the convergence study (CPU, --quick, in a scratch folder, unless --convergence
#                DIR) and paper_report over runs/paper (report/README.md, report/figures/; the
#                snapshots it copies are removed from runs/paper)
# then stages.tsv, check.md (adapter, stages, throughput table when python3 is there) and a
# size check. No VTU; every file is far under 16 MiB, so OUT can be committed as paper/gpu/.
#
# Usage: experiments/gpu_device_check.sh [--out DIR] [--carry DIR | --bin-dir DIR | --no-carry]
#          [--smoke] [--gpu-software] [--steps N] [--budget S] [--convergence DIR]
#          [--tests-filter 'NAME ...'] [--carried-vulkan]
#   --out DIR          output folder (default results/gpu_check; on the device tool: "$OUT/gpu")
#   --carry DIR        what gpu_device_prepare.sh gathered (default target/gpu-carry when present)
#   --bin-dir DIR      dam_break, paper_report, convergence and the GPU test binary (gpu_tests, or
#                      the newest gpu-<hash> in DIR or DIR/deps: --bin-dir target/release works
#                      after cargo test --release --no-run), instead of DIR/bin of --carry
#                      MLSPH_DAM_BREAK, MLSPH_PAPER_REPORT, MLSPH_CONVERGENCE, MLSPH_GPU_TESTS
#                      name single binaries (tests/gpu_device_check.rs passes cargo's)
#   --no-carry         ignore target/gpu-carry (only --bin-dir and those variables)
#   --smoke            tiny cases (Δp = 0.05 to t = 0.01 s, 3200 particles for 20 steps, a few
#                      GPU tests): the whole script in seconds, also on a software adapter
#   --gpu-software     the full check even on a software adapter (hours; its timings are a CPU's)
#   --steps N          steps of the large case (default 1000; 20 with --smoke)
#   --budget S         wall-clock budget of the whole check in seconds (default 480: 8 minutes);
#                      each stage runs under `timeout` with what is left of it
#   --tests-filter     test names for the GPU test binary (default: all; with --smoke four quick ones)
#   --carried-vulkan   unpack and use the carried loader even when the machine has one (a test of the carry)
# Exit status: 0 all stages passed, 1 a stage failed or timed out, 2 no adapter or a missing
# binary, 3 a software adapter without --smoke or --gpu-software.
set -uo pipefail
cd "$(dirname "$0")/.."

out=results/gpu_check
carry=
bin_dir=
smoke=0
software_ok=0
carried_vulkan=0
no_carry=0
steps=
budget=480
convergence_in=
tests_filter=
while [[ $# -gt 0 ]]; do
  case "$1" in
    --out) out=$2; shift 2 ;;
    --carry) carry=$2; shift 2 ;;
    --bin-dir) bin_dir=$2; shift 2 ;;
    --smoke) smoke=1; shift ;;
    --gpu-software) software_ok=1; shift ;;
    --carried-vulkan) carried_vulkan=1; shift ;;
    --no-carry) no_carry=1; shift ;;
    --steps) steps=$2; shift 2 ;;
    --budget) budget=$2; shift 2 ;;
    --convergence) convergence_in=$2; shift 2 ;;
    --tests-filter) tests_filter=$2; shift 2 ;;
    -h | --help) sed -n '2,/^set -uo/p' "$0" | sed '$d; s/^# \{0,1\}//'; exit 0 ;;
    *) echo "gpu_device_check: unknown option $1 (see --help)" >&2; exit 2 ;;
  esac
done

now() { if [[ -n "${EPOCHREALTIME:-}" ]]; then echo "${EPOCHREALTIME/,/.}"; else date +%s.%N; fi; }
elapsed() { awk -v a="$1" -v b="$(now)" 'BEGIN { printf "%.1f", b - a }'; }
t_check=$(now)
deadline=$(awk -v t="$t_check" -v b="$budget" 'BEGIN { printf "%d", t + b }')

# ---- binaries ----
if [[ $no_carry == 0 && -z "$carry" && -z "$bin_dir" && -d target/gpu-carry ]]; then carry=target/gpu-carry; fi
if [[ -z "$bin_dir" && -n "$carry" ]]; then bin_dir=$carry/bin; fi
# A carry that lost its executable bits on the way.
[[ -n "$carry" && -d "$carry/bin" ]] && chmod u+x "$carry"/bin/* 2>/dev/null
find_bin() { # variable value, name
  if [[ -n "$1" ]]; then echo "$1"; return; fi
  [[ -n "$bin_dir" && -x "$bin_dir/$2" ]] && echo "$bin_dir/$2"
}
dam_break=$(find_bin "${MLSPH_DAM_BREAK:-}" dam_break)
paper_report=$(find_bin "${MLSPH_PAPER_REPORT:-}" paper_report)
convergence=$(find_bin "${MLSPH_CONVERGENCE:-}" convergence)
gpu_tests=$(find_bin "${MLSPH_GPU_TESTS:-}" gpu_tests)
if [[ -z "$gpu_tests" && -n "$bin_dir" ]]; then
  gpu_tests=$(ls -t "$bin_dir"/gpu-[0-9a-f]* "$bin_dir"/deps/gpu-[0-9a-f]* 2>/dev/null | grep -v '\.d$' | head -n 1)
fi
missing=()
[[ -x "$dam_break" ]] || missing+=(dam_break)
[[ -x "$paper_report" ]] || missing+=(paper_report)
[[ -n "$convergence_in" || -x "$convergence" ]] || missing+=(convergence)
[[ $smoke == 1 || -x "$gpu_tests" ]] || missing+=("the GPU test binary (gpu_tests)")
if [[ ${#missing[@]} -gt 0 ]]; then
  echo "gpu_device_check: missing ${missing[*]}: run experiments/gpu_device_prepare.sh on a machine" \
    "with the Rust toolchain and carry target/gpu-carry, or pass --bin-dir (see --help)" >&2
  exit 2
fi

mkdir -p "$out"
out=$(cd "$out" && pwd)
scratch=$(mktemp -d "${TMPDIR:-/tmp}/mlsph-gpu-check.XXXXXX")
trap 'rm -rf "$scratch"' EXIT
rm -f "$out/stages.tsv"
printf 'stage\tseconds\trc\tstatus\n' >"$out/stages.tsv"
failed=0
record() { # stage, start, rc
  local s status
  s=$(elapsed "$2")
  case "$3" in
    0) status=ok ;;
    124 | 137) status=timeout; failed=1 ;;
    skip) status=skipped ;;
    *) status=failed; failed=1 ;;
  esac
  printf '%s\t%s\t%s\t%s\n' "$1" "$s" "$3" "$status" >>"$out/stages.tsv"
  echo "gpu_device_check: stage $1: $status in $s s" >&2
}
# The seconds a stage may take: what is left of the budget less `reserve` (at least 10).
left() { awk -v d="$deadline" -v t="$(now)" -v r="${1:-0}" 'BEGIN { s = d - t - r; printf "%d", (s < 10 ? 10 : s) }'; }
limited() { # seconds, command...
  local s=$1
  shift
  if command -v timeout >/dev/null; then timeout -k 10 "$s" "$@"; else "$@"; fi
}

# ---- 1. adapter (and the Vulkan loader) ----
t0=$(now)
env_txt=$out/environment.txt
{
  echo "date: $(date -u +%Y-%m-%dT%H:%M:%SZ)"
  echo "host: $(uname -srm)"
  echo "glibc: $(ldd --version 2>/dev/null | head -n 1)"
  echo "cpu: $(grep -m 1 'model name' /proc/cpuinfo 2>/dev/null | cut -d: -f2- | sed 's/^ //'), $(nproc 2>/dev/null) cores"
  if command -v nvidia-smi >/dev/null; then
    echo "nvidia-smi: $(nvidia-smi --query-gpu=name,driver_version,memory.total --format=csv,noheader 2>&1 | head -n 4 | tr '\n' ';')"
  fi
  echo "binaries: dam_break=$dam_break paper_report=$paper_report convergence=${convergence:-} gpu_tests=${gpu_tests:-none}"
} >"$env_txt"
[[ -n "$carry" && -f "$carry/MANIFEST" ]] && cp "$carry/MANIFEST" "$out/MANIFEST"
have_loader() {
  ldconfig -p 2>/dev/null | grep 'libvulkan\.so\.1' >/dev/null && return 0
  local d lp=${LD_LIBRARY_PATH:-}
  for d in ${lp//:/ } /usr/lib/x86_64-linux-gnu /usr/lib64 /usr/lib /usr/local/lib; do
    [[ -e "$d/libvulkan.so.1" ]] && return 0
  done
  return 1
}
if [[ $carried_vulkan == 0 ]] && have_loader; then
  echo "vulkan loader: the machine's" >>"$env_txt"
else
  debs=()
  [[ -n "$carry" ]] && debs=("$carry"/vulkan/*.deb)
  if [[ ${#debs[@]} -gt 0 && -e "${debs[0]}" ]]; then
    root=$scratch/vulkan-root
    mkdir -p "$root"
    for d in "${debs[@]}"; do
      if command -v dpkg-deb >/dev/null; then
        dpkg-deb -x "$d" "$root"
      elif command -v ar >/dev/null; then
        (cd "$scratch" && ar x "$d" && tar -xf data.tar.* -C "$root" && rm -f data.tar.* control.tar.* debian-binary)
      else
        echo "gpu_device_check: neither dpkg-deb nor ar to unpack $d" >&2
      fi
    done
    lib=$(find "$root" -name 'libvulkan.so.1*' -print 2>/dev/null | head -n 1)
    if [[ -n "$lib" ]]; then
      export LD_LIBRARY_PATH="$(dirname "$lib")${LD_LIBRARY_PATH:+:$LD_LIBRARY_PATH}"
      echo "vulkan loader: carried ($(basename "${debs[0]}"), unpacked; LD_LIBRARY_PATH=$LD_LIBRARY_PATH)" >>"$env_txt"
    fi
  else
    echo "vulkan loader: none (no libvulkan.so.1 and no carried .deb)" >>"$env_txt"
  fi
fi
icd_dirs=(/usr/share/vulkan/icd.d /etc/vulkan/icd.d /usr/local/share/vulkan/icd.d)
icds=$(ls "${icd_dirs[@]}" 2>/dev/null | grep '\.json$' | tr '\n' ' ')
echo "vulkan ICD files: ${icds:-none}" >>"$env_txt"
[[ -n "${VK_DRIVER_FILES:-}${VK_ICD_FILENAMES:-}" ]] &&
  echo "set: VK_DRIVER_FILES=${VK_DRIVER_FILES:-} VK_ICD_FILENAMES=${VK_ICD_FILENAMES:-}" >>"$env_txt"
if [[ -z "${VK_DRIVER_FILES:-}${VK_ICD_FILENAMES:-}" && "$icds" != *nvidia* ]] &&
  { [[ -e /proc/driver/nvidia/version ]] || command -v nvidia-smi >/dev/null; } &&
  { ldconfig -p 2>/dev/null | grep 'libGLX_nvidia\.so\.0' >/dev/null || ls /usr/lib*/libGLX_nvidia.so.0 /usr/lib/*/libGLX_nvidia.so.0 >/dev/null 2>&1; }; then
  printf '{"file_format_version": "1.0.0", "ICD": {"library_path": "libGLX_nvidia.so.0", "api_version": "1.3.0"}}\n' \
    >"$scratch/nvidia_icd.json"
  export VK_DRIVER_FILES=$scratch/nvidia_icd.json VK_ICD_FILENAMES=$scratch/nvidia_icd.json
  echo "vulkan ICD: none for the NVIDIA driver: wrote one for libGLX_nvidia.so.0 (VK_DRIVER_FILES)" >>"$env_txt"
fi
"$dam_break" --gpu-info >"$out/adapter.txt" 2>"$scratch/adapter.err"
rc=$?
grep -v XDG_RUNTIME_DIR "$scratch/adapter.err" >&2
cat "$out/adapter.txt" >&2
record adapter "$t0" "$rc"
if [[ $rc != 0 ]]; then
  {
    echo "gpu_device_check: no GPU adapter: $(grep -v XDG_RUNTIME_DIR "$scratch/adapter.err" | tail -n 1)"
    echo "  $(grep 'vulkan' "$env_txt" | tr '\n' ';')"
    echo "  a GPU needs its Vulkan driver (NVIDIA: libGLX_nvidia.so.0, in containers"
    echo "  NVIDIA_DRIVER_CAPABILITIES=graphics or all) and the loader libvulkan.so.1"
  } | tee -a "$env_txt" >&2
  exit 2
fi
adapter=$(sed -n 's/^adapter: //p' "$out/adapter.txt")
device_type=$(sed -n 's/^device_type: //p' "$out/adapter.txt")
if grep -q '^software: yes' "$out/adapter.txt" && [[ $smoke == 0 && $software_ok == 0 ]]; then
  echo "gpu_device_check: '$adapter' (device type $device_type) is a software rasteriser, not a" \
    "GPU: its figures would be a CPU's and the full check would take hours. Nothing else was run." \
    "Pass --smoke for the tiny cases or --gpu-software to run the full check on it anyway." >&2
  if command -v nvidia-smi >/dev/null; then
    echo "gpu_device_check: nvidia-smi sees a GPU, but Vulkan has no driver for it (environment.txt)." >&2
  fi
  printf 'refused\t0\t3\tsoftware adapter\n' >>"$out/stages.tsv"
  exit 3
fi

# ---- the cases ----
if [[ $smoke == 1 ]]; then
  paper_args=(--dp 0.05 --t-end 0.01)
  large_dp=0.025
  steps=${steps:-20}
  tests_filter=${tests_filter:-host_and_wgsl_struct_layouts_match every_shader_validates a_lone_particle_falls_freely neighbour_lists_are_the_brute_force_sets}
else
  paper_args=()
  large_dp=0.0014142
  steps=${steps:-1000}
fi
# The acoustic step of the first steps, cfl h / c_s (cfl 0.3, h = 1.6 Δp, c_s = 10 √(2 g H0),
# experiments/dam_break.toml): the CFL step is within about 2 % of it while the flow is slow.
large_t=$(awk -v n="$steps" -v dp="$large_dp" 'BEGIN { printf "%.6g", n * 0.3 * 1.6 * dp / (10 * sqrt(2 * 9.81 * 2)) }')

# ---- 2. GPU tests ----
t0=$(now)
if [[ -x "${gpu_tests:-}" ]]; then
  # shellcheck disable=SC2086 # the filter is a list of test names
  limited "$(left 120)" env MLSPH_REQUIRE_GPU=1 "$gpu_tests" $tests_filter >"$out/gpu_tests.log" 2>&1
  rc=$?
  sed -i '/XDG_RUNTIME_DIR/d' "$out/gpu_tests.log"
  grep '^test result' "$out/gpu_tests.log" >&2
  record tests "$t0" "$rc"
else
  echo "no GPU test binary given: the GPU tests did not run (smoke)" >"$out/gpu_tests.log"
  record tests "$t0" skip
fi

# ---- 3. the paper's case, three methods ----
mkdir -p "$out/runs/paper"
for m in sph mls-corr mls; do
  t0=$(now)
  # What is left, less about 40 s for each later stage.
  case $m in sph) r=140 ;; mls-corr) r=100 ;; *) r=70 ;; esac
  limited "$(left $r)" "$dam_break" --gpu --method "$m" "${paper_args[@]}" --no-progress \
    --out "$out/runs/paper" >"$out/runs/paper/$m.log" 2>&1
  rc=$?
  sed -i '/XDG_RUNTIME_DIR/d' "$out/runs/paper/$m.log"
  grep -E "steps in|error" "$out/runs/paper/$m.log" >&2
  record "paper-$m" "$t0" "$rc"
done

# ---- 4. sph at about 1 M particles ----
t0=$(now)
mkdir -p "$out/runs/large"
limited "$(left 40)" "$dam_break" --gpu --method sph --dp "$large_dp" --t-end "$large_t" --gpu-batch 256 \
  --no-progress --out "$out/runs/large" >"$out/runs/large/sph.log" 2>&1
rc=$?
sed -i '/XDG_RUNTIME_DIR/d' "$out/runs/large/sph.log"
grep -E "fluid particles|steps in|error" "$out/runs/large/sph.log" >&2
record large-sph "$t0" "$rc"

# ---- 5. report ----
t0=$(now)
conv_dir=$convergence_in
conv_cmd="convergence study in $convergence_in"
rc=0
if [[ -z "$conv_dir" ]]; then
  conv_dir=$scratch/convergence
  conv_cmd="convergence --quick (CPU)"
  limited "$(left 0)" "$convergence" --quick --out "$conv_dir" >"$scratch/convergence.log" 2>&1 || {
    rc=$?
    tail -n 5 "$scratch/convergence.log" >&2
  }
fi
if [[ $rc == 0 ]]; then
  db_cmd="dam_break --gpu --method <sph|mls-corr|mls> ${paper_args[*]}"
  limited "$(left 0)" "$paper_report" --convergence "$conv_dir" --dam-break "$out/runs/paper" \
    --out "$out/report" --variants "$scratch/no-variants" \
    --convergence-command "$conv_cmd" --dam-break-command "${db_cmd% }" >"$out/report.log" 2>&1
  rc=$?
  cat "$out/report.log" >&2
fi
record report "$t0" "$rc"
# The snapshots the report copied (byte for byte) are not kept twice.
if [[ $rc == 0 ]]; then
  for f in "$out"/runs/paper/*/density*_t*.png; do
    [[ -e "$f" ]] || continue
    m=$(basename "$(dirname "$f")")
    cmp -s "$f" "$out/report/figures/${m}_$(basename "$f")" && rm -f "$f"
  done
fi

# ---- check.md and the size check ----
{
  echo "# GPU device check"
  echo
  echo "\`experiments/gpu_device_check.sh$([[ $smoke == 1 ]] && echo ' --smoke')$([[ $software_ok == 1 ]] && echo ' --gpu-software')\`," \
    "$(date -u +%Y-%m-%d), adapter **$adapter** ($device_type); the commit is in MANIFEST when carried."
  echo
  echo '```'
  cat "$out/adapter.txt"
  echo '```'
  echo
  echo "| stage | seconds | status |"
  echo "|---|---|---|"
  tail -n +2 "$out/stages.tsv" | awk -F'\t' '{ printf "| %s | %s | %s |\n", $1, $2, $4 }'
  echo
  if command -v python3 >/dev/null; then
    python3 - "$out/runs" <<'PY'
import json, os, sys
root = sys.argv[1]
print("| case | method | particles | steps | t reached (s) | status | wall (s) | compute (s) | particle-steps/s | neighbours ms/step | forces ms/step | integration ms/step |")
print("|---|---|---|---|---|---|---|---|---|---|---|---|")
for case in ("paper", "large"):
    for m in ("sph", "mls-corr", "mls"):
        d = os.path.join(root, case, m)
        try:
            g = json.load(open(os.path.join(d, "gpu.json")))
            s = json.load(open(os.path.join(d, "summary.json")))
        except (OSError, ValueError):
            continue
        t, n = g["timings_s"], max(g["steps"], 1)
        print(f"| {case} | {m} | {g['n_fluid']} | {g['steps']} | {s['t_reached']:.4g} | {s['status']} | {s['wall_s']:.2f} | "
              f"{g['compute_s']:.2f} | {g['particle_steps_per_s_compute']:.3e} | {1e3 * t['neighbors'] / n:.3f} | "
              f"{1e3 * t['forces'] / n:.3f} | {1e3 * t['integrate'] / n:.3f} |")
print("\nwall: the whole run, host diagnostics every batch included; compute: the batches from submission to")
print("readback; ms/step from timestamp queries. The report over the paper runs is report/README.md.")
PY
  else
    echo "(no python3 here: the figures are in runs/*/*/gpu.json and summary.json; the report is report/README.md)"
  fi
} >"$out/check.md"
big=$(find "$out" -type f -size +15M)
if [[ -n "$big" ]]; then
  echo "gpu_device_check: files over 15 MiB (too big to commit): $big" >&2
  failed=1
fi
echo "gpu_device_check: $(find "$out" -type f | wc -l) files, $(du -sh "$out" | cut -f1) in $out;" \
  "total $(elapsed "$t_check") s (budget $budget s)" >&2
if [[ $failed != 0 ]]; then
  echo "gpu_device_check: a stage failed or timed out (stages.tsv)" >&2
  exit 1
fi
