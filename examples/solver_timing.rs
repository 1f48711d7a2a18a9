//! `cargo run --release --example solver_timing -- [method] [steps]`: the cost of the MLS
//! solvers on the real 5×5 matrices of the paper's dam break (12 800 particles, 2D, f64).
//!
//! After `steps` steps (comma-separated marks, default `300,12000`) of `method` (`mls`, the
//! default, or `mls-corr`), one evaluation's MLS matrices are captured (a solver that records
//! them and then solves as [`Auto`] does), and timed on one thread, each the best of 100 passes:
//! LDLᵀ with its three solves on all of them; on those whose LDLᵀ failed (the fallbacks of
//! `auto`), the Jacobi pseudo-inverse with its three solves, and its eigen-decomposition alone in
//! the library's round-robin ordering and, for comparison, in the row-by-row cyclic ordering (a
//! reference copy here), with the largest difference of the two orderings' pseudo-inverses and
//! the number of matrices whose ranks (eigenvalues at or above ε) differ.

use mlsph::Real;
use mlsph::cases::dam_break::water_column;
use mlsph::fluid::forces::{Derivs, evaluate};
use mlsph::fluid::{Method, Params, Simulation};
use mlsph::solve::{Auto, Factor, Jacobi, Ldlt, SolveError, SymSolver, jacobi_eigen};
use std::cell::RefCell;
use std::time::Instant;

type M5 = [[f64; 5]; 5];

thread_local! {
    /// The matrices seen by [`Capture`], with whether LDLᵀ failed on them.
    static SEEN: RefCell<Vec<(M5, bool)>> = const { RefCell::new(Vec::new()) };
}

/// [`Auto`], recording every 5×5 `f64` matrix it factors.
#[derive(Clone, Copy, Debug, Default)]
struct Capture;

impl SymSolver for Capture {
    const NAME: &'static str = "capture";
    fn factor<T: Real, const N: usize>(
        m: &[[T; N]; N],
        eps: T,
    ) -> Result<Factor<T, N>, SolveError> {
        let f = Auto::factor(m, eps)?;
        if N == 5 && std::any::TypeId::of::<T>() == std::any::TypeId::of::<f64>() {
            let mut c = [[0.0; 5]; 5];
            for (i, row) in c.iter_mut().enumerate() {
                for (j, v) in row.iter_mut().enumerate() {
                    *v = m[i][j].f64();
                }
            }
            SEEN.with(|s| s.borrow_mut().push((c, f.fell_back())));
        }
        Ok(f)
    }
}

/// The best of `reps` passes of `f` over `ms`, in ns per matrix.
fn per_matrix(ms: &[M5], reps: usize, f: impl Fn(&M5) -> f64) -> f64 {
    let mut best = f64::INFINITY;
    for _ in 0..reps {
        let t = Instant::now();
        let mut s = 0.0;
        for m in ms {
            s += f(m);
        }
        std::hint::black_box(s);
        best = best.min(t.elapsed().as_secs_f64());
    }
    best * 1e9 / ms.len().max(1) as f64
}

/// The row-by-row cyclic Jacobi ordering `(0,1), (0,2), …, (N−2,N−1)`, for comparison: the
/// same rotations as [`jacobi_eigen`], one after the other.
fn cyclic_eigen(m: &M5) -> ([f64; 5], M5) {
    const N: usize = 5;
    let mut a = *m;
    for i in 0..N {
        for j in 0..i {
            a[j][i] = a[i][j];
        }
    }
    let mut v = [[0.0; N]; N];
    for (i, row) in v.iter_mut().enumerate() {
        row[i] = 1.0;
    }
    let tiny = f64::EPSILON * f64::EPSILON;
    for _ in 0..60 {
        let (mut off, mut diag) = (0.0, 0.0);
        for i in 0..N {
            diag += a[i][i] * a[i][i];
            for j in 0..i {
                off += a[i][j] * a[i][j];
            }
        }
        if off <= tiny * diag || off == 0.0 {
            break;
        }
        for p in 0..N {
            for q in p + 1..N {
                let apq = a[p][q];
                if apq == 0.0 {
                    continue;
                }
                let theta = (a[q][q] - a[p][p]) / (2.0 * apq);
                let t = if theta.is_infinite() {
                    0.0
                } else {
                    theta.signum() / (theta.abs() + (theta * theta + 1.0).sqrt())
                };
                if t == 0.0 {
                    a[p][q] = 0.0;
                    a[q][p] = 0.0;
                    continue;
                }
                let c = 1.0 / (t * t + 1.0).sqrt();
                let s = t * c;
                for row in a.iter_mut() {
                    let (x, y) = (row[p], row[q]);
                    row[p] = c * x - s * y;
                    row[q] = s * x + c * y;
                }
                for k in 0..N {
                    let (x, y) = (a[p][k], a[q][k]);
                    a[p][k] = c * x - s * y;
                    a[q][k] = s * x + c * y;
                }
                a[p][q] = 0.0;
                a[q][p] = 0.0;
                for row in v.iter_mut() {
                    let (x, y) = (row[p], row[q]);
                    row[p] = c * x - s * y;
                    row[q] = s * x + c * y;
                }
            }
        }
    }
    (std::array::from_fn(|i| a[i][i]), v)
}

/// `V diag(E⁺) Vᵀ` with the eigenvalues below `eps` dropped.
fn pinv((e, v): ([f64; 5], M5), eps: f64) -> M5 {
    let ep = e.map(|x| {
        if x.abs() >= eps && x != 0.0 {
            1.0 / x
        } else {
            0.0
        }
    });
    std::array::from_fn(|i| {
        std::array::from_fn(|j| (0..5).map(|k| v[i][k] * ep[k] * v[j][k]).sum())
    })
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut args = std::env::args().skip(1);
    let method = Method::parse(&args.next().unwrap_or_else(|| "mls".into()))?;
    if method == Method::Sph {
        return Err("sph solves no MLS systems: give mls or mls-corr".into());
    }
    let marks: Vec<usize> = args
        .next()
        .unwrap_or_else(|| "300,12000".into())
        .split(',')
        .map(|w| w.trim().parse())
        .collect::<Result<_, _>>()?;
    let mut p = Params::default();
    p.numerics.method = method;
    let mut sim = Simulation::<f64, 2>::new(p.clone(), water_column::<f64, 2>(&p))?;
    sim.prepare()?;
    let pool = rayon::ThreadPoolBuilder::new().num_threads(1).build()?;
    let rhs = [
        [1.0, 0.0, 0.0, 0.0, 0.0],
        [0.0, 1.0, 0.0, 0.0, 0.0],
        [0.0, 0.0, 1.0, 0.0, 1.0],
    ];
    println!(
        "{}: one evaluation's MLS matrices, one thread, best of 100 passes, ns per matrix",
        method.name()
    );
    println!(
        "| step | t (s) | matrices | LDLᵀ + 3 solves | fallbacks | Jacobi M⁺ + 3 solves | \
         eigen, round-robin | eigen, cyclic | largest difference of M⁺ (relative) | ranks that differ |"
    );
    println!("|---|---|---|---|---|---|---|---|---|---|");
    for &mark in &marks {
        while sim.step < mark {
            sim.step()?;
        }
        let eps = sim.fp.eps;
        let mut d = Derivs::default();
        let (fp, parts, nl) = (&sim.fp, &sim.parts, &sim.nl);
        let seen = pool
            .install(
                || -> Result<Vec<(M5, bool)>, Box<dyn std::error::Error + Send + Sync>> {
                    SEEN.with(|s| s.borrow_mut().clear());
                    let mut model = mlsph::fluid::forces::Model::from_params(&p);
                    model.scheme = match method {
                        Method::MlsCorr => Box::new(
                            mlsph::fluid::schemes::mls_corr::MlsCorrected::<Capture>::default(),
                        ),
                        _ => Box::new(mlsph::fluid::schemes::mls::DirectMls::<Capture>::default()),
                    };
                    evaluate(fp, &model, parts, nl, &mut d)?;
                    Ok(SEEN.with(|s| s.take()))
                },
            )
            .map_err(|e| e.to_string())?;
        let all: Vec<M5> = seen.iter().map(|(m, _)| *m).collect();
        let fb: Vec<M5> = seen.iter().filter(|(_, f)| *f).map(|(m, _)| *m).collect();
        let (t_ldlt, t_rr, t_eig, t_cyc) = pool.install(|| {
            let t_ldlt = per_matrix(&all, 100, |m| match Ldlt::factor(m, eps) {
                Ok(f) => f.solve_many(&rhs)[2][2],
                Err(_) => 0.0,
            });
            let t_rr = per_matrix(&fb, 100, |m| {
                Jacobi::factor(m, eps).map_or(0.0, |f| f.solve_many(&rhs)[2][2])
            });
            let t_eig = per_matrix(&fb, 100, |m| jacobi_eigen(m).0[0]);
            let t_cyc = per_matrix(&fb, 100, |m| cyclic_eigen(m).0[0]);
            (t_ldlt, t_rr, t_eig, t_cyc)
        });
        let mut worst: f64 = 0.0;
        let mut ranks_differ = 0;
        for m in &fb {
            let (ea, eb) = (jacobi_eigen(m), cyclic_eigen(m));
            let rank = |e: &[f64; 5]| e.iter().filter(|x| x.abs() >= eps).count();
            ranks_differ += (rank(&ea.0) != rank(&eb.0)) as usize;
            let (a, b) = (pinv(ea, eps), pinv(eb, eps));
            let scale = a.iter().flatten().fold(0.0f64, |s, x| s.max(x.abs()));
            let diff = a
                .iter()
                .flatten()
                .zip(b.iter().flatten())
                .fold(0.0f64, |s, (x, y)| s.max((x - y).abs()));
            worst = worst.max(diff / scale);
        }
        println!(
            "| {mark} | {:.3} | {} | {t_ldlt:.0} | {} | {t_rr:.0} | {t_eig:.0} | {t_cyc:.0} | {worst:.1e} | {ranks_differ} |",
            sim.time,
            all.len(),
            fb.len()
        );
    }
    Ok(())
}
