//! `cargo run --release --example gradient_on_my_cloud -- cloud.csv [gradient.csv]`: reads a 2D
//! cloud with a field (a CSV with the columns `x,y,u`), builds the order-2 MLS stencil and
//! writes `x,y,u,du_dx,du_dy` (to stdout without a second argument). Without arguments it runs
//! on a demo cloud (u = x² + 3xy on 2 500 scattered points) and prints the largest error.

use mlsph::basis::Quadratic;
use mlsph::cloud::jittered_lattice;
use mlsph::mls::MlsStencil;
use mlsph::operators::{StencilOptions, build_stencil};
use mlsph::report::csv;

fn main() {
    if let Err(e) = run() {
        eprintln!("error: {e}");
        std::process::exit(1);
    }
}

fn run() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let (points, u): (Vec<[f64; 2]>, Vec<f64>) = match args.first() {
        Some(path) => {
            let t = csv::read(path.as_ref())?;
            if t.header != ["x", "y", "u"] {
                return Err(
                    format!("{path}: give the columns x,y,u, not {}", t.header.join(",")).into(),
                );
            }
            let num = |s: &String| s.parse::<f64>();
            let rows: Vec<[f64; 3]> = t
                .rows
                .iter()
                .map(|r| Ok([num(&r[0])?, num(&r[1])?, num(&r[2])?]))
                .collect::<Result<_, std::num::ParseFloatError>>()?;
            (
                rows.iter().map(|r| [r[0], r[1]]).collect(),
                rows.iter().map(|r| r[2]).collect(),
            )
        }
        None => {
            let pts = jittered_lattice::<2>(50, 0.25, 1).points;
            let u = pts
                .iter()
                .map(|p| p[0] * p[0] + 3.0 * p[0] * p[1])
                .collect();
            (pts, u)
        }
    };
    // Order 2 (exact for quadratics), Wendland C2, LDLᵀ, support 1.6 × the mean spacing.
    let st: MlsStencil<f64, 2, 5, Quadratic> = build_stencil(&points, &StencilOptions::default())?;
    let grad = st.gradient_field(&u)?;
    if args.is_empty() {
        let err = points.iter().zip(&grad).map(|(p, g)| {
            (g[0] - 2.0 * p[0] - 3.0 * p[1])
                .abs()
                .max((g[1] - 3.0 * p[0]).abs())
        });
        println!(
            "{} points, max |∇u − exact| = {:.2e}",
            points.len(),
            err.fold(0.0, f64::max)
        );
        return Ok(());
    }
    let rows: Vec<Vec<String>> = (0..points.len())
        .map(|i| {
            [points[i][0], points[i][1], u[i], grad[i][0], grad[i][1]]
                .iter()
                .map(|v| format!("{v:e}"))
                .collect()
        })
        .collect();
    let header = ["x", "y", "u", "du_dx", "du_dy"];
    match args.get(1) {
        Some(out) => csv::write(out.as_ref(), &header, &rows)?,
        None => print!("{}", csv::to_string(&header, &rows)),
    }
    Ok(())
}
