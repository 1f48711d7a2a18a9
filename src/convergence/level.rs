//! The clouds of the study (generated or the user's) and a [`Level`]: a cloud with its
//! neighbour list, the region of every point and the exact fields.

use super::{Config, Region, UserCloud};
use crate::cloud::{CloudKind, Field};
use crate::kernel::KernelKind;
use crate::neighbors::{NeighborList, cell_list};
use crate::real::dist2;
use rayon::prelude::*;
use std::borrow::Cow;

/// A cloud ready for evaluation.
pub(super) struct Prepared<const D: usize> {
    /// Name used in reports: the cloud kind or the user cloud's name.
    pub(super) name: String,
    /// Points per side (0 for a user cloud).
    pub(super) level: usize,
    /// The points.
    pub(super) points: Vec<[f64; D]>,
    /// Their volumes.
    pub(super) volumes: Vec<f64>,
    /// The mean spacing `Δp`.
    pub(super) dp: f64,
    /// Lower corner of the domain.
    pub(super) lo: [f64; D],
    /// Upper corner of the domain.
    pub(super) hi: [f64; D],
}

/// The generated cloud of `kind` with `n` points per side on the unit cube, seeded from `seed`.
pub(super) fn generated<const D: usize>(kind: CloudKind, n: usize, seed: u64) -> Prepared<D> {
    let salt = match kind {
        CloudKind::Jittered => 0x11,
        CloudKind::Random => 0x22,
    };
    let c = kind.build::<D>(n, seed.wrapping_mul(1_000_003) ^ ((n as u64) << 8) ^ salt);
    Prepared {
        name: kind.name().to_string(),
        level: n,
        points: c.points,
        volumes: c.volumes,
        dp: c.dp,
        lo: [0.0; D],
        hi: [1.0; D],
    }
}

/// A user cloud, moved and scaled into the unit box ([`UserCloud::geometry`]): the domain is
/// its mapped bounding box, `Δp` its median nearest-neighbour distance, and the volumes equal
/// (the box's volume over the number of points).
pub(super) fn user<const D: usize>(u: &UserCloud) -> Result<Prepared<D>, String> {
    let g = u
        .geometry(D)
        .map_err(|e| format!("the cloud '{}': {e}", u.name))?;
    let points: Vec<[f64; D]> = g
        .points
        .iter()
        .map(|p| std::array::from_fn(|a| p[a]))
        .collect();
    let n = points.len();
    let vol: f64 = g.upper.iter().product();
    Ok(Prepared {
        name: u.name.clone(),
        level: 0,
        volumes: vec![vol / n as f64; n],
        dp: g.spacing,
        points,
        lo: [0.0; D],
        hi: std::array::from_fn(|a| g.upper[a]),
    })
}

/// Exact values of one field on a cloud.
pub(super) struct Exact<const D: usize> {
    /// The field.
    pub(super) field: Field,
    /// `u` at every point.
    pub(super) u: Vec<f64>,
    /// `∇u` at every point.
    pub(super) grad: Vec<[f64; D]>,
    /// `∇²u` at every point.
    pub(super) lap: Vec<f64>,
}

/// One level: a cloud, its neighbour list and labels.
pub(super) struct Level<'a, const D: usize> {
    /// The cloud.
    pub(super) cloud: &'a Prepared<D>,
    /// The kernel of the study.
    pub(super) kernel: KernelKind,
    /// The SPH smoothing length `h = h/Δp · Δp`.
    pub(super) h: f64,
    /// Neighbours within the largest support evaluated on this level (centre included).
    pub(super) nl: NeighborList,
    /// The radius of `nl`.
    pub(super) radius: f64,
    /// The region of every point.
    pub(super) region: Vec<Region>,
    /// The exact values of every field.
    pub(super) exact: Vec<Exact<D>>,
}

impl<'a, const D: usize> Level<'a, D> {
    /// Builds the neighbour list for supports up to `max_ratio` times the kernel's (at least
    /// the SPH support), labels the regions and evaluates the exact `fields`.
    pub(super) fn new(
        cloud: &'a Prepared<D>,
        cfg: &Config,
        fields: &[Field],
        max_ratio: f64,
    ) -> Result<Self, String> {
        let h = cfg.h_over_dp * cloud.dp;
        let support = cfg.kernel.support() * h;
        let radius = support * max_ratio.max(1.0);
        let nl = cell_list(&cloud.points, radius).map_err(|e| {
            format!(
                "cannot build the neighbour list of the {} cloud ({e}); change --h-over-dp or \
                 the cloud",
                cloud.name
            )
        })?;
        let region = cloud
            .points
            .iter()
            .map(|p| {
                let d = (0..D)
                    .map(|a| (p[a] - cloud.lo[a]).min(cloud.hi[a] - p[a]))
                    .fold(f64::INFINITY, f64::min);
                if d > support {
                    Region::Interior
                } else {
                    Region::Boundary
                }
            })
            .collect();
        let exact = fields
            .iter()
            .map(|&field| {
                let ev: Vec<_> = cloud.points.iter().map(|p| field.eval(p)).collect();
                Exact {
                    field,
                    u: ev.iter().map(|e| e.0).collect(),
                    grad: ev.iter().map(|e| e.1).collect(),
                    lap: ev.iter().map(|e| (0..D).map(|a| e.2[a][a]).sum()).collect(),
                }
            })
            .collect();
        Ok(Level {
            cloud,
            kernel: cfg.kernel,
            h,
            nl,
            radius,
            region,
            exact,
        })
    }

    /// The neighbour list of a support of `radius`: `nl` where that is its radius or more,
    /// else its entries within `radius (1 + 10⁻⁶)` ([`NeighborList::within`]), so that a
    /// stencil of a support smaller than the list's does the work of its own neighbours only
    /// (the neighbours beyond would add lanes of zero weight to its assembly and zero entries
    /// to its rows). The margin keeps every neighbour that the assembly's own test, on scaled
    /// offsets in `f32` or `f64`, could put inside.
    pub(super) fn list_within(&self, radius: f64) -> Cow<'_, NeighborList> {
        if radius >= self.radius {
            Cow::Borrowed(&self.nl)
        } else {
            Cow::Owned(self.nl.within(&self.cloud.points, radius * (1.0 + 1e-6)))
        }
    }

    /// Number of points.
    pub(super) fn n(&self) -> usize {
        self.cloud.points.len()
    }

    /// Neighbours (centre excluded) of each point strictly inside `radius`.
    pub(super) fn counts(&self, radius: f64) -> Vec<usize> {
        let r2 = radius * radius;
        let p = &self.cloud.points;
        (0..self.n())
            .into_par_iter()
            .map(|i| {
                self.nl
                    .neighbors(i)
                    .iter()
                    .filter(|&&j| j as usize != i && dist2(&p[i], &p[j as usize]) < r2)
                    .count()
            })
            .collect()
    }
}
