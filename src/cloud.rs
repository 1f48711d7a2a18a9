//! Scattered point clouds and analytic fields with exact derivatives, for tests and the
//! convergence study. Every random cloud is seeded (ChaCha8), so the same call gives the same
//! cloud on every machine.

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// A point cloud in the unit box `[0, 1]^D` with per-point volumes.
#[derive(Clone, Debug)]
pub struct Cloud<const D: usize> {
    /// Point positions.
    pub points: Vec<[f64; D]>,
    /// Volumes `V_j` (the box volume divided by the number of points).
    pub volumes: Vec<f64>,
    /// Mean spacing `Δp = n^{-1/D}`.
    pub dp: f64,
}

/// The kinds of cloud of the convergence study.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum CloudKind {
    /// A lattice of `n^D` cells with each point moved by up to ±25 % of the spacing per axis.
    Jittered,
    /// Independent uniform points.
    Random,
}

impl CloudKind {
    /// Name used in reports.
    pub fn name(self) -> &'static str {
        match self {
            CloudKind::Jittered => "jittered",
            CloudKind::Random => "random",
        }
    }
    /// Builds a cloud of `n` points per side (`n^D` in all).
    pub fn build<const D: usize>(self, n: usize, seed: u64) -> Cloud<D> {
        match self {
            CloudKind::Jittered => jittered_lattice(n, 0.25, seed),
            CloudKind::Random => uniform_random(n.pow(D as u32), seed),
        }
    }
}

/// A lattice of `n^D` points at the cell centres `(k + ½) Δp`, `Δp = 1/n`, each coordinate moved
/// by a uniform offset in `±jitter · Δp`.
pub fn jittered_lattice<const D: usize>(n: usize, jitter: f64, seed: u64) -> Cloud<D> {
    assert!(n > 0, "a lattice needs at least one point per side");
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let dp = 1.0 / n as f64;
    let total = n.pow(D as u32);
    let points = (0..total)
        .map(|k| {
            let mut idx = k;
            std::array::from_fn(|_| {
                let c = idx % n;
                idx /= n;
                let j: f64 = if jitter > 0.0 {
                    rng.random_range(-jitter..=jitter)
                } else {
                    0.0
                };
                (c as f64 + 0.5 + j) * dp
            })
        })
        .collect();
    Cloud {
        points,
        volumes: vec![dp.powi(D as i32); total],
        dp,
    }
}

/// `n` independent uniform points in `[0, 1]^D`.
pub fn uniform_random<const D: usize>(n: usize, seed: u64) -> Cloud<D> {
    assert!(n > 0, "a cloud needs at least one point");
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let points = (0..n)
        .map(|_| std::array::from_fn(|_| rng.random::<f64>()))
        .collect();
    Cloud {
        points,
        volumes: vec![1.0 / n as f64; n],
        dp: (1.0 / n as f64).powf(1.0 / D as f64),
    }
}

/// Distance from `x` to the boundary of the unit box.
pub fn edge_distance<const D: usize>(x: &[f64; D]) -> f64 {
    x.iter()
        .map(|&c| c.min(1.0 - c))
        .fold(f64::INFINITY, f64::min)
}

/// Analytic fields with exact first and second derivatives, in `D = 1, 2, 3`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Field {
    /// `sin(πx) cos(πy) cos(πz)` (the factors for absent coordinates dropped).
    Trig,
    /// A fixed quadratic `c + g·x + ½ xᵀ H x`.
    Poly2,
    /// The quadratic plus fixed cubic terms.
    Poly3,
    /// A Gaussian bump `exp(−|x − c|² / s²)`, `c = 0.45`, `s = 0.3`.
    Gauss,
}

const P2_C: f64 = 0.5;
const P2_G: [f64; 3] = [0.8, -0.6, 0.3];
const P2_H: [[f64; 3]; 3] = [[1.4, -0.4, 0.5], [-0.4, 1.8, 0.2], [0.5, 0.2, -0.7]];

impl Field {
    /// All fields of the study.
    pub const ALL: [Field; 4] = [Field::Trig, Field::Poly2, Field::Poly3, Field::Gauss];

    /// Name used in reports.
    pub fn name(self) -> &'static str {
        match self {
            Field::Trig => "trig",
            Field::Poly2 => "poly2",
            Field::Poly3 => "poly3",
            Field::Gauss => "gauss",
        }
    }

    /// Value, gradient and Hessian at `x`.
    pub fn eval<const D: usize>(self, x: &[f64; D]) -> (f64, [f64; D], [[f64; D]; D]) {
        // Pad to 3D with zeros; every field is written so that this gives its lower-D form.
        let mut p = [0.0; 3];
        p[..D].copy_from_slice(x);
        let (v, g3, h3) = match self {
            Field::Trig => trig(&p, D),
            Field::Poly2 => poly2(&p),
            Field::Poly3 => {
                let (v, g, h) = poly2(&p);
                let (cv, cg, ch) = cubic(&p);
                (
                    v + cv,
                    std::array::from_fn(|a| g[a] + cg[a]),
                    std::array::from_fn(|a| std::array::from_fn(|b| h[a][b] + ch[a][b])),
                )
            }
            Field::Gauss => gauss(&p, D),
        };
        (
            v,
            std::array::from_fn(|a| g3[a]),
            std::array::from_fn(|a| std::array::from_fn(|b| h3[a][b])),
        )
    }

    /// The value at `x`.
    pub fn value<const D: usize>(self, x: &[f64; D]) -> f64 {
        self.eval(x).0
    }

    /// The Laplacian at `x`.
    pub fn laplacian<const D: usize>(self, x: &[f64; D]) -> f64 {
        let (_, _, h) = self.eval(x);
        (0..D).map(|a| h[a][a]).sum()
    }
}

type Eval3 = (f64, [f64; 3], [[f64; 3]; 3]);

fn trig(p: &[f64; 3], d: usize) -> Eval3 {
    let pi = std::f64::consts::PI;
    // Factors: sin(πx), cos(πy), cos(πz); absent coordinates contribute 1 (cos 0 = 1, and their
    // derivatives are not reported).
    let mut f = [0.0; 3];
    let mut f1 = [0.0; 3];
    let mut f2 = [0.0; 3];
    for a in 0..3 {
        let t = pi * p[a];
        if a >= d {
            f[a] = 1.0;
        } else if a == 0 {
            f[a] = t.sin();
            f1[a] = pi * t.cos();
            f2[a] = -pi * pi * t.sin();
        } else {
            f[a] = t.cos();
            f1[a] = -pi * t.sin();
            f2[a] = -pi * pi * t.cos();
        }
    }
    let v = f[0] * f[1] * f[2];
    let others = |a: usize, b: usize| {
        (0..3)
            .filter(|&c| c != a && c != b)
            .map(|c| f[c])
            .product::<f64>()
    };
    let g = std::array::from_fn(|a| f1[a] * others(a, a));
    let h = std::array::from_fn(|a| {
        std::array::from_fn(|b| {
            if a == b {
                f2[a] * others(a, a)
            } else {
                f1[a] * f1[b] * others(a, b)
            }
        })
    });
    (v, g, h)
}

fn poly2(p: &[f64; 3]) -> Eval3 {
    let mut v = P2_C;
    let mut g = P2_G;
    for a in 0..3 {
        v += P2_G[a] * p[a];
        for b in 0..3 {
            v += 0.5 * P2_H[a][b] * p[a] * p[b];
            g[a] += P2_H[a][b] * p[b];
        }
    }
    (v, g, P2_H)
}

/// `0.5 x³ − 0.6 x y² + 0.4 y³ + 0.3 x y z + 0.2 z³`.
fn cubic(p: &[f64; 3]) -> Eval3 {
    let [x, y, z] = *p;
    let v = 0.5 * x * x * x - 0.6 * x * y * y + 0.4 * y * y * y + 0.3 * x * y * z + 0.2 * z * z * z;
    let g = [
        1.5 * x * x - 0.6 * y * y + 0.3 * y * z,
        -1.2 * x * y + 1.2 * y * y + 0.3 * x * z,
        0.3 * x * y + 0.6 * z * z,
    ];
    let h = [
        [3.0 * x, -1.2 * y + 0.3 * z, 0.3 * y],
        [-1.2 * y + 0.3 * z, -1.2 * x + 2.4 * y, 0.3 * x],
        [0.3 * y, 0.3 * x, 1.2 * z],
    ];
    (v, g, h)
}

fn gauss(p: &[f64; 3], d: usize) -> Eval3 {
    let (c, s2) = (0.45, 0.09);
    let mut r2 = 0.0;
    let mut dx = [0.0; 3];
    for a in 0..d {
        dx[a] = p[a] - c;
        r2 += dx[a] * dx[a];
    }
    let v = (-r2 / s2).exp();
    let g = std::array::from_fn(|a| -2.0 * dx[a] / s2 * v);
    let h = std::array::from_fn(|a| {
        std::array::from_fn(|b| {
            let delta = if a == b && a < d { 1.0 } else { 0.0 };
            (4.0 * dx[a] * dx[b] / (s2 * s2) - 2.0 * delta / s2) * v
        })
    });
    (v, g, h)
}
