//! `paper_report`: regenerates `paper/README.md` and its figures from the outputs of the
//! convergence study and the dam-break runs (see `experiments/reproduce.sh`).

use clap::Parser;
use mlsph::report::paper::{PaperInputs, generate};
use std::path::PathBuf;
use std::process::ExitCode;

#[derive(Parser, Debug)]
#[command(
    name = "paper_report",
    about = "Writes the reproduction report from the runs' outputs"
)]
struct Cli {
    /// Output folder of the convergence study.
    #[arg(long, default_value = "results/convergence")]
    convergence: PathBuf,
    /// Output root of the dam-break runs.
    #[arg(long, default_value = "results/dam_break")]
    dam_break: PathBuf,
    /// The report's folder.
    #[arg(long, default_value = "paper")]
    out: PathBuf,
    /// The command that made the convergence study (written under its figures).
    #[arg(long, default_value = "cargo run --release --bin convergence")]
    convergence_command: String,
    /// The command that made the dam-break runs (written under their figures).
    #[arg(
        long,
        default_value = "cargo run --release --bin dam_break -- --method all"
    )]
    dam_break_command: String,
    /// Root of the sensitivity runs (`experiments/variants.sh`): `<DIR>/<variant>/<method>/`;
    /// skipped when missing.
    #[arg(long, default_value = "results/variants")]
    variants: PathBuf,
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    let inputs = PaperInputs {
        convergence: cli.convergence,
        dam_break: cli.dam_break,
        convergence_command: cli.convergence_command,
        dam_break_command: cli.dam_break_command,
        variants: cli.variants.is_dir().then_some(cli.variants),
    };
    match generate(&inputs, &cli.out) {
        Ok(r) => {
            println!(
                "report: {} ({} figures; methods {})",
                r.readme.display(),
                r.figures.len(),
                r.methods.join(", ")
            );
            ExitCode::SUCCESS
        }
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::from(2)
        }
    }
}
