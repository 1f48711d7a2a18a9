//! `mls_rows = "once-per-step"`: the MLS schemes' rows kept from the corrector for the next
//! step's predictor (formulas and error in `mlsph::fluid::schemes`).

use mlsph::cases::dam_break::water_column;
use mlsph::fluid::forces::{Derivs, evaluate_with_rows};
use mlsph::fluid::schemes::{RowStore, Rows};
use mlsph::fluid::{Method, MlsRows, Params, Simulation};

/// The coarse paper case (Δp = 0.025, h = 0.04: 3 200 particles).
fn coarse(method: Method, rows: MlsRows) -> Params {
    let mut p = Params::default();
    p.numerics.method = method;
    p.numerics.dp = 0.025;
    p.numerics.h = 0.04;
    p.mls.mls_rows = rows;
    p
}

fn sim(p: &Params) -> Simulation<f64, 2> {
    let mut s = Simulation::<f64, 2>::new(p.clone(), water_column::<f64, 2>(p)).unwrap();
    s.prepare().unwrap();
    s
}

fn bits(d: &Derivs<f64, 2>) -> Vec<u64> {
    let mut b: Vec<u64> = d.acc.iter().flatten().map(|x| x.to_bits()).collect();
    b.extend(d.drho.iter().map(|x| x.to_bits()));
    b.extend([d.max_acc, d.max_mu, d.max_nu, d.max_sound].map(f64::to_bits));
    b.extend([d.fallbacks as u64, d.sph_fallbacks as u64]);
    b
}

/// Rows kept by one evaluation and reused by another at the same positions give the same bits
/// as rows formed afresh: the store holds every particle's neighbours, rows and solver
/// information, in order. Checked for both MLS schemes, after 150 steps (a moving, no longer
/// lattice-like flow), and with `min_mls_neighbors` raised to 20 so that the surface particles
/// take the SPH fallback (its path through the store is exercised too).
#[test]
fn reused_rows_at_the_same_positions_give_the_same_bits() {
    for method in [Method::MlsCorr, Method::Mls] {
        for min_nb in [10, 20] {
            let mut p = coarse(method, MlsRows::EachEvaluation);
            p.mls.min_mls_neighbors = min_nb;
            let mut s = sim(&p);
            for _ in 0..150 {
                s.step().unwrap();
            }
            s.prepare().unwrap();
            let (fp, model, parts, nl) = (&s.fp, &s.model, &s.parts, &s.nl);
            let mut fresh = Derivs::default();
            evaluate_with_rows(fp, model, parts, nl, Rows::Compute, &mut fresh).unwrap();
            let mut store = RowStore::default();
            assert!(!store.is_filled(parts.n_fluid));
            let mut kept = Derivs::default();
            evaluate_with_rows(fp, model, parts, nl, Rows::Keep(&mut store), &mut kept).unwrap();
            assert!(store.is_filled(parts.n_fluid));
            let mut reused = Derivs::default();
            evaluate_with_rows(fp, model, parts, nl, Rows::Reuse(&store), &mut reused).unwrap();
            let label = format!("{method:?}, min_mls_neighbors = {min_nb}");
            assert_eq!(
                bits(&fresh),
                bits(&kept),
                "{label}: keeping changed the result"
            );
            assert_eq!(bits(&fresh), bits(&reused), "{label}: reused rows differ");
            if min_nb == 20 {
                assert!(
                    fresh.sph_fallbacks > 0,
                    "{label}: no SPH fallback exercised"
                );
            }
            // Every particle's kept neighbours are its list entries within 2h, centre included.
            let (nb, rows, _) = store.rows_of(0).unwrap();
            assert_eq!(nb.len(), rows.len());
            assert!(nb.contains(&0));
            assert!(store.rows_of(parts.n_fluid).is_none());
            store.invalidate();
            assert!(store.rows_of(0).is_none());
        }
    }
}

/// With `once-per-step`, every step's predictor reuses the rows of the step before, except
/// after a neighbour-list build (its list, and possibly the particles' order, are new): the
/// first step, every step that starts with a build, and the step after a predictor build
/// (which marks the list stale, so that step starts with a build). Hence, with the initial
/// `prepare` counted in `builds`, `rows_reused = steps − builds` exactly. A scheme without
/// MLS rows (SPH) keeps nothing and reuses nothing.
#[test]
fn rows_are_reused_exactly_between_builds() {
    for method in [Method::MlsCorr, Method::Mls, Method::Sph] {
        let mut s = sim(&coarse(method, MlsRows::OncePerStep));
        for _ in 0..300 {
            s.step().unwrap();
        }
        if method == Method::Sph {
            assert_eq!(s.rows_reused, 0);
            continue;
        }
        assert!(s.builds > 1, "{method:?}: the list was never rebuilt");
        assert_eq!(s.rows_reused, s.step - s.builds, "{method:?}");
    }
}

/// The default forms the rows at each evaluation and never reuses them.
#[test]
fn each_evaluation_never_reuses() {
    let mut s = sim(&coarse(Method::MlsCorr, MlsRows::EachEvaluation));
    for _ in 0..50 {
        s.step().unwrap();
    }
    assert_eq!(s.rows_reused, 0);
}
