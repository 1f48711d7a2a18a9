//! The spectra of the order-2 MLS matrices `M_i`: what the solvers' threshold `ε` is compared
//! with.

use super::{Level, Region};
use crate::basis::{Basis, Quadratic};
use crate::kernel::Kernel;
use crate::solve::jacobi_eigen;
use rayon::prelude::*;

/// Eigenvalue statistics of the order-2 MLS matrices `M_i` (offsets scaled by `h_mls`, as the
/// solvers see them) over a region, in `f64`.
#[derive(Clone, Debug, PartialEq)]
pub struct SpectrumRow {
    /// `h_mls/h`.
    pub h_mls_over_h: f64,
    /// The region.
    pub region: Region,
    /// Smallest `λ_min` over the region.
    pub lambda_min_min: f64,
    /// 5th percentile of `λ_min`.
    pub lambda_min_p5: f64,
    /// Median `λ_min`.
    pub lambda_min_median: f64,
    /// Median `λ_max`.
    pub lambda_max_median: f64,
}

/// The eigenvalue statistics of the order-2 matrices of a level with the MLS support
/// `ratio · h` and kernel `K`, for all points and for each region.
pub(super) fn spectrum<K: Kernel, const D: usize, const N2: usize>(
    lvl: &Level<'_, D>,
    ratio: f64,
) -> Vec<SpectrumRow>
where
    Quadratic: Basis<D, N2>,
{
    let h = lvl.h * ratio;
    let pts = &lvl.cloud.points;
    let vol = &lvl.cloud.volumes;
    let norm = K::sigma(D) / h.powi(D as i32);
    let eig: Vec<(f64, f64)> = (0..lvl.n())
        .into_par_iter()
        .map(|i| {
            let mut m = [[0.0f64; N2]; N2];
            for &j in lvl.nl.neighbors(i) {
                let j = j as usize;
                let y: [f64; D] = std::array::from_fn(|a| (pts[j][a] - pts[i][a]) / h);
                let q = y.iter().map(|v| v * v).sum::<f64>().sqrt();
                if !(q < K::SUPPORT) {
                    continue;
                }
                let w = vol[j] * norm * K::w(q);
                let p = <Quadratic as Basis<D, N2>>::eval(&y);
                for a in 0..N2 {
                    for b in 0..=a {
                        m[a][b] += w * p[a] * p[b];
                    }
                }
            }
            let (e, _) = jacobi_eigen(&m);
            let lo = e.iter().copied().fold(f64::INFINITY, f64::min);
            let hi = e.iter().copied().fold(f64::NEG_INFINITY, f64::max);
            (lo, hi)
        })
        .collect();
    [Region::All, Region::Interior, Region::Boundary]
        .into_iter()
        .filter_map(|region| {
            let mut lo: Vec<f64> = Vec::new();
            let mut hi: Vec<f64> = Vec::new();
            for (k, e) in eig.iter().enumerate() {
                if region.contains(lvl.region[k]) {
                    lo.push(e.0);
                    hi.push(e.1);
                }
            }
            if lo.is_empty() {
                return None;
            }
            lo.sort_by(f64::total_cmp);
            hi.sort_by(f64::total_cmp);
            let q = |v: &[f64], f: f64| v[((v.len() - 1) as f64 * f).round() as usize];
            Some(SpectrumRow {
                h_mls_over_h: ratio,
                region,
                lambda_min_min: lo[0],
                lambda_min_p5: q(&lo, 0.05),
                lambda_min_median: q(&lo, 0.5),
                lambda_max_median: q(&hi, 0.5),
            })
        })
        .collect()
}
