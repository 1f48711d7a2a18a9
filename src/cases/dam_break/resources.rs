//! The memory a dam-break run will need, estimated before it allocates anything, so that a
//! resolution the machine cannot hold is refused with the numbers instead of swapping or being
//! killed.
//!
//! With `Δp` the spacing, `h* = max(h, h_mls)` and `r = 2 h* (1 + skin)` the neighbour-list
//! radius:
//!
//! - fluid particles `N_f = (a/Δp)(H_0/Δp)` (× `a/Δp` across the channel in 3D);
//! - ghosts `N_g = ⌈r/Δp⌉ · A_w / Δp^(D−1)`, with `A_w` the walls the fluid can wet: in 2D the
//!   floor and both side walls up to `H_0` (`W + 2 H_0`), in 3D the floor and the four walls up
//!   to `H_0` (`W a + 2 a H_0 + 2 W H_0`);
//! - neighbours per particle `n = π (r/Δp)²` in 2D, `4/3 π (r/Δp)³` in 3D;
//! - bytes `≈ (N_f + N_g) (B_p + n B_n) + B_0`, with [`BYTES_PER_PARTICLE`] `B_p` (state,
//!   predictor, derived values, cell keys), [`BYTES_PER_NEIGHBOUR`] `B_n` (the list's index and
//!   the pair loop's buffers) and [`BASE_BYTES`] `B_0` (the program).
//!
//! Calibration: the paper's case (12 800 particles) peaks at 20 MB resident, and at
//! `Δp = 0.00625` (51 200) at 44 MB, with `sph` and `mls` alike (`/usr/bin/time -f %M`); the
//! estimate gives 37 MB and 99 MB, about twice as much, so that a run it allows fits.

use crate::fluid::params::{ConfigError, Params, bad};
use crate::resources::{available_memory_bytes, format_bytes};

/// Bytes per particle, fluid or ghost (about twice the measured 0.6 kB).
pub const BYTES_PER_PARTICLE: f64 = 1024.0;
/// Bytes per neighbour entry of the list (a 4-byte index, twice over for the pair buffers).
pub const BYTES_PER_NEIGHBOUR: f64 = 8.0;
/// The program itself (code, the allocator's arenas, the thread pool).
pub const BASE_BYTES: f64 = 16.0 * 1024.0 * 1024.0;

/// What [`estimate`] found.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Estimate {
    /// Fluid particles.
    pub fluid: f64,
    /// Ghosts (an upper estimate).
    pub ghosts: f64,
    /// Neighbours per particle in the list.
    pub neighbors: f64,
    /// Bytes in all.
    pub bytes: f64,
}

/// The memory estimate of the module docs for `p` (finite for any validated `p`).
pub fn estimate(p: &Params) -> Estimate {
    let dp = p.numerics.dp;
    let h = p.numerics.h.max(p.h_mls());
    let r = 2.0 * h * (1.0 + p.numerics.skin);
    let (a, h0, w) = (p.case.column_width, p.case.column_height, p.case.box_width);
    let three = p.case.dim == 3;
    let across = if three { (a / dp).round() } else { 1.0 };
    let fluid = (a / dp).round() * (h0 / dp).round() * across;
    let layers = (r / dp).ceil();
    let ghosts = if three {
        layers * (w * a + 2.0 * a * h0 + 2.0 * w * h0) / (dp * dp)
    } else {
        layers * (w + 2.0 * h0) / dp
    };
    let q = r / dp;
    let neighbors = if three {
        4.0 / 3.0 * std::f64::consts::PI * q * q * q
    } else {
        std::f64::consts::PI * q * q
    };
    let bytes =
        (fluid + ghosts) * (BYTES_PER_PARTICLE + neighbors * BYTES_PER_NEIGHBOUR) + BASE_BYTES;
    Estimate {
        fluid,
        ghosts,
        neighbors,
        bytes,
    }
}

/// Refuses a run whose [`estimate`] exceeds the machine's available memory (`MemAvailable`),
/// naming both and what to change. Skipped where the available memory cannot be read.
pub fn check_memory(p: &Params) -> Result<(), ConfigError> {
    let Some(avail) = available_memory_bytes() else {
        return Ok(());
    };
    let e = estimate(p);
    if e.bytes > avail as f64 {
        return Err(bad(
            "dp",
            format!(
                "{} with h = {} would need about {} ({:.3e} particles with ghosts × {:.0} \
                 neighbours each), but this machine has {} available; use a larger dp, or a \
                 smaller h/dp",
                p.numerics.dp,
                p.numerics.h,
                format_bytes(e.bytes),
                e.fluid + e.ghosts,
                e.neighbors,
                format_bytes(avail as f64)
            ),
        ));
    }
    Ok(())
}

/// The runs of `dam_break --interleave`, held in memory at once: an error naming their total
/// when their estimates together exceed `avail` bytes (`None`: unknown, no check). Each run
/// alone is checked by [`check_memory`].
pub fn check_memory_together(ps: &[Params], avail: Option<u64>) -> Result<(), ConfigError> {
    let Some(avail) = avail else {
        return Ok(());
    };
    // One program, and each run's particles and lists.
    let total = BASE_BYTES
        + ps.iter()
            .map(|p| estimate(p).bytes - BASE_BYTES)
            .sum::<f64>();
    if ps.len() > 1 && total > avail as f64 {
        return Err(bad(
            "dp",
            format!(
                "the {} interleaved runs would hold about {} at once, but this machine has {} \
                 available; drop --interleave to run them one at a time, or use a larger dp",
                ps.len(),
                format_bytes(total),
                format_bytes(avail as f64)
            ),
        ));
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn interleaved_runs_are_checked_together() {
        let p = Params::default();
        let one = estimate(&p).bytes;
        // Room for a bit more than two runs (one program and the runs' own parts).
        let avail = (BASE_BYTES + 2.5 * (one - BASE_BYTES)) as u64;
        let three = [p.clone(), p.clone(), p.clone()];
        let msg = check_memory_together(&three, Some(avail))
            .unwrap_err()
            .to_string();
        assert!(
            msg.contains("3 interleaved runs") && msg.contains("--interleave"),
            "{msg}"
        );
        assert!(check_memory_together(&three[..2], Some(avail)).is_ok());
        assert!(check_memory_together(&three, None).is_ok());
        // A single run is check_memory's to judge.
        assert!(check_memory_together(&three[..1], Some(1)).is_ok());
    }

    #[test]
    fn the_paper_case_is_estimated_within_a_few_times_its_measured_peak() {
        let p = Params::default();
        let e = estimate(&p);
        assert_eq!(e.fluid, 12_800.0);
        // r/Δp = 2 · 1.6 · 1.2 = 3.84: π 3.84² ≈ 46 neighbours.
        assert!((e.neighbors - 46.3).abs() < 0.1, "{}", e.neighbors);
        // Measured: 20 MB resident; the estimate is meant to be above it, and not by 10×.
        let mb = e.bytes / (1024.0 * 1024.0);
        assert!(mb > 20.0 && mb < 100.0, "{mb} MB");
    }

    #[test]
    fn a_huge_smoothing_length_is_refused_with_the_numbers() {
        let mut p = Params::default();
        p.numerics.h = 1000.0 * p.numerics.dp;
        let e = estimate(&p);
        assert!(e.bytes > 1e12, "{}", e.bytes);
        if available_memory_bytes().is_some() {
            let msg = check_memory(&p).unwrap_err().to_string();
            assert!(
                msg.contains("available") && msg.contains("neighbours"),
                "{msg}"
            );
        }
        assert!(check_memory(&Params::default()).is_ok());
    }
}
