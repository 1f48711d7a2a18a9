//! The experiment the dam break is checked against: Martin & Moyce (1952) as the paper's
//! Tables 1–2 give it (`experiments/martin_moyce_tables.csv`, with the paper's own times), and
//! the Markdown tables that set a run beside them.

use super::summary::{Crossing, Summary};
use std::fmt::Write as _;

/// The paper's Tables 1 and 2 (`experiments/martin_moyce_tables.csv`).
pub const TABLES_CSV: &str = include_str!("../../../experiments/martin_moyce_tables.csv");

/// One row of Tables 1–2.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TableRow {
    /// `front` (Table 1, `Z/a`) or `column` (Table 2, `H/H_0`).
    pub front: bool,
    /// The value reached.
    pub value: f64,
    /// Experimental range of `T`.
    pub exp: (f64, f64),
    /// The paper's `T` for sph, mls-corr, mls.
    pub paper: [f64; 3],
}

impl TableRow {
    /// The run's `T` for this row (`None` if never reached); Table 2 from the gauge at `0.2 a`.
    pub fn time_in(&self, s: &Summary) -> Option<f64> {
        let list = if self.front { &s.front } else { &s.column };
        Self::find(list, self.value)
    }

    /// The run's `T` for a Table 2 row from another column measure (`near`: the gauge at `2h`;
    /// else the highest particle at the wall); `None` for Table 1 rows.
    pub fn column_time_in(&self, s: &Summary, near: bool) -> Option<f64> {
        if self.front {
            return None;
        }
        Self::find(
            if near { &s.column_near } else { &s.column_wall },
            self.value,
        )
    }

    fn find(list: &[Crossing], value: f64) -> Option<f64> {
        list.iter()
            .find(|c| (c.value - value).abs() < 1e-9)
            .and_then(|c| c.t_nd)
    }

    /// How far `t` lies outside the experimental range: negative below it, positive above,
    /// 0 inside.
    pub fn outside(&self, t: f64) -> f64 {
        if t < self.exp.0 {
            t - self.exp.0
        } else {
            (t - self.exp.1).max(0.0)
        }
    }
}

/// Parses [`TABLES_CSV`].
pub fn table_rows() -> Vec<TableRow> {
    TABLES_CSV
        .lines()
        .filter(|l| !l.starts_with('#') && !l.starts_with("quantity") && !l.trim().is_empty())
        .map(|l| {
            let f: Vec<&str> = l.split(',').collect();
            let n = |k: usize| f[k].trim().parse::<f64>().expect("table value");
            TableRow {
                front: f[0] == "front",
                value: n(1),
                exp: (n(2), n(3)),
                paper: [n(4), n(5), n(6)],
            }
        })
        .collect()
}

fn fmt_t(t: Option<f64>) -> String {
    t.map(|v| format!("{v:.2}")).unwrap_or_else(|| "—".into())
}

/// Tables 1 and 2 in Markdown for one or more runs (one column of ours per run).
pub fn tables_markdown(runs: &[&Summary]) -> String {
    let rows = table_rows();
    let mut s = String::new();
    for (front, title, q, scale) in [
        (true, "Table 1 — surge front", "Z/a", "T = t √(2g/a)"),
        (false, "Table 2 — residual column", "H/H₀", "T = t √(g/a)"),
    ] {
        let _ = writeln!(s, "### {title} ({scale})\n");
        let mut head = format!("| {q} | experiment |");
        let mut rule = String::from("|---|---|");
        for r in runs {
            let _ = write!(
                head,
                " paper {} | ours {} | Δ to range |",
                r.method, r.method
            );
            rule.push_str("---|---|---|");
            if !front {
                let _ = write!(head, " at 2h | at the wall |");
                rule.push_str("---|---|");
            }
        }
        let _ = writeln!(s, "{head}\n{rule}");
        for row in rows.iter().filter(|r| r.front == front) {
            let mut line = format!("| {:.2} | {:.2} – {:.2} |", row.value, row.exp.0, row.exp.1);
            for r in runs {
                let k = match r.method.as_str() {
                    "sph" => 0,
                    "mls-corr" => 1,
                    _ => 2,
                };
                let ours = row.time_in(r);
                let delta = ours.map(|t| format!("{:+.2}", row.outside(t)));
                let _ = write!(
                    line,
                    " {:.2} | {} | {} |",
                    row.paper[k],
                    fmt_t(ours),
                    delta.unwrap_or_else(|| "—".into())
                );
                if !front {
                    let _ = write!(
                        line,
                        " {} | {} |",
                        fmt_t(row.column_time_in(r, true)),
                        fmt_t(row.column_time_in(r, false))
                    );
                }
            }
            let _ = writeln!(s, "{line}");
        }
        s.push('\n');
    }
    s.push_str(
        "Δ to range: how far our T lies outside the experimental range (0.00 inside it). Table 2 \
         takes H from the free-surface gauge at x = 0.2 a; \"at 2h\" is the same gauge at x = 2h, \
         inside the wall's boundary layer, and \"at the wall\" the highest particle within Δp of \
         the wall (the film that clings to it).\n",
    );
    s
}
