//! The dam break's measures (`mlsph::fluid::diagnostics`): the free-surface column gauge on a
//! flat surface and on thin films, and the density noise.

use mlsph::cases::dam_break::water_column;
use mlsph::cases::dam_break::{GAUGE_X_OVER_A, measure};
use mlsph::fluid::diagnostics::{density_noise, main_body, main_body_and_noise, surface_gauge};
use mlsph::fluid::{Params, State};
use mlsph::neighbors::{cell_list, cell_list_unsorted};

/// The paper's column at rest (Δp = 0.0125 m, h = 1.6 Δp), on its lattice.
fn column() -> (Params, State<f64>) {
    let p = Params::default();
    let s = water_column::<f64, 2>(&p);
    (p, s)
}

/// A fixed linear congruential generator from `seed`: uniform numbers on `[0, 1)`, the same
/// on every machine.
fn lcg(seed: u64) -> impl FnMut() -> f64 {
    let mut x = seed;
    move || {
        x = x
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (x >> 11) as f64 / (1u64 << 53) as f64
    }
}

/// The column with a detached film (`add_film(3.0, 2, 0.2, 0.6)`), each particle's density
/// moved by up to ±10⁻³ ρ₀ and its coordinate `axis` by up to ±`jitter`/2 · Δp, both from one
/// draw of `lcg(seed)`.
fn noisy_column_with_film(seed: u64, axis: usize, jitter: f64) -> (Params, State<f64>) {
    let (p, mut s) = column();
    add_film(&mut s, &p, 3.0, 2, 0.2, 0.6);
    let mut uniform = lcg(seed);
    for (r, xp) in s.rho.iter_mut().zip(s.pos.iter_mut()) {
        let u = uniform();
        *r += p.physics.rho0 * 1e-3 * (2.0 * u - 1.0);
        xp[axis] += jitter * p.numerics.dp * (u - 0.5);
    }
    (p, s)
}

/// Adds a vertical lattice film `cols` particles thick, its first column at `x0`, from `y0` to
/// `y1`, with the density and volume of the surface (`ρ_0`, `Δp²`).
fn add_film(s: &mut State<f64>, p: &Params, x0: f64, cols: usize, y0: f64, y1: f64) {
    let rows = ((y1 - y0) / p.numerics.dp).round() as usize;
    for c in 0..cols {
        for r in 0..rows {
            s.pos.push([
                x0 + c as f64 * p.numerics.dp,
                y0 + (r as f64 + 0.5) * p.numerics.dp,
            ]);
            s.vel.push([0.0; 2]);
            s.rho.push(p.physics.rho0);
            s.mass.push(p.physics.rho0 * p.numerics.dp * p.numerics.dp);
            s.id.push(s.id.len() as u32);
        }
    }
}

/// On the flat free surface of the column at rest the gauge reads the true height `H_0 = 2 m`
/// within its scan step `Δp/4` (the limit the gauge's definition allows; the particles stand for
/// cells of `Δp`, the top row at `H_0 − Δp/2`), at both gauge lines and at a line between lattice
/// columns.
#[test]
fn the_gauge_reads_a_flat_surface_within_a_quarter_spacing() {
    let (p, s) = column();
    for x in [
        GAUGE_X_OVER_A * p.case.column_width,
        2.0 * p.numerics.h,
        0.5 * p.case.column_width,
    ] {
        let y = surface_gauge(&s, x, p.numerics.h, p.numerics.dp);
        eprintln!(
            "flat surface, gauge at x = {x:.4} m: {y:.5} m (H0 = {})",
            p.case.column_height
        );
        assert!(
            (y - p.case.column_height).abs() <= 0.25 * p.numerics.dp,
            "gauge at x = {x}: {y} vs {}",
            p.case.column_height
        );
    }
    // A shallower column (a different top-row position relative to the scan grid).
    let q = {
        let mut p = Params::default();
        // The solver settings this test was written with (the default before it became the
        // shipped experiments/dam_break.toml).
        p.mls.solver = mlsph::solve::SolverKind::Ldlt;
        p.mls.epsilon = None;
        p.case.column_height = 0.83 * 2.0;
        p
    };
    let s = water_column::<f64, 2>(&q);
    let h_true = (q.case.column_height / q.numerics.dp).round() * q.numerics.dp;
    let y = surface_gauge(&s, GAUGE_X_OVER_A, q.numerics.h, q.numerics.dp);
    assert!(
        (y - h_true).abs() <= 0.25 * q.numerics.dp,
        "{y} vs {h_true}"
    );
}

/// A film one particle thick standing 0.5 m above the surface, centred on the gauge line, does
/// not count: the kernel-weighted volume along it is ≈ 0.47 < 1/2, so the gauge stops where the
/// film's root leaves the surface's kernel, within `h` of the surface (measured 1.2 Δp above
/// it), not at the film's top 0.5 m higher. A film one or two particles thick clinging to the
/// wall (at x = Δp/2, 3Δp/2), seen by the near-wall gauge at 2h, and a sheet two particles thick
/// separated from the surface by a gap of 2h (the scan stops at the first surface) do not move
/// the reading beyond the scan step Δp/4.
#[test]
fn thin_films_do_not_count() {
    let (p, base) = column();
    let h0 = p.case.column_height;
    let xg = GAUGE_X_OVER_A * p.case.column_width;
    // The lattice column nearest the gauge line, so the film sits on it.
    let x_film = ((xg / p.numerics.dp).floor() + 0.5) * p.numerics.dp;
    let mut s = base.clone();
    add_film(&mut s, &p, x_film, 1, h0, h0 + 0.5);
    let y = surface_gauge(&s, x_film, p.numerics.h, p.numerics.dp);
    eprintln!("one-particle film on the line: gauge {y:.4} m");
    assert!((y - h0).abs() <= p.numerics.h, "{y}");

    for cols in [1, 2] {
        let mut s = base.clone();
        // Replace nothing: the film stands on the column top along the wall.
        add_film(&mut s, &p, 0.5 * p.numerics.dp, cols, h0, h0 + 0.5);
        let y = surface_gauge(&s, 2.0 * p.numerics.h, p.numerics.h, p.numerics.dp);
        eprintln!("wall film {cols} thick, gauge at 2h: {y:.4} m");
        assert!((y - h0).abs() <= 0.25 * p.numerics.dp, "{cols}: {y}");
    }

    let mut s = base.clone();
    let gap = 2.0 * p.numerics.h;
    for r in 0..2 {
        for c in 0..(p.case.column_width / p.numerics.dp) as usize {
            s.pos.push([
                (c as f64 + 0.5) * p.numerics.dp,
                h0 + gap + (r as f64 + 0.5) * p.numerics.dp,
            ]);
            s.vel.push([0.0; 2]);
            s.rho.push(p.physics.rho0);
            s.mass.push(p.physics.rho0 * p.numerics.dp * p.numerics.dp);
            s.id.push(s.id.len() as u32);
        }
    }
    let y = surface_gauge(&s, xg, p.numerics.h, p.numerics.dp);
    eprintln!("sheet above a gap of 2h: gauge {y:.4} m");
    assert!((y - h0).abs() <= 0.25 * p.numerics.dp, "{y}");
}

/// What the gauge is not blind to: a film two particles thick centred on the line fills ≈ 78 %
/// of the kernel there and reads as fluid (the gauge measures the surface of whatever fluid
/// stands on its line; the 0.2 a placement keeps it away from the wall film).
#[test]
fn a_film_two_particles_thick_on_the_line_counts() {
    let (p, base) = column();
    let h0 = p.case.column_height;
    let xg = GAUGE_X_OVER_A * p.case.column_width;
    let x_film = ((xg / p.numerics.dp).floor() + 0.5) * p.numerics.dp;
    let mut s = base.clone();
    add_film(&mut s, &p, x_film, 2, h0, h0 + 0.5);
    let y = surface_gauge(
        &s,
        x_film + 0.5 * p.numerics.dp,
        p.numerics.h,
        p.numerics.dp,
    );
    eprintln!("two-particle film on the line: gauge {y:.4} m");
    assert!(y > h0 + 0.4, "{y}");
}

/// No fluid on the line: the gauge reads 0.
#[test]
fn the_gauge_reads_zero_without_fluid() {
    let (p, s) = column();
    assert_eq!(surface_gauge(&s, 2.5, p.numerics.h, p.numerics.dp), 0.0);
}

/// The density noise of the hydrostatic column is the Shepard filter's error on a smooth
/// profile: O(h²) inside (the profile is nearly linear) plus the truncated support at the
/// surface and walls. It must be small (below 1e-4 ρ₀: the column's whole density range is
/// 1.4e-2 ρ₀), and random noise of amplitude 1e-3 ρ₀ added to every particle must show up at
/// about its own size (between 0.5e-3 and 1.5e-3: the Shepard mean removes a few per cent of it).
#[test]
fn density_noise_measures_particle_noise() {
    let (p, s) = column();
    let nl = cell_list(&s.pos, 2.0 * p.numerics.h).unwrap();
    let body = main_body(&s, &nl, 1.5 * p.numerics.dp);
    let quiet = density_noise(&s, &nl, &body, p.numerics.h, p.physics.rho0);
    eprintln!("hydrostatic column: density noise {quiet:.3e}");
    assert!(quiet < 1e-4, "{quiet}");
    let mut noisy = s.clone();
    let mut uniform = lcg(12345);
    for r in noisy.rho.iter_mut() {
        // Uniform on ±√3·10⁻³ ρ₀, an RMS of 10⁻³ ρ₀.
        let u = uniform();
        *r += p.physics.rho0 * 1e-3 * (2.0 * u - 1.0) * 3f64.sqrt();
    }
    let loud = density_noise(&noisy, &nl, &body, p.numerics.h, p.physics.rho0);
    eprintln!("with 1e-3 noise: {loud:.3e}");
    assert!((0.5e-3..1.5e-3).contains(&loud), "{loud}");
    // `measure` reports the same number.
    let m = measure(&noisy, &nl, &p);
    assert_eq!(m.density_noise, loud);
    assert!((m.column - 1.0).abs() <= 0.25 * p.numerics.dp / p.case.column_height);
}

/// `main_body_and_noise` (one pass over the list, as `measure` uses it) gives exactly the mask
/// of `main_body` and the number of `density_noise` over it: on a noisy column with a detached
/// film (so that the body is not everything), with the sorted list of radius `2h` and with the
/// fluid's kind of list (centre first, then larger and smaller indices) reaching beyond `2h`.
/// Exact equality: the same distances, links and sums in the same order.
#[test]
fn main_body_and_noise_in_one_pass_equals_the_two_measures() {
    let (p, s) = noisy_column_with_film(777, 0, 0.1);
    let (h, dp, rho0) = (p.numerics.h, p.numerics.dp, p.physics.rho0);
    for nl in [
        cell_list(&s.pos, 2.0 * h).unwrap(),
        cell_list_unsorted(&s.pos, 2.6 * h).unwrap(),
    ] {
        let body = main_body(&s, &nl, 1.5 * dp);
        let film = body.iter().filter(|&&b| !b).count();
        assert!(film > 0 && film < s.len() / 2, "{film} outside the body");
        let noise = density_noise(&s, &nl, &body, h, rho0);
        let (body1, noise1) = main_body_and_noise(&s, &nl, 1.5 * dp, h, rho0);
        assert_eq!(body1, body);
        assert_eq!(noise1.to_bits(), noise.to_bits());
    }
}

/// The density noise against its definition, summed row by row from the plain kernel:
/// `ρ̄_i = Σ_j m_j W_ij / Σ_j V_j W_ij` over the fluid particles within `2h` (`i` included), then
/// the RMS of `(ρ_i − ρ̄_i)/ρ_0` over the main body. `density_noise` drops the kernel's
/// normaliser (it cancels) and skips the entries beyond `2h` by a zero weight, so the two agree
/// to rounding: within 1e-9 of the value, far below the 5e-4 noise measured (on a noisy,
/// jittered column with a detached film, with the sorted list of radius `2h` and with the
/// fluid's list reaching beyond `2h`, ghosts absent).
#[test]
fn density_noise_equals_its_definition_summed_by_rows() {
    use mlsph::fluid::forces::FluidKernel;
    use mlsph::kernel::Kernel;
    let (p, s) = noisy_column_with_film(4242, 1, 0.2);
    let (h, dp, rho0) = (p.numerics.h, p.numerics.dp, p.physics.rho0);
    let sorted = cell_list(&s.pos, 2.0 * h).unwrap();
    let body = main_body(&s, &sorted, 1.5 * dp);
    let (mut sum, mut count) = (0.0f64, 0usize);
    for i in (0..s.len()).filter(|&i| body[i]) {
        let (mut num, mut den) = (0.0, 0.0);
        for &j in sorted.neighbors(i) {
            let j = j as usize;
            let r =
                ((s.pos[i][0] - s.pos[j][0]).powi(2) + (s.pos[i][1] - s.pos[j][1]).powi(2)).sqrt();
            let w = FluidKernel::value::<f64, 2>(r, h);
            num += s.mass[j] * w;
            den += s.mass[j] / s.rho[j] * w;
        }
        sum += ((s.rho[i] - num / den) / rho0).powi(2);
        count += 1;
    }
    let reference = (sum / count as f64).sqrt();
    // The noise added has an RMS of 1e-3 / √3 ≈ 5.8e-4 ρ₀, a few per cent of which the Shepard
    // mean removes.
    assert!(reference > 3e-4, "the noise is measurable: {reference}");
    for nl in [sorted.clone(), cell_list_unsorted(&s.pos, 2.6 * h).unwrap()] {
        let noise = density_noise(&s, &nl, &body, h, rho0);
        assert!(
            (noise - reference).abs() <= 1e-9 * reference,
            "{noise} against {reference}"
        );
    }
}

/// `measure`'s largest speed is the largest `|v|` of any particle, exactly (a 3-4-5 velocity
/// against smaller ones: one square root of a sum of squares, no rounding in between).
#[test]
fn measure_reports_the_largest_speed() {
    let (p, mut s) = column();
    for (k, v) in s.vel.iter_mut().enumerate() {
        *v = [0.001 * (k % 7) as f64, -0.002];
    }
    s.vel[1234] = [3.0, -4.0];
    let nl = cell_list(&s.pos, 2.0 * p.numerics.h).unwrap();
    assert_eq!(measure(&s, &nl, &p).max_speed, 5.0);
}

/// `summary.json`'s peaks: the largest density ratio and Mach number `|v|/c_s` over the
/// samples, each with the time of the first sample that holds it (exact: a division and
/// comparisons of the given numbers).
#[test]
fn the_summary_gives_the_peaks_and_their_times() {
    use mlsph::cases::dam_break::{RunRecord, Sample, summary_of};
    let p = Params::default();
    let sample = |t: f64, rho: f64, v: f64| Sample {
        t,
        max_density_ratio: rho,
        max_speed: v,
        ..Sample::default()
    };
    let series = [
        sample(0.0, 1.0, 0.0),
        sample(0.1, 1.3, 10.0),
        sample(0.2, 1.1, 25.0),
        sample(0.3, 1.3, 25.0),
    ];
    let rec = RunRecord {
        backend: "cpu",
        adapter: None,
        precision: "f64",
        n_fluid: 1,
        time: 0.3,
        steps: 3,
        counters: Default::default(),
        mass: 1.0,
        mass0: 1.0,
        wall: 1.0,
        min_dt: 1e-4,
        diagnostics: 0.0,
        counters_at: vec![],
        cpu_steal: None,
        interleaved: false,
    };
    let s = summary_of(&p, rec, &series, None);
    assert_eq!((s.max_density_ratio, s.max_density_t), (1.3, 0.1));
    assert_eq!(s.max_mach, 25.0 / p.sound_speed());
    assert_eq!(s.max_mach_t, 0.2);
}
