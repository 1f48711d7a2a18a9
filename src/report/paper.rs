//! The reproduction report `paper/README.md`, generated from the outputs of the convergence study
//! and the dam-break runs (nothing in it is typed by hand except the prose around the numbers).
//!
//! [`generate`] reads `<convergence>/summary.md`, `rates.csv` and its plots, and
//! `<dam_break>/<method>/summary.json` with the density snapshots of each method present, copies
//! the figures under `<out>/figures/`, draws the timing figure (the paper's Figure 4) for each
//! backend, and writes `<out>/README.md`. Every figure is followed by the machine, backend,
//! commit and command behind it.

use crate::cases::dam_break::{Summary, table_rows, tables_markdown};
use crate::fluid::MlsPressure;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// Where the inputs are and how they were made.
#[derive(Clone, Debug)]
pub struct PaperInputs {
    /// Output folder of the convergence study.
    pub convergence: PathBuf,
    /// Output root of the dam-break runs (one folder per method).
    pub dam_break: PathBuf,
    /// The command that produced the convergence study.
    pub convergence_command: String,
    /// The command that produced the dam-break runs.
    pub dam_break_command: String,
    /// Root of the sensitivity runs, `<root>/<variant>/<method>/summary.json` (with the run's
    /// `config.toml` beside the method folders); `None`: no such section.
    pub variants: Option<PathBuf>,
}

/// What [`generate`] wrote.
#[derive(Clone, Debug, Default)]
pub struct PaperReport {
    /// The Markdown file.
    pub readme: PathBuf,
    /// Every figure the report links to (relative to the report's folder).
    pub figures: Vec<String>,
    /// Methods found.
    pub methods: Vec<String>,
}

/// The CPU steal (a fraction) above which Claim 4 says that a run's timings are partly the
/// machine's load.
const STEAL_NOTE: f64 = 0.02;

/// The machine, as a short line (CPU model, cores, OS).
pub fn machine() -> String {
    let cpu = std::fs::read_to_string("/proc/cpuinfo")
        .ok()
        .and_then(|s| {
            s.lines()
                .find(|l| l.starts_with("model name"))
                .map(|l| l.split(':').nth(1).unwrap_or("").trim().to_string())
        })
        .unwrap_or_else(|| std::env::consts::ARCH.to_string());
    let cores = std::thread::available_parallelism()
        .map(|n| n.get())
        .unwrap_or(1);
    format!("{cpu}, {cores} cores, {}", std::env::consts::OS)
}

pub use crate::io::commit;

/// Copies a file into the report; a PNG must decode whole first.
fn copy(from: &Path, to: &Path) -> Result<(), String> {
    if from.extension().is_some_and(|e| e == "png") {
        crate::io::png_decodes(from).map_err(|e| {
            format!(
                "{} is {e}: rerun what wrote it, the report does not copy it",
                from.display()
            )
        })?;
    }
    std::fs::copy(from, to)
        .map(|_| ())
        .map_err(|e| format!("cannot copy {} to {}: {e}", from.display(), to.display()))
}

/// Checks a run's folder before the report uses it. With a `manifest.json`: every file is as
/// the run wrote it (no stray file of another run, no size changed, every PNG decodes, see
/// [`Manifest::check`]) and the summary's `run_id` is the manifest's. Without one (a run older
/// than manifests): only that its PNGs decode; the note returned says so for the report.
///
/// [`Manifest::check`]: crate::io::Manifest::check
fn check_run_folder(dir: &Path, run_id: Option<&str>) -> Result<Option<String>, String> {
    let refuse = |problems: Vec<String>| {
        format!(
            "{} is not one run's consistent output: {}; rerun it (run folders are written whole, so \
             this means it was edited or mixed by hand)",
            dir.display(),
            problems.join("; ")
        )
    };
    if dir.join(crate::io::run_folder::MANIFEST).exists() {
        let m = crate::io::Manifest::read(dir)?;
        let mut problems = m.check(dir);
        if let Some(id) = run_id.filter(|id| !id.is_empty() && *id != m.run_id) {
            problems.push(format!(
                "its summary is of run {id} but its manifest of run {}",
                m.run_id
            ));
        }
        return if problems.is_empty() {
            Ok(None)
        } else {
            Err(refuse(problems))
        };
    }
    let mut problems = vec![];
    for e in std::fs::read_dir(dir)
        .map_err(|e| format!("cannot list {}: {e}", dir.display()))?
        .flatten()
    {
        let p = e.path();
        if p.extension().is_some_and(|x| x == "png")
            && let Err(e) = crate::io::png_decodes(&p)
        {
            problems.push(format!("{} is {e}", p.display()));
        }
    }
    if !problems.is_empty() {
        return Err(refuse(problems));
    }
    Ok(Some(format!(
        "`{}` was written before run folders had manifests: only its images were checked",
        dir.display()
    )))
}

fn read_summary(path: &Path) -> Result<Summary, String> {
    let text = std::fs::read_to_string(path)
        .map_err(|e| format!("cannot read {}: {e}", path.display()))?;
    let mut value: serde_json::Value = serde_json::from_str(&text)
        .map_err(|e| format!("{} is not a dam-break summary: {e}", path.display()))?;
    nest_legacy_params(&mut value);
    serde_json::from_value(value)
        .map_err(|e| format!("{} is not a dam-break summary: {e}", path.display()))
}

/// Summaries written before the parameters moved into tables (`[case]`, `[numerics]`, …) have
/// a flat `params` object: its keys are moved into their tables ([`KEY_TABLES`]), so that older
/// runs (the sensitivity runs) can still be reported. Keys of no table are left where they are
/// (and then refused by the parser, naming them).
///
/// [`KEY_TABLES`]: crate::fluid::params::KEY_TABLES
fn nest_legacy_params(summary: &mut serde_json::Value) {
    use crate::fluid::params::KEY_TABLES;
    let Some(params) = summary.get_mut("params").and_then(|p| p.as_object_mut()) else {
        return;
    };
    if params.values().any(|v| v.is_object()) {
        return;
    }
    let flat = std::mem::take(params);
    for (key, value) in flat {
        match KEY_TABLES.iter().find(|(k, _)| *k == key) {
            Some((_, table)) => {
                let t = params
                    .entry(table.to_string())
                    .or_insert_with(|| serde_json::Value::Object(Default::default()));
                if let Some(t) = t.as_object_mut() {
                    t.insert(key, value);
                }
            }
            None => {
                params.insert(key, value);
            }
        }
    }
}

/// Demotes Markdown headings by `levels` (so an included document nests under ours).
fn demote(md: &str, levels: usize) -> String {
    md.lines()
        .map(|l| {
            if l.starts_with('#') {
                format!("{}{l}", "#".repeat(levels))
            } else {
                l.to_string()
            }
        })
        .collect::<Vec<_>>()
        .join("\n")
}

/// Writes the report into `out` (created if missing).
pub fn generate(inp: &PaperInputs, out: &Path) -> Result<PaperReport, String> {
    let figs = out.join("figures");
    std::fs::create_dir_all(&figs).map_err(|e| format!("cannot create {}: {e}", figs.display()))?;
    let machine = machine();
    let mut rep = PaperReport::default();
    let mut md = String::new();
    let prov = |backend: &str, commit: &str, cmd: &str| {
        format!("*Machine: {machine}; backend: {backend}; commit `{commit}`; command: `{cmd}`.*\n")
    };

    // ---- dam break ----
    let mut runs: Vec<Summary> = vec![];
    let mut unchecked: Vec<String> = vec![];
    for m in ["sph", "mls-corr", "mls"] {
        let p = inp.dam_break.join(m).join("summary.json");
        if p.exists() {
            let s = read_summary(&p)?;
            unchecked.extend(check_run_folder(&inp.dam_break.join(m), Some(&s.run_id))?);
            runs.push(s);
        }
    }
    if runs.is_empty() {
        return Err(format!(
            "no dam-break summary under {}: run `dam_break --method all --out {}` first",
            inp.dam_break.display(),
            inp.dam_break.display()
        ));
    }
    rep.methods = runs.iter().map(|r| r.method.clone()).collect();
    let backend = runs[0].backend.clone();
    let backend_desc = match &runs[0].adapter {
        Some(a) => format!("{backend} ({a})"),
        None => backend.clone(),
    };
    let conv_summary =
        std::fs::read_to_string(inp.convergence.join("summary.md")).map_err(|e| {
            format!(
                "cannot read {}/summary.md: {e}; run the convergence study first",
                inp.convergence.display()
            )
        })?;
    if conv_summary.trim().is_empty() {
        return Err(format!(
            "{}/summary.md is empty: rerun the convergence study",
            inp.convergence.display()
        ));
    }
    unchecked.extend(check_run_folder(&inp.convergence, None)?);
    // The commits the inputs were made by (what their binaries were built from), not the
    // report generator's: the dam-break runs' (one per distinct commit, in method order) and
    // the convergence study's (its manifest; the generator's own for a study without one).
    let dam_commits = distinct(runs.iter().map(|r| r.commit.as_str()));
    let dam_commit = dam_commits.join(", ");
    let conv_commit = crate::io::Manifest::read(&inp.convergence)
        .map(|m| m.commit)
        .unwrap_or_else(|_| commit());
    let all_commits = if dam_commits.contains(&conv_commit.as_str()) {
        dam_commit.clone()
    } else {
        format!("{dam_commit}; convergence study {conv_commit}")
    };

    let _ = writeln!(
        md,
        "# Reproduction report: Bilotta et al. (2011), *Moving least-squares corrections for SPH*\n"
    );
    let _ = writeln!(
        md,
        "Generated by `paper_report` (which `experiments/reproduce.sh` runs last) from the runs' own outputs (commit `{all_commits}`, {machine}). \
         Each claim of the paper is followed by our evidence. Dam-break backend: {backend_desc}.\n"
    );

    // Claim 1: accuracy.
    let _ = writeln!(
        md,
        "## Claim 1 — MLS gives first- and second-order consistent derivatives, also at the boundary\n"
    );
    let _ = writeln!(
        md,
        "The paper (Sections 2–3): order-1 MLS is exact for linear fields and order-2 for quadratics, unaffected by \
         the missing surface integral that spoils SPH near a boundary. Our convergence study measures the \
         rates on scattered clouds against exact derivatives (`h/Δp` fixed, so SPH is not expected to converge). \
         Its own summary follows.\n"
    );
    md.push_str(&demote(&conv_summary, 2));
    md.push_str("\n\n");
    let mut conv_pngs: Vec<PathBuf> = std::fs::read_dir(&inp.convergence)
        .map_err(|e| format!("cannot list {}: {e}", inp.convergence.display()))?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|x| x == "png"))
        .collect();
    conv_pngs.sort();
    if !conv_pngs.is_empty() {
        let _ = writeln!(md, "### Convergence figures\n");
        let cdir = figs.join("convergence");
        std::fs::create_dir_all(&cdir).map_err(|e| e.to_string())?;
        for p in &conv_pngs {
            let name = p.file_name().unwrap().to_string_lossy().to_string();
            copy(p, &cdir.join(&name))?;
            let rel = format!("figures/convergence/{name}");
            let _ = writeln!(md, "![{name}]({rel})\n");
            rep.figures.push(rel);
        }
        md.push_str(&prov("cpu", &conv_commit, &inp.convergence_command));
        md.push('\n');
    }

    // Claim 2: the dam break against the experiment.
    let _ = writeln!(
        md,
        "## Claim 2 — on the dam break, MLS stays closer to the experiment than SPH\n"
    );
    let _ = writeln!(
        md,
        "The paper's Tables 1–2 (Martin & Moyce 1952): non-dimensional times at which the surge front `Z/a` and the \
         residual column `H/H₀` reach given values. Ours come from `summary.json` of each run; *Δ to range* is how \
         far our time lies outside the experimental range.\n"
    );
    let refs: Vec<&Summary> = runs.iter().collect();
    md.push_str(&tables_markdown(&refs));
    md.push('\n');
    for r in &runs {
        let status = if r.status == "completed" {
            format!("completed to t = {:.3} s in {} steps", r.t_reached, r.steps)
        } else if r.status == "interrupted" {
            format!(
                "**interrupted** at t = {:.4} s after {} steps",
                r.t_reached, r.steps
            )
        } else {
            format!(
                "**failed** at t = {:.4} s after {} steps: {}",
                r.t_reached,
                r.steps,
                r.error.clone().unwrap_or_default()
            )
        };
        // Where the largest density and speed were (summaries older than these fields have
        // max_mach = 0 and give the density alone).
        let peaks = if r.max_mach > 0.0 {
            format!(
                "largest ρ/ρ₀ {:.4} (t = {:.3} s), fastest particle at Mach {:.2} (t = {:.3} s)",
                r.max_density_ratio, r.max_density_t, r.max_mach, r.max_mach_t
            )
        } else {
            format!("largest ρ/ρ₀ {:.4}", r.max_density_ratio)
        };
        let _ = writeln!(
            md,
            "- `{}`: {} particles, Δp = {} m, h = {} m, {}; mass drift {:.1e}, {peaks}, MLS fallbacks {}.",
            r.method, r.n_fluid, r.dp, r.h, status, r.mass_drift, r.mls_fallbacks
        );
        if r.run_id.is_empty() {
            let _ = writeln!(
                md,
                "  - trust not checked: the run is older than the trust checks."
            );
        } else if r.trusted {
            let _ = writeln!(md, "  - trusted: no bound of the trust checks broken.");
        } else {
            for w in &r.warnings {
                let _ = writeln!(md, "  - **not to be trusted**: {w}.");
            }
        }
        for n in &r.notes {
            let _ = writeln!(md, "  - note: {n}.");
        }
    }
    for u in &unchecked {
        let _ = writeln!(md, "- Note: {u}.");
    }
    let _ = writeln!(md);
    md.push_str(&super::fidelity::distance_section(&runs));
    md.push_str(&super::fidelity::wall_layer_section(&runs));
    let misses = super::fidelity::misses(&runs, 0.1);
    if misses.is_empty() {
        let _ = writeln!(
            md,
            "Every time we measured lies within 0.1 of the experimental range.\n"
        );
    } else {
        let _ = writeln!(
            md,
            "Times more than 0.1 outside the experimental range: {}.\n",
            misses.join("; ")
        );
    }
    md.push_str(&prov(&backend_desc, &dam_commit, &inp.dam_break_command));
    md.push('\n');

    // Figures 1–3.
    let _ = writeln!(
        md,
        "## Claim 3 — MLS gives smoother density fields (the paper's Figures 1–3)\n"
    );
    let (noise_md, noise_fig) = super::fidelity::noise_section(&runs, &inp.dam_break, &figs)?;
    md.push_str(&noise_md);
    if let Some(f) = noise_fig {
        let _ = writeln!(md, "![density noise against time]({f})\n");
        rep.figures.push(f);
    }
    let _ = writeln!(
        md,
        "Density on one fixed colour scale (990–1020 kg/m³) for every method and time, then the departure from \
         the hydrostatic density below the local free surface, ρ − ρ_H, on one symmetric scale (±{} kg/m³), where \
         the noise shows as speckle.\n",
        crate::cases::dam_break::DEVIATION_SCALE
    );
    let mut times: Vec<f64> = runs
        .iter()
        .flat_map(|r| r.params.output.snapshot_times.iter().cloned())
        .collect();
    times.sort_by(|a, b| a.partial_cmp(b).unwrap());
    times.dedup();
    for prefix in ["density", "density_dev"] {
        let mut header = String::from("| t (s) |");
        let mut rule = String::from("|---|");
        for r in &runs {
            let _ = write!(header, " {} |", r.method);
            rule.push_str("---|");
        }
        let _ = writeln!(md, "{header}\n{rule}");
        for t in &times {
            let mut line = format!("| {t:.2} |");
            for r in &runs {
                let name = format!("{prefix}_t{t:.2}.png");
                let src = inp.dam_break.join(&r.method).join(&name);
                if src.exists() {
                    let dst = format!("{}_{name}", r.method);
                    copy(&src, &figs.join(&dst))?;
                    let rel = format!("figures/{dst}");
                    let _ = write!(line, " ![{} t = {t:.2}]({rel}) |", r.method);
                    rep.figures.push(rel);
                } else {
                    let _ = write!(
                        line,
                        " not reached (run ended at t = {:.3} s) |",
                        r.t_reached
                    );
                }
            }
            let _ = writeln!(md, "{line}");
        }
        let _ = writeln!(md);
    }
    md.push_str(&prov(&backend_desc, &dam_commit, &inp.dam_break_command));
    md.push('\n');

    // Figure 4 and cost.
    let _ = writeln!(
        md,
        "## Claim 4 — MLS costs about 60 % more than SPH for the whole run (the paper's Figure 4)\n"
    );
    let _ = writeln!(
        md,
        "The paper (GPUSPH on a GTX 280): forces about 4× SPH's per iteration, neighbour list and integration equal, \
         fewer iterations for MLS, whole run 158 s against 98 s. Ours, per backend ({backend_desc}):\n"
    );
    let _ = writeln!(
        md,
        "| method | steps | wall (s) | per step (ms) | neighbours (ms/step) | forces (ms/step) | integration (ms/step) | diagnostics (ms/step) | particle-steps/s | CPU steal |"
    );
    let _ = writeln!(md, "|---|---|---|---|---|---|---|---|---|---|");
    for r in &runs {
        let n = r.steps.max(1) as f64;
        let _ = writeln!(
            md,
            "| {} | {} | {:.1} | {:.2} | {:.2} | {:.2} | {:.2} | {:.2} | {:.3e} | {} |",
            r.method,
            r.steps,
            r.wall_s,
            1e3 * r.wall_s / n,
            1e3 * r.timings_s.neighbors / n,
            1e3 * r.timings_s.forces / n,
            1e3 * r.timings_s.integrate / n,
            1e3 * r.timings_s.diagnostics / n,
            r.particle_steps_per_s,
            r.cpu_steal
                .map(|f| format!("{:.1} %", 100.0 * f))
                .unwrap_or_else(|| "—".into())
        );
    }
    let _ = writeln!(md);
    let _ = writeln!(
        md,
        "CPU steal: the share of the machine's CPU time that the hypervisor took during the run \
         (Linux's `/proc/stat`; — where it could not be read).\n"
    );
    let stolen: Vec<String> = runs
        .iter()
        .filter(|r| r.cpu_steal.is_some_and(|f| f > STEAL_NOTE))
        .map(|r| format!("`{}`", r.method))
        .collect();
    if !stolen.is_empty() {
        let _ = writeln!(
            md,
            "**The host took more than {:.0} % of the CPU time during {}:** those runs' timings \
             are partly the machine's load, and so are the ratios below.\n",
            100.0 * STEAL_NOTE,
            stolen.join(", ")
        );
    }
    if let Some(sph) = runs.iter().find(|r| r.method == "sph") {
        for r in runs.iter().filter(|r| r.method != "sph") {
            let per_step =
                (r.wall_s / r.steps.max(1) as f64) / (sph.wall_s / sph.steps.max(1) as f64);
            let forces = (r.timings_s.forces / r.steps.max(1) as f64)
                / (sph.timings_s.forces / sph.steps.max(1) as f64);
            let same_t = (r.t_reached - sph.t_reached).abs() < 1e-9;
            let _ = write!(
                md,
                "- `{}` against `sph`: {per_step:.2}× per step, forces {forces:.2}× per step",
                r.method
            );
            if same_t {
                let _ = writeln!(
                    md,
                    ", {:.2}× for the whole run ({} against {} steps).",
                    r.wall_s / sph.wall_s,
                    r.steps,
                    sph.steps
                );
            } else {
                let _ = writeln!(
                    md,
                    " (the runs reached different times, so no whole-run ratio)."
                );
            }
        }
        let _ = write!(
            md,
            "\nThe per-step ratios are the stable figures: after the impact on the far wall a few \
             spray particles set the time step, and the step count is chaotic there (a change in \
             the last bits moved `mls-corr`'s by about 10 %; see PERFORMANCE.md). "
        );
        if runs.iter().all(|r| r.interleaved) {
            let _ = writeln!(
                md,
                "These runs were interleaved (`dam_break --interleave`): they advanced in turn in \
                 simulated time, each stepping when it was the furthest behind, so they shared the \
                 machine's state minute by minute, and each wall time counts the run's own steps, \
                 not its waits. Their ratios carry no drift between runs."
            );
        } else {
            let _ = writeln!(
                md,
                "But runs made one after another also carry the machine's drift, which the CPU \
                 steal does not show: on the shared 2-core machines the same `sph` binary took 57 \
                 to 149 s on one day. `dam_break --interleave` (which `experiments/reproduce.sh` \
                 uses on the CPU) and `examples/step_ratio` advance the methods in turn, so that \
                 they share the machine's state."
            );
        }
        if let Some(gauge) = drift_gauge(&runs) {
            let _ = writeln!(md, "\n{gauge}");
        }
        if let Some(cmp) = against_figure4(&runs) {
            let _ = writeln!(md, "\n{cmp}");
        }
        let _ = writeln!(md);
    }
    // The runs' own Figure 4 (time per iteration against simulated time), when they wrote one.
    let own = inp.dam_break.join("timings.png");
    if own.is_file() {
        let dst = format!("figure4_{backend}.png");
        copy(&own, &figs.join(&dst))?;
        let _ = writeln!(
            md,
            "![Figure 4: time per iteration against simulated time](figures/{dst})\n"
        );
        rep.figures.push(format!("figures/{dst}"));
    } else {
        // Runs made one method at a time (`--method M` into the same folder) have no combined
        // figure: draw it from their own timings.csv, side by side in the summaries' order.
        let mut per = vec![];
        for r in &runs {
            let p = inp.dam_break.join(&r.method).join("timings.csv");
            if !p.is_file() {
                continue;
            }
            let text = std::fs::read_to_string(&p)
                .map_err(|e| format!("cannot read {}: {e}", p.display()))?;
            let batches = crate::report::timing::parse_timings_csv(&text)
                .map_err(|e| format!("{}: {e}", p.display()))?;
            per.extend(batches.into_iter().filter(|(m, _)| *m == r.method));
        }
        if !per.is_empty() {
            let dst = format!("figure4_{backend}.png");
            let refs: Vec<(&str, &[crate::gpu::GpuTimings])> = per
                .iter()
                .map(|(m, b)| (m.as_str(), b.as_slice()))
                .collect();
            let device = format!("{backend_desc}, {}", runs[0].precision);
            crate::report::timing::timings_png(&figs.join(&dst), &refs, &device)?;
            let _ = writeln!(
                md,
                "![Figure 4: time per iteration against simulated time](figures/{dst})\n\n\
                 *Figure 4 drawn from the runs' own `timings.csv` ({}), which were made one \
                 method at a time.*\n",
                per.iter()
                    .map(|(m, _)| format!("`{m}`"))
                    .collect::<Vec<_>>()
                    .join(", ")
            );
            rep.figures.push(format!("figures/{dst}"));
        }
    }
    let fig = format!("timings_{backend}.png");
    crate::report::timing::timing_bars(
        &figs.join(&fig),
        &runs,
        &format!("time per step, {backend_desc}"),
    )?;
    let _ = writeln!(md, "![time per step](figures/{fig})\n");
    rep.figures.push(format!("figures/{fig}"));
    md.push_str(&prov(&backend_desc, &dam_commit, &inp.dam_break_command));
    md.push('\n');

    if let Some(root) = &inp.variants {
        md.push_str(&variants_section(root)?);
    }

    let _ = writeln!(
        md,
        "## Where we differ from the paper, and why we think so\n"
    );
    let _ = writeln!(
        md,
        "- **The solvers' ε.** The paper found `d_M ε_M/2 ≤ ε ≤ 2 d_M ε_M` best in single precision. We scale offsets by h \
         before assembling the MLS matrix, so its entries are O(1) and that window is a pure round-off guard (the \
         convergence study finds a window of seven decades). On the dam break the ill-conditioned quadratic modes of \
         free-surface corners (eigenvalues ≈ 2·10⁻³ against ≥ 3.6·10⁻² inside) then make MLS-corrected SPH blow up at \
         t ≈ 0.04 s; we use ε = {} on the scaled matrix, which truncates only those modes. We believe the paper's ε, \
         applied to unscaled matrices whose quadratic block is O(h⁴), regularised the same modes.\n\
         - **Direct MLS: the free surface.** The paper's difference form of the pressure gradient, `Σ_j α_ij (P_j − P_i)`, \
         is unstable at a free surface. Written as `Σ_j α_ij P_j − P_i A_i` with the anchor `A_i = Σ_j α_ij` (zero for a \
         symmetric neighbourhood, `h |A_i|` ≈ 0.86 on the top row of a lattice with the ε above, 1.71 with an exact solve), and linearised in a surface particle's \
         own density and velocity, it gives `d²δρ/dt² = c² |A_i|² δρ`: a saddle that grows like `exp(c |A_i| t)`, \
         `c |A_i|` ≈ 2 700 s⁻¹ on the top row at the paper's resolution. As written, the dam break blows up at t ≈ 0.012 s and a tank at rest at t ≈ 0.06 s. We use \
         the sum form `Σ_j α_ij (P_j + P_i)` on the free surface, blended in as `h |A_i|` goes from 0.05 to 0.2 \
         (`mls_pressure = \"surface-switch\"`; Sun et al. 2017 use the same switch in δ⁺-SPH), which turns the saddle \
         into an oscillation and is consistent where the free-surface condition `P = 0` holds; the tank at rest then \
         stays within 0.02 % of √(gH) and its bottom pressure within 0.05 %. The direct-MLS run above used {}.\n\
         - **Direct MLS: the viscosity.** The paper's direct MLS adds `α c_s h` to `ν` where `∇·v < 0`. Read \
         literally that is{} — about eight times the effective viscosity of SPH's artificial term, \
         `α c h / (2(d + 2))` = `α c h / 8` in 2D (Monaghan 2005, for a term acting on every pair; SPH's acts on \
         approaching pairs only) — and the flow is visibly too viscous (a rounded, \
         late front; a thick layer held at the wall). We read the formula as that effective viscosity and use \
         `mls_visc_factor = 1/8`{}; the literal reading (factor 1) is a sensitivity run.\n\
         - **Direct MLS: density diffusion.** At the factor 1/8 nothing damps direct MLS's density noise and the \
         coarse dam break breaks up (about t = 0.55 s). The continuity equation of `mls` therefore gains a δ-SPH \
         diffusion term, `δ h c₀ Σ_j ψ_ij (−F_ij) V_j` with δ = 0.1 over the fluid neighbours, with the hydrostatic \
         part of `ρ_j − ρ_i` subtracted (after Fourtakas et al. 2019; `density_diffusion = \"fourtakas\"`), so that \
         it vanishes for a fluid at rest; plain Molteni–Colagrossi diffusion drains a tank's bottom pressure by \
         about 5 % in 1 s (tests/fluid.rs). `sph` and `mls-corr` run without it, as the paper ran them; the \
         sensitivity runs toggle it for every method. This is our addition, not the paper's.\n\
         - **Sparse and collapsed neighbourhoods.** The paper cites Müller et al.'s minimum of 10 neighbours for \
         an MLS fit but does not say what it did below it. Here a particle takes plain SPH when fewer than \
         `min_mls_neighbors` of its neighbours in the MLS support are at least `min_mls_offset · h_mls` from it{}. \
         The offset matters in splashes: counting every neighbour let a droplet collapsed onto itself (12 \
         particles within 0.18 h of one another, 11 neighbours each) keep direct MLS, whose nearly singular matrices \
         and undamped relative motion once drove a density negative at t = 1.59 s (the docs of `mlsph::fluid::schemes`, \
         \"Collapsed neighbourhoods\"). This is our addition, not the paper's.\n\
         - **The column gauge.** The paper does not say how it measured `H`. The old measure, the highest particle \
         within Δp of the left wall, reads the film that the no-slip wall holds up (the paper's \"small peak \
         adherent to the left boundary\"); Table 2 now uses a free-surface gauge at x = 0.2 a (the placement of \
         DualSPHysics's validation of this case), outside the wall's numerical boundary layer, with the gauge at 2h \
         and the wall particle beside it. The gauge's line, threshold (1/2) and step (Δp/4) are fixed, not fitted \
         to the experiment.\n\
         - **Walls.** With free-slip ghosts (the sensitivity runs) nothing holds the fluid back at the floor and the \
         front runs early; the paper's no-slip ghosts give the front within about 0.1 of the experiment.\n",
        runs.iter()
            .find_map(|r| r.params.mls.epsilon)
            .map(|e| format!("{e:e}"))
            .unwrap_or_else(|| "d_M ε_M".into()),
        runs.iter()
            .find(|r| r.method == "mls")
            .map(|r| match r.params.mls.mls_pressure {
                MlsPressure::SurfaceSwitch => format!(
                    "`mls_pressure = \"surface-switch\"`, `surface_lo = {}`, `surface_hi = {}`",
                    r.params.mls.surface_lo, r.params.mls.surface_hi
                ),
                MlsPressure::Difference => "`mls_pressure = \"difference\"`".into(),
            })
            .unwrap_or_else(|| "(no direct-MLS run)".into()),
        runs.iter()
            .map(|r| &r.params)
            .next()
            .map(|p| format!(
                " {:.2} m²/s here",
                p.numerics.alpha * p.sound_speed() * p.numerics.h
            ))
            .unwrap_or_default(),
        runs.iter()
            .find(|r| r.method == "mls")
            .map(|r| &r.params)
            .map(|p| format!(
                " (the run above: k = {}, {:.3} m²/s)",
                p.mls.mls_visc_factor,
                p.mls.mls_visc_factor * p.numerics.alpha * p.sound_speed() * p.numerics.h
            ))
            .unwrap_or_default(),
        runs.iter()
            .find(|r| r.method != "sph")
            .map(|r| format!(
                " (the runs above: {} and {})",
                r.params.mls.min_mls_neighbors, r.params.mls.min_mls_offset
            ))
            .unwrap_or_default()
    );

    let readme = out.join("README.md");
    crate::report::write_atomic(&readme, md.as_bytes())
        .map_err(|e| format!("cannot write {}: {e}", readme.display()))?;
    rep.readme = readme;
    Ok(rep)
}

/// A sentence on the machine's drift between the runs, from their integration phase, which is
/// the same work per step for every method (the same particles, the same integrator, the same
/// backend): its cost per step in each run, and how much slower the slowest was than the
/// fastest. `None` with fewer than two runs, runs on different backends, or no integration
/// time. A gauge, not a correction: the integration is a streaming loop, and a machine's load
/// need not slow it as much as the force loops.
fn drift_gauge(runs: &[Summary]) -> Option<String> {
    if runs.len() < 2 || runs.iter().any(|r| r.backend != runs[0].backend) {
        return None;
    }
    let per: Vec<(&str, f64)> = runs
        .iter()
        .map(|r| {
            (
                r.method.as_str(),
                1e3 * r.timings_s.integrate / r.steps.max(1) as f64,
            )
        })
        .collect();
    let lo = per.iter().map(|p| p.1).fold(f64::INFINITY, f64::min);
    let hi = per.iter().map(|p| p.1).fold(0.0, f64::max);
    if !(lo > 0.0 && hi.is_finite()) {
        return None;
    }
    let list: Vec<String> = per
        .iter()
        .map(|(m, v)| format!("{v:.3} ms/step for `{m}`"))
        .collect();
    Some(format!(
        "**A gauge of the drift:** the integration is the same work per step for every method, \
         and took {} in these runs: the machine ran the slowest of them {:.0} % slower than the \
         fastest. (A gauge, not a correction: the integration is a streaming loop, which a \
         machine's load need not slow as much as the force loops.)",
        list.join(", "),
        100.0 * (hi / lo - 1.0)
    ))
}

/// The paper's MLS forces per iteration against SPH's (Section 5.1: "about 4 times greater").
const PAPER_FORCES_RATIO: f64 = 4.0;
/// The paper's whole-run time of MLS against SPH's (Section 5.1: 158 s against 98 s).
const PAPER_RUN_RATIO: f64 = 158.0 / 98.0;

/// Claim 4 against the paper's Figure 4: each MLS method's forces per step beside the paper's
/// "about 4 times" SPH's, the rest of its step against SPH's (the paper: "essentially the
/// same"), and what the forces' share `f` of SPH's step makes of a forces ratio `r`: with the
/// rest equal, a step costs `1 + f (r − 1)` SPH steps. The paper gives no split; at equal
/// iteration counts its whole-run 1.6× and forces at 4× would need `f = 0.6/3 = 0.2`, and
/// its fewer MLS iterations allow a larger `f`.
fn against_figure4(runs: &[Summary]) -> Option<String> {
    let sph = runs.iter().find(|r| r.method == "sph")?;
    let per = |r: &Summary, x: f64| x / r.steps.max(1) as f64;
    let (sph_step, sph_forces) = (per(sph, sph.wall_s), per(sph, sph.timings_s.forces));
    if !(sph_step > sph_forces && sph_forces > 0.0) {
        return None;
    }
    let share = sph_forces / sph_step;
    let mut items = vec![];
    let mut whole = vec![];
    let mut close = true;
    for r in runs
        .iter()
        .filter(|r| r.method != "sph" && r.backend == sph.backend)
    {
        if (r.t_reached - sph.t_reached).abs() < 1e-9 && sph.wall_s > 0.0 {
            whole.push((
                r.method.as_str(),
                r.wall_s / sph.wall_s,
                r.steps as f64 / sph.steps.max(1) as f64,
            ));
        }
        let forces = per(r, r.timings_s.forces) / sph_forces;
        let rest = (per(r, r.wall_s) - per(r, r.timings_s.forces)) / (sph_step - sph_forces);
        close &= (0.75..=1.25).contains(&(forces / PAPER_FORCES_RATIO));
        items.push(format!(
            "`{}` {forces:.2}× (the rest of its step {rest:.2}× SPH's)",
            r.method
        ));
    }
    if items.is_empty() {
        return None;
    }
    let implied = (PAPER_RUN_RATIO - 1.0) / (PAPER_FORCES_RATIO - 1.0);
    // The verdict on the whole runs, where they reached the same time: the claim holds where
    // a run costs at most a quarter more than the paper's ratio.
    let verdict = if whole.is_empty() {
        String::new()
    } else {
        let holds = whole
            .iter()
            .filter(|w| w.1 <= 1.25 * PAPER_RUN_RATIO)
            .count();
        format!(
            "**Claim 4 for our runs:** the whole run cost {} SPH's, against the paper's {:.1}×: \
             {} (we count a ratio within a quarter of the paper's, ≤ {:.2}, as agreeing).\n\n",
            whole
                .iter()
                .map(|(m, w, _)| format!("{w:.2}× (`{m}`)"))
                .collect::<Vec<_>>()
                .join(" and "),
            PAPER_RUN_RATIO,
            match holds {
                0 => "not reproduced",
                n if n == whole.len() => "reproduced",
                _ => "reproduced for only some of the methods",
            },
            1.25 * PAPER_RUN_RATIO
        )
    };
    Some(format!(
        "{verdict}**Against the paper's Figure 4.** The paper's forces cost about {:.0}× SPH's per \
         iteration, with the neighbour list and the integration the same; ours cost {} per step. \
         {} A step's ratio follows from the forces' ratio `r` and their share `f` of SPH's step: \
         with the rest of the step equal, `1 + f (r − 1)`. Here the forces are {:.0} % of an \
         SPH step ({:.2} of {:.2} ms), so forces at {:.0}× would make a step cost {:.2}× SPH's. \
         The paper gives no split, but its whole run cost {:.1}× SPH's (158 against 98 s): at \
         equal iteration counts that needs `f` = {:.2}, and its fewer MLS iterations allow a \
         larger `f`.{} The `fluid::schemes` \
         module docs count the operations per particle behind the forces' ratio.",
        PAPER_FORCES_RATIO,
        items.join(", "),
        if close {
            "All within a quarter of the paper's."
        } else {
            "Not all within a quarter of the paper's."
        },
        100.0 * share,
        1e3 * sph_forces,
        1e3 * sph_step,
        PAPER_FORCES_RATIO,
        1.0 + share * (PAPER_FORCES_RATIO - 1.0),
        PAPER_RUN_RATIO,
        implied,
        if close {
            // The whole runs' iteration counts, where they reached the same time.
            let iterations = if whole.is_empty() {
                String::new()
            } else {
                format!(
                    ", and for the whole run from the iteration counts too: {} SPH's",
                    whole
                        .iter()
                        .map(|(m, _, n)| format!("{n:.2}× (`{m}`)"))
                        .collect::<Vec<_>>()
                        .join(" and ")
                )
            };
            format!(
                " So the forces' ratio agrees with the paper's, and the larger step {}ratios here \
                 come from how much of a step the forces are{iterations}.",
                if whole.is_empty() { "" } else { "and run " }
            )
        } else {
            String::new()
        },
    ))
}

/// The distinct values of `items`, in order of first appearance (the commits of a set of runs).
fn distinct<'a>(items: impl IntoIterator<Item = &'a str>) -> Vec<&'a str> {
    let mut out: Vec<&str> = vec![];
    for c in items {
        if !out.contains(&c) {
            out.push(c);
        }
    }
    out
}

/// The sensitivity runs under `root` as one table: a row per run, the crossing times of
/// Tables 1–2 as columns, a `*` on each time more than 0.1 outside the experimental range.
/// `p` as the report shows it: relative to the working folder where it lies under it (the
/// runs' folders are given from the repository's root, and an absolute path of the machine
/// that made them means nothing to a reader), else as given.
fn shown_path(p: &Path) -> String {
    let rel = std::env::current_dir()
        .ok()
        .and_then(|cwd| p.strip_prefix(cwd).ok().map(Path::to_path_buf));
    rel.unwrap_or_else(|| p.to_path_buf()).display().to_string()
}

fn variants_section(root: &Path) -> Result<String, String> {
    let mut found: Vec<(String, Summary)> = vec![];
    let mut dirs: Vec<PathBuf> = std::fs::read_dir(root)
        .map_err(|e| format!("cannot read {}: {e}", root.display()))?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.is_dir())
        .collect();
    dirs.sort();
    for d in &dirs {
        let name = d
            .file_name()
            .unwrap_or_default()
            .to_string_lossy()
            .to_string();
        for m in ["sph", "mls-corr", "mls"] {
            let p = d.join(m).join("summary.json");
            if p.exists() {
                found.push((name.clone(), read_summary(&p)?));
            }
        }
    }
    let mut md = String::new();
    if found.is_empty() {
        return Ok(md);
    }
    let rows = table_rows();
    let _ = writeln!(
        md,
        "## Sensitivity runs: walls, viscosity, density diffusion, resolution\n"
    );
    let _ = writeln!(
        md,
        "`experiments/variants.sh` reruns the dam break with one setting changed at a time; each run's \
         configuration is `{}/<run>/config.toml`. Times as in Tables 1–2; `*`: more than 0.1 outside the \
         experimental range; —: not reached.\n",
        shown_path(root)
    );
    let mut head = String::from("| run | method | Δp (m) | walls | k_ν | diffusion | status |");
    let mut rule = String::from("|---|---|---|---|---|---|---|");
    let mut exp = String::from("| experiment | | | | | | |");
    for r in &rows {
        let q = if r.front { "Z/a" } else { "H/H₀" };
        let _ = write!(head, " {q} {:.2} |", r.value);
        rule.push_str("---|");
        let _ = write!(exp, " {:.2}–{:.2} |", r.exp.0, r.exp.1);
    }
    let _ = writeln!(md, "{head}\n{rule}\n{exp}");
    for (name, s) in &found {
        let p = &s.params;
        let status = if s.status == "completed" {
            format!("t = {:.2} s", s.t_reached)
        } else {
            format!("failed at t = {:.3} s", s.t_reached)
        };
        let mut line = format!(
            "| {name} | {} | {} | {} | {} | {} | {status} |",
            s.method,
            s.dp,
            match p.boundary.wall_slip {
                crate::fluid::WallSlip::NoSlip => "no-slip",
                crate::fluid::WallSlip::FreeSlip => "free-slip",
            },
            if s.method == "mls" {
                format!("{}", p.mls.mls_visc_factor)
            } else {
                "".into()
            },
            p.diffusion().name()
        );
        for r in &rows {
            match r.time_in(s) {
                Some(t) => {
                    let far = r.outside(t).abs() > 0.1;
                    let _ = write!(line, " {t:.2}{} |", if far { "*" } else { "" });
                }
                None => line.push_str(" — |"),
            }
        }
        let _ = writeln!(md, "{line}");
    }
    let _ = writeln!(
        md,
        "\nk_ν: direct MLS's factor on the paper's `α c_s h` (`mls_visc_factor`; 1 is the literal reading, 1/8 our \
         default); diffusion: the density-diffusion term (`fourtakas`: hydrostatically consistent). Table 2 from the \
         gauge at 0.2 a. Largest ρ/ρ₀ per run: {}.\n",
        found
            .iter()
            .map(|(n, s)| format!("{n}/{} {:.3}", s.method, s.max_density_ratio))
            .collect::<Vec<_>>()
            .join(", ")
    );
    let commits = distinct(found.iter().map(|(_, s)| match s.commit.as_str() {
        "" => "unknown",
        c => c,
    }));
    let _ = writeln!(
        md,
        "*Commit of these runs: `{}` (`experiments/variants.sh`).*\n",
        commits.join("`, `")
    );
    Ok(md)
}

#[cfg(test)]
mod legacy_tests {
    use super::nest_legacy_params;

    /// A flat `params` object (summaries before the tables) is moved into its tables; a nested
    /// one is left alone.
    #[test]
    fn flat_params_are_nested() {
        let mut v = serde_json::json!({"params": {"method": "sph", "dp": 0.025, "skin": 0.2,
            "gravity": 9.81, "walls": true, "solver": "auto", "diag_every": 5, "t_end": 0.7}});
        nest_legacy_params(&mut v);
        let p = &v["params"];
        assert_eq!(p["numerics"]["method"], "sph");
        assert_eq!(p["numerics"]["dp"], 0.025);
        assert_eq!(p["physics"]["gravity"], 9.81);
        assert_eq!(p["boundary"]["walls"], true);
        assert_eq!(p["mls"]["solver"], "auto");
        assert_eq!(p["output"]["diag_every"], 5);
        assert_eq!(p["case"]["t_end"], 0.7);
        assert!(p.get("dp").is_none());
        let before = v.clone();
        nest_legacy_params(&mut v);
        assert_eq!(v, before);
    }
}

#[cfg(test)]
mod tests {
    use super::shown_path;
    use std::path::Path;

    /// A folder under the working folder is shown relative to it; one elsewhere, and a relative
    /// one, as given.
    #[test]
    fn the_report_shows_run_folders_without_the_machines_prefix() {
        let cwd = std::env::current_dir().unwrap();
        assert_eq!(
            shown_path(&cwd.join("results").join("variants")),
            Path::new("results").join("variants").display().to_string()
        );
        assert_eq!(
            shown_path(Path::new("/elsewhere/results")),
            "/elsewhere/results"
        );
        assert_eq!(
            shown_path(Path::new("results/variants")),
            "results/variants"
        );
    }
}
