//! `cargo run --release --example poisson`: solves −∇²u = f on scattered clouds of the unit
//! square and cube with Dirichlet data on the boundary points (order-2 MLS Laplacian, faer's
//! sparse LU), for the manufactured solution u = sin(πx) cos(πy) [cos(πz)], and prints the
//! error and its rate against h, interior and boundary (see `mlsph::poisson`).

use mlsph::cloud::Field;
use mlsph::convergence::fit_rate;
use mlsph::operators::StencilOptions;
use mlsph::poisson::{PoissonOptions, manufactured_dyn};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let opts = StencilOptions::default(); // Wendland C2, LDLᵀ, h_mls = 1.6 Δp
    for (dim, levels) in [(2, vec![20, 40, 80, 160]), (3, vec![12, 16, 24])] {
        println!("{dim}D: n  unknowns  h_mls  RMS err interior  RMS err boundary  κ₁  time");
        let mut rows = Vec::new();
        for &n in &levels {
            let r = manufactured_dyn(
                dim,
                n,
                2011,
                Field::Trig,
                1.6,
                &opts,
                &PoissonOptions::default(),
            )?;
            println!(
                "  {:>4} {:>8} {:.4} {:>12.3e} {:>16.3e} {:>10.2e} {:.2} s",
                r.n, r.unknowns, r.h, r.err_l2_interior, r.err_l2_boundary, r.condition, r.seconds
            );
            rows.push(r);
        }
        let rate = |f: fn(&mlsph::poisson::ManufacturedResult) -> f64| {
            fit_rate(&rows.iter().map(|r| (r.h, f(r))).collect::<Vec<_>>()).0
        };
        println!(
            "  rate (least squares over {} levels): interior {:.2}, boundary {:.2}\n",
            rows.len(),
            rate(|r| r.err_l2_interior),
            rate(|r| r.err_l2_boundary)
        );
    }
    Ok(())
}
