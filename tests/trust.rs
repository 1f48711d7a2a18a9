//! The SPH-fallback trust check counts the fallbacks while Tables 1–2 are measured
//! (`TablesWindow`), and notes, without a warning, a run whose fallbacks pass the bound only
//! later (the spray after the impact on the far wall).

use mlsph::cases::dam_break::{TablesWindow, bounds, fallback_note, trust_warnings};
use mlsph::fluid::backend::Counters;
use mlsph::fluid::{Method, Params};

/// Cumulative counters: `evals` particle evaluations, `sph` of them on the SPH fallback.
fn at(evals: usize, sph: usize) -> Counters {
    Counters {
        evaluations: evals,
        sph_fallbacks: sph,
        ..Counters::default()
    }
}

/// Samples at t = 0, 0.5, 1.0, 1.5 s: 0.2 % fallbacks up to 0.5 s, 3 % afterwards (1.5 %
/// over the whole run).
fn samples() -> Vec<(f64, Counters)> {
    vec![
        (0.0, at(0, 0)),
        (0.5, at(1_000_000, 2_000)),
        (1.0, at(2_000_000, 32_000)),
        (1.5, at(3_000_000, 62_000)),
    ]
}

fn params() -> Params {
    let mut p = Params::default();
    p.numerics.method = Method::Mls;
    p
}

fn warnings(c: &Counters, tw: Option<TablesWindow>) -> Vec<String> {
    trust_warnings(&params(), c, tw, 1.1, 0.003, 1e-4)
}

#[test]
fn the_window_ends_at_the_last_table_time_and_takes_the_counters_of_the_next_sample() {
    let s = samples();
    let tw = TablesWindow::of(&[Some(0.2), Some(0.45), Some(0.3)], &s).unwrap();
    assert_eq!(tw.t, 0.45);
    assert_eq!((tw.evaluations, tw.sph_fallbacks), (1_000_000, 2_000));
    // A Table value the run never reached: no window (the whole run is checked).
    assert_eq!(TablesWindow::of(&[Some(0.2), None], &s), None);
    // No Table times at all: no window.
    assert_eq!(TablesWindow::of(&[], &s), None);
    // No sample at or after the last time: no window either.
    assert_eq!(TablesWindow::of(&[Some(2.0)], &s), None);
}

#[test]
fn late_fallbacks_give_a_note_not_a_warning() {
    let s = samples();
    let total = s.last().unwrap().1;
    assert!(total.sph_fallbacks as f64 / total.evaluations as f64 > bounds::SPH_FALLBACKS);
    let tw = TablesWindow::of(&[Some(0.4)], &s);
    assert!(
        warnings(&total, tw).is_empty(),
        "{:?}",
        warnings(&total, tw)
    );
    let note = fallback_note(&total, tw).expect("a note");
    // 2.1 % over the whole run, 0.20 % up to the Tables' end, 3.0 % after it.
    assert!(note.contains("2.1 %"), "{note}");
    assert!(note.contains("0.20 %"), "{note}");
    assert!(note.contains("3.0 % after"), "{note}");
    // Without a window the same run breaks the bound over the whole run.
    let w = warnings(&total, None);
    assert_eq!(w.len(), 1, "{w:?}");
    assert!(
        w[0].contains("2.1 %") && w[0].contains("plain SPH"),
        "{}",
        w[0]
    );
    assert_eq!(fallback_note(&total, None), None);
}

#[test]
fn fallbacks_inside_the_window_are_a_warning() {
    let s = samples();
    let total = s.last().unwrap().1;
    // The Tables end at 1.2 s: the window takes the sample at 1.5 s (2.1 %).
    let tw = TablesWindow::of(&[Some(1.2)], &s);
    let w = warnings(&total, tw);
    assert_eq!(w.len(), 1, "{w:?}");
    assert!(w[0].contains("up to t = 1.200 s"), "{}", w[0]);
    assert_eq!(fallback_note(&total, tw), None);
    // A run within the bound everywhere: neither.
    let quiet = at(3_000_000, 3_000);
    let tw = TablesWindow::of(&[Some(0.4)], &[(0.5, at(1_000_000, 1_000))]);
    assert!(warnings(&quiet, tw).is_empty());
    assert_eq!(fallback_note(&quiet, tw), None);
}
