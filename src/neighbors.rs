//! Neighbour lists (temporary brute-force stand-in; the cell grid and kd-tree are being written).
use crate::Real;
use crate::real::dist2;

/// CSR neighbour list; rows sorted, centre included; `j` is a neighbour of `i` when `|x_i − x_j|² < radius²`.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct NeighborList {
    /// Row offsets.
    pub offsets: Vec<usize>,
    /// Neighbour indices.
    pub indices: Vec<u32>,
}

impl NeighborList {
    /// Number of centres.
    pub fn len(&self) -> usize {
        self.offsets.len().saturating_sub(1)
    }
    /// No centres.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }
    /// Neighbours of `i`.
    pub fn neighbors(&self, i: usize) -> &[u32] {
        &self.indices[self.offsets[i]..self.offsets[i + 1]]
    }
    /// Brute force reference.
    pub fn brute_force<T: Real, const D: usize>(points: &[[T; D]], radius: T) -> Self {
        let r2 = radius * radius;
        let mut offsets = vec![0];
        let mut indices = vec![];
        for p in points {
            for (j, q) in points.iter().enumerate() {
                if dist2(p, q) < r2 {
                    indices.push(j as u32);
                }
            }
            offsets.push(indices.len());
        }
        NeighborList { offsets, indices }
    }
}
