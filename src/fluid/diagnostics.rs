//! Measures of a particle state that any case can use.
//!
//! - **Main body** ([`main_body`]): particles are linked when closer than a link length
//!   (`1.5 Δp` in the dam break); the main body is the largest connected cluster, so droplets and
//!   sprays that separated from it do not count.
//! - **Free-surface gauge** ([`surface_gauge`]) on a vertical line `x = x_g`: the fluid's
//!   kernel-weighted volume fraction
//!
//!   `s(y) = Σ_j V_j W(|(x_g, y) − x_j|, h)`, `V_j = m_j/ρ_j`,
//!
//!   over the fluid particles only (no ghosts) is evaluated upwards from `y = 0` in steps of
//!   `Δp/4`; the surface is the first height where `s` falls below `1/2` after having been at
//!   or above it, interpolated linearly between the two steps. `s = 1` inside the fluid and
//!   `≈ 1/2` on a flat free surface (half the kernel's support is filled), so the gauge reads
//!   the surface, not the highest particle, and a sheet or drop above a gap does not count.
//!   A film one particle thick standing on the gauge line has `s ≈ 0.47` at the line and does
//!   not count; one two particles thick has `s ≈ 0.78` there and does (it is fluid over most of
//!   the kernel's support; tests/gauges.rs).
//! - **Density noise** ([`density_noise`]): the RMS over a mask (the main body) of
//!   `(ρ_i − ρ̄_i)/ρ_0`, with `ρ̄_i` the Shepard-smoothed density
//!   `Σ_j m_j W_ij / Σ_j V_j W_ij` over the fluid neighbours within `2h` (`i` included). It
//!   vanishes for a density field that is linear over a kernel support (a hydrostatic column, to
//!   `O(h²)`) wherever that support's fluid neighbourhood is symmetric, and measures the
//!   particle-to-particle noise the paper's Figures 1–3 show. Where it is one-sided (the free
//!   surface, and the floor, whose ghosts do not count), a linear field leaves its gradient times
//!   the neighbourhood's weighted mean offset: 0.405 Δp on the top row of a lattice at
//!   `h = 1.6 Δp`, 0.060 Δp on the second, so that the hydrostatic gradient `ρ₀ g / c²` leaves
//!   `1.3·10⁻⁵` on the top and bottom rows of the paper's column and about `1.4·10⁻⁶` in the RMS
//!   over it, a tenth of the smallest value the report measures (direct MLS at t = 0.01 s).
//!
//!   Its sums run row by row, over every neighbour. A pair-once form was measured and not kept:
//!   each pair `j > i` of a row's upper part weighed once and added to both particles' sums (in
//!   16 fixed chunks, each chunk's sums reaching past its particles, then added up per
//!   particle in chunk order). It reads half the list's entries, agreed with the row sums to
//!   rounding, and was slower: 1.46–1.63 ms against 1.19–1.26 ms per density-noise pass of the
//!   paper's case after 2 000 steps (`examples/phase_timing`, two runs of each build
//!   alternated, 2 threads; December 2026). The scattered adds to `j` cost more than the
//!   distances and kernel values they save.
//! - **Crossing times** ([`crossing_time`]) of a sampled series, linearly interpolated.
//!
//! The dam break's own measures (front, the three column readings, the wall layer) are in
//! `crate::cases::dam_break::gauges`.

use super::forces::FluidKernel;
use super::state::State;
use crate::Real;
use crate::kernel::Kernel;
use crate::neighbors::NeighborList;

/// The threshold of the free-surface gauge: half the kernel's support filled.
pub const GAUGE_THRESHOLD: f64 = 0.5;

/// The free-surface gauge on the vertical line `x = x_g` of a 2D state (see the module docs):
/// [`surface_gauge_at`] on that line.
pub fn surface_gauge<T: Real>(state: &State<T, 2>, x_g: f64, h: f64, dp: f64) -> f64 {
    surface_gauge_at(state, &[x_g, 0.0], h, dp)
}

/// The free-surface gauge on the vertical line through `line` (its `y`, axis 1, is ignored; in
/// 3D the line stands at `(line[0], ·, line[2])`): the height (m) where
/// `s(y) = Σ_j V_j W(|(x_g, y) − x_j|, h)` first falls below [`GAUGE_THRESHOLD`] after having
/// been at or above it, scanning upwards from `y = 0` in steps of `Δp/4`; 0 when `s` never
/// reaches the threshold (no fluid on the line).
pub fn surface_gauge_at<T: Real, const D: usize>(
    state: &State<T, D>,
    line: &[f64; D],
    h: f64,
    dp: f64,
) -> f64 {
    let r = FluidKernel::radius(h);
    // The particles within the support of the line, binned by height (bins of one support).
    let mut y_top = 0.0f64;
    let mut band: Vec<(f64, f64, f64)> = vec![];
    for k in 0..state.len() {
        let x = &state.pos[k];
        let y = x[1].f64();
        let mut dx2 = 0.0;
        for a in (0..D).filter(|&a| a != 1) {
            let d = x[a].f64() - line[a];
            dx2 += d * d;
        }
        if dx2.sqrt() < r && y.is_finite() {
            band.push((dx2, y, (state.mass[k] / state.rho[k]).f64()));
            y_top = y_top.max(y);
        }
    }
    if band.is_empty() {
        return 0.0;
    }
    let nbins = (y_top / r).floor().max(0.0) as usize + 2;
    let mut bins: Vec<Vec<(f64, f64, f64)>> = vec![vec![]; nbins];
    for &(dx2, y, v) in &band {
        let b = ((y.max(0.0) / r).floor() as usize).min(nbins - 1);
        bins[b].push((dx2, y, v));
    }
    let s_at = |y: f64| -> f64 {
        let b = (y / r).floor() as isize;
        let mut s = 0.0;
        for bb in (b - 1).max(0)..=(b + 1).min(nbins as isize - 1) {
            for &(dx2, yj, v) in &bins[bb as usize] {
                let d = (dx2 + (y - yj) * (y - yj)).sqrt();
                if d < r {
                    s += v * FluidKernel::value::<f64, D>(d, h);
                }
            }
        }
        s
    };
    let step = 0.25 * dp;
    let steps = ((y_top + r) / step).ceil() as usize + 1;
    let mut armed = false;
    let (mut y0, mut s0) = (0.0, s_at(0.0));
    armed |= s0 >= GAUGE_THRESHOLD;
    for k in 1..=steps {
        let y1 = k as f64 * step;
        let s1 = s_at(y1);
        if armed && s1 < GAUGE_THRESHOLD {
            let f = (s0 - GAUGE_THRESHOLD) / (s0 - s1);
            return y0 + f.clamp(0.0, 1.0) * step;
        }
        armed |= s1 >= GAUGE_THRESHOLD;
        (y0, s0) = (y1, s1);
    }
    0.0
}

/// RMS over the particles of `mask` of `(ρ_i − ρ̄_i)/ρ_0`, `ρ̄_i` the Shepard-smoothed density
/// over the fluid neighbours within `2h` (rows of `nl` beyond `state.len()`, and neighbours
/// `j ≥ state.len()`, i.e. ghosts, are ignored; the list must reach `2h`).
pub fn density_noise<T: Real, const D: usize>(
    state: &State<T, D>,
    nl: &NeighborList,
    mask: &[bool],
    h: f64,
    rho0: f64,
) -> f64 {
    let noise = Noise::new(state, h, rho0);
    let chunks = row_pass(state, nl, None, Some((&noise, Some(mask))));
    noise_rms(mask, &chunks)
}

/// [`main_body`] and [`density_noise`] over it, from one pass over the rows of `nl` (the
/// distances computed once, the list read once): the same mask and the same number as the two
/// calls. The dam break's diagnostics use it.
pub fn main_body_and_noise<T: Real, const D: usize>(
    state: &State<T, D>,
    nl: &NeighborList,
    link: f64,
    h: f64,
    rho0: f64,
) -> (Vec<bool>, f64) {
    let noise = Noise::new(state, h, rho0);
    let chunks = row_pass(state, nl, Some(link), Some((&noise, None)));
    let body = body_of_links(state.len(), &chunks);
    let rms = noise_rms(&body, &chunks);
    (body, rms)
}

/// The RMS of the deviations of the particles of `mask` (summed serially in index order: the
/// same bits for any thread count); 0 when there are none.
fn noise_rms(mask: &[bool], chunks: &[RowsOut]) -> f64 {
    let (mut sum, mut count) = (0.0f64, 0usize);
    let devs = chunks.iter().flat_map(|c| c.devs.iter());
    for (&keep, d) in mask.iter().zip(devs) {
        if let (true, Some(d)) = (keep, d) {
            sum += d * d;
            count += 1;
        }
    }
    if count == 0 {
        0.0
    } else {
        (sum / count as f64).sqrt()
    }
}

/// The constants of the density deviations `(ρ_i − ρ̄_i)/ρ_0` ([`density_noise`]).
struct Noise {
    /// The volumes `m_j/ρ_j`.
    vol: Vec<f64>,
    /// `(2h)²`.
    r2: f64,
    inv_h: f64,
    /// `w(0)`.
    w0: f64,
    rho0: f64,
}

impl Noise {
    fn new<T: Real, const D: usize>(state: &State<T, D>, h: f64, rho0: f64) -> Self {
        use rayon::prelude::*;
        // ρ̄_i = Σ_j m_j W_ij / Σ_j V_j W_ij: the kernel's normaliser σ_D / h^D cancels, so the
        // sums take w(r/h) alone.
        let vol = (0..state.len())
            .into_par_iter()
            .with_min_len(4096)
            .map(|k| (state.mass[k] / state.rho[k]).f64())
            .collect();
        Noise {
            vol,
            r2: FluidKernel::radius(h).powi(2),
            inv_h: 1.0 / h,
            w0: FluidKernel::w(0.0f64),
            rho0,
        }
    }
}

/// What [`row_pass`] finds for a chunk of particles: the links `(i, j)`, `i < j`, in row order,
/// and the density deviation of each particle (`None` where it was not asked for, or the
/// Shepard sum of the volumes is not positive).
#[derive(Default)]
struct RowsOut {
    links: Vec<(u32, u32)>,
    devs: Vec<Option<f64>>,
}

/// Particles per chunk of [`row_pass`].
const ROW_CHUNK: usize = 256;

/// One pass over the rows of the fluid particles of `nl`, in parallel over chunks of
/// [`ROW_CHUNK`] particles, the chunks' results in particle order: the links shorter than
/// `link` (when given), and the density deviations (when `noise` is given; only for the
/// particles of its mask, when it has one).
fn row_pass<T: Real, const D: usize>(
    state: &State<T, D>,
    nl: &NeighborList,
    link: Option<f64>,
    noise: Option<(&Noise, Option<&[bool]>)>,
) -> Vec<RowsOut> {
    use rayon::prelude::*;
    let m = state.len().min(nl.len());
    (0..m.div_ceil(ROW_CHUNK))
        .into_par_iter()
        .map_init(
            || (Vec::new(), Vec::new()),
            |(d2, w), c| {
                // Compiled for AVX2 where the CPU has it (`crate::wide`: the same bits).
                crate::wide::run(RowChunk {
                    state,
                    nl,
                    rows: c * ROW_CHUNK..((c + 1) * ROW_CHUNK).min(m),
                    l2: link.map(|l| l * l),
                    noise,
                    d2,
                    w,
                })
            },
        )
        .collect()
}

/// A chunk of [`row_pass`], as a [`crate::wide::Task`].
struct RowChunk<'a, T, const D: usize> {
    state: &'a State<T, D>,
    nl: &'a NeighborList,
    rows: std::ops::Range<usize>,
    /// The squared link length, when links are asked for.
    l2: Option<f64>,
    noise: Option<(&'a Noise, Option<&'a [bool]>)>,
    /// Scratch: the squared distances of a row, and its weights.
    d2: &'a mut Vec<f64>,
    w: &'a mut Vec<f64>,
}

impl<T: Real, const D: usize> crate::wide::Task for RowChunk<'_, T, D> {
    type Output = RowsOut;

    #[inline(always)]
    fn call(self) -> RowsOut {
        let RowChunk {
            state,
            nl,
            rows,
            l2,
            noise,
            d2,
            w,
        } = self;
        let n = state.len();
        let mut out = RowsOut::default();
        if noise.is_some() {
            out.devs.reserve(rows.len());
        }
        for i in rows {
            let xi = state.pos[i];
            let want_dev = noise.map(|(_, mask)| mask.is_none_or(|m| m[i]));
            // The whole row for the noise; for links alone its upper part (`j > i` after the
            // centre; the same links in the same order as the whole row tested for `j > i`).
            let row = if want_dev == Some(true) {
                nl.neighbors(i)
            } else if l2.is_some() {
                nl.upper(i)
            } else {
                out.devs.push(None);
                continue;
            };
            // The distances, without branches (a ghost, j ≥ n, reads the last fluid particle
            // and is dropped by the tests below).
            d2.resize(row.len(), 0.0);
            for (d, &j) in d2.iter_mut().zip(row) {
                *d = dist2_f64(&xi, &state.pos[(j as usize).min(n - 1)]);
            }
            if let Some(l2) = l2 {
                // From the row's upper part (`j > i` after the centre, the rows of
                // `cell_list_unsorted`; else the whole row): the same links in the same order
                // as the whole row tested for `j > i`, from half the entries. `upper` is `row`
                // itself or `row[1..]`'s first run.
                let up = if want_dev == Some(true) {
                    nl.upper(i)
                } else {
                    row
                };
                let off = usize::from(up.len() != row.len());
                // Kept without branches (the test is unpredictable once the fluid moves).
                let links = &mut out.links;
                let start = links.len();
                links.resize(start + up.len(), (0, 0));
                let mut k = start;
                for (&j, &d) in up.iter().zip(&d2[off..]) {
                    let jj = j as usize;
                    links[k] = (i as u32, j);
                    k += ((jj > i) & (jj < n) & (d < l2)) as usize;
                }
                links.truncate(k);
            }
            if let Some((noise, _)) = noise {
                let dev = if want_dev == Some(true) {
                    shepard(state, noise, i, row, d2, w)
                        .map(|rho_bar| (state.rho[i].f64() - rho_bar) / noise.rho0)
                } else {
                    None
                };
                out.devs.push(dev);
            }
        }
        out
    }
}

/// The Shepard density `Σ_j m_j w_ij / Σ_j V_j w_ij` of particle `i` over its fluid neighbours
/// within `2h` ([`density_noise`]), from the squared distances `d2` of its row; `w` is
/// scratch. `None` when the sum of the volumes is not positive.
#[inline(always)]
fn shepard<T: Real, const D: usize>(
    state: &State<T, D>,
    noise: &Noise,
    i: usize,
    row: &[u32],
    d2: &[f64],
    w: &mut Vec<f64>,
) -> Option<f64> {
    let n = state.len();
    // The weights, without branches: 0 for a ghost (j ≥ n) and beyond 2h (the list reaches
    // beyond 2h, so the test is unpredictable).
    w.resize(row.len(), 0.0);
    for ((wj, &j), &d) in w.iter_mut().zip(row).zip(d2) {
        let q = d.sqrt() * noise.inv_h;
        let v = FluidKernel::w_inside(q);
        // `q < SUPPORT` too: the kernel's own test, under which `w_inside = w` (d2 < r2 alone
        // lets q round up to just past the support).
        *wj = if (d < noise.r2) & ((j as usize) < n) & (q < FluidKernel::SUPPORT) {
            v
        } else {
            0.0
        };
    }
    // The sums in row order (a zero weight adds +0 to a sum ≥ 0: the same as skipping it).
    let (mut num, mut den) = (0.0f64, 0.0f64);
    let mut self_seen = false;
    for (&j, &wj) in row.iter().zip(w.iter()) {
        let j = j as usize;
        self_seen |= j == i;
        let j = j.min(n - 1);
        num += state.mass[j].f64() * wj;
        den += noise.vol[j] * wj;
    }
    if !self_seen {
        num += state.mass[i].f64() * noise.w0;
        den += noise.vol[i] * noise.w0;
    }
    (den > 0.0).then(|| num / den)
}

/// `|a − b|²` in f64, summed from the first component (`D = 2`: `dx² + dy²`).
#[inline(always)]
fn dist2_f64<T: Real, const D: usize>(a: &[T; D], b: &[T; D]) -> f64 {
    let mut s = (a[0] - b[0]).f64().powi(2);
    for k in 1..D {
        s += (a[k] - b[k]).f64().powi(2);
    }
    s
}

fn find(parent: &mut [u32], mut i: u32) -> u32 {
    while parent[i as usize] != i {
        let p = parent[i as usize];
        parent[i as usize] = parent[p as usize];
        i = p;
    }
    i
}

/// Labels of the largest connected cluster (links shorter than `link`), using the pairs of a
/// neighbour list whose first `state.len()` rows are the fluid particles (ghosts, if any, are
/// ignored). Returns a mask.
pub fn main_body<T: Real, const D: usize>(
    state: &State<T, D>,
    nl: &NeighborList,
    link: f64,
) -> Vec<bool> {
    // The links, found in parallel and kept in row order, then joined serially in that order:
    // the same forest for any thread count. Each pair once, from its smaller index.
    let chunks = row_pass(state, nl, Some(link), None);
    body_of_links(state.len(), &chunks)
}

/// The mask of the largest cluster of `n` particles joined by the links of `chunks`, taken in
/// order (union by the smaller root; ties between clusters of equal size go to the one with the
/// smallest root).
fn body_of_links(n: usize, chunks: &[RowsOut]) -> Vec<bool> {
    let mut parent: Vec<u32> = (0..n as u32).collect();
    for &(i, j) in chunks.iter().flat_map(|c| c.links.iter()) {
        let (ri, rj) = (find(&mut parent, i), find(&mut parent, j));
        if ri != rj {
            // Union by smaller root index: deterministic.
            let (lo, hi) = if ri < rj { (ri, rj) } else { (rj, ri) };
            parent[hi as usize] = lo;
        }
    }
    let mut size = vec![0u32; n];
    let roots: Vec<u32> = (0..n as u32).map(|i| find(&mut parent, i)).collect();
    for &r in &roots {
        size[r as usize] += 1;
    }
    let best = (0..n)
        .max_by_key(|&r| (size[r], std::cmp::Reverse(r)))
        .unwrap_or(0) as u32;
    roots.iter().map(|&r| r == best).collect()
}

/// The largest `x` of the particles of `body`, and their largest `y` within `dp` of the wall
/// `x = 0`, each plus `dp/2` (a particle stands for a cell of width `dp`); 0 when none.
pub fn front_and_wall<T: Real, const D: usize>(
    state: &State<T, D>,
    body: &[bool],
    dp: f64,
) -> (f64, f64) {
    let mut front = 0.0f64;
    let mut wall = 0.0f64;
    for (k, x) in state.pos.iter().enumerate() {
        if !body[k] {
            continue;
        }
        let (px, py) = (x[0].f64(), x[1].f64());
        front = front.max(px + 0.5 * dp);
        if px < dp {
            wall = wall.max(py + 0.5 * dp);
        }
    }
    (front, wall)
}

/// Front, wall column (`column_wall` of `cases::dam_break::measure`), kinetic energy and largest density ratio
/// (`a` = column width, `h0` = column height, `dp` = spacing): the measures that need no `h`.
pub fn sample<T: Real>(
    state: &State<T>,
    nl: &NeighborList,
    dp: f64,
    a: f64,
    h0: f64,
    rho0: f64,
) -> (f64, f64, f64, f64) {
    let body = main_body(state, nl, 1.5 * dp);
    let (front, column) = front_and_wall(state, &body, dp);
    let max_rho = state.rho.iter().fold(0.0f64, |m, r| m.max(r.f64()));
    (
        front / a,
        column / h0,
        state.kinetic_energy(),
        max_rho / rho0,
    )
}

/// The first time a series crosses `value` (upwards when `rising`), linearly interpolated
/// between samples; `None` if it never does.
pub fn crossing_time(series: &[(f64, f64)], value: f64, rising: bool) -> Option<f64> {
    let hit = |v: f64| if rising { v >= value } else { v <= value };
    for w in series.windows(2) {
        let ((t0, v0), (t1, v1)) = (w[0], w[1]);
        if !hit(v0) && hit(v1) {
            let s = if v1 != v0 {
                (value - v0) / (v1 - v0)
            } else {
                1.0
            };
            return Some(t0 + s.clamp(0.0, 1.0) * (t1 - t0));
        }
    }
    match series.first() {
        Some(&(t, v)) if hit(v) => Some(t),
        _ => None,
    }
}
