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
    check_finite(points)?;
    if n == 0 {
        return Ok(NeighborList {
            offsets: vec![0],
            indices: Vec::new(),
        });
    }
    let r2 = radius * radius;
    let eps = T::MACHINE_EPSILON.f64().max(f64::EPSILON);
    let r = radius.f64();
    let query_r2 = r * r * (1.0 + 64.0 * eps);

    let pts: Vec<[f64; D]> = points.iter().map(|p| p.map(|x| x.f64())).collect();
    let tree: ImmutableKdTree<f64, D> =
        ImmutableKdTree::new_from_slice(&pts).map_err(|e| NeighborError::KdTree(e.to_string()))?;

    let target = chunk_target(n);
    let chunks: Vec<(Vec<u32>, Vec<u32>)> = points
        .par_chunks(target)
        .zip(pts.par_chunks(target))
        .map(|(ps, qs)| {
            let mut counts = Vec::with_capacity(ps.len());
            let mut idx = Vec::with_capacity(ps.len() * 48);
            for (p, q) in ps.iter().zip(qs) {
                let start = idx.len();
                tree.query(q)
                    .within::<SquaredEuclidean<f64>>(query_r2)
                    .unsorted()
                    .visit(|hit| {
                        let j = hit.item;
                        if dist2(p, &points[j as usize]) < r2 {
                            idx.push(j);
                        }
                    });
                idx[start..].sort_unstable();
                counts.push((idx.len() - start) as u32);
            }
            (counts, idx)
        })
        .collect();
    Ok(concat_chunks(n, chunks))
}
