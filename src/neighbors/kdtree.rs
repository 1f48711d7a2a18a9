//! The kd-tree builder (kiddo) for arbitrary scattered clouds.

use super::*;
use crate::real::Real;
use kiddo::{ImmutableKdTree, SquaredEuclidean};

/// The neighbour list of an arbitrary cloud, from a kiddo kd-tree, in parallel over particles.
///
/// The tree is queried in `f64` with a slightly enlarged radius, and the candidates are filtered
/// with the exact test `dist2 < radius²` in `T`, so the result equals
/// [`NeighborList::brute_force`] exactly.
///
/// # Errors
/// [`NeighborError::InvalidRadius`], [`NeighborError::NonFiniteCoordinate`] naming the first
/// particle with a NaN or infinite coordinate, [`NeighborError::TooManyParticles`], or
/// [`NeighborError::KdTree`].
pub fn kd_tree_list<T: Real, const D: usize>(
    points: &[[T; D]],
    radius: T,
) -> Result<NeighborList, NeighborError> {
    let n = points.len();
    check_count(n)?;
    check_radius(radius)?;
    if n == 0 {
        return Ok(NeighborList {
            offsets: vec![0],
            ..NeighborList::default()
        });
    }
    // (The tree checks the coordinates.)
    let tree = PointTree::new(points)?;
    let target = chunk_target(n);
    let starts: Vec<usize> = (0..n).step_by(target).collect();
    let chunks: Vec<(Vec<u32>, Vec<u32>)> = starts
        .par_iter()
        .map(|&a| {
            let rows = a..(a + target).min(n);
            let mut counts = Vec::with_capacity(rows.len());
            let mut idx = Vec::with_capacity(rows.len() * 48);
            for i in rows {
                let start = idx.len();
                tree.push_within(points, i, radius, &mut idx);
                counts.push((idx.len() - start) as u32);
            }
            (counts, idx)
        })
        .collect();
    Ok(concat_chunks(n, chunks))
}

/// A kd-tree of a cloud for the neighbours of single points
/// ([`MlsStencil`](crate::mls::MlsStencil)'s rows rebuilt with a larger support).
pub(crate) struct PointTree<const D: usize> {
    tree: ImmutableKdTree<f64, D>,
    pts: Vec<[f64; D]>,
}

impl<const D: usize> PointTree<D> {
    /// The tree of `points`, after the checks every builder makes.
    pub(crate) fn new<T: Real>(points: &[[T; D]]) -> Result<Self, NeighborError> {
        let (pts, tree) = checked_tree(points)?;
        Ok(PointTree { tree, pts })
    }

    /// The points closer than `radius` to point `i` (itself included), in increasing index:
    /// the row `i` of [`kd_tree_list`] for `radius`.
    pub(crate) fn within<T: Real>(&self, points: &[[T; D]], i: usize, radius: T) -> Vec<u32> {
        let mut row = Vec::new();
        self.push_within(points, i, radius, &mut row);
        row
    }

    /// [`within`](Self::within) appended to `out`: the tree is queried in `f64` with a
    /// slightly enlarged radius, and the candidates are kept by the exact test
    /// `dist2 < radius²` in `T`, so that the row equals [`NeighborList::brute_force`]'s.
    fn push_within<T: Real>(&self, points: &[[T; D]], i: usize, radius: T, out: &mut Vec<u32>) {
        let r2 = radius * radius;
        let eps = T::MACHINE_EPSILON.f64().max(f64::EPSILON);
        let r = radius.f64();
        let start = out.len();
        self.tree
            .query(&self.pts[i])
            .within::<SquaredEuclidean<f64>>(r * r * (1.0 + 64.0 * eps))
            .unsorted()
            .visit(|hit| {
                if dist2(&points[i], &points[hit.item as usize]) < r2 {
                    out.push(hit.item);
                }
            });
        out[start..].sort_unstable();
    }
}

/// The kd-tree of `points` in `f64`, after the checks every builder makes.
fn checked_tree<T: Real, const D: usize>(
    points: &[[T; D]],
) -> Result<(Vec<[f64; D]>, ImmutableKdTree<f64, D>), NeighborError> {
    check_count(points.len())?;
    check_finite(points)?;
    let pts: Vec<[f64; D]> = points.iter().map(|p| p.map(|x| x.f64())).collect();
    let tree =
        ImmutableKdTree::new_from_slice(&pts).map_err(|e| NeighborError::KdTree(e.to_string()))?;
    Ok((pts, tree))
}

/// The nearest other point of every point, `(index, distance)` (Euclidean, in `f64`), from a
/// kiddo kd-tree, in parallel. Coincident points are each other's nearest, at distance 0; a
/// cloud of one point gets `(u32::MAX, ∞)`.
///
/// # Errors
/// [`NeighborError::NonFiniteCoordinate`] naming the first particle with a NaN or infinite
/// coordinate, [`NeighborError::TooManyParticles`], or [`NeighborError::KdTree`].
pub fn nearest_neighbors<T: Real, const D: usize>(
    points: &[[T; D]],
) -> Result<Vec<(u32, f64)>, NeighborError> {
    if points.is_empty() {
        return Ok(Vec::new());
    }
    let (pts, tree) = checked_tree(points)?;
    let two = std::num::NonZeroUsize::new(2).expect("2 is not zero");
    Ok(pts
        .par_iter()
        .enumerate()
        .map(|(i, q)| {
            // The two nearest hold the point itself unless two others coincide with it, so the
            // first hit that is not `i` is the nearest other point.
            tree.query(q)
                .nearest_n::<SquaredEuclidean<f64>>(two)
                .execute()
                .iter()
                .find(|hit| hit.item as usize != i)
                .map_or((u32::MAX, f64::INFINITY), |hit| {
                    (hit.item, hit.distance.sqrt())
                })
        })
        .collect())
}

/// The number of (centre, neighbour) pairs closer than `radius`, self-pairs included (the
/// length of [`kd_tree_list`]'s `indices`, give or take pairs at the radius up to rounding),
/// counted with a kd-tree without storing them. Counting stops soon after the total passes
/// `limit`: the result is then some number above `limit`, so that a cloud with far too many
/// pairs costs about `limit` tree visits, not its pair count.
///
/// # Errors
/// As [`kd_tree_list`].
pub fn count_pairs<T: Real, const D: usize>(
    points: &[[T; D]],
    radius: f64,
    limit: u64,
) -> Result<u64, NeighborError> {
    check_radius(radius)?;
    if points.is_empty() {
        return Ok(0);
    }
    let (pts, tree) = checked_tree(points)?;
    let r2 = radius * radius;
    let total = std::sync::atomic::AtomicU64::new(0);
    let relaxed = std::sync::atomic::Ordering::Relaxed;
    pts.par_chunks(chunk_target(pts.len())).for_each(|qs| {
        for q in qs {
            if total.load(relaxed) > limit {
                return;
            }
            let mut c = 0u64;
            tree.query(q)
                .within::<SquaredEuclidean<f64>>(r2)
                .unsorted()
                .visit(|_| c += 1);
            total.fetch_add(c, relaxed);
        }
    });
    Ok(total.into_inner())
}
