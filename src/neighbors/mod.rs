//! Fixed-radius neighbour lists.
//!
//! A particle `j` is a neighbour of the centre `i` when the squared distance, computed in the
//! points' own scalar type by [`dist2`], is strictly below `radius²`:
//! `dist2(&x[i], &x[j]) < radius * radius`. Every particle is its own neighbour.
//!
//! Three builders produce the same [`NeighborList`] (bit-for-bit, the rows sorted ascending):
//!
//! * [`NeighborList::brute_force`], the O(n²) reference;
//! * a uniform cell grid, [`CellGrid`] and its shortcut [`cell_list`], for fluids (quasi-uniform
//!   particle distributions); the grid also exposes the permutation that sorts the particles by
//!   cell, so that the fluid can reorder its particles for memory locality;
//! * a kd-tree, [`kd_tree_list`], for arbitrary scattered clouds.
//!
//! [`cell_list_unsorted`] (the fluid's) finds the same neighbour sets as [`cell_list`] but does
//! not sort the rows: each holds the centre, then the larger indices, then the smaller ones,
//! in search order (fixed, whatever the thread count), which saves sorting them and lets a
//! pair-once loop read its pairs `j > i` as one run, whose length the list records per row
//! ([`NeighborList::upper_len`], read by [`NeighborList::upper`]).
//! [`cell_list_unsorted_into`] builds the same list over the memory of the last build
//! ([`ListBuffers`]), as a time loop rebuilding it every few steps should.
//!
//! The cell grid and the kd-tree run in parallel with rayon.

use crate::real::{Real, dist2};
use rayon::prelude::*;

/// Errors from building a neighbour search structure.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum NeighborError {
    /// A coordinate of a particle is NaN or infinite.
    #[error("particle {index} has a non-finite coordinate on axis {axis}")]
    NonFiniteCoordinate {
        /// The index of the (first) offending particle.
        index: usize,
        /// The axis of its first non-finite coordinate.
        axis: usize,
    },
    /// The search radius is not finite and positive, or its square is not a positive finite
    /// number (underflow or overflow).
    #[error("invalid search radius {0:e}: it must be finite and positive")]
    InvalidRadius(f64),
    /// The cell size is not finite and positive.
    #[error("invalid cell size {0:e}: it must be finite and positive")]
    InvalidCellSize(f64),
    /// More particles than `u32` indices can address.
    #[error("too many particles: {0} (at most {max})", max = u32::MAX)]
    TooManyParticles(usize),
    /// The cell grid over the bounding box would have more than [`MAX_CELLS`] cells.
    #[error(
        "the cell grid would have {0:e} cells (at most {MAX_CELLS}); use a larger cell size or the kd-tree"
    )]
    TooManyCells(f64),
    /// The kd-tree could not be built.
    #[error("kd-tree construction failed: {0}")]
    KdTree(String),
}

/// The largest number of cells a [`CellGrid`] may have (its `cell_start` costs 8 bytes a cell).
pub const MAX_CELLS: usize = 1 << 26;

/// Relative enlargement of the requested cell edge, so that a neighbour found by the rounded
/// distance test in `f32` or `f64` can never lie more than one (reach) cell away.
const CELL_INFLATION: f64 = 1e-5;

// ---------------------------------------------------------------------------------------------
// NeighborList
// ---------------------------------------------------------------------------------------------

/// A neighbour list in compressed sparse row (CSR) form.
///
/// The neighbours of centre `i` are `indices[offsets[i]..offsets[i + 1]]`, sorted ascending,
/// and include `i` itself. `offsets` has `len() + 1` entries, starting at 0.
///
/// Two lists are equal when their rows are (`offsets` and `indices`); `upper_len`, derived
/// from them, is not compared.
#[derive(Debug, Clone, Default)]
pub struct NeighborList {
    /// Row offsets into `indices`, `len() + 1` of them, non-decreasing, `offsets[0] == 0`.
    pub offsets: Vec<usize>,
    /// The neighbour indices, row after row, each row sorted ascending.
    pub indices: Vec<u32>,
    /// Empty, or one entry per row: the length of the run of larger indices that follows the
    /// centre at the start of the row, which [`upper`](Self::upper) then returns without a
    /// search. [`cell_list_unsorted`] records it (its rows all start with the centre); the
    /// sorted builders leave it empty. Code that edits `offsets` or `indices` of a list that
    /// has it must clear it (or keep it true).
    pub upper_len: Vec<u32>,
}

impl PartialEq for NeighborList {
    fn eq(&self, other: &Self) -> bool {
        self.offsets == other.offsets && self.indices == other.indices
    }
}

impl Eq for NeighborList {}

impl NeighborList {
    /// The number of centres (rows).
    #[inline]
    pub fn len(&self) -> usize {
        self.offsets.len().saturating_sub(1)
    }

    /// Whether the list has no centres.
    #[inline]
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// The neighbours of centre `i`, sorted ascending (including `i`).
    ///
    /// # Panics
    /// If `i >= self.len()`.
    #[inline]
    pub fn neighbors(&self, i: usize) -> &[u32] {
        &self.indices[self.offsets[i]..self.offsets[i + 1]]
    }

    /// The part of row `i` that can hold the neighbours `j > i`: when the row starts with the
    /// centre (the rows of [`cell_list_unsorted`]: centre, larger indices, smaller indices),
    /// the run of larger indices after it, of length `upper_len[i]` where the list records it
    /// and otherwise found by bisection (so a row that starts with its centre must hold its
    /// larger indices as one run after it); otherwise the whole row. A pair-once loop still
    /// tests `j > i`, but reads about half the entries.
    ///
    /// The recorded length saves the bisection's chain of dependent loads: 0.13 ms per pass
    /// over the 12 800 rows of the paper's dam break on one core, which the SPH forces pay
    /// twice a step and the diagnostics once a sample.
    ///
    /// # Panics
    /// If `i >= self.len()`, or if a recorded length runs past the row.
    #[inline]
    pub fn upper(&self, i: usize) -> &[u32] {
        let row = self.neighbors(i);
        if let Some(&k) = self.upper_len.get(i) {
            return &row[1..1 + k as usize];
        }
        match row.first() {
            Some(&c) if c as usize == i => {
                // The larger indices come first after the centre: a binary search finds
                // where they end.
                let rest = &row[1..];
                &rest[..rest.partition_point(|&j| j as usize > i)]
            }
            _ => row,
        }
    }

    /// The number of (centre, neighbour) pairs, self-pairs included.
    #[inline]
    pub fn n_pairs(&self) -> usize {
        self.indices.len()
    }

    /// The mean number of neighbours per centre (self included); 0 for an empty list.
    pub fn mean_neighbors(&self) -> f64 {
        if self.is_empty() {
            0.0
        } else {
            self.n_pairs() as f64 / self.len() as f64
        }
    }

    /// The largest number of neighbours of any centre (self included); 0 for an empty list.
    pub fn max_neighbors(&self) -> usize {
        self.offsets
            .windows(2)
            .map(|w| w[1] - w[0])
            .max()
            .unwrap_or(0)
    }

    /// The entries of this list strictly inside `radius` (`dist2 < radius²`), in the same
    /// order: the list for a smaller support without a new search, e.g. the MLS support
    /// `2 h_mls` of a list built for the SPH support `2h`. A stencil built on it does the work
    /// of its own neighbours only, where one built on the larger list also assembles (and
    /// stores) the zero-weight entries beyond its support. `upper_len` is not kept (the rows
    /// keep their order, so [`upper`](Self::upper) still finds its run).
    ///
    /// # Panics
    /// If `radius` is not a finite number > 0, if `points` is shorter than the list, or if an
    /// index is out of its range.
    pub fn within<T: Real, const D: usize>(&self, points: &[[T; D]], radius: T) -> Self {
        if let Err(e) = check_radius(radius) {
            panic!("{e}");
        }
        assert!(
            points.len() >= self.len(),
            "{} points for a list of {} rows",
            points.len(),
            self.len()
        );
        let r2 = radius * radius;
        let rows: Vec<Vec<u32>> = (0..self.len())
            .into_par_iter()
            .map(|i| {
                let p = &points[i];
                self.neighbors(i)
                    .iter()
                    .copied()
                    .filter(|&j| dist2(p, &points[j as usize]) < r2)
                    .collect()
            })
            .collect();
        let mut offsets = Vec::with_capacity(rows.len() + 1);
        let mut indices = Vec::with_capacity(rows.iter().map(Vec::len).sum());
        offsets.push(0);
        for r in &rows {
            indices.extend_from_slice(r);
            offsets.push(indices.len());
        }
        Self {
            offsets,
            indices,
            upper_len: Vec::new(),
        }
    }

    /// The O(n²) reference: compares every pair with `dist2(&points[i], &points[j]) < radius²`.
    ///
    /// No validation is done: with a NaN coordinate the particle has no neighbours (not even
    /// itself), and a radius whose square is not positive gives empty rows.
    ///
    /// # Panics
    /// If there are more than `u32::MAX` points.
    pub fn brute_force<T: Real, const D: usize>(points: &[[T; D]], radius: T) -> Self {
        assert!(
            points.len() <= u32::MAX as usize,
            "too many points for u32 indices"
        );
        let r2 = radius * radius;
        let mut offsets = Vec::with_capacity(points.len() + 1);
        let mut indices = Vec::new();
        offsets.push(0);
        for p in points {
            for (j, q) in points.iter().enumerate() {
                if dist2(p, q) < r2 {
                    indices.push(j as u32);
                }
            }
            offsets.push(indices.len());
        }
        Self {
            offsets,
            indices,
            upper_len: Vec::new(),
        }
    }
}

// ---------------------------------------------------------------------------------------------
// Validation helpers
// ---------------------------------------------------------------------------------------------

pub(crate) fn check_count(n: usize) -> Result<(), NeighborError> {
    if n > u32::MAX as usize {
        Err(NeighborError::TooManyParticles(n))
    } else {
        Ok(())
    }
}

pub(crate) fn check_radius<T: Real>(radius: T) -> Result<(), NeighborError> {
    let r2 = radius * radius;
    if radius.is_finite() && radius > T::zero() && r2 > T::zero() && r2.is_finite() {
        Ok(())
    } else {
        Err(NeighborError::InvalidRadius(radius.f64()))
    }
}

/// The first particle with a non-finite coordinate, if any.
pub(crate) fn check_finite<T: Real, const D: usize>(
    points: &[[T; D]],
) -> Result<(), NeighborError> {
    let bad = |p: &[T; D]| p.iter().any(|x| !x.is_finite());
    let index = if points.len() >= 1 << 16 {
        points.par_iter().position_first(bad)
    } else {
        points.iter().position(bad)
    };
    match index {
        None => Ok(()),
        Some(index) => {
            let axis = points[index]
                .iter()
                .position(|x| !x.is_finite())
                .unwrap_or(0);
            Err(NeighborError::NonFiniteCoordinate { index, axis })
        }
    }
}

/// The bounding box of `points` in `f64` (zero for no points), checking that they are finite.
pub(crate) fn bounding_box<T: Real, const D: usize>(
    points: &[[T; D]],
) -> Result<([f64; D], [f64; D]), NeighborError> {
    check_finite(points)?;
    let first: [f64; D] = match points.first() {
        Some(p0) => p0.map(|x| x.f64()),
        None => [0.0; D],
    };
    let (mut lo, mut hi) = (first, first);
    for p in points {
        for ((x, l), h) in p.iter().zip(&mut lo).zip(&mut hi) {
            let x = x.f64();
            *l = l.min(x);
            *h = h.max(x);
        }
    }
    Ok((lo, hi))
}

/// Rows of `(counts, indices)` produced chunk by chunk, in row order, into one CSR list.
pub(crate) fn concat_chunks(n: usize, chunks: Vec<(Vec<u32>, Vec<u32>)>) -> NeighborList {
    let total: usize = chunks.iter().map(|(_, idx)| idx.len()).sum();
    let mut offsets = Vec::with_capacity(n + 1);
    let mut indices = Vec::with_capacity(total);
    let mut acc = 0usize;
    offsets.push(0);
    for (counts, idx) in chunks {
        for c in counts {
            acc += c as usize;
            offsets.push(acc);
        }
        indices.extend_from_slice(&idx);
    }
    debug_assert_eq!(offsets.len(), n + 1);
    NeighborList {
        offsets,
        indices,
        upper_len: Vec::new(),
    }
}

/// The number of particles a parallel task should take.
pub(crate) fn chunk_target(n: usize) -> usize {
    (n / (rayon::current_num_threads() * 8)).clamp(256, 16_384)
}

// ---------------------------------------------------------------------------------------------
// Cell grid
// ---------------------------------------------------------------------------------------------

mod grid;
mod kdtree;

pub use grid::{CellGrid, ListBuffers, cell_list, cell_list_unsorted, cell_list_unsorted_into};
pub(crate) use kdtree::PointTree;
pub use kdtree::{count_pairs, kd_tree_list, nearest_neighbors};
