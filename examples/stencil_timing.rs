//! `cargo run --release --example stencil_timing -- cloud.csv`: the wall time of the library
//! path the Python module runs — `build_stencil` (neighbour list, order-2 stencils) plus one
//! `gradient_field` — on a 2D cloud read from a CSV with columns `x,y,u` (as
//! `python/examples/timing.py` writes it), best of five. Without an argument: a 400 × 400
//! jittered lattice (160 000 points) with u = sin(πx) cos(πy).

use mlsph::basis::Quadratic;
use mlsph::mls::MlsStencil;
use mlsph::operators::{StencilOptions, build_stencil};
use std::time::Instant;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let (pts, u): (Vec<[f64; 2]>, Vec<f64>) = match std::env::args().nth(1) {
        Some(path) => {
            let t = mlsph::report::csv::read(path.as_ref())?;
            let v: Vec<[f64; 3]> = t
                .rows
                .iter()
                .map(|r| Ok([r[0].parse()?, r[1].parse()?, r[2].parse()?]))
                .collect::<Result<_, std::num::ParseFloatError>>()?;
            (
                v.iter().map(|r| [r[0], r[1]]).collect(),
                v.iter().map(|r| r[2]).collect(),
            )
        }
        None => {
            let p = mlsph::cloud::jittered_lattice::<2>(400, 0.25, 1).points;
            let u = p
                .iter()
                .map(|x| mlsph::cloud::Field::Trig.value(x))
                .collect();
            (p, u)
        }
    };
    let mut best = (f64::INFINITY, f64::INFINITY);
    for _ in 0..5 {
        let t0 = Instant::now();
        let st: MlsStencil<f64, 2, 5, Quadratic> = build_stencil(&pts, &StencilOptions::default())?;
        let t1 = Instant::now();
        let g = st.gradient_field(&u)?;
        let t2 = Instant::now();
        std::hint::black_box(&g);
        best.0 = best.0.min((t1 - t0).as_secs_f64());
        best.1 = best.1.min((t2 - t1).as_secs_f64());
    }
    println!(
        "rust: {} points, {} threads: build {:.3} s, gradient {:.4} s, total {:.3} s (best of 5)",
        pts.len(),
        rayon::current_num_threads(),
        best.0,
        best.1,
        best.0 + best.1
    );
    Ok(())
}
