//! `cargo run --release --example support_tradeoff -- [dim] [points_per_side] [rounds]`: the
//! accuracy and the cost of the order-2 MLS stencils of a cloud against their support
//! `h_mls`, through the library path a user takes ([`build_stencil`]: the neighbour list, then
//! the stencils), for choosing the default support of stencils on clouds
//! ([`mlsph::operators::default_support_over_spacing`]; the `mlsph::operators` docs hold the
//! tables this prints and the choice made from them).
//!
//! For a jittered and a uniform random cloud of `points_per_side^dim` points on the unit box
//! (default 2D, 400 per side: 160 000 points; 3D, 40 per side), and `h_mls/Δp` = 1.6 (the 2D
//! default), 1.44 (the 3D default), 1.28 and 1.12 (`h_mls/h` = 1, 0.9, 0.8, 0.7 at the
//! convergence study's `h = 1.6 Δp`):
//! - **cost**: the wall time of `build_stencil` with LDLᵀ (the default solver), in ns per point,
//!   the supports taken in turn within each of `rounds` rounds (default 5), so that the
//!   machine's drift is shared; median and minimum over the rounds; and, timed apart in the
//!   same rounds, the median of its first part, the neighbour list (`neighbor_list`);
//! - **robustness**: whether LDLᵀ builds the whole cloud, and how many rows the `auto` solver
//!   (LDLᵀ, with the pseudo-inverse where it fails) takes to the pseudo-inverse;
//! - **accuracy**: with `auto`, the RMS and largest errors of the gradient and the Laplacian of
//!   `u = sin(πx) cos(πy)` (the study's `trig` field; times `cos(πz)` in 3D), over
//!   the interior (farther than `3.2 Δp`, the largest support, from the box's faces) and over
//!   all points.
//!
//! Prints one markdown table per cloud.

use mlsph::basis::Quadratic;
use mlsph::cloud::{CloudKind, Field, edge_distance};
use mlsph::mls::MlsStencil;
use mlsph::operators::{
    DEFAULT_SUPPORT_OVER_SPACING, DEFAULT_SUPPORT_OVER_SPACING_3D, StencilOptions, build_stencil,
    mean_spacing, neighbor_list,
};
use mlsph::solve::SolverKind;
use std::time::Instant;

/// `h_mls/Δp` of the sweep.
const RATIOS: [f64; 4] = [
    DEFAULT_SUPPORT_OVER_SPACING,
    DEFAULT_SUPPORT_OVER_SPACING_3D,
    1.28,
    1.12,
];

fn main() {
    let arg = |k: usize, d: usize| -> usize {
        std::env::args()
            .nth(k)
            .map(|s| s.parse().expect("a whole number"))
            .unwrap_or(d)
    };
    let dim = arg(1, 2);
    let rounds = arg(3, 5).max(1);
    match dim {
        2 => run::<2, 5>(arg(2, 400), rounds),
        3 => run::<3, 9>(arg(2, 40), rounds),
        _ => panic!("dim must be 2 or 3"),
    }
}

/// One support's measurements.
#[derive(Default)]
struct Entry {
    times: Vec<f64>,
    list_times: Vec<f64>,
    ldlt: Option<String>,
    fallbacks: usize,
    neighbours: f64,
    errs: [f64; 8],
}

fn run<const D: usize, const N: usize>(n: usize, rounds: usize)
where
    Quadratic: mlsph::basis::Basis<D, N>,
{
    println!(
        "{D}D, {n} points per side, {rounds} rounds, {} thread(s)\n",
        rayon::current_num_threads()
    );
    for kind in [CloudKind::Jittered, CloudKind::Random] {
        let cloud = kind.build::<D>(n, 2011);
        let pts = &cloud.points;
        // The mean spacing `build_stencil` takes (from the bounding box), so that the first
        // rows are the defaults' own supports.
        let dp = mean_spacing(pts).expect("a cloud with a volume");
        let ev: Vec<_> = pts.iter().map(|x| Field::Trig.eval(x)).collect();
        let u: Vec<f64> = ev.iter().map(|e| e.0).collect();
        let interior: Vec<bool> = pts
            .iter()
            .map(|x| edge_distance(x) > 2.0 * RATIOS[0] * dp)
            .collect();
        let opts = |r: f64, solver| StencilOptions {
            solver,
            support: Some(r * dp),
            ..StencilOptions::default()
        };
        let mut entries: Vec<Entry> = RATIOS.iter().map(|_| Entry::default()).collect();
        for _ in 0..rounds {
            for (e, &r) in entries.iter_mut().zip(&RATIOS) {
                let t = Instant::now();
                let reach = StencilOptions::default().kernel.support() * r * dp;
                let nl = neighbor_list(pts, reach).expect("a neighbour list");
                e.list_times
                    .push(t.elapsed().as_secs_f64() * 1e9 / pts.len() as f64);
                drop(nl);
                let t = Instant::now();
                let st = build_stencil::<f64, D, N, Quadratic>(pts, &opts(r, SolverKind::Ldlt));
                e.times
                    .push(t.elapsed().as_secs_f64() * 1e9 / pts.len() as f64);
                e.ldlt = Some(match st {
                    Ok(_) => "builds".to_string(),
                    Err(err) => format!("fails ({})", first_words(&err.to_string())),
                });
            }
        }
        for (e, &r) in entries.iter_mut().zip(&RATIOS) {
            let st: MlsStencil<f64, D, N, Quadratic> =
                build_stencil(pts, &opts(r, SolverKind::Auto)).expect("auto builds");
            e.fallbacks = st.fallbacks;
            e.neighbours = (st.indices.len() - pts.len()) as f64 / pts.len() as f64;
            let g = st.gradient_field(&u).expect("the cloud's field");
            let l = st.laplacian_field(&u).expect("the cloud's field");
            let mut acc = [(0.0f64, 0usize, 0.0f64); 4];
            for i in 0..pts.len() {
                let ge = (0..D)
                    .map(|a| (g[i][a] - ev[i].1[a]).powi(2))
                    .sum::<f64>()
                    .sqrt();
                let le = (l[i] - (0..D).map(|a| ev[i].2[a][a]).sum::<f64>()).abs();
                for (k, err) in [(0, ge), (2, le)] {
                    for region in [k, k + 1] {
                        if region % 2 == 1 || interior[i] {
                            let a = &mut acc[region];
                            a.0 += err * err;
                            a.1 += 1;
                            a.2 = a.2.max(err);
                        }
                    }
                }
            }
            for (k, a) in acc.iter().enumerate() {
                e.errs[2 * k] = (a.0 / a.1.max(1) as f64).sqrt();
                e.errs[2 * k + 1] = a.2;
            }
        }
        println!(
            "**{}** ({} points; neighbours counted within `2 h_mls`, the centre excluded; \
             errors with `auto`)\n",
            kind.name(),
            pts.len()
        );
        println!(
            "| h_mls/Δp | neighbours | ns/point (median) | ns/point (min) | of which the list | LDLᵀ | pseudo-inverse rows | \
             ∇ RMS int. | ∇ max int. | ∇ RMS all | ∇ max all | ∇² RMS int. | ∇² max int. | \
             ∇² RMS all | ∇² max all |"
        );
        println!("|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|");
        for (e, &r) in entries.iter().zip(&RATIOS) {
            let mut t = e.times.clone();
            t.sort_by(f64::total_cmp);
            let mut tl = e.list_times.clone();
            tl.sort_by(f64::total_cmp);
            let errs: Vec<String> = e.errs.iter().map(|x| format!("{x:.3e}")).collect();
            println!(
                "| {r} | {:.1} | {:.0} | {:.0} | {:.0} | {} | {} | {} |",
                e.neighbours,
                t[t.len() / 2],
                t[0],
                tl[tl.len() / 2],
                e.ldlt.as_deref().unwrap_or("—"),
                e.fallbacks,
                errs.join(" | ")
            );
        }
        println!();
    }
}

/// The error message up to its first semicolon (the particle and its cause).
fn first_words(s: &str) -> String {
    s.split(';').next().unwrap_or(s).to_string()
}
