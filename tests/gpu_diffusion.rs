//! The density-diffusion term on the GPU against the CPU (f32, Mesa's software Vulkan device in
//! CI; without an adapter these tests print why and pass, unless `MLSPH_REQUIRE_GPU=1`). Each
//! test states its tolerance and what it measured.

use mlsph::cases::dam_break::water_column;
use mlsph::fluid::{DensityDiffusion, Method, Params, Simulation, State};
use mlsph::gpu::GpuSimulation;
use mlsph::gpu::device::test_context;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

mod common;
use common::{by_id, coarse, cpu_derivatives};

/// `p` with the density diffusion `d` (δ as in `p`).
fn with_diffusion(p: &Params, d: DensityDiffusion) -> Params {
    let mut q = p.clone();
    q.numerics.density_diffusion = d;
    q
}

/// The coarse column (hydrostatic, at rest) with ±1 kg/m³ of random density noise (0.1 %, some
/// 16 times the hydrostatic difference between two rows), the masses kept: a density that the
/// diffusion acts on, for both forms, everywhere, walls and free surface included.
fn perturbed_column(p: &Params, seed: u64) -> State<f32> {
    let mut s = water_column::<f32, 2>(p);
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    for r in &mut s.rho {
        *r += rng.random_range(-1.0..1.0f32);
    }
    s
}

/// The largest `|gpu_i − cpu_i| / (|cpu_i| + median_j |cpu_j|)` (as [`assert_close_rows`], for
/// one column), and that median.
fn worst_relative(gpu: &[f32], cpu: &[f32]) -> (f32, f32) {
    let mut mags: Vec<f32> = cpu.iter().map(|c| c.abs()).collect();
    mags.sort_by(f32::total_cmp);
    let med = mags[mags.len() / 2];
    let typical = med.max(1e-6);
    let worst = gpu
        .iter()
        .zip(cpu)
        .map(|(g, c)| (g - c).abs() / (c.abs() + typical))
        .fold(0.0f32, f32::max);
    (worst, med)
}

#[test]
fn density_diffusion_matches_the_cpu() {
    let Some(ctx) = test_context() else { return };
    for m in Method::ALL {
        let p = coarse(m);
        // Two states whose density is not hydrostatic: the perturbed column at rest, and the
        // (unperturbed) dam break after 30 CPU steps without diffusion (t ≈ 5.6 ms: the
        // collapse has begun, and the pressure waves of the start are in the density).
        let mut after = Simulation::<f32>::new(
            with_diffusion(&p, DensityDiffusion::None),
            water_column::<f32, 2>(&p),
        )
        .unwrap();
        for _ in 0..30 {
            after.step().unwrap();
        }
        for (what, s) in [
            ("perturbed column", perturbed_column(&p, 41)),
            ("30 steps", after.state.clone()),
        ] {
            let off = with_diffusion(&p, DensityDiffusion::None);
            let (cpu_off, _) = cpu_derivatives(&off, &s);
            let mut gpu = GpuSimulation::new(&ctx, &off, &s).unwrap();
            assert_eq!(gpu.sp.diffusion, 0);
            let (gpu_off, _) = gpu.derivatives().unwrap();
            for (d, code) in [
                (DensityDiffusion::Molteni, 1),
                (DensityDiffusion::Fourtakas, 2),
            ] {
                let on = with_diffusion(&p, d);
                let label = format!("{} {} {what}", m.name(), d.name());
                let (cpu, cmax) = cpu_derivatives(&on, &s);
                let mut gpu = GpuSimulation::new(&ctx, &on, &s).unwrap();
                assert_eq!((gpu.sp.diffusion, gpu.sp.delta), (code, 0.1));
                let (g, gmax) = gpu.derivatives().unwrap();
                // dρ/dt with the tolerance of the tests without diffusion, 1e-4 (|cpu_i| +
                // median |cpu|) (measured ≤ 4e-6). The accelerations (untouched by the
                // diffusion) within 1e-3 (|cpu_i| + g) (measured ≤ 3.6e-4): these states are
                // near hydrostatic balance, with an absolute GPU − CPU floor of ~4e-3 m/s²
                // (measured, every method, with and without diffusion), 1e-2 of the median |a|
                // (0.3 m/s² after 30 steps). Our estimate of its source: the f32 Tait pressure,
                // powf on the CPU and repeated squaring on the GPU, differs by a few ulp of
                // B (ρ/ρ₀)^γ, ~0.1 Pa, and 0.1 Pa / (ρ Δp) ≈ 4e-3 m/s².
                let drho = |r: &[[f32; 3]]| -> Vec<f32> { r.iter().map(|x| x[2]).collect() };
                let (worst, _) = worst_relative(&drho(&g), &drho(&cpu));
                eprintln!("{label}: dρ/dt: worst relative difference {worst:.2e}");
                assert!(
                    worst <= 1e-4,
                    "{label}: dρ/dt differs by {worst:e} (relative)"
                );
                let g0 = p.physics.gravity as f32;
                let worst_a = g
                    .iter()
                    .zip(&cpu)
                    .flat_map(|(a, b)| (0..2).map(move |c| (a[c] - b[c]).abs() / (b[c].abs() + g0)))
                    .fold(0.0f32, f32::max);
                eprintln!("{label}: accelerations: worst difference {worst_a:.2e} (|a| + g)");
                assert!(
                    worst_a <= 1e-3,
                    "{label}: accelerations differ by {worst_a:e}"
                );
                for k in 0..4 {
                    let rel = (gmax[k] - cmax[k]).abs() / cmax[k].abs().max(1e-6);
                    eprintln!("{label}: maximum {k}: relative difference {rel:.2e}");
                    assert!(
                        rel < 1e-3,
                        "{label}: maximum {k}: {} vs {}",
                        gmax[k],
                        cmax[k]
                    );
                }
                // The diffusion term alone, D_i = dρ_i/dt (on) − dρ_i/dt (off), on each side:
                // not swamped by the method's own dρ/dt, so an error in D (a ghost let in, a
                // wrong sign or factor) cannot hide inside the 1e-4 of the total. Within
                // 2e-4 (|D_cpu,i| + median |D_cpu|) (measured ≤ 2.1e-5): D is a difference of two
                // f32 rates, so it carries the rounding of the total (|dρ/dt| up to ~10³
                // kg/m³/s, an ulp of 6e-5), against a median |D| of ~3 kg/m³/s after 30 steps.
                let part = |a: &[[f32; 3]], b: &[[f32; 3]]| -> Vec<f32> {
                    a.iter().zip(b).map(|(x, y)| x[2] - y[2]).collect()
                };
                let (dg, dc) = (part(&g, &gpu_off), part(&cpu, &cpu_off));
                let (worst, med) = worst_relative(&dg, &dc);
                let top = dc.iter().fold(0.0f32, |m, d| m.max(d.abs()));
                assert!(med > 0.0, "{label}: no diffusion on the CPU");
                eprintln!(
                    "{label}: |D| median {med:.3e}, largest {top:.3e} kg/m³/s; \
                     D alone: worst relative difference {worst:.2e}"
                );
                assert!(worst <= 2e-4, "{label}: D differs by {worst:e} (relative)");
            }
        }
    }
}

#[test]
fn mls_dam_break_with_the_default_diffusion_takes_steps_like_the_cpu() {
    let Some(ctx) = test_context() else { return };
    let p = coarse(Method::Mls);
    assert_eq!(
        p.diffusion(),
        DensityDiffusion::Fourtakas,
        "the default for mls"
    );
    let steps = 40;
    let s0 = water_column::<f32, 2>(&p);
    let mut cpu = Simulation::<f32>::new(p.clone(), s0.clone()).unwrap();
    // The same run without diffusion, to size what the diffusion does in these steps.
    let mut plain =
        Simulation::<f32>::new(with_diffusion(&p, DensityDiffusion::None), s0.clone()).unwrap();
    let mut gpu = GpuSimulation::new(&ctx, &p, &s0).unwrap();
    assert_eq!(gpu.sp.diffusion, 2);
    for _ in 0..steps {
        cpu.step().unwrap();
        plain.step().unwrap();
    }
    assert_eq!(gpu.run_batch(steps, p.case.t_end).unwrap(), steps as usize);
    // The clock within 1e-4 relative (as one step of the SPH test above; measured 6e-8).
    let dt_rel = (gpu.time - cpu.time).abs() / cpu.time;
    eprintln!("mls fourtakas, {steps} steps: clock relative difference {dt_rel:.2e}");
    assert!(dt_rel < 1e-4, "t {} vs {}", gpu.time, cpu.time);
    let gs = gpu.read_state().unwrap();
    let rho = |s: &State<f32>| {
        let mut out = vec![0.0f32; s.len()];
        for (k, &id) in s.id.iter().enumerate() {
            out[id as usize] = s.rho[k];
        }
        out
    };
    let (rg, rc, rp) = (rho(&gs), rho(&cpu.state), rho(&plain.state));
    let max_diff = |a: &[f32], b: &[f32]| {
        a.iter()
            .zip(b)
            .map(|(x, y)| (x - y).abs())
            .fold(0.0f32, f32::max)
    };
    let (d_gpu, d_diff) = (max_diff(&rg, &rc), max_diff(&rc, &rp));
    let (a, b) = (by_id(&gs), by_id(&cpu.state));
    let worst = a
        .iter()
        .zip(&b)
        .map(|(x, y)| (x[0] - y[0]).hypot(x[1] - y[1]))
        .fold(0.0f32, f32::max);
    eprintln!(
        "mls fourtakas, {steps} steps, t = {:.4} s: worst particle {worst:e} m; density: \
         gpu − cpu up to {d_gpu:.3e}, the diffusion's own effect up to {d_diff:.3e} kg/m³",
        gpu.time
    );
    // Positions within 1e-3 Δp (measured 1e-5 Δp: 40 steps are still far from the chaotic
    // splash). The diffusion changes some densities by over 1 kg/m³ in these steps (measured
    // 2.8, at the free surface), and the GPU reproduces that to 2e-3 of it (measured 9e-5: the
    // GPU − CPU difference is the f32 rounding of ρ ≈ 1000, an ulp of 6e-5, over 40 steps).
    assert!(worst < 1e-3 * p.numerics.dp as f32, "{worst:e} m off");
    assert!(
        d_diff > 1.0,
        "the diffusion changed the density by only {d_diff:e} kg/m³"
    );
    assert!(
        d_gpu < 2e-3 * d_diff,
        "density: gpu − cpu {d_gpu:e}, the diffusion's effect {d_diff:e} kg/m³"
    );
}
