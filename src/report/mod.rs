//! Report writers shared by the crate's binaries: atomic file writes, CSV tables, Markdown
//! tables and log-log line plots (PNG and SVG).
//!
//! The signatures are deliberately plain (headers as `&[&str]`, rows as `Vec<String>`, series
//! as `(x, y)` pairs) so that any study — the convergence study, the dam break — can use them.

pub mod csv;
pub mod fidelity;
pub mod markdown;
pub mod paper;
pub mod plot;
pub mod timing;

pub use crate::io::{tmp_path, write_atomic};

/// Formats a number for machine-readable output: shortest round-trip scientific notation
/// (`1.25e-3`), `NaN` for a missing value.
pub fn num(x: f64) -> String {
    if x.is_nan() {
        "NaN".to_string()
    } else {
        format!("{x:e}")
    }
}

/// Formats a number for humans with `sig` significant digits (`1.23e-4`, `0.914`), `—` for a
/// missing value.
pub fn sig(x: f64, sig: usize) -> String {
    if !x.is_finite() {
        return if x.is_nan() {
            "—".to_string()
        } else {
            format!("{x}")
        };
    }
    let a = x.abs();
    if a != 0.0 && !(1e-3..1e4).contains(&a) {
        format!("{:.*e}", sig.saturating_sub(1), x)
    } else {
        let digits = if a == 0.0 {
            0
        } else {
            (sig as i32 - 1 - a.log10().floor() as i32).max(0) as usize
        };
        format!("{x:.digits$}")
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn formats() {
        assert_eq!(num(f64::NAN), "NaN");
        assert_eq!(num(0.00125), "1.25e-3");
        assert_eq!(sig(0.91432, 3), "0.914");
        assert_eq!(sig(1.2345e-7, 3), "1.23e-7");
        assert_eq!(sig(12.0, 3), "12.0");
        assert_eq!(sig(f64::NAN, 3), "—");
    }
}
