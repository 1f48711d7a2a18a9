//! The uniform cell grid: particles binned (and sortable) by cell, pairs from the `3^D` cells
//! around each one.

use super::*;
use crate::real::Real;
use std::ops::Range;

/// A uniform grid of cubic cells over the bounding box of a particle cloud, with the particles
/// counting-sorted by cell.
///
/// Cells are numbered linearly with axis 0 fastest: the cell with integer coordinates
/// `c = [c0, c1, …]` has id `c0 + dims[0] * (c1 + dims[1] * (c2 + …))`. Particle `order[k]`
/// is the `k`-th particle in cell order (stable: ascending index within a cell), and cell `c`
/// holds particles `order[cell_start[c]..cell_start[c + 1]]`.
///
/// The public fields are read-only data for the fluid code (reordering particles for locality,
/// cell-wise loops); changing them makes [`CellGrid::neighbor_list`] wrong or panic.
#[derive(Debug, Clone, PartialEq)]
pub struct CellGrid<const D: usize> {
    /// The permutation sorting the particles by cell: `order[k]` is the particle at sorted
    /// position `k`. Stable, so ascending particle index within each cell.
    pub order: Vec<u32>,
    /// Cell offsets into `order`, `n_cells() + 1` of them: cell `c` holds the particles
    /// `order[cell_start[c]..cell_start[c + 1]]`.
    pub cell_start: Vec<usize>,
    /// The cell id of each particle, in the original particle order.
    pub cells: Vec<u32>,
    origin: [f64; D],
    cell_size: f64,
    inv_cell_size: f64,
    dims: [usize; D],
    strides: [usize; D],
}

impl<const D: usize> CellGrid<D> {
    /// Builds the grid over the bounding box of `points` with cells of edge `cell_size`
    /// (enlarged by a relative 10⁻⁵ so that rounding can never hide a neighbour).
    ///
    /// With `cell_size ≥ radius`, [`neighbor_list`](Self::neighbor_list) searches the 3^D
    /// adjacent cells; smaller cells work too, searching more cells but fewer candidates
    /// (`radius / 2`, 5^D cells, is the fastest for a 2D fluid; [`cell_list`] uses it).
    ///
    /// # Errors
    /// [`NeighborError::NonFiniteCoordinate`] naming the first particle with a NaN or infinite
    /// coordinate, [`NeighborError::InvalidCellSize`], [`NeighborError::TooManyParticles`], or
    /// [`NeighborError::TooManyCells`] when the box is too large for the cell size.
    pub fn new<T: Real>(points: &[[T; D]], cell_size: T) -> Result<Self, NeighborError> {
        check_count(points.len())?;
        let h0 = cell_size.f64();
        if !(h0.is_finite() && h0 > 0.0) {
            return Err(NeighborError::InvalidCellSize(h0));
        }
        let (lo, hi) = bounding_box(points)?;
        Self::from_box(points, lo, hi, h0)
    }

    /// The grid over the box `[lo, hi]` (which holds all the finite `points`), requested cell
    /// edge `h0 > 0`.
    fn from_box<T: Real>(
        points: &[[T; D]],
        lo: [f64; D],
        hi: [f64; D],
        h0: f64,
    ) -> Result<Self, NeighborError> {
        let n = points.len();
        let h = h0 * (1.0 + CELL_INFLATION);
        let inv_h = 1.0 / h;

        // Grid dimensions.
        let mut dims = [1usize; D];
        let mut strides = [1usize; D];
        let mut n_cells = 1.0f64;
        for (dim, (l, u)) in dims.iter_mut().zip(lo.iter().zip(&hi)) {
            let m = ((u - l) * inv_h).floor() + 1.0;
            n_cells *= m;
            if !(n_cells.is_finite() && n_cells <= MAX_CELLS as f64) {
                return Err(NeighborError::TooManyCells(if n_cells.is_finite() {
                    n_cells
                } else {
                    f64::INFINITY
                }));
            }
            *dim = m as usize;
        }
        for k in 1..D {
            strides[k] = strides[k - 1] * dims[k - 1];
        }
        let n_cells = n_cells as usize;

        let mut grid = Self {
            order: Vec::new(),
            cell_start: Vec::new(),
            cells: Vec::new(),
            origin: lo,
            cell_size: h,
            inv_cell_size: inv_h,
            dims,
            strides,
        };

        // The cell of each particle.
        let cell_of = |p: &[T; D]| grid.cell_id_of(p) as u32;
        grid.cells = if n >= 1 << 14 {
            points.par_iter().with_min_len(4096).map(cell_of).collect()
        } else {
            points.iter().map(cell_of).collect()
        };

        // Stable counting sort: the rank of each particle in its cell, the cell offsets, and
        // the scatter (free of the read-modify-write chains of the counting).
        let mut cell_start = vec![0usize; n_cells + 1];
        let rank: Vec<u32> = grid
            .cells
            .iter()
            .map(|&c| {
                let count = &mut cell_start[c as usize + 1];
                *count += 1;
                (*count - 1) as u32
            })
            .collect();
        for c in 0..n_cells {
            cell_start[c + 1] += cell_start[c];
        }
        let mut order = vec![0u32; n];
        for (i, (&c, &k)) in grid.cells.iter().zip(&rank).enumerate() {
            order[cell_start[c as usize] + k as usize] = i as u32;
        }
        grid.order = order;
        grid.cell_start = cell_start;
        Ok(grid)
    }

    /// The number of particles the grid was built from.
    #[inline]
    pub fn len(&self) -> usize {
        self.order.len()
    }

    /// Whether the grid was built from no particles.
    #[inline]
    pub fn is_empty(&self) -> bool {
        self.order.is_empty()
    }

    /// The number of cells.
    #[inline]
    pub fn n_cells(&self) -> usize {
        self.cell_start.len() - 1
    }

    /// The number of cells along each axis.
    #[inline]
    pub fn dims(&self) -> [usize; D] {
        self.dims
    }

    /// The lower corner of the grid (the minimum of the particle coordinates; 0 when empty).
    #[inline]
    pub fn origin(&self) -> [f64; D] {
        self.origin
    }

    /// The effective cell edge (the requested one times `1 + 10⁻⁵`).
    #[inline]
    pub fn cell_size(&self) -> f64 {
        self.cell_size
    }

    /// The particles in cell `c`, in ascending index order.
    ///
    /// # Panics
    /// If `c >= self.n_cells()`.
    #[inline]
    pub fn particles_in_cell(&self, c: usize) -> &[u32] {
        &self.order[self.cell_start[c]..self.cell_start[c + 1]]
    }

    /// The integer coordinates of cell `c`.
    #[inline]
    pub fn cell_coords(&self, c: usize) -> [usize; D] {
        let mut rest = c;
        std::array::from_fn(|k| {
            let q = rest % self.dims[k];
            rest /= self.dims[k];
            q
        })
    }

    /// The id of the cell containing the point `p` (points outside the box are clamped into
    /// the boundary cells).
    #[inline]
    pub fn cell_id_of<T: Real>(&self, p: &[T; D]) -> usize {
        let mut id = 0usize;
        for (k, x) in p.iter().enumerate() {
            // Truncation is the floor for the non-negative values of points in the box; the
            // saturating cast sends negative values (and NaN) to 0. (No `floor` call: without
            // SSE4.1 it is a libm call; no division: the multiplication is as consistent.)
            let u = (x.f64() - self.origin[k]) * self.inv_cell_size;
            let c = (u as u32 as usize).min(self.dims[k] - 1);
            id += c * self.strides[k];
        }
        id
    }

    /// Reorders per-particle data into cell order: element `k` of the result is
    /// `data[order[k]]`.
    ///
    /// # Panics
    /// If `data.len() != self.len()`.
    pub fn permute<X: Clone>(&self, data: &[X]) -> Vec<X> {
        assert_eq!(
            data.len(),
            self.len(),
            "data length differs from the grid's"
        );
        self.order
            .iter()
            .map(|&i| data[i as usize].clone())
            .collect()
    }

    /// The particle ranges (in sorted positions) of the cells within `reach` of cell `cell`,
    /// one range per row of cells along axis 0, in increasing order, merged when contiguous.
    fn neighbor_ranges(&self, cell: usize, reach: &[usize; D], out: &mut Vec<Range<usize>>) {
        out.clear();
        if D == 0 {
            out.push(0..self.len());
            return;
        }
        let c = self.cell_coords(cell);
        let lo: [usize; D] = std::array::from_fn(|k| c[k].saturating_sub(reach[k]));
        let hi: [usize; D] = std::array::from_fn(|k| (c[k] + reach[k]).min(self.dims[k] - 1));
        let mut cur = lo;
        loop {
            let base: usize = (1..D).map(|k| cur[k] * self.strides[k]).sum();
            let a = self.cell_start[base + lo[0]];
            let b = self.cell_start[base + hi[0] + 1];
            if a < b {
                match out.last_mut() {
                    Some(last) if last.end == a => last.end = b,
                    _ => out.push(a..b),
                }
            }
            let mut k = 1;
            loop {
                if k >= D {
                    return;
                }
                if cur[k] < hi[k] {
                    cur[k] += 1;
                    break;
                }
                cur[k] = lo[k];
                k += 1;
            }
        }
    }

    /// Splits the cells into consecutive groups of about `target` particles.
    fn cell_chunks(&self, target: usize) -> Vec<Range<usize>> {
        let mut chunks = Vec::new();
        let mut first = 0;
        let n_cells = self.n_cells();
        for c in 0..n_cells {
            if self.cell_start[c + 1] - self.cell_start[first] >= target {
                chunks.push(first..c + 1);
                first = c + 1;
            }
        }
        if first < n_cells && self.cell_start[n_cells] > self.cell_start[first] {
            chunks.push(first..n_cells);
        }
        chunks
    }

    /// The neighbour list of `points`, which must be the points the grid was built from.
    ///
    /// Searches the cells within `ceil(radius / cell_size)` cells of each particle's cell
    /// (the 3^D adjacent ones when `cell_size ≥ radius`), in parallel over groups of cells; the
    /// result equals [`NeighborList::brute_force`] exactly.
    ///
    /// The search runs in cell order, so its rows come out sorted by *cell position*; unless the
    /// particles are already in cell order (`order` is the identity, e.g. after reordering them
    /// with [`permute`](Self::permute)), each row is then moved to its particle's place and
    /// sorted there.
    ///
    /// # Panics
    /// If `points.len() != self.len()`, or if `radius` is not finite and positive.
    pub fn neighbor_list<T: Real>(&self, points: &[[T; D]], radius: T) -> NeighborList {
        let n = self.len();
        assert_eq!(
            points.len(),
            n,
            "points differ from those the grid was built from"
        );
        if let Err(e) = check_radius(radius) {
            panic!("{e}");
        }
        if n == 0 {
            return NeighborList {
                offsets: vec![0],
                ..NeighborList::default()
            };
        }
        let mut rows = Vec::new();
        self.search_sorted(points, radius, false, &mut rows);
        if self.order.iter().enumerate().all(|(k, &i)| k == i as usize) {
            // Particles already in cell order: the rows are in place and sorted.
            concat_chunks(n, rows)
        } else {
            sorted_rows(n, &self.order, &rows)
        }
    }

    /// Like [`neighbor_list`](Self::neighbor_list), but each row is not sorted: it holds the
    /// centre first, then the neighbours of larger index, then those of smaller index, each
    /// group in the order the search found them (by cell position, the same for any thread
    /// count). The rows are moved into particle order row by row, in parallel, and not sorted
    /// there. The fluid uses this list: its sums only need a fixed order,
    /// and a pair-once loop reads the pairs `j > i` of row `i` as the run after the centre. The
    /// sets of neighbours are those of [`neighbor_list`](Self::neighbor_list).
    ///
    /// # Panics
    /// As [`neighbor_list`](Self::neighbor_list).
    pub fn neighbor_list_unsorted<T: Real>(&self, points: &[[T; D]], radius: T) -> NeighborList {
        let mut out = NeighborList::default();
        self.neighbor_list_unsorted_into(points, radius, &mut ListBuffers::default(), &mut out);
        out
    }

    /// [`neighbor_list_unsorted`](Self::neighbor_list_unsorted) written into `out`, with the
    /// search's rows kept in `bufs`: a build into the last build's list and buffers reuses
    /// their memory (see [`ListBuffers`]). The result is the same.
    ///
    /// # Panics
    /// As [`neighbor_list`](Self::neighbor_list).
    pub fn neighbor_list_unsorted_into<T: Real>(
        &self,
        points: &[[T; D]],
        radius: T,
        bufs: &mut ListBuffers,
        out: &mut NeighborList,
    ) {
        let n = self.len();
        assert_eq!(
            points.len(),
            n,
            "points differ from those the grid was built from"
        );
        if let Err(e) = check_radius(radius) {
            panic!("{e}");
        }
        if n == 0 {
            out.offsets.clear();
            out.offsets.push(0);
            out.indices.clear();
            out.upper_len.clear();
            return;
        }
        self.search_sorted(points, radius, true, &mut bufs.rows);
        place_rows(n, &self.order, &bufs.rows, &mut bufs.at, out);
    }

    /// The cells to search on each side along each axis for `radius`, with margins for the
    /// rounding of the distance test in `T` and of the cell coordinates in `f64`.
    fn reach<T: Real>(&self, radius: T) -> [usize; D] {
        let eps = T::MACHINE_EPSILON.f64().max(f64::EPSILON);
        let need = radius.f64() * (1.0 + 16.0 * eps) / self.cell_size + 1e-7;
        let reach_all = need.ceil().max(1.0);
        std::array::from_fn(|k| {
            if reach_all >= self.dims[k] as f64 {
                self.dims[k]
            } else {
                reach_all as usize
            }
        })
    }

    /// The neighbour rows of the particles in cell order, chunk by chunk, into `rows`: for each
    /// chunk, the row lengths and the concatenated rows (particle indices, in increasing cell
    /// position). The vectors already in `rows` are cleared and refilled (their memory reused).
    ///
    /// With `split`, each row comes out as the fluid's list holds it (see
    /// [`neighbor_list_unsorted`](Self::neighbor_list_unsorted)): the centre, then the larger
    /// indices, then the smaller ones, each group in search order.
    fn search_sorted<T: Real>(
        &self,
        points: &[[T; D]],
        radius: T,
        split: bool,
        rows: &mut Vec<(Vec<u32>, Vec<u32>)>,
    ) {
        let n = self.len();
        let r2 = radius * radius;
        let reach = self.reach(radius);
        // Coordinates in cell order, axis after axis (structure of arrays, for vector code).
        let mut soa = vec![T::zero(); D * n];
        for (k, axis) in soa.chunks_mut(n.max(1)).enumerate() {
            for (x, &i) in axis.iter_mut().zip(&self.order) {
                *x = points[i as usize][k];
            }
        }
        let order = &self.order[..];
        let chunks = self.cell_chunks(chunk_target(n));
        rows.resize_with(chunks.len(), Default::default);
        chunks
            .par_iter()
            .zip(rows.par_iter_mut())
            .for_each(|(cells, out)| {
                // Compiled for AVX2 where the CPU has it (`crate::wide`: the same result).
                crate::wide::run(SearchChunk {
                    grid: self,
                    cells: cells.clone(),
                    soa: &soa,
                    order,
                    r2,
                    reach,
                    split,
                    out,
                })
            });
    }
}

/// The rows of the particles of a range of cells ([`CellGrid::search_sorted`]), as a
/// [`crate::wide::Task`]: the row lengths and the concatenated rows, written over `out`.
struct SearchChunk<'a, T, const D: usize> {
    grid: &'a CellGrid<D>,
    cells: Range<usize>,
    /// The coordinates in cell order, axis after axis.
    soa: &'a [T],
    order: &'a [u32],
    r2: T,
    reach: [usize; D],
    /// Rows split into centre, larger and smaller indices.
    split: bool,
    out: &'a mut (Vec<u32>, Vec<u32>),
}

impl<T: Real, const D: usize> crate::wide::Task for SearchChunk<'_, T, D> {
    type Output = ();

    #[inline(always)]
    fn call(self) {
        let SearchChunk {
            grid,
            cells,
            soa,
            order,
            r2,
            reach,
            split,
            out: (counts, idx),
        } = self;
        let n = grid.len();
        let first = grid.cell_start[cells.start];
        let last = grid.cell_start[cells.end];
        counts.clear();
        idx.clear();
        counts.reserve(last - first);
        idx.reserve((last - first) * 40);
        let mut ranges = Vec::new();
        // The candidates of the current cell, gathered: coordinates axis after axis, and
        // particle indices; and their squared distances to the current centre.
        let mut cand: Vec<T> = Vec::new();
        let mut cand_idx: Vec<u32> = Vec::new();
        let mut d2: Vec<T> = Vec::new();
        // Scratch for the larger and the smaller indices of a split row.
        let (mut large, mut small): (Vec<u32>, Vec<u32>) = (Vec::new(), Vec::new());
        for c in cells {
            let members = grid.cell_start[c]..grid.cell_start[c + 1];
            if members.is_empty() {
                continue;
            }
            grid.neighbor_ranges(c, &reach, &mut ranges);
            cand.clear();
            cand_idx.clear();
            for k in 0..D {
                let axis = &soa[k * n..(k + 1) * n];
                for r in &ranges {
                    cand.extend_from_slice(&axis[r.clone()]);
                }
            }
            for r in &ranges {
                cand_idx.extend_from_slice(&order[r.clone()]);
            }
            let m_cand = cand_idx.len();
            d2.resize(m_cand, T::zero());
            for s in members {
                let p: [T; D] = crate::real::arr(|k| soa[k * n + s]);
                let start = idx.len();
                distances(p, &cand, &mut d2);
                idx.resize(start + m_cand, 0);
                let out = &mut idx[start..];
                let m = crate::wide::compact_below(&d2, &cand_idx, r2, out);
                if split {
                    // While the row is in cache: the centre, then the larger indices, then the
                    // smaller ones (each in search order).
                    split_row(order[s], &mut out[..m], &mut large, &mut small);
                }
                idx.truncate(start + m);
                counts.push(m as u32);
            }
        }
    }
}

/// The squared distances from `p` to the candidates `cand` (their coordinates axis after axis,
/// `d2.len()` per axis): the same operations in the same order as [`dist2`] (whose first step
/// `0 + e0²` is `e0²`), so the same values.
#[inline(always)]
fn distances<T: Real, const D: usize>(p: [T; D], cand: &[T], d2: &mut [T]) {
    let m = d2.len();
    for (k, &pk) in p.iter().enumerate() {
        let xk = &cand[k * m..(k + 1) * m];
        if k == 0 {
            for (d, &x) in d2.iter_mut().zip(xk) {
                let e = pk - x;
                *d = e * e;
            }
        } else {
            for (d, &x) in d2.iter_mut().zip(xk) {
                let e = pk - x;
                *d += e * e;
            }
        }
    }
}

/// Reorders the row of particle `i` (which holds `i` once) into the centre, then the indices
/// larger than `i`, then the smaller ones, each group in its order in the row: one pass without
/// branches (the comparisons are unpredictable), each index written to both scratch lists and
/// kept by the one whose count it advances, then the two copied back. (Writing each index
/// straight to its place instead, after a count of the larger ones, with a spare slot for
/// the write of the group it is not in, gave the same lists and no faster builds: medians
/// 1.00–1.02× of 300–400 alternated builds of the paper's case, t = 0.27–1.09 s; December
/// 2026. The copies are short, and the partition's own pass stays.)
#[inline(always)]
fn split_row(i: u32, row: &mut [u32], large: &mut Vec<u32>, small: &mut Vec<u32>) {
    large.resize(row.len() + 1, 0);
    small.resize(row.len() + 1, 0);
    let (mut nl, mut ns) = (0usize, 0usize);
    for &j in row.iter() {
        large[nl] = j;
        small[ns] = j;
        nl += (j > i) as usize;
        ns += (j < i) as usize;
    }
    debug_assert_eq!(nl + ns + 1, row.len());
    row[0] = i;
    row[1..1 + nl].copy_from_slice(&large[..nl]);
    row[1 + nl..].copy_from_slice(&small[..ns]);
}

/// Where the found row of a particle lies: `rows[chunk].1[start..start + len]`, as
/// `(chunk, start, len)`.
type RowAt = (u32, u32, u32);

/// The row at `a` of `rows`.
#[inline(always)]
fn row_at(rows: &[(Vec<u32>, Vec<u32>)], a: RowAt) -> &[u32] {
    let (c, s, l) = (a.0 as usize, a.1 as usize, a.2 as usize);
    &rows[c].1[s..s + l]
}

/// Where the row found for each particle lies (`rows` holds, chunk after chunk, the rows of
/// the particles `order[0], order[1], …`), into `at`, and the CSR offsets of those rows in
/// particle order, into `offsets` (both cleared first).
fn locate_rows(
    n: usize,
    order: &[u32],
    rows: &[(Vec<u32>, Vec<u32>)],
    at: &mut Vec<RowAt>,
    offsets: &mut Vec<usize>,
) {
    at.clear();
    at.resize(n, (0, 0, 0));
    let mut sorted_pos = order.iter();
    for (chunk, (counts, _)) in rows.iter().enumerate() {
        let mut start = 0u32;
        for (&c, &i) in counts.iter().zip(sorted_pos.by_ref()) {
            at[i as usize] = (chunk as u32, start, c);
            start += c;
        }
    }
    offsets.clear();
    offsets.reserve(n + 1);
    let mut total = 0;
    offsets.push(0);
    for a in at.iter() {
        total += a.2 as usize;
        offsets.push(total);
    }
}

/// The CSR list with the rows found in cell order (`rows`: chunk after chunk, the rows of the
/// particles `order[0], order[1], …`, here each already split into centre, larger and smaller
/// indices by the search) moved to particle
/// order, written over `out`: a prefix sum of the row lengths in particle order, then one copy
/// per row, in parallel over ranges of particles. `at` is scratch.
fn place_rows(
    n: usize,
    order: &[u32],
    rows: &[(Vec<u32>, Vec<u32>)],
    at: &mut Vec<RowAt>,
    out: &mut NeighborList,
) {
    let NeighborList {
        offsets,
        indices,
        upper_len,
    } = out;
    locate_rows(n, order, rows, at, offsets);
    let total = offsets[n];
    // Every entry is written below, so the last build's values may stay in place: resizing
    // (not clearing) writes zeros only where the list grew.
    indices.resize(total, 0);
    upper_len.resize(n, 0);
    let found = &at[..];
    // Ranges of particles, and the matching pieces of `indices` and `upper_len`.
    let part = chunk_target(n);
    let mut pieces = Vec::with_capacity(n.div_ceil(part));
    let (mut rest, mut rest_up) = (&mut indices[..], &mut upper_len[..]);
    for a in (0..n).step_by(part) {
        let b = (a + part).min(n);
        let (head, tail) = std::mem::take(&mut rest).split_at_mut(offsets[b] - offsets[a]);
        let (up, up_tail) = std::mem::take(&mut rest_up).split_at_mut(b - a);
        pieces.push((a..b, head, up));
        rest = tail;
        rest_up = up_tail;
    }
    pieces.into_par_iter().for_each(|(range, piece, up)| {
        let mut at = 0;
        for ((i, &a), k) in range.clone().zip(&found[range]).zip(up) {
            let row = row_at(rows, a);
            debug_assert_eq!(row.first().map(|&c| c as usize), Some(i), "centre first");
            piece[at..at + row.len()].copy_from_slice(row);
            at += row.len();
            // The run of larger indices after the centre (`NeighborList::upper`): every
            // larger index of the row is in it, so a count (vector code) finds its length.
            *k = row.iter().filter(|&&j| j as usize > i).count() as u32;
        }
    });
}

/// The CSR list, rows in particle order and sorted, from the rows found in cell order
/// (`rows`, as for [`place_rows`], unsplit): each row is copied to its place in particle order
/// and sorted there, in parallel over ranges of particles.
///
/// (This replaced a transposition that filled every row in increasing order without sorting,
/// by appending each particle `i`, in increasing `i`, to the rows of its neighbours: for
/// points in random order its writes scattered over the whole list. On 160 000 points in 2D
/// at the default stencil support, the list took 796 ns per point that way for a random-order
/// cloud, against 223 for the unsorted list; copying and sorting the rows gave the same list
/// in 456 against 1 210 ns per point on a slower hour, and 273 against 362 for a jittered
/// cloud, whose points lie in row-major order; medians of 7 alternated builds, 2 threads,
/// December 2026.)
fn sorted_rows(n: usize, order: &[u32], rows: &[(Vec<u32>, Vec<u32>)]) -> NeighborList {
    let (mut at, mut offsets) = (Vec::new(), Vec::new());
    locate_rows(n, order, rows, &mut at, &mut offsets);
    let mut indices = vec![0u32; offsets[n]];
    let found = &at[..];
    let part = chunk_target(n);
    let mut pieces = Vec::with_capacity(n.div_ceil(part));
    let mut rest = &mut indices[..];
    for a in (0..n).step_by(part) {
        let b = (a + part).min(n);
        let (head, tail) = std::mem::take(&mut rest).split_at_mut(offsets[b] - offsets[a]);
        pieces.push((a..b, head));
        rest = tail;
    }
    pieces.into_par_iter().for_each(|(range, piece)| {
        let mut at = 0;
        for &a in &found[range] {
            let row = row_at(rows, a);
            let dst = &mut piece[at..at + row.len()];
            dst.copy_from_slice(row);
            dst.sort_unstable();
            at += row.len();
        }
    });
    NeighborList {
        offsets,
        indices,
        upper_len: Vec::new(),
    }
}

/// The cell edge, as a fraction of the radius, that [`cell_list`] uses in `D` dimensions
/// (cells smaller than the radius cut the candidates examined; too small ones cost more in
/// per-cell work than they save).
const fn cell_fraction(d: usize) -> f64 {
    if d <= 3 { 0.5 } else { 1.0 }
}

/// The cell edge of [`cell_list`] for `n` points in the box `[lo, hi]`: the radius times
/// [`cell_fraction`], or the radius itself when that would make more than four cells per point.
fn fluid_cell_size<T: Real, const D: usize>(
    n: usize,
    lo: [f64; D],
    hi: [f64; D],
    radius: T,
) -> f64 {
    let r = radius.f64();
    let fine = r * cell_fraction(D);
    let cells_at = |h: f64| -> f64 {
        let h = h * (1.0 + CELL_INFLATION);
        (0..D)
            .map(|k| ((hi[k] - lo[k]) / h).floor() + 1.0)
            .product()
    };
    if cells_at(fine) <= 4.0 * n as f64 + 64.0 {
        fine
    } else {
        r
    }
}

/// Builds a [`CellGrid`] and returns its neighbour list.
///
/// The cells are half the radius (in 1 to 3 dimensions: fewer candidates to examine than with
/// cells of the radius), or the radius itself when the finer grid would have more than four
/// cells per particle (sparse clouds).
///
/// # Errors
/// [`NeighborError::InvalidRadius`] unless `radius` is finite and positive, and the errors of
/// [`CellGrid::new`] (a non-finite coordinate names the particle).
pub fn cell_list<T: Real, const D: usize>(
    points: &[[T; D]],
    radius: T,
) -> Result<NeighborList, NeighborError> {
    check_count(points.len())?;
    check_radius(radius)?;
    let (lo, hi) = bounding_box(points)?;
    let grid = CellGrid::from_box(
        points,
        lo,
        hi,
        fluid_cell_size(points.len(), lo, hi, radius),
    )?;
    Ok(grid.neighbor_list(points, radius))
}

/// [`cell_list`] with each row's entries in search order
/// ([`CellGrid::neighbor_list_unsorted`]): the same neighbour sets, cheaper to build. The
/// fluid's list.
///
/// # Errors
/// As [`cell_list`].
pub fn cell_list_unsorted<T: Real, const D: usize>(
    points: &[[T; D]],
    radius: T,
) -> Result<NeighborList, NeighborError> {
    let mut out = NeighborList::default();
    cell_list_unsorted_into(points, radius, &mut ListBuffers::default(), &mut out)?;
    Ok(out)
}

/// The buffers of the fluid's list builds ([`cell_list_unsorted_into`]), kept from one build
/// to the next: the search's rows, chunk by chunk, and where each particle's row lies in them.
///
/// A build into the last build's buffers and list ([`NeighborList`]'s `offsets` and `indices`)
/// writes over memory already in use instead of allocating ≈ 5 MB afresh for the paper's dam
/// break (13 838 particles with ghosts, ≈ 48 entries per row): there, zeroing the fresh
/// `indices` alone took 0.53 ms of a 3.0–3.5 ms build in a run (the search 1.4 ms); over the
/// reused memory, 15 µs.
#[derive(Debug, Default, Clone)]
pub struct ListBuffers {
    rows: Vec<(Vec<u32>, Vec<u32>)>,
    at: Vec<RowAt>,
}

/// [`cell_list_unsorted`] written into `out`, reusing its memory and that of `bufs` (see
/// [`ListBuffers`]): the same list. On an error `out` is left as it was.
///
/// # Errors
/// As [`cell_list`].
pub fn cell_list_unsorted_into<T: Real, const D: usize>(
    points: &[[T; D]],
    radius: T,
    bufs: &mut ListBuffers,
    out: &mut NeighborList,
) -> Result<(), NeighborError> {
    check_count(points.len())?;
    check_radius(radius)?;
    let (lo, hi) = bounding_box(points)?;
    let grid = CellGrid::from_box(
        points,
        lo,
        hi,
        fluid_cell_size(points.len(), lo, hi, radius),
    )?;
    grid.neighbor_list_unsorted_into(points, radius, bufs, out);
    Ok(())
}

// ---------------------------------------------------------------------------------------------
// kd-tree
// ---------------------------------------------------------------------------------------------
