//! `cargo run --release --example laplacian_3d`: the order-2 MLS Laplacian (Eq. 17) of
//! u = sin(πx) cos(πy) cos(πz) on scattered points of the unit cube, handed over as nalgebra
//! points (as a rapier or salva code holds them), at three resolutions: the error against the
//! exact −3π² u, inside and next to the cube's faces, and its rate (theory: 1 on irregular
//! points; the order-2 gradient, also printed, converges at rate 2).

use mlsph::basis::Quadratic;
use mlsph::cloud::{Field, edge_distance, jittered_lattice};
use mlsph::convergence::fit_rate;
use mlsph::interop::{NalgebraStencil, build_stencil_from_points};
use mlsph::mls::MlsStencil;
use mlsph::operators::StencilOptions;
use nalgebra::Point3;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let (mut lap_in, mut lap_edge, mut grad_in) = (Vec::new(), Vec::new(), Vec::new());
    println!("   n   points   h_mls   |Δu err| interior  |Δu err| edge  |∇u err| interior");
    for n in [12, 24, 48] {
        let cloud = jittered_lattice::<3>(n, 0.25, 3);
        let pts: Vec<Point3<f64>> = cloud.points.iter().map(|&p| Point3::from(p)).collect();
        let st: MlsStencil<f64, 3, 9, Quadratic> =
            build_stencil_from_points(&pts, &StencilOptions::default())?;
        let u: Vec<f64> = cloud.points.iter().map(|p| Field::Trig.value(p)).collect();
        let lap = st.laplacian_field(&u)?;
        let grad = st.gradient_vectors(&u)?;
        let (mut s_in, mut n_in, mut s_edge, mut n_edge, mut g_in) = (0.0, 0, 0.0, 0, 0.0);
        for (i, p) in cloud.points.iter().enumerate() {
            let (_, g, _) = Field::Trig.eval(p);
            let e = (lap[i] - Field::Trig.laplacian(p)).powi(2);
            if edge_distance(p) > 2.0 * st.h {
                (s_in, n_in) = (s_in + e, n_in + 1);
                g_in += (grad[i] - nalgebra::Vector3::from(g)).norm_squared();
            } else {
                (s_edge, n_edge) = (s_edge + e, n_edge + 1);
            }
        }
        let rms = |s: f64, k: usize| (s / k as f64).sqrt();
        let (a, b, c) = (rms(s_in, n_in), rms(s_edge, n_edge), rms(g_in, n_in));
        println!(
            "{n:>4} {:>8} {:.4} {a:>18.3e} {b:>14.3e} {c:>18.3e}",
            pts.len(),
            st.h
        );
        lap_in.push((st.h, a));
        lap_edge.push((st.h, b));
        grad_in.push((st.h, c));
    }
    println!(
        "rates: Laplacian interior {:.2}, edge {:.2}; gradient interior {:.2}",
        fit_rate(&lap_in).0,
        fit_rate(&lap_edge).0,
        fit_rate(&grad_in).0
    );
    Ok(())
}
