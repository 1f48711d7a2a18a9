//! A user cloud's geometry ([`UserCloud::geometry`]): its map into the unit box, its spacing
//! `Δp`, and the checks that refuse a cloud the study cannot measure on.
//!
//! * **Unit box.** The analytic fields ([`Field`](crate::cloud::Field)) are defined on the unit
//!   box, so the cloud is moved and scaled into it with one factor, keeping its aspect ratio:
//!   `x' = (x − lo) · s`, `lo` the lower corner of its bounding box and `s = 1 / L`, `L` the
//!   bounding box's longest side. The study runs on `x'` (its domain `[0, L_a/L]` per axis), so
//!   a cloud scaled by `1e-12` or `1e12` gives the errors of the unscaled one.
//! * **Spacing.** `Δp` is the median over the points of the distance to the nearest other
//!   point (in the unit box), and `h = h/Δp · Δp`. The median, not the mean: a few isolated
//!   points, or a minority of near-coincident ones, do not move it. For a lattice `Δp` is the
//!   lattice spacing; for the study's jittered lattices (±25 %) it is about 0.8 of it, for a
//!   uniform random cloud about 0.47 of `(V/n)^{1/D}` in 2D, so such a cloud wants a larger
//!   `h/Δp` than the generated ones (the bounding box, used before, made a collinear cloud's
//!   `h` as large as its length allowed).
//! * **Duplicates.** Two points closer than [`DUPLICATE_FRACTION`] `· Δp` are rejected
//!   ([`CloudProblem::Duplicates`]): their MLS matrices would be those of one point counted
//!   twice, and the SPH volumes would be wrong.
//! * **Flat clouds.** A cloud whose RMS spread across its thinnest principal direction (the
//!   square root of its covariance matrix's smallest eigenvalue) is below [`FLAT_FRACTION`]
//!   `· Δp` spans fewer than `D` dimensions (points on a line in 2D, on a plane or a line in
//!   3D): every order-1 and order-2 matrix is singular there, so it is rejected
//!   ([`CloudProblem::Flat`]).

use super::UserCloud;
use crate::neighbors::nearest_neighbors;
use crate::solve::jacobi_eigen;
use std::fmt;

/// Points closer than this fraction of the spacing `Δp` are duplicates.
pub const DUPLICATE_FRACTION: f64 = 1e-9;

/// A cloud whose RMS spread across its thinnest principal direction is below this fraction of
/// the spacing `Δp` is flat (it spans fewer dimensions than its coordinates).
pub const FLAT_FRACTION: f64 = 1e-2;

/// The map of a cloud into the unit box: `x' = (x − offset) · scale`, the same factor on every
/// axis.
#[derive(Clone, Debug, PartialEq)]
pub struct UnitBoxMap {
    /// The lower corner of the cloud's bounding box (`lo`).
    pub offset: Vec<f64>,
    /// Half the longest side of the bounding box, `L/2` (halves, so that a box wider than the
    /// largest `f64` still has a finite size).
    half_side: f64,
}

impl UnitBoxMap {
    /// The map of the bounding box `[lo, hi]`; `None` when the box is a point or a coordinate
    /// is not finite.
    fn of_box(lo: &[f64], hi: &[f64]) -> Option<UnitBoxMap> {
        let half_side = lo
            .iter()
            .zip(hi)
            .map(|(&a, &b)| 0.5 * b - 0.5 * a)
            .fold(0.0f64, f64::max);
        (half_side > 0.0 && half_side.is_finite() && lo.iter().all(|x| x.is_finite())).then(|| {
            UnitBoxMap {
                offset: lo.to_vec(),
                half_side,
            }
        })
    }

    /// The factor `s = 1/L`.
    pub fn scale(&self) -> f64 {
        0.5 / self.half_side
    }

    /// `x' = (x − offset) · s` of one coordinate on `axis`, computed as
    /// `(x/2 − offset/2) / (L/2)` so that it cannot overflow.
    pub fn apply_axis(&self, axis: usize, x: f64) -> f64 {
        (0.5 * x - 0.5 * self.offset[axis]) / self.half_side
    }

    /// The image of a point.
    pub fn apply<const D: usize>(&self, p: &[f64]) -> [f64; D] {
        std::array::from_fn(|a| self.apply_axis(a, p[a]))
    }
}

/// What the study derives from a user cloud ([`UserCloud::geometry`]).
#[derive(Clone, Debug, PartialEq)]
pub struct CloudGeometry {
    /// The map into the unit box.
    pub map: UnitBoxMap,
    /// The points in the unit box.
    pub points: Vec<Vec<f64>>,
    /// The upper corner of the mapped bounding box (its lower corner is the origin; its longest
    /// side is 1).
    pub upper: Vec<f64>,
    /// The spacing `Δp` in the unit box: the median nearest-neighbour distance.
    pub spacing: f64,
    /// The RMS spread across the thinnest principal direction, in the unit box.
    pub thickness: f64,
}

/// Why a user cloud cannot be measured on. Points are numbered from 0 in the order given.
#[derive(Clone, Debug, PartialEq)]
pub enum CloudProblem {
    /// Fewer than two points.
    TooFew {
        /// The number of points.
        points: usize,
    },
    /// A point with another number of coordinates than the dimension.
    WrongDimension {
        /// The point.
        point: usize,
        /// Its coordinates.
        found: usize,
        /// The dimension.
        dim: usize,
    },
    /// A coordinate that is NaN or infinite.
    NonFinite {
        /// The point.
        point: usize,
        /// The axis.
        axis: usize,
    },
    /// Points closer than [`DUPLICATE_FRACTION`] of the spacing.
    Duplicates {
        /// The pairs `(i, j, distance)`, `i < j`, ascending; distances in the unit box.
        pairs: Vec<(usize, usize, f64)>,
        /// The spacing `Δp` in the unit box.
        spacing: f64,
    },
    /// A cloud that spans fewer dimensions than its coordinates.
    Flat {
        /// The dimension.
        dim: usize,
        /// The dimensions it spans.
        spans: usize,
        /// The RMS spread across its thinnest principal direction, in the unit box.
        thickness: f64,
        /// The spacing `Δp` in the unit box.
        spacing: f64,
    },
}

impl CloudProblem {
    /// The pairs shown in a message (the others are counted).
    pub const PAIRS_SHOWN: usize = 5;

    /// The message with each point named by `name(k)` (`point 12` by default in
    /// [`Display`](fmt::Display); the binary gives the CSV line instead).
    pub fn message(&self, name: &dyn Fn(usize) -> String) -> String {
        match self {
            CloudProblem::TooFew { points } => {
                format!("the cloud has {points} point(s); give at least 2")
            }
            CloudProblem::WrongDimension { point, found, dim } => format!(
                "{} has {found} coordinate(s) but the dimension is {dim}",
                name(*point)
            ),
            CloudProblem::NonFinite { point, axis } => format!(
                "coordinate {axis} of {} is not a finite number; fix or remove it",
                name(*point)
            ),
            CloudProblem::Duplicates { pairs, spacing } => {
                let shown: Vec<String> = pairs
                    .iter()
                    .take(Self::PAIRS_SHOWN)
                    .map(|&(i, j, d)| format!("{} and {} ({d:.1e} apart)", name(i), name(j)))
                    .collect();
                let more = pairs.len().saturating_sub(Self::PAIRS_SHOWN);
                format!(
                    "duplicate points, closer than {DUPLICATE_FRACTION:e} of the spacing \
                     {spacing:.3e} (distances after scaling into the unit box): {}{}; remove one \
                     point of each pair",
                    shown.join(", "),
                    if more > 0 {
                        format!(" and {more} more pair(s)")
                    } else {
                        String::new()
                    }
                )
            }
            CloudProblem::Flat {
                dim,
                spans,
                thickness,
                spacing,
            } => format!(
                "the points lie on a {} (their RMS spread across it, {thickness:.1e}, is under \
                 {:.0} % of the nearest-neighbour spacing {spacing:.3e}); the {dim}D operators \
                 need a cloud that spans {dim} dimensions",
                if *spans <= 1 { "line" } else { "plane" },
                FLAT_FRACTION * 100.0
            ),
        }
    }
}

impl fmt::Display for CloudProblem {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.message(&|k| format!("point {k}")))
    }
}

impl std::error::Error for CloudProblem {}

impl UserCloud {
    /// The cloud's map into the unit box, its spacing and its checks in `dim` dimensions (see
    /// the [`convergence`](crate::convergence#user-clouds) module docs); costs a kd-tree over the points.
    ///
    /// # Errors
    /// A [`CloudProblem`]: too few points, a point with the wrong number of coordinates or a
    /// non-finite one, duplicate points, or a flat cloud.
    pub fn geometry(&self, dim: usize) -> Result<CloudGeometry, CloudProblem> {
        match dim {
            1 => geometry::<1>(&self.points),
            2 => geometry::<2>(&self.points),
            _ => geometry::<3>(&self.points),
        }
    }
}

/// [`UserCloud::geometry`] in `D` dimensions.
fn geometry<const D: usize>(points: &[Vec<f64>]) -> Result<CloudGeometry, CloudProblem> {
    let n = points.len();
    if n < 2 {
        return Err(CloudProblem::TooFew { points: n });
    }
    let mut lo = [f64::INFINITY; D];
    let mut hi = [f64::NEG_INFINITY; D];
    for (k, p) in points.iter().enumerate() {
        if p.len() != D {
            return Err(CloudProblem::WrongDimension {
                point: k,
                found: p.len(),
                dim: D,
            });
        }
        for a in 0..D {
            if !p[a].is_finite() {
                return Err(CloudProblem::NonFinite { point: k, axis: a });
            }
            lo[a] = lo[a].min(p[a]);
            hi[a] = hi[a].max(p[a]);
        }
    }
    let Some(map) = UnitBoxMap::of_box(&lo, &hi) else {
        // Every point is the same point.
        return Err(CloudProblem::Duplicates {
            pairs: (1..n).map(|j| (0, j, 0.0)).collect(),
            spacing: 0.0,
        });
    };
    let mapped: Vec<[f64; D]> = points.iter().map(|p| map.apply::<D>(p)).collect();
    let nearest = nearest_neighbors(&mapped).expect("finite points, fewer than u32::MAX");
    let mut dist: Vec<f64> = nearest.iter().map(|&(_, d)| d).collect();
    let mid = n / 2;
    dist.select_nth_unstable_by(mid, f64::total_cmp);
    let spacing = dist[mid];
    let mut pairs: Vec<(usize, usize, f64)> = nearest
        .iter()
        .enumerate()
        .filter(|&(_, &(_, d))| d == 0.0 || d < DUPLICATE_FRACTION * spacing)
        .map(|(i, &(j, d))| (i.min(j as usize), i.max(j as usize), d))
        .collect();
    if !pairs.is_empty() {
        pairs.sort_by_key(|a| (a.0, a.1));
        pairs.dedup_by_key(|p| (p.0, p.1));
        return Err(CloudProblem::Duplicates { pairs, spacing });
    }
    let (spans, thickness) = principal_spread(&mapped, FLAT_FRACTION * spacing);
    if spans < D {
        return Err(CloudProblem::Flat {
            dim: D,
            spans,
            thickness,
            spacing,
        });
    }
    Ok(CloudGeometry {
        map,
        points: mapped.iter().map(|p| p.to_vec()).collect(),
        upper: (0..D)
            .map(|a| mapped.iter().fold(0.0f64, |m, p| m.max(p[a])))
            .collect(),
        spacing,
        thickness,
    })
}

/// The number of principal directions along which the RMS spread of `points` reaches `floor`,
/// and the smallest spread.
fn principal_spread<const D: usize>(points: &[[f64; D]], floor: f64) -> (usize, f64) {
    let n = points.len() as f64;
    let mean: [f64; D] = std::array::from_fn(|a| points.iter().map(|p| p[a]).sum::<f64>() / n);
    let mut cov = [[0.0f64; D]; D];
    for p in points {
        for a in 0..D {
            for b in 0..=a {
                cov[a][b] += (p[a] - mean[a]) * (p[b] - mean[b]) / n;
            }
        }
    }
    let (e, _) = jacobi_eigen(&cov);
    let spread: Vec<f64> = e.iter().map(|&l| l.max(0.0).sqrt()).collect();
    let spans = spread.iter().filter(|&&s| s >= floor).count();
    (spans, spread.iter().copied().fold(f64::INFINITY, f64::min))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::cloud::CloudKind;

    fn cloud(points: Vec<Vec<f64>>) -> UserCloud {
        UserCloud {
            name: "t".into(),
            points,
        }
    }

    fn lattice(n: usize, dp: f64) -> Vec<Vec<f64>> {
        (0..n * n)
            .map(|k| vec![(k % n) as f64 * dp, (k / n) as f64 * dp])
            .collect()
    }

    #[test]
    fn lattice_spacing_is_its_step_in_the_unit_box() {
        // A 10 × 10 lattice of step 0.3 spans 2.7: Δp = 0.3 / 2.7 after scaling, to rounding
        // (1e-12 relative: a handful of operations on O(1) numbers).
        let g = cloud(lattice(10, 0.3)).geometry(2).unwrap();
        assert!((g.spacing - 1.0 / 9.0).abs() < 1e-12, "{}", g.spacing);
        assert!((g.map.scale() - 1.0 / 2.7).abs() < 1e-12);
        assert_eq!(g.map.offset, vec![0.0, 0.0]);
        assert!(g.upper.iter().all(|u| (u - 1.0).abs() < 1e-12));
    }

    #[test]
    fn jittered_spacing_is_the_median_nearest_distance() {
        // Brute force over the jittered 2D lattice of the study (n = 20): the median of the
        // nearest distances, exactly (the same numbers, one selection).
        let c = CloudKind::Jittered.build::<2>(20, 3);
        let pts: Vec<Vec<f64>> = c.points.iter().map(|p| p.to_vec()).collect();
        let g = cloud(pts.clone()).geometry(2).unwrap();
        let mut nn: Vec<f64> = g
            .points
            .iter()
            .enumerate()
            .map(|(i, p)| {
                g.points
                    .iter()
                    .enumerate()
                    .filter(|&(j, _)| j != i)
                    .map(|(_, q)| ((p[0] - q[0]).powi(2) + (p[1] - q[1]).powi(2)).sqrt())
                    .fold(f64::INFINITY, f64::min)
            })
            .collect();
        nn.sort_by(f64::total_cmp);
        assert_eq!(g.spacing, nn[nn.len() / 2]);
        // About 0.8 of the lattice step 1/20 in unit-box units (the box is ~0.95 wide): a
        // property of ±25 % jitter, checked loosely (0.7–0.95).
        let ratio = g.spacing / (g.map.scale() / 20.0);
        assert!((0.7..0.95).contains(&ratio), "{ratio}");
    }

    #[test]
    fn scaling_the_cloud_changes_nothing_but_the_map() {
        // The mapped points of a cloud scaled by 1e-12 and shifted by twice its size agree
        // with the original's to 2e-15 (absolute, in the unit box): the rounding of the scaled
        // coordinates (an ulp of 3e-12 is 4e-28, 4e-16 of the cloud's size) and of the map, a
        // few ulps of O(1) numbers.
        let c = CloudKind::Random.build::<2>(15, 4);
        let a: Vec<Vec<f64>> = c.points.iter().map(|p| p.to_vec()).collect();
        let b: Vec<Vec<f64>> = a
            .iter()
            .map(|p| vec![2e-12 + p[0] * 1e-12, -2e-12 + p[1] * 1e-12])
            .collect();
        let (ga, gb) = (cloud(a).geometry(2).unwrap(), cloud(b).geometry(2).unwrap());
        for (p, q) in ga.points.iter().zip(&gb.points) {
            assert!((p[0] - q[0]).abs() < 2e-15 && (p[1] - q[1]).abs() < 2e-15);
        }
        // The spacing, a difference of such points ~0.07 apart: 1e-13 relative.
        assert!((ga.spacing / gb.spacing - 1.0).abs() < 1e-13);
        assert!((gb.map.scale() / ga.map.scale() - 1e12).abs() < 1e-2);
        // So does a box wider than the largest f64 once halved.
        let wide = vec![vec![-1.5e308, 0.0], vec![1.5e308, 1e308], vec![0.0, -1e308]];
        let g = geometry::<2>(&wide).unwrap();
        let near = |p: &[f64], q: [f64; 2]| (p[0] - q[0]).abs() + (p[1] - q[1]).abs() < 1e-15;
        assert!(near(&g.points[1], [1.0, 2.0 / 3.0]), "{:?}", g.points);
        assert!(near(&g.points[2], [0.5, 0.0]), "{:?}", g.points);
    }

    #[test]
    fn duplicates_are_reported_in_pairs() {
        let mut p = lattice(5, 1.0);
        p.push(p[7].clone());
        p.push(vec![p[12][0] + 1e-11, p[12][1]]);
        let e = cloud(p).geometry(2).unwrap_err();
        let CloudProblem::Duplicates { pairs, spacing } = &e else {
            panic!("{e}");
        };
        assert_eq!(
            pairs.iter().map(|p| (p.0, p.1)).collect::<Vec<_>>(),
            vec![(7, 25), (12, 26)]
        );
        // Step 1 over side 4, to rounding of the map (a few ulps of O(1) numbers).
        assert!((spacing - 0.25).abs() < 1e-12);
        let m = e.to_string();
        assert!(
            m.contains("point 7 and point 25") && m.contains("point 12 and point 26"),
            "{m}"
        );
        // Every point the same: all pairs with the first.
        let e = cloud(vec![vec![1.0, 2.0]; 4]).geometry(2).unwrap_err();
        assert!(matches!(e, CloudProblem::Duplicates { ref pairs, .. } if pairs.len() == 3));
        // A point 1e-6 of the spacing from another is close but not a duplicate.
        let mut p = lattice(5, 1.0);
        p.push(vec![p[3][0] + 1e-6, p[3][1]]);
        assert!(cloud(p).geometry(2).is_ok());
    }

    #[test]
    fn flat_clouds_are_rejected() {
        // 200 points on the diagonal of the square: a line in 2D.
        let line: Vec<Vec<f64>> = (0..200)
            .map(|k| vec![k as f64 * 0.005, k as f64 * 0.005])
            .collect();
        let e = cloud(line.clone()).geometry(2).unwrap_err();
        assert!(
            matches!(
                e,
                CloudProblem::Flat {
                    dim: 2,
                    spans: 1,
                    ..
                }
            ),
            "{e}"
        );
        assert!(e.to_string().contains("lie on a line"), "{e}");
        // A plane in 3D.
        let plane: Vec<Vec<f64>> = lattice(8, 0.1)
            .into_iter()
            .map(|p| vec![p[0], p[1], 0.5 * p[0] - p[1]])
            .collect();
        let e = cloud(plane).geometry(3).unwrap_err();
        assert!(e.to_string().contains("lie on a plane"), "{e}");
        // Two rows of points are thin but span 2D: spread 0.5 Δp, above the 1 % floor.
        let two_rows: Vec<Vec<f64>> = (0..100)
            .map(|k| vec![(k % 50) as f64 * 0.02, (k / 50) as f64 * 0.02])
            .collect();
        let g = cloud(two_rows).geometry(2).unwrap();
        // Half the rows at each of two heights one step apart: spread 0.5 step exactly, up to
        // the rounding of the covariance and its Jacobi eigenvalues (1e-9 is generous).
        assert!((g.thickness / g.spacing - 0.5).abs() < 1e-9);
        // The same line in 1D is fine.
        let e1: Vec<Vec<f64>> = line.iter().map(|p| vec![p[0]]).collect();
        assert!(cloud(e1).geometry(1).is_ok());
    }

    #[test]
    fn bad_points_are_named() {
        let e = cloud(vec![vec![0.0, 1.0], vec![0.5]])
            .geometry(2)
            .unwrap_err();
        assert_eq!(
            e.to_string(),
            "point 1 has 1 coordinate(s) but the dimension is 2"
        );
        let e = cloud(vec![vec![0.0, 1.0], vec![0.5, f64::NAN]])
            .geometry(2)
            .unwrap_err();
        assert!(e.to_string().contains("coordinate 1 of point 1"), "{e}");
        assert!(matches!(
            cloud(vec![vec![0.0]]).geometry(1),
            Err(CloudProblem::TooFew { points: 1 })
        ));
    }
}
