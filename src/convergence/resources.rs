//! The memory a study needs, estimated before anything is allocated ([`estimate_memory`]),
//! and the guard that refuses a study the machine cannot hold ([`check_memory`]).
//!
//! The estimate is the largest of the study's phases, each `points × bytes per point + pairs
//! × bytes per pair`, where a pair is a (centre, neighbour) entry of the neighbour list and of
//! every array aligned with it, at the phase's peak:
//!
//! | phase | held at its peak |
//! |---|---|
//! | error table | the clouds of *every* level (built up front, `8 (D + 1)` bytes a point), and at its largest level the neighbour list (4 bytes a pair) with the order-2 stencil rows (`d_M` scalars a pair), twice while a build is timed more than once (`timing_repeats > 1`: the previous result lives until the next is done) |
//! | sweeps | their one cloud, each build timed once |
//! | Poisson | the stencil (`4 + 8 d_M` bytes a pair), the Laplacian as CSR and the system matrix (16 bytes a pair each, and the rows in between), and the sparse LU, [`LU_FILL`] times the system's entries (measured; at most the dense `m²`) |
//!
//! plus per-point arrays (offsets, regions, exact fields, per-point errors of every operator)
//! and [`BASE_BYTES`] for the program. The total is raised by [`MARGIN`].
//!
//! Pairs: for a generated level of `n` points per side (`Δp = 1/n`), `n^D ×
//! min(n^D, ν)` with [`expected_neighbors`] `ν`; for a user cloud, the pairs counted with a
//! kd-tree at the largest radius of the study ([`count_pairs`]), so that a clustered cloud is
//! not underestimated.

use super::{Config, PoissonStudy, Precision, UserCloud, quadratic_len};
use crate::neighbors::count_pairs;
use crate::resources::{available_memory_bytes, format_bytes};

/// Memory of the program itself (code, thread stacks, allocator slack), bytes.
pub const BASE_BYTES: f64 = 64.0 * 1024.0 * 1024.0;

/// The factor by which the sum of the arrays is raised (allocator rounding, small arrays not
/// counted). With [`NEIGHBOR_SLACK`] the estimate comes out 1.2 to 1.75 times the maximum
/// resident memory measured for the standard and quick studies (2D and 3D, `--poisson-only`
/// included).
pub const MARGIN: f64 = 1.1;

/// Entries (16 bytes each) of faer's sparse LU of the Poisson system per estimated pair of its
/// finest level, by dimension. Measured (maximum resident memory of `--poisson-only`, less the
/// stencil and matrices) with the default `h_mls = 1.6 Δp`: 31 in 2D (n = 320), 30 in 3D
/// (n = 32); 1D is banded. At most the dense `m²` is counted.
pub const LU_FILL: [f64; 3] = [4.0, 32.0, 32.0];

/// What [`estimate_memory`] found.
#[derive(Clone, Debug, PartialEq)]
pub struct MemoryEstimate {
    /// Bytes at the study's peak.
    pub bytes: f64,
    /// The phase that sets the peak, for messages (e.g. `the level n = 640 (409600 points,
    /// about 38 neighbours each)`).
    pub peak: String,
    /// What would make that phase smaller, for messages.
    pub advice: String,
}

/// Slack on the expected neighbour count of [`expected_neighbors`]: a ball of radius
/// `R ≥ 2.5 Δp` holds up to 14 % (2D) or 22 % (3D) more lattice points than its volume says.
pub const NEIGHBOR_SLACK: f64 = 1.25;

/// The expected number of neighbours (the centre included) of a point of a cloud with spacing
/// `Δp` within a radius `R = radius_over_dp · Δp` in `dim` dimensions, slightly generous:
/// `1 + 1.25 ω_D (R/Δp)^D`, `ω_D` the volume of the unit ball (2, π, 4π/3), the mean count of
/// an interior point of a uniform random cloud with [`NEIGHBOR_SLACK`], at least the count of
/// a lattice for `R ≥ 2.5 Δp` (checked from 2.5 to 8; the default `R` is `3.2 Δp`). Points near the edge have fewer.
pub fn expected_neighbors(dim: usize, radius_over_dp: f64) -> f64 {
    let omega = match dim {
        1 => 2.0,
        2 => std::f64::consts::PI,
        _ => 4.0 * std::f64::consts::PI / 3.0,
    };
    1.0 + NEIGHBOR_SLACK * omega * radius_over_dp.powi(dim as i32)
}

/// Bytes a (centre, neighbour) pair costs at the peak of a level of the error table or a
/// sweep: the neighbour list's 4-byte index, and the largest of the arrays aligned with it that
/// live together: SPH kernel gradients (`D` scalars), order-1 rows with their corrected kernel
/// gradients (`2D`), order-2 rows (`d_M`); `copies = 2` when a build is timed more than once.
/// `scalar` is 8 (`f64`) or 4 (`f32`).
pub fn bytes_per_pair(dim: usize, scalar: usize, copies: usize) -> usize {
    let n2 = quadratic_len(dim);
    4 + scalar * (copies * dim).max(2 * dim).max(copies * n2)
}

/// `n^D` as a float (no overflow).
fn points_of(n: usize, dim: usize) -> f64 {
    (n as f64).powi(dim as i32)
}

/// One phase's memory, what it is and what would make it smaller.
struct Phase {
    bytes: f64,
    what: String,
    advice: &'static str,
}

/// The bytes of one level of `points` points with `pairs` pairs in the error table or a sweep.
fn level_bytes(cfg: &Config, points: f64, pairs: f64, copies: usize, operators: usize) -> f64 {
    let d = cfg.dim as f64;
    let scalar = if cfg.precisions.contains(&Precision::F64) {
        8
    } else {
        4
    };
    let fields = cfg.fields.len() as f64;
    let evals = fields * operators as f64 * cfg.solvers.len().max(1) as f64;
    // Offsets, region, exact values and derivatives, the cast points, volumes and fields, and
    // the per-point error and success of every evaluation.
    let per_point =
        8.0 + 1.0 + fields * (d + 2.0) * 8.0 + (d + 2.0 + fields) * scalar as f64 + evals * 9.0;
    points * per_point + pairs * bytes_per_pair(cfg.dim, scalar, copies) as f64
}

/// `points × min(points, ν)` pairs of a generated level, `ν` the expected neighbours.
fn generated_pairs(dim: usize, points: f64, radius_over_dp: f64) -> f64 {
    points * points.min(expected_neighbors(dim, radius_over_dp))
}

/// The largest MLS support ratio `h_mls/h` of a phase, at least 1 (the SPH support).
fn max_ratio(ratios: impl IntoIterator<Item = f64>) -> f64 {
    ratios.into_iter().fold(1.0, f64::max)
}

/// The largest neighbour radius over `h` of any phase that runs on the user cloud.
fn user_radius_ratio(cfg: &Config) -> f64 {
    let mut r = cfg.h_mls_over_h;
    if let Some(e) = &cfg.eps_sweep {
        r = r.max(max_ratio(e.supports.iter().copied()));
    }
    if let Some(s) = &cfg.support_sweep {
        r = r.max(max_ratio(s.ratios.iter().copied()));
    }
    max_ratio([r]) * cfg.kernel.support()
}

/// The Poisson sub-study's largest level.
fn poisson_phase(cfg: &Config, ps: &PoissonStudy) -> Option<Phase> {
    let dim = cfg.dim;
    let n2 = quadratic_len(dim) as f64;
    ps.levels
        .iter()
        .map(|&n| {
            // The jittered n^D unknowns and the nodes on the faces of the (n + 1)^D lattice.
            let unknowns = points_of(n, dim);
            let points = unknowns + points_of(n + 1, dim) - points_of(n.saturating_sub(1), dim);
            let nu =
                expected_neighbors(dim, cfg.kernel.support() * cfg.h_over_dp * cfg.h_mls_over_h);
            let pairs = points * points.min(nu);
            let lu = (LU_FILL[dim - 1] * pairs).min(unknowns * unknowns);
            let bytes = points * 64.0 + pairs * (4.0 + 8.0 * n2 + 16.0 * 3.0) + lu * 16.0;
            Phase {
                bytes,
                what: format!(
                    "the Poisson level n = {n} ({points:.0} points, about {:.0} neighbours each)",
                    points.min(nu)
                ),
                advice: "or use --quick (coarser Poisson levels)",
            }
        })
        .max_by(|a, b| a.bytes.total_cmp(&b.bytes))
}

/// The memory the study of `cfg` needs at its peak (see [the module docs](crate::convergence#memory)); nothing the
/// size of a level is allocated. For a user cloud its pairs are counted with a kd-tree, and
/// the count stops once the estimate passes `budget` bytes (`f64::INFINITY`: the whole count),
/// the estimate then being some value above `budget`.
///
/// # Errors
/// The user cloud's problems ([`UserCloud::geometry`]) and an invalid configuration.
pub fn estimate_memory(cfg: &Config, budget: f64) -> Result<MemoryEstimate, String> {
    cfg.validate()?;
    let dim = cfg.dim;
    let copies = if cfg.timing_repeats > 1 { 2 } else { 1 };
    let ops = cfg.operators.len();
    let mut phases: Vec<Phase> = Vec::new();
    if let Some(u) = &cfg.user_cloud {
        phases.push(user_phase(cfg, u, copies, ops, budget)?);
    } else {
        // The error table: every cloud held, the largest level's working set on top.
        let held: f64 = cfg.levels.iter().map(|&n| points_of(n, dim)).sum::<f64>()
            * cfg.clouds.len() as f64
            * 8.0
            * (dim as f64 + 1.0);
        let radius = cfg.kernel.support() * cfg.h_over_dp * max_ratio([cfg.h_mls_over_h]);
        if let Some(&n) = cfg.levels.iter().max() {
            let points = points_of(n, dim);
            let pairs = generated_pairs(dim, points, radius);
            phases.push(Phase {
                bytes: held + level_bytes(cfg, points, pairs, copies, ops),
                what: format!(
                    "the level n = {n} ({points:.0} points, about {:.0} neighbours each)",
                    pairs / points
                ),
                advice: "or the finest level (--levels)",
            });
        }
        // The ε sweep builds each stencil once; the support sweep times them as the levels
        // are (`copies`).
        let sweeps = [
            cfg.eps_sweep
                .as_ref()
                .map(|e| (e.n, max_ratio(e.supports.iter().copied()), 2, 1, "ε")),
            cfg.support_sweep.as_ref().map(|s| {
                (
                    s.n,
                    max_ratio(s.ratios.iter().copied()),
                    4,
                    copies,
                    "support",
                )
            }),
        ];
        for (n, ratio, ops, copies, name) in sweeps.into_iter().flatten() {
            let points = points_of(n, dim);
            let r = cfg.kernel.support() * cfg.h_over_dp * ratio;
            let pairs = generated_pairs(dim, points, r);
            phases.push(Phase {
                bytes: points * 8.0 * (dim as f64 + 1.0)
                    + level_bytes(cfg, points, pairs, copies, ops),
                what: format!(
                    "the {name} sweep's cloud n = {n} ({points:.0} points, about {:.0} \
                     neighbours each)",
                    pairs / points
                ),
                advice: "",
            });
        }
    }
    if let Some(ps) = &cfg.poisson {
        phases.extend(poisson_phase(cfg, ps));
    }
    let peak = phases
        .into_iter()
        .max_by(|a, b| a.bytes.total_cmp(&b.bytes))
        .unwrap_or(Phase {
            bytes: 0.0,
            what: "nothing".into(),
            advice: "",
        });
    Ok(MemoryEstimate {
        bytes: BASE_BYTES + MARGIN * peak.bytes,
        peak: peak.what,
        advice: peak.advice.into(),
    })
}

/// The user cloud's phase: its one level (the error table and the sweeps hold the same
/// points), its pairs counted at the largest radius of the study.
fn user_phase(
    cfg: &Config,
    u: &UserCloud,
    copies: usize,
    ops: usize,
    budget: f64,
) -> Result<Phase, String> {
    let g = u
        .geometry(cfg.dim)
        .map_err(|e| format!("the cloud '{}': {e}", u.name))?;
    let points = g.points.len() as f64;
    let radius = user_radius_ratio(cfg) * cfg.h_over_dp * g.spacing;
    let per_pair = bytes_per_pair(cfg.dim, 8, copies) as f64 * MARGIN;
    let limit = ((budget - BASE_BYTES) / per_pair).clamp(0.0, u64::MAX as f64) as u64;
    let pairs = if radius.is_finite() && radius > 0.0 {
        let pairs = match cfg.dim {
            1 => count(&g.points, radius, limit, |p| [p[0]]),
            2 => count(&g.points, radius, limit, |p| [p[0], p[1]]),
            _ => count(&g.points, radius, limit, |p| [p[0], p[1], p[2]]),
        };
        pairs.map_err(|e| format!("the cloud '{}': {e}", u.name))?
    } else {
        points * points
    };
    Ok(Phase {
        bytes: points * 8.0 * (cfg.dim as f64 + 1.0) + level_bytes(cfg, points, pairs, copies, ops),
        what: format!(
            "the cloud '{}' ({points:.0} points, {}{:.0} neighbours each on average)",
            u.name,
            if (pairs as u64) > limit { "over " } else { "" },
            pairs / points
        ),
        advice: "or give a smaller cloud",
    })
}

/// [`count_pairs`] of points given as vectors.
fn count<const D: usize>(
    points: &[Vec<f64>],
    radius: f64,
    limit: u64,
    f: impl Fn(&[f64]) -> [f64; D],
) -> Result<f64, String> {
    let p: Vec<[f64; D]> = points.iter().map(|p| f(p)).collect();
    count_pairs(&p, radius, limit)
        .map(|c| c as f64)
        .map_err(|e| e.to_string())
}

/// Refuses a study that would not fit: `Err` with the estimate, what sets it and the
/// `available` bytes when [`estimate_memory`] exceeds them; `Ok(None)` when `available` is
/// unknown (the check is skipped), `Ok(Some(estimate))` when it fits. With `available = None`
/// nothing is counted.
///
/// # Errors
/// The message above, or [`estimate_memory`]'s.
pub fn check_memory(
    cfg: &Config,
    available: Option<u64>,
) -> Result<Option<MemoryEstimate>, String> {
    let Some(avail) = available else {
        return Ok(None);
    };
    let e = estimate_memory(cfg, avail as f64)?;
    if e.bytes > avail as f64 {
        return Err(format!(
            "the study would need about {} of memory at its peak, {}, but {} is available \
             (MemAvailable); lower h/Δp (--h-over-dp, now {}) or h_mls/h (--h-mls-over-h, now \
             {}){}",
            format_bytes(e.bytes),
            e.peak,
            format_bytes(avail as f64),
            cfg.h_over_dp,
            cfg.h_mls_over_h,
            if e.advice.is_empty() {
                String::new()
            } else {
                format!(", {}", e.advice)
            }
        ));
    }
    Ok(Some(e))
}

/// [`check_memory`] against this machine's [`available_memory_bytes`].
///
/// # Errors
/// As [`check_memory`].
pub fn check_memory_here(cfg: &Config) -> Result<Option<MemoryEstimate>, String> {
    check_memory(cfg, available_memory_bytes())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::cloud::CloudKind;

    #[test]
    fn expected_neighbors_bound_a_lattice() {
        // Count the lattice points strictly within R of a lattice point (Δp = 1): the estimate
        // is at least the count and at most 1.6 times it (slightly generous, not wildly).
        let cases: [(usize, f64); 9] = [
            (1, 2.5),
            (1, 3.2),
            (2, 2.5),
            (2, 3.2),
            (2, 4.8),
            (3, 2.5),
            (3, 3.2),
            (3, 4.8),
            (3, 6.4),
        ];
        for (dim, r) in cases {
            let k = r.ceil() as i64;
            let range = || -k..=k;
            let mut count = 0usize;
            for a in range() {
                for b in if dim >= 2 { range() } else { 0..=0 } {
                    for c in if dim >= 3 { range() } else { 0..=0 } {
                        if ((a * a + b * b + c * c) as f64) < r * r {
                            count += 1;
                        }
                    }
                }
            }
            let e = expected_neighbors(dim, r);
            assert!(
                e >= count as f64 && e <= 1.6 * count as f64,
                "{dim}D R={r}: {e} vs {count}"
            );
        }
    }

    #[test]
    fn bytes_per_pair_follow_the_stored_rows() {
        // 2D, f64, timed thrice: 4 + 2 × 5 × 8; timed once: 4 + 8 × max(2, 4, 5) = 4 + 40.
        assert_eq!(bytes_per_pair(2, 8, 2), 84);
        assert_eq!(bytes_per_pair(2, 8, 1), 44);
        assert_eq!(bytes_per_pair(3, 8, 2), 148);
        assert_eq!(bytes_per_pair(1, 4, 1), 4 + 4 * 2);
    }

    #[test]
    fn estimate_grows_with_the_support_and_refuses_what_does_not_fit() {
        let cfg = Config::standard(2);
        let e = estimate_memory(&cfg, f64::INFINITY).unwrap();
        // The standard 2D study: ~2 × 10⁵ points per level at n = 640 × 84 B × ~48
        // neighbours: a few GiB at most, well over 100 MiB.
        assert!(e.bytes > 1e8 && e.bytes < 8e9, "{} {}", e.bytes, e.peak);
        assert!(e.peak.contains("n = 640"), "{}", e.peak);
        let mut wide = cfg.clone();
        wide.h_over_dp = 1000.0;
        let w = estimate_memory(&wide, f64::INFINITY).unwrap();
        // Every point a neighbour of every other: 640⁴ pairs.
        assert!(w.bytes > 640f64.powi(4) * 84.0, "{}", w.bytes);
        let err = check_memory(&wide, Some(16 << 30)).unwrap_err();
        assert!(err.contains("TiB") && err.contains("16.0 GiB"), "{err}");
        assert!(check_memory(&cfg, Some(1 << 40)).unwrap().is_some());
        assert!(check_memory(&wide, None).unwrap().is_none());
    }

    #[test]
    fn a_huge_level_is_estimated_without_overflow() {
        let mut cfg = Config::quick(3);
        cfg.levels = vec![1625];
        let e = estimate_memory(&cfg, f64::INFINITY).unwrap();
        assert!(e.bytes.is_finite() && e.bytes > 1625f64.powi(3) * 100.0);
    }

    #[test]
    fn pairs_are_counted_as_the_list_stores_them() {
        // The count equals the kd-tree list's length (random points: no pair at the radius).
        let c = CloudKind::Random.build::<3>(12, 8);
        let nl = crate::neighbors::kd_tree_list(&c.points, 0.2).unwrap();
        assert_eq!(
            count_pairs(&c.points, 0.2, u64::MAX).unwrap(),
            nl.n_pairs() as u64
        );
        // With a limit it stops early, above the limit.
        let capped = count_pairs(&c.points, 0.2, 1000).unwrap();
        assert!(capped > 1000 && capped <= nl.n_pairs() as u64);
    }

    #[test]
    fn user_cloud_pairs_are_counted() {
        // A jittered 40 × 40 cloud as a user cloud: its counted estimate lies below the
        // generated level's (the formula is generous, and the user cloud's Δp, its median
        // nearest-neighbour distance, is smaller than the lattice step) but not far below.
        let c = CloudKind::Jittered.build::<2>(40, 1);
        let mut cfg = Config::quick(2);
        cfg.levels = vec![40];
        cfg.clouds = vec![CloudKind::Jittered];
        cfg.eps_sweep = None;
        cfg.support_sweep = None;
        let g = estimate_memory(&cfg, f64::INFINITY).unwrap();
        cfg.user_cloud = Some(UserCloud {
            name: "u".into(),
            points: c.points.iter().map(|p| p.to_vec()).collect(),
        });
        let u = estimate_memory(&cfg, f64::INFINITY).unwrap();
        assert!(u.peak.contains("1600 points"), "{}", u.peak);
        let (gb, ub) = (g.bytes - BASE_BYTES, u.bytes - BASE_BYTES);
        assert!(ub < gb && ub > 0.3 * gb, "{ub} vs {gb}");
        // A budget stops the count early and says so.
        let small = estimate_memory(&cfg, BASE_BYTES + 1000.0).unwrap();
        assert!(small.peak.contains("over "), "{}", small.peak);
        assert!(small.bytes > BASE_BYTES + 1000.0);
    }
}
