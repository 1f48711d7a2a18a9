//! `cargo run --release --example neighbor_counts`: the neighbour counts per fluid particle
//! of the paper's dam break (SPH, f64) at a few steps of the run: the list's row length (it
//! reaches `2h (1 + skin)`), its upper part (what SPH's pair-once loop reads), the entries
//! within `2h` (the centre included: what the MLS schemes keep), and the pairs within `2h`
//! that SPH evaluates (fluid pairs `j > i`, and fluid–ghost pairs). The operation count in the
//! `fluid::schemes` docs uses them.

use mlsph::cases::dam_break::water_column;
use mlsph::fluid::{Method, Params, Simulation};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut p = Params::default();
    p.numerics.method = Method::Sph;
    let mut s = Simulation::<f64, 2>::new(p.clone(), water_column::<f64, 2>(&p))?;
    s.prepare()?;
    let marks = [300usize, 3000, 6000, 10000, 15000, 20000];
    let mut done = 0;
    for &m in &marks {
        while done < m {
            s.step()?;
            done += 1;
        }
        let n = s.parts.n_fluid;
        let h = p.numerics.h;
        let r2max = 4.0 * h * h;
        let (mut row, mut close, mut upper_ff, mut fg, mut upper_entries) =
            (0usize, 0usize, 0usize, 0usize, 0usize);
        for i in 0..n {
            let xi = s.parts.pos[i];
            row += s.nl.neighbors(i).len();
            upper_entries += s.nl.upper(i).len();
            for &j in s.nl.neighbors(i) {
                let j = j as usize;
                let x = s.parts.pos[j];
                let d2 = (x[0] - xi[0]).powi(2) + (x[1] - xi[1]).powi(2);
                if d2 < r2max {
                    close += 1;
                    if j > i && j < n {
                        upper_ff += 1;
                    }
                    if j >= n {
                        fg += 1;
                    }
                }
            }
        }
        let nf = n as f64;
        println!(
            "step {m} t {:.3}: ghosts {} row {:.1} upper-entries {:.1} close(incl self) {:.1} ff-pairs/particle {:.1} fg/particle {:.1}",
            s.time,
            s.parts.pos.len() - n,
            row as f64 / nf,
            upper_entries as f64 / nf,
            close as f64 / nf,
            upper_ff as f64 / nf,
            fg as f64 / nf
        );
    }
    Ok(())
}
