//! Markdown (GitHub-flavoured) tables.

/// Renders a Markdown table with columns padded to equal width. Columns whose every cell parses
/// as a number (or is `—`) are right-aligned.
pub fn table<S: AsRef<str>>(header: &[&str], rows: &[Vec<S>]) -> String {
    let ncol = header.len();
    let mut width: Vec<usize> = header.iter().map(|h| h.chars().count().max(3)).collect();
    let mut numeric = vec![true; ncol];
    for r in rows {
        for (k, c) in r.iter().enumerate().take(ncol) {
            let c = c.as_ref();
            width[k] = width[k].max(c.chars().count());
            if c.parse::<f64>().is_err() && c != "—" && !c.is_empty() {
                numeric[k] = false;
            }
        }
    }
    let pad = |s: &str, w: usize, right: bool| {
        let n = s.chars().count();
        let fill = " ".repeat(w.saturating_sub(n));
        if right {
            format!("{fill}{s}")
        } else {
            format!("{s}{fill}")
        }
    };
    let mut out = String::new();
    let line = |cells: Vec<String>| format!("| {} |\n", cells.join(" | "));
    out.push_str(&line(
        (0..ncol)
            .map(|k| pad(header[k], width[k], numeric[k]))
            .collect(),
    ));
    out.push_str(&line(
        (0..ncol)
            .map(|k| {
                let mut d = "-".repeat(width[k]);
                if numeric[k] {
                    d.replace_range(width[k] - 1.., ":");
                }
                d
            })
            .collect(),
    ));
    for r in rows {
        out.push_str(&line(
            (0..ncol)
                .map(|k| {
                    let c = r.get(k).map(|c| c.as_ref()).unwrap_or("");
                    pad(&c.replace('|', "\\|"), width[k], numeric[k])
                })
                .collect(),
        ));
    }
    out
}

#[cfg(test)]
mod tests {
    #[test]
    fn aligned() {
        let t = super::table(
            &["op", "rate"],
            &[vec!["mls2_grad", "2.01"], vec!["sph", "—"]],
        );
        assert_eq!(
            t,
            "| op        | rate |\n| --------- | ---: |\n| mls2_grad | 2.01 |\n| sph       |    — |\n"
        );
    }
}
