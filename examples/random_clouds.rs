//! `cargo run --release --example random_clouds -- [dim] [points_per_side] [clouds]`: how the
//! default order-2 stencil of [`build_stencil`] (LDLᵀ, the default support) fares on uniform
//! random clouds, whose corners and edges now and then leave a point with too few neighbours
//! to fit a quadratic. The `mlsph::operators` docs ("Points the default support cannot fit")
//! hold the tables this prints.
//!
//! For `clouds` uniform random clouds (seeds 0, 1, …) of `points_per_side^dim` points on the
//! unit box (default 2D, 100 per side, 100 clouds):
//! - **the default support given explicitly** (`support = Some(…)`: no point's support is
//!   enlarged, the behaviour before enlargement): on how many clouds LDLᵀ fails;
//! - **the default** (`support = None`): on how many clouds it fails, on how many it enlarges
//!   some point's support, how many points in all, and the largest enlargement;
//! - **accuracy at those points** for `u = sin(πx) cos(πy)` (times `cos(πz)` in 3D): the
//!   largest errors of the gradient and the Laplacian at the enlarged points, against the
//!   same points at the default support (with the `auto` solver, which takes the rows LDLᵀ
//!   fails on to the pseudo-inverse), and against the largest errors over all the other
//!   points of the same clouds.

use mlsph::basis::Quadratic;
use mlsph::cloud::{CloudKind, Field};
use mlsph::mls::MlsStencil;
use mlsph::operators::{StencilOptions, build_stencil, default_support_over_spacing, mean_spacing};
use mlsph::solve::SolverKind;

fn main() {
    let arg = |k: usize, d: usize| -> usize {
        std::env::args()
            .nth(k)
            .map(|s| s.parse().expect("a whole number"))
            .unwrap_or(d)
    };
    let dim = arg(1, 2);
    let clouds = arg(3, 100) as u64;
    match dim {
        2 => run::<2, 5>(arg(2, 100), clouds),
        3 => run::<3, 9>(arg(2, 22), clouds),
        _ => panic!("dim must be 2 or 3"),
    }
}

/// The largest gradient and Laplacian errors of `st` at the points `at`.
fn worst<const D: usize, const N: usize>(
    st: &MlsStencil<f64, D, N, Quadratic>,
    pts: &[[f64; D]],
    at: impl Iterator<Item = usize>,
) -> [f64; 2]
where
    Quadratic: mlsph::basis::Basis<D, N>,
{
    let u: Vec<f64> = pts.iter().map(|x| Field::Trig.value(x)).collect();
    let mut w = [0.0f64; 2];
    for i in at {
        let (_, g, hess) = Field::Trig.eval(&pts[i]);
        let gi = st.gradient(i, &u);
        let ge = (0..D).map(|a| (gi[a] - g[a]).powi(2)).sum::<f64>().sqrt();
        let lap: f64 = (0..D).map(|a| hess[a][a]).sum();
        let le = (st.laplacian(i, &u).expect("order 2") - lap).abs();
        w = [w[0].max(ge), w[1].max(le)];
    }
    w
}

fn run<const D: usize, const N: usize>(n: usize, clouds: u64)
where
    Quadratic: mlsph::basis::Basis<D, N>,
{
    let ratio = default_support_over_spacing(D);
    let (mut explicit_fails, mut default_fails, mut enlarged_clouds, mut enlarged_points) =
        (0, 0, 0, 0);
    let mut largest = 1.0f64;
    let (mut at_enlarged, mut at_pinv, mut elsewhere) = ([0.0f64; 2], [0.0f64; 2], [0.0f64; 2]);
    let max2 = |a: [f64; 2], b: [f64; 2]| [a[0].max(b[0]), a[1].max(b[1])];
    for seed in 0..clouds {
        let cloud = CloudKind::Random.build::<D>(n, seed);
        let pts = &cloud.points;
        let dp = mean_spacing(pts).expect("a cloud with a volume");
        let explicit = StencilOptions {
            support: Some(ratio * dp),
            ..StencilOptions::default()
        };
        if build_stencil::<f64, D, N, Quadratic>(pts, &explicit).is_err() {
            explicit_fails += 1;
        }
        let st = match build_stencil::<f64, D, N, Quadratic>(pts, &StencilOptions::default()) {
            Ok(st) => st,
            Err(e) => {
                default_fails += 1;
                println!("seed {seed}: the default fails: {e}");
                continue;
            }
        };
        if st.enlarged.is_empty() {
            elsewhere = max2(elsewhere, worst(&st, pts, 0..pts.len()));
            continue;
        }
        enlarged_clouds += 1;
        enlarged_points += st.enlarged.len();
        for &(_, h) in &st.enlarged {
            largest = largest.max(h / st.h);
        }
        let is_enlarged = |i: usize| st.enlarged.iter().any(|&(k, _)| k == i);
        at_enlarged = max2(
            at_enlarged,
            worst(&st, pts, st.enlarged.iter().map(|&(i, _)| i)),
        );
        elsewhere = max2(
            elsewhere,
            worst(&st, pts, (0..pts.len()).filter(|&i| !is_enlarged(i))),
        );
        let auto = StencilOptions {
            solver: SolverKind::Auto,
            ..explicit
        };
        let pinv: MlsStencil<f64, D, N, Quadratic> =
            build_stencil(pts, &auto).expect("auto builds");
        at_pinv = max2(
            at_pinv,
            worst(&pinv, pts, st.enlarged.iter().map(|&(i, _)| i)),
        );
    }
    let total = n.pow(D as u32);
    println!(
        "{D}D, {clouds} uniform random clouds of {total} points, default support {ratio} Δp, LDLᵀ\n"
    );
    println!("| | clouds |\n|---|---|");
    println!("| LDLᵀ fails with the default support given explicitly | {explicit_fails} |");
    println!("| LDLᵀ fails with the default | {default_fails} |");
    println!(
        "| the default enlarges some point's support | {enlarged_clouds} ({enlarged_points} \
         points in all, up to {largest:.3}× the default) |\n"
    );
    println!("| largest error | `∇u` | `∇²u` |\n|---|---|---|");
    println!(
        "| at the enlarged points | {:.3e} | {:.3e} |",
        at_enlarged[0], at_enlarged[1]
    );
    println!(
        "| the same points at the default support (`auto`: the pseudo-inverse where LDLᵀ \
         fails) | {:.3e} | {:.3e} |",
        at_pinv[0], at_pinv[1]
    );
    println!(
        "| every other point | {:.3e} | {:.3e} |",
        elsewhere[0], elsewhere[1]
    );
}
