//! The force schemes: the pair interactions of the momentum and continuity equations. A
//! [`Scheme`] fills `dv/dt` and `dρ/dt` of the fluid particles from their neighbours (ghosts
//! included); [`crate::fluid::forces::evaluate`] then adds the body forces and, unless the
//! scheme added it itself (`Derivs::diffusion_added`: the MLS schemes do, inside their particle
//! loop), the density diffusion. The paper's three (Section 4) are [`sph::Sph`],
//! [`mls_corr::MlsCorrected`] and [`mls::DirectMls`]; [`scheme_of`] maps the config's `method`
//! to them. A new scheme is a type implementing [`Scheme`] (in a new file here, plus one line
//! in [`scheme_of`], or in user code: tests/extend.rs defines one) and is run with
//! [`Simulation::with_model`](crate::fluid::Simulation::with_model).
//!
//! With `x_ij = x_i − x_j`, `v_ij = v_i − v_j`, `∇_i W_ij = x_ij F_ij` and `η² = 0.01 h²`:
//!
//! - **`sph`**: `dρ_i/dt = Σ_j m_j v_ij · ∇_i W_ij`;
//!   `dv_i/dt = −Σ_j m_j (P_i/ρ_i² + P_j/ρ_j² + Π_ij) ∇_i W_ij +
//!   Σ_j m_j 4ν/(ρ_i + ρ_j) F_ij r_ij²/(r_ij² + η²) v_ij + g + f_LJ` (Eq. 14 viscosity), with the
//!   artificial viscosity `Π_ij = −α c̄_ij μ_ij / ρ̄_ij`, `μ_ij = h v_ij·x_ij/(r_ij² + η²)` for
//!   approaching pairs (`v_ij·x_ij < 0`), else 0; `c̄`, `ρ̄` pair means of the local sound speed
//!   and density.
//! - **`mls-corr`**: the same with `∇_i W_ij` replaced by the order-2 corrected kernel gradient
//!   `∇̃_i W_ij` (Eq. 18), and the viscous term by `ν (∇²v)_i` from the order-2 MLS Laplacian
//!   (Eq. 17).
//! - **`mls`**: `dρ_i/dt = −ρ_i (∇·v)_i`, `dv_i/dt = −(∇P)_i/ρ_i + ν_i (∇²v)_i + g + f_LJ`, all
//!   derivatives from order-2 MLS, with `ν_i = ν + k_ν α c_s h` where `(∇·v)_i < 0`, else `ν`
//!   (`k_ν = mls_visc_factor`: 1 is the literal reading of the paper, whose `ν + α c_s h` is eight
//!   times the effective viscosity `α c_s h/(2(d + 2))` of the artificial term in 2D, a figure for
//!   a term acting on every pair where SPH's acts on approaching pairs only; the default
//!   1/8 is that effective viscosity). The pressure gradient, see below.
//!
//! # The free surface in direct MLS
//!
//! The MLS gradient is the difference form `(∇u)_i = Σ_j α_ij (u_j − u_i)` (Eq. 16), i.e.
//! `Σ_j α_ij u_j − u_i A_i` with the *anchor vector* `A_i = Σ_j α_ij`. `A_i = 0` for a
//! neighbourhood symmetric about `i` (the interior, and near walls, whose mirror ghosts complete
//! the neighbourhood); at a free surface, where the neighbours lie on one side, `A_i` points into
//! the fluid with `h |A_i| ≈ 0.86` for the top row of a lattice at `h = 1.6 Δp`, ≈ 0.19 for the
//! second row, below 10⁻³ deeper (measured on a half-plane lattice with the dam break's
//! `epsilon = 10⁻²`, whose pseudo-inverse truncates the top row's ill-conditioned quadratic
//! mode: with an exact LDLᵀ solve the top row has 1.71, the second the same 0.19). Linearising the surface particle's own density and
//! velocity, `dδρ/dt = −ρ (∂(∇·v)/∂v_i) δv = ρ A_i·δv` and
//! `dδv/dt = −(c²/ρ) (∂(∇P)/∂P_i) δρ = (c²/ρ) A_i δρ`, so `d²δρ/dt² = c² |A_i|² δρ`: the
//! difference form makes a free-surface particle a saddle that grows like `exp(c |A_i| t)`
//! (`c |A_i|` ≈ 2 700 s⁻¹ on the top row at the paper's resolution, c_s = 62.6 m/s, h = 0.02 m;
//! the coupling to the neighbours slows it, but not by much: the paper's formula as written blows the dam break up
//! at t ≈ 0.012 s, and a tank at rest at t ≈ 0.06 s, measured). Damping (density diffusion,
//! viscosity) cannot remove a saddle; the sign of the self-coupling must change. SPH's symmetric
//! form `Σ_j m_j (P_i/ρ_i² + P_j/ρ_j²) ∇_i W_ij` has the opposite sign there, which is why SPH
//! and `mls-corr` are stable.
//!
//! `mls_pressure = "surface-switch"` (the default) therefore uses
//!
//! `(∇P)_i = Σ_j α_ij P_j − (1 − 2θ_i) P_i A_i`,
//! `θ_i = clamp((h |A_i| − s_lo)/(s_hi − s_lo), 0, 1)`,
//!
//! with `s_lo = surface_lo = 0.05`, `s_hi = surface_hi = 0.2`: the difference form (exact for
//! constant and linear fields) where `θ = 0`, i.e. everywhere but the outer two rows; the
//! sum form `Σ_j α_ij (P_j + P_i)` where `θ = 1`, which flips the self-coupling to a stable
//! oscillation and is consistent where `P_i = 0`, the free-surface condition (surface particles
//! settle at `P_i ≈ −ρ g Δp/2` instead of `+ρ g Δp/2`, a density change of 10⁻⁴ ρ₀). The same
//! switch is used for SPH by Sun et al. (2017, δ⁺-SPH, "tensile instability control"); here the
//! indicator is the MLS anchor itself, so no separate surface detection is needed. Measured on
//! the tank at rest (1 m × 0.5 m, Δp = 0.025): largest speed after 0.5 s 5·10⁻⁴ m/s (0.02 % of
//! √(gH)), bottom pressure +0.05 %. `mls_pressure = "difference"` keeps the paper's formula.
//!
//! `sph` evaluates each fluid pair once and applies it to both particles (deterministically,
//! whatever the thread count); the MLS methods loop per particle.
//!
//! The MLS stencils use weights `V_j W(r_ij, h_mls)` with `V_j = m_j/ρ_j` and the Wendland C2
//! kernel; ghosts take part as neighbours. Only the gradient and Laplacian rows are formed
//! ([`crate::mls::MlsDim::grad_lap_rows`]), inside the particle loop, so nothing per pair is stored.
//!
//! # Collapsed neighbourhoods (`min_mls_offset`)
//!
//! A particle takes plain SPH when fewer than `min_mls_neighbors` (10) of its neighbours in the MLS
//! support lie at least `min_mls_offset · h_mls` (0.25 h_mls) from it. Counting every neighbour
//! (`min_mls_offset = 0`, the rule before December 2026) kept MLS for a splash fragment whose
//! particles had collapsed onto one another, and such a fragment once ended a run. The paper's
//! direct-MLS run with a Jacobi sweep changed at rounding level (reverted, then re-landed with this
//! rule, see [`crate::solve::jacobi_eigen`]) blew up at t = 1.592 s (step 21 968): a droplet of 12
//! particles against the left wall (x ≈ 0.055 m, y ≈ 0.71 m), all within 0.18 h of one another and
//! nothing else within 2h, so 11 neighbours each, over the old bound. For the 400 steps before, it
//! had drifted 9 cm towards the wall with its particles moving at 20–40 m/s relative to one
//! another, its densities swinging between 450 and 1 200 kg/m³ and `|dρ/dt|/ρ` up to 2·10⁴ s⁻¹,
//! until one step drove a density to −2.8·10⁵. Offsets of at most 0.18 h_mls leave the MLS matrix
//! nearly singular at the scale `h_mls` (LDLᵀ fails; the pseudo-inverse keeps modes whose rows grow
//! as the offsets shrink), and `ν_i` is plain `ν` wherever `∇·v > 0`, so nothing damped the
//! droplet. Under the new rule it takes plain SPH, whose artificial viscosity does; a neighbourhood
//! with enough spread neighbours is unchanged, whatever its close pairs (SPH and MLS runs alike
//! keep a few hundred pairs closer than 0.3 Δp after t ≈ 1 s, some coincident: harmless where the
//! rest of the support is filled).
//!
//! The paper's case to t = 1.6 s (2 threads, `dam_break --method M`; the default settings but
//! where named; commit `323a5e0` against the report's runs before it):
//!
//! | run | before | with the rule |
//! |---|---|---|
//! | `mls` | 22 172 steps | 22 277 steps; SPH fallbacks 1.26 % of the evaluations (1.2 % before) |
//! | `mls`, the faster Jacobi sweep | blew up at t = 1.592 s | 21 460 steps |
//! | `mls`, `h_mls = 0.8 h` | blew up at t = 1.585 s (26 918 steps) | 23 673 steps, smallest Δt 1.3·10⁻⁵ s (5.6·10⁻⁶ before) |
//! | `mls-corr` | 19 914 steps | 20 224 steps; SPH fallbacks 0.44 % (0.47 % before) |
//!
//! Tables 1–2 of the `mls` and `mls-corr` runs moved by at most 0.02 in `T` (`mls`, the column
//! at `H/H₀` = 0.61: 1.69 against 1.67), what rounding alone moves them by over a run. The
//! column's two wall-side readings moved more: the gauge at 2h by up to 0.11 (`mls`, 1.67
//! against 1.78 at `H/H₀` = 0.67), and the highest particle of the film that clings to the wall
//! by up to 0.93 (`mls`, 1.70 against 2.63 at 0.67; 0.40 at 0.89), because that film is where
//! collapsed neighbourhoods first appear: with the old rule, the `mls` run's first one is at
//! t = 0.22 s, at the top of the wall film (x = 0.007 m, y = 1.93 m), then from t ≈ 0.38 s
//! some in 144 of the 221 samples (one every 100 steps), up to 22 particles at a time (t =
//! 1.45 s), mostly near the two walls (a scratch monitor counting, on the old rule's run,
//! the particles with 10 or more neighbours within 2h but fewer than 10 at 0.25 h or more).
//! The largest `ρ/ρ₀` of the `mls` run rose from 1.32 to 1.53, a single sample at t = 1.42 s:
//! the run with the re-landed Jacobi sweep, changed from it at rounding level, peaks at 1.28
//! (where such peaks come from: `bounds::DENSITY_RATIO` in `cases::dam_break::summary`).
//! `min_mls_offset = 0` restores the old rule bit for bit.
//! The rule costs one comparison per neighbour in [`close_neighbours`]: the forces per step
//! moved within the machine's noise (`dam_break --method M --t-end 0.05`, three pairs
//! alternated with the code before it: `mls-corr` 9.4–10.3 against 9.7–10.7 ms, `mls`
//! 10.7–11.1 against 9.8–10.7 ms).
//!
//! # Where the MLS schemes' time goes
//!
//! Measured on the paper's case after 300 steps (12 800 fluid particles, one thread, in-process,
//! alternating with the built-in scheme; 2-core AMD EPYC): `mls-corr`'s interactions took 10.9 ms
//! (p10), of which the rows alone (the 2h filter, the assembly, the solve and the projection)
//! took 7.9 ms, so the per-neighbour pair terms about 3 ms (28 %). Computing the pair terms in
//! blocks of 4 neighbours with the lanes innermost (as the SPH loop does), then adding them in
//! list order, gives the same bits but was slower (11.2 against 9.6 ms), so the loop stays
//! scalar. The density diffusion of direct MLS, added inside the particle loop over the
//! neighbours within 2h rather than in a separate pass over the whole list, made its evaluation
//! about 7 % cheaper (p10 6.44–6.55 against 6.91–7.09 ms, 2 threads). In the scalar pair loop,
//! the particle arrays are cut to one length first (one bounds check per neighbour instead of
//! four or five), the `2h` test that the rows' filter has already made is not repeated, and the
//! largest `μ` is kept by a plain comparison: the same bits, and the interactions 6 % cheaper
//! for `mls-corr` and 3 % for `mls` (medians of 300 alternated evaluations against the previous
//! code in one process, at t = 0.03 and 0.53 s, 2 threads; December 2026). The products into
//! `M`, the projection and the schemes' sums over the rows are fused multiply-adds
//! ([`crate::wide`]), and the centre is left out of the rows (it adds a zero lane): about 4 %
//! off both schemes' interactions, and 2–3.5 % off their steps relative to `sph`'s
//! (`examples/step_ratio`, three alternated pairs of the two builds at t = 0.06 s: medians
//! 2.79–2.83 → 2.73–2.77 for `mls-corr`, 3.16–3.27 → 3.08–3.13 for `mls`). The bits differ
//! from before: one rounding instead of two in each fused product, and the lanes of `M`'s sums
//! hold other neighbours once the centre is gone.
//!
//! # Why an MLS step costs several SPH steps: the operation count
//!
//! Counted from the code, per fluid particle and force evaluation, with the neighbour counts
//! of the paper's case measured over `t` = 0.27–1.54 s: 43.5–45.2 list entries per particle
//! (the list reaches `2h (1 + skin)`), 30.4–31.7 of them within `2h` (the centre included),
//! 14.4–15.2 fluid pairs `j > i` and 0.4–0.6 ghost pairs within `2h`. An operation is one
//! add, multiply, compare, square root or division (a fused multiply-add, one instruction,
//! counts as two):
//!
//! | part | `sph` | `mls-corr` | `mls` |
//! |---|---|---|---|
//! | the `2h` filter, 5 per entry | 22 upper entries: 110 | 45 entries: 225 | 225 |
//! | `M`: offset, `q²`, `√`, `W`, `V W`, basis, `w p`, 15 products (57 per lane), then the lanes summed | — | 32 lanes: 1 870 | 1 870 |
//! | LDLᵀ of the 5×5 `M`, and the three solves of `proj M⁻¹` | — | 250 | 250 |
//! | the rows `α_ij = P w p(y)`, 30 per lane | — | 32 lanes: 960 | 960 |
//! | pair terms: `sph` 53 per pair, for both particles; `mls-corr` 38 and `mls` 30 per neighbour | 15.5 pairs: 820 | 30.5: 1 160 | 30.5: 915 |
//! | density diffusion (Fourtakas), about 31 per lane | — | — | 32 lanes: 1 000 |
//! | **total** | **≈ 930** | **≈ 4 470 (4.8×)** | **≈ 5 220 (5.6×)** |
//!
//! Two things set this ratio, not the implementation:
//! - SPH's pair terms are antisymmetric in the pair, so each pair is evaluated once for both
//!   particles. The corrected gradient is not (`α_ij ≠ −α_ji`), so `mls-corr` evaluates
//!   every pair from both sides: twice the pairs, before any MLS work.
//! - Each particle builds and solves its own 5×5 moment matrix over its 31 neighbours. A
//!   pair-once assembly (`w p pᵀ` once per pair, added to `M_i` and, with the linear
//!   components' signs flipped, to `M_j`) would share the square root, kernel and basis of a
//!   pair, but it still adds 15 products into each of the two matrices, and the rows need
//!   `w p(y)` per neighbour again afterwards. It does not lower the count.
//!
//! Measured against this (the report's Claim 4: whole runs of commit `1154c05` on a quiet
//! machine, 2 threads), the forces took 3.91 ms per step for `sph` and 12.36 ms for `mls-corr`:
//! 3.2× the time for 4.8× the operations, i.e. about 9.3 against 6.1 G operations/s. The MLS
//! assembly and projection (two thirds of its operations) are vector code over blocks of 4
//! neighbours; SPH's pair loop computes its terms in blocks of 4 too, but adds them to `i` and
//! `j` one pair at a time. The rest of a step (the neighbour list, the integration, the
//! driver's diagnostics) takes 1.25–1.5 ms per step for either scheme. At equal operation
//! rates, `mls-corr` would cost about 3.9 SPH steps per step. To cost 2, its forces would have
//! to run at 2.1× SPH's operation rate: 9.0 ms per step, against 12.4 measured.
//!
//! The report regenerated from interleaved runs (commit `841900b`, on a day when the machine
//! ran twice as fast: `sph` at 2.31 ms per step, 5.5·10⁶ particle-steps/s) gives the same
//! picture: forces of 1.68 ms per step for `sph`, 5.42 for `mls-corr` (3.22×) and 6.02 for
//! `mls` (3.59×), i.e. about 14, 21 and 22 G operations/s (the same 1.5× ratio of rates), and
//! the rest of a step 0.63, 0.74 and 0.76 ms. For `mls-corr` to cost 2 SPH steps, its forces
//! would have to take 3.9 ms per step, 2.1× SPH's operation rate again.
//!
//! Over whole runs to t = 1.6 s with the three methods advanced in turn in simulated time
//! (`examples/run_ratio`, so that they share the machine's state; 2 threads, December 2026):
//! `mls-corr` cost 2.45 and `mls` 2.62 `sph` steps per step, over 19 914, 22 172 and (`sph`)
//! 20 816 steps. The machine was loaded for much of that run (`sph` took 2.5–11.5 ms per step
//! from one 0.1 s interval to the next), and a loaded machine slows `sph`'s step more than the
//! MLS steps; in the intervals where `sph` took under 3.2 ms per step the ratios were
//! 2.56–2.88 (`mls-corr`) and 2.78–3.21 (`mls`). A second run on a quiet machine (CPU steal
//! 0 % before it; commit `9628121`) took 82.4, 206.5 and 261.5 s of solver time: **2.62** for
//! `mls-corr` and **2.98** for `mls`, with 2.53–2.84 and 2.79–3.13 in its sixteen 0.1 s
//! intervals, the same step counts, and `sph` at 2.7–5.2 ms per step. On another day (CPU
//! steal 0 % again; the same code) the same example gave **3.09** and **3.54** (`sph` 4.38 ms
//! per step; 2.80–3.37 and 3.26–3.78 per interval), and `dam_break --method all --interleave`
//! just before it 2.93 and 3.27 per step (3.15 and 3.52 without the driver's diagnostics,
//! which cost every method the same 0.47–0.49 ms per step): the two agree with each other,
//! but the ratio itself moves with the machine's state by a sixth, the MLS loops more than
//! SPH's (`run_ratio`: `sph` 4.38 against 3.96 ms per step, `mls-corr` 13.5 against 10.4).
//!
//! # Tried and not kept: the rows once per step
//!
//! The rows are three quarters of the MLS work, and a step forms them twice: at `Xⁿ` for the
//! predictor and at `X̃ = Xⁿ + Δt₁ Vⁿ` for the corrector. Since the step ends at
//! `Xⁿ⁺¹ = X̃ + (Δt − Δt₁) Vⁿ + Δt² Fⁿ⁺¹/2`, the corrector's rows could serve the next
//! predictor (unless the list is rebuilt in between) with positions off by only `O(Δt²)`.
//! This was built and measured (December 2026, commits `ceaaff2`–`9b7c2d4`, reverted):
//! - **Saving**: 17–25 % of an `mls-corr` step and 11–16 % of an `mls` step (steps interleaved
//!   with the default's from the same state), less than the rows' share because the list is
//!   rebuilt every 4–6 steps after the impact and the kept rows (28 bytes per neighbour, 11 MB
//!   per evaluation) are written and read back.
//! - **Error per evaluation** (coarse case, release): the median particle's acceleration
//!   changed by 2·10⁻⁵ g, the largest by 3.6 % (`mls-corr`) and 8 % (`mls`) of its own, since
//!   `mls-corr`'s sum form weights the pressure itself, not its differences, and direct MLS's
//!   adaptive viscosity switches on the sign of `∇·v`.
//! - **Stability**: at the paper's resolution, 2 of 4 full runs blew up (a density gone
//!   negative): `mls-corr` at t = 1.355 s with every row reused, `mls` at t = 1.067 s with the
//!   pseudo-inverse rows formed afresh (the first had run 5–13 % above the default's kinetic
//!   energy since the impact). The other two completed: `mls-corr` with the pseudo-inverse
//!   rows afresh (Tables 1–2 within 0.02 of the default's, kinetic energy 1–6 % above it after
//!   the impact, 7 % more steps), `mls` with every row reused (kinetic energy within ±3 %).
//!   The default runs of this case have completed in every regeneration of the report.
//!   An option that trades a fifth of the time for runs that may not finish was not kept.

//!
//! # Tried and not kept: a smaller MLS support
//!
//! The rows are formed over the neighbours within the MLS support `2 h_mls` only
//! ([`mls_rows`]), so `h_mls_ratio < 1` costs in proportion to its neighbours (about
//! `h_mls_ratio²` of the rows' work). At `h_mls = 0.8 h` (about 19 neighbours instead of 30)
//! one step costs about a tenth less: `mls-corr` × `sph` 2.26–2.35 against 2.40–2.68 at
//! `h_mls = h`, `mls` × `sph` 2.70–2.84 against 2.68–3.07 (`examples/step_ratio -- 300 300
//! 0.8`, three runs each, alternated with `h_mls = h`, on a slow machine: `sph` at 4.2–6.2
//! ms/step; December 2026). A whole run does not gain (the paper's case to t = 1.6 s, 2
//! threads, commit `cace957`, against the report's runs at `h_mls = h`):
//!
//! | | `mls-corr`, `h_mls = h` | `mls-corr`, `0.8 h` | `mls`, `h_mls = h` | `mls`, `0.8 h` |
//! |---|---|---|---|---|
//! | steps | 19 914 | 38 404 | 22 172 | 26 918, then blew up at t = 1.585 s (a density < 0; with `min_mls_offset`, see above, it completes in 23 673) |
//! | smallest Δt (s) | 3.0·10⁻⁵ | 1.2·10⁻⁵ | 1.6·10⁻⁵ | 5.6·10⁻⁶ |
//! | evaluations with the SPH fallback (< 10 in the support) | 0.47 % | 2.1 % | 1.15 % | 2.9 % |
//! | density noise (rms) at t = 0.8 s | 9.8·10⁻⁴ | 2.8·10⁻³ | 2.0·10⁻⁴ | 8.4·10⁻⁴ |
//!
//! The times of Tables 1–2 (in `t √(2g/a)`) moved by up to 0.03 for `mls-corr`, and by up
//! to 0.07 (the front) and 0.11 (the column at `H/H₀` = 0.61) for `mls`. With fewer
//! neighbours, more particles near the surface fall back to SPH, the fits are noisier, and
//! the time step is smaller: twice the steps for a tenth off each. In the coarse case
//! (`--quick`) the trend is the same from `0.9 h` down: `mls-corr`'s SPH fallbacks 0.08 %,
//! 0.27 %, 0.37 % and 4.6 % of the evaluations at `h_mls/h` = 1, 0.9, 0.8 and 0.7, its
//! density noise at t = 0.4 s 8.5·10⁻⁴, 1.08·10⁻³, 1.17·10⁻³ and 2.14·10⁻³. The paper's
//! `h_mls = h` stays the default.
//!
//! # Tried and not kept: the pair terms in the assembly's vector lanes
//!
//! Two ways of moving `mls-corr`'s scalar pair loop into the assembly's blocks of 4
//! neighbours (December 2026; in-process, the paper's case after 300 steps, 2 threads, 100
//! evaluations alternated with the code below, quartiles of the per-evaluation time ratio):
//!
//! - **The moments form.** Since `α_ij = P M_i⁻¹ w_ij p(y_ji)`, every sum over the rows is
//!   `Σ_j α_ij u(j) = P M_i⁻¹ Σ_j w_ij p(y_ji) u(j)`: one pass over the neighbours that sums
//!   `M` and the moment vectors of the pair quantities side by side, then one solve, and no
//!   rows stored. `mls-corr` needs one scalar and two vector quantities (`s_j`, `ρ_j v_ij`,
//!   `v_j − v_i`), 25 lane sums on top of `M`'s 15. It agreed with the rows to 3.5·10⁻¹⁵ of
//!   the largest `|dv/dt|`, but took 1.27–1.31× as long, and still 1.26–1.30× with the pair
//!   quantities replaced by placeholders: 40 lane sums do not fit the 16 vector registers, and
//!   in that build the compiler kept the moment sums as scalar fused multiply-adds, each with a
//!   load and a store.
//! - **The pair quantities in the assembly's lanes, the rows kept.** The assembly's blocks
//!   also formed `s_j = −ρ_j (P_i/ρ_i² + P_j/ρ_j² + Π_ij)`, `ρ_j`, `v_ij` and `|μ_ij|` (the two
//!   divisions as vector divisions) and stored them, leaving the pass over the rows 6 fused
//!   multiply-adds per neighbour, with no gathers and no divisions. The same `dv/dt` bits
//!   (`dρ/dt` within 4·10⁻¹⁶), and 1.02–1.06× as long as the scalar loop. So the scalar
//!   loop's cost is not its arithmetic.
//!
//! Blocks of 8 `f64` lanes, with a third copy of the code compiled for AVX-512 (a 2-core AMD
//! EPYC of the Zen 5 family, whose vector units are 512 bits wide), made the interactions
//! take 1.8–1.9× as long for `mls-corr` and 1.6–1.7× for `mls` (p10 and medians of 100
//! evaluations, two runs alternated with the current build), and 1.8–2.3× with 8 lanes in the
//! AVX2 copy; the particle closure of [`mls_interactions`] was then no longer inlined into the
//! vector copy.
//!
//! # Tried and not kept: a faster neighbour filter, one record per particle
//!
//! A sampling profile of `mls-corr` and `mls` on the paper's case (`perf`, the first 0.05 s,
//! 2 threads, December 2026) puts about 14 % of each run's samples in [`close_neighbours`]:
//! about three times its 4–5 % of the operations (the table above). Timed alone over the 12 800
//! particles (one thread, after 3000 steps: 45.1 list entries per particle, 30.8 kept), it
//! took 1.46–1.81 ms per evaluation (p10 of 50, six runs), 2.5–3.1 ns per entry, against
//! 9.7–12.3 ms for the interactions. Variants, each checked to keep the same neighbours in the
//! same order (so the same bits), p10 of 50 passes each, in two to five runs of one process:
//!
//! | filter | ns per entry |
//! |---|---|
//! | the loop here (one entry at a time, a branch-free conditional store) | 2.49–2.61 |
//! | blocks of 4: the 4 distances first, then the 4 stores | 2.24–2.35 |
//! | AVX2: 4 positions by two gathers, a 4-bit mask, the kept indices packed by a byte shuffle | 2.34–2.41 |
//! | a bit mask per row, then only the kept indices stored | 3.18–3.68 |
//! | (a bound) the count alone, nothing stored | 1.87–1.99 (2.96) |
//! | (a bound) the count alone, positions read in order instead of through the list | 2.09–2.25 (2.90) |
//!
//! (The figures in brackets: the last run, whose last variants met a slower machine.) So the
//! loads and the comparison set the cost, not the stores or the loop's form: the best
//! variant saves about a tenth of the filter, about 1 % of the interactions, within the
//! machine's noise, and is not kept.
//!
//! Nor is one 64-byte record per particle (`x`, `v`, `ρ`, `P/ρ²`, `c`, `V`: one cache line per
//! neighbour instead of five arrays) for `mls-corr`'s pair loop: packed afresh per evaluation,
//! it gave the same bits and took 1.02–1.04× as long (medians of 100 alternated evaluations,
//! 2 threads, after 300 and 3000 steps). The particles are sorted by cell, so the five arrays'
//! lines are shared by consecutive neighbours already.
//!
//! The same filter timed again in the AVX2 copy that the schemes run (a scratch function
//! compiled with `avx2,fma`, one thread, best of 50, after 300 and 3000 steps, two runs each;
//! December 2026): 0.84–1.05 ms per evaluation, 1.47–1.82 ns per entry, about a tenth of a
//! one-thread `mls-corr` evaluation (9.0–10.1 ms); the count alone 1.16–1.40 ns, and the pass
//! over the list's indices without the positions 0.26–0.28 ns. The count's loop is 19
//! instructions per entry with no chain between entries, so at the measured ~3 GHz it runs at
//! about 4 instructions per cycle: the filter is bound by its instruction count, and what is
//! left to save is the stores' quarter (the variants above).
//!
//! The loop as it is compiled there is not branch-free, as the source reads: the
//! short-circuit `&&` of the support test became a branch on the distance (a profile of the
//! copy, December 2026). Written with `&` instead, it compiles without that branch, and the
//! `mls-corr` interactions took longer (`examples/phase_timing -- 300 mls-corr`, best of
//! repeats, six alternated pairs: 2.65–2.71 against 2.51–2.70 ms; one pair on a busy moment,
//! 3.10 against 2.70, left out). Probably the rows' cell order makes the branch mostly
//! predictable, while without it each store's place waits for the comparisons before it. The
//! source is kept as it was. Nor did gathering a block's positions first and forming its offsets
//! `(x_j − x_i)/h` as one vector subtraction and product per coordinate (the assembly's
//! gather, which the compiler does lane by lane) change the interactions (2.65–2.77 against
//! 2.66–2.74 ms, six pairs).
//!
//! # Measured, not built: the solves of several particles in vector lanes
//!
//! Each particle's LDLᵀ and its three solves are a chain of five divisions and dependent
//! products, which the next particle's assembly can overlap only once the processor has got
//! past this particle's projection and pair loop. Factoring four particles' matrices side by
//! side in vector lanes would give the same bits (the same IEEE operations per lane) and hide
//! that latency. Its bound was measured first: with the factor taken of a fixed diagonal
//! matrix instead of `M` (so that it depends on nothing; the rows are then meaningless, but
//! every operation of the evaluation is still done, and no matrix falls back to the
//! pseudo-inverse), the interactions took 0.95–0.97× as long for `mls-corr` and 0.95–0.96×
//! for `mls` (medians of 60 alternated one-thread evaluations after 300 and 3000 steps). Of
//! that, the 224–239 Jacobi fallbacks (about 1 µs each) are 2.5 %, so the latency of the solves
//! costs at most 0.5–2.5 %: the lanes would save less than the machine's noise, and were not
//! built.

pub mod mls;
pub mod mls_corr;
pub mod sph;

use super::forces::{
    Derivs, Diffusion, FluidKernel, ForceError, ForceParams, One, Particles, per_particle,
    sph_particle,
};
use super::params::Method;
use crate::Real;
use crate::kernel::Kernel;
use crate::mls::{Dim, MlsDim, RowInfo};
use crate::neighbors::NeighborList;
use crate::solve::{SolverKind, SolverVisitor, SymSolver};

/// A discretisation of the momentum and continuity equations' pair terms.
pub trait Scheme<T: Real, const D: usize>: Send + Sync {
    /// The name in configs, summaries and file names.
    fn name(&self) -> &'static str;
    /// Fills `out.acc` and `out.drho` of the `parts.n_fluid` fluid particles (sized and zeroed
    /// by the caller) from their neighbours in `nl` (fluid and ghosts, centre included, radius
    /// ≥ 2h), and raises `out.max_mu`, `out.max_nu` and the fallback counts. No body forces:
    /// [`crate::fluid::forces::evaluate`] adds them, and the density diffusion unless this
    /// added it (and set `out.diffusion_added`).
    fn interactions(
        &self,
        fp: &ForceParams<T>,
        parts: &Particles<T, D>,
        nl: &NeighborList,
        out: &mut Derivs<T, D>,
    ) -> Result<(), ForceError>;
}

struct MakeScheme<T, const D: usize> {
    method: Method,
    _t: std::marker::PhantomData<T>,
}

impl<T: Real, const D: usize> SolverVisitor for MakeScheme<T, D>
where
    Dim<D>: MlsDim<D>,
{
    type Output = Box<dyn Scheme<T, D>>;
    fn visit<S: SymSolver>(self) -> Self::Output {
        match self.method {
            Method::Sph => Box::new(sph::Sph),
            Method::MlsCorr => Box::new(mls_corr::MlsCorrected::<S>::default()),
            Method::Mls => Box::new(mls::DirectMls::<S>::default()),
        }
    }
}

/// The scheme a config's `method` names, with the MLS solver `solver`: the one place where
/// names map to schemes.
pub fn scheme_of<T: Real, const D: usize>(
    method: Method,
    solver: SolverKind,
) -> Box<dyn Scheme<T, D>>
where
    Dim<D>: MlsDim<D>,
{
    solver.dispatch(MakeScheme::<T, D> {
        method,
        _t: std::marker::PhantomData,
    })
}

/// Per-thread scratch of the MLS schemes.
pub struct MlsScratch<T: Real, const D: usize>
where
    Dim<D>: MlsDim<D>,
{
    /// Per-neighbour `w_ij p(x_ji)`.
    pub pw: Vec<<Dim<D> as MlsDim<D>>::Scratch<T>>,
    /// Per-neighbour `(α^∇_ij, α^Δ_ij)` (gradient at `0..D`, Laplacian at `D`).
    pub rows: Vec<<Dim<D> as MlsDim<D>>::Row<T>>,
    /// The neighbours within `2h`: those within the MLS support `2 h_mls` first
    /// ([`close_neighbours`] returns their count), then, where `h_mls < h`, the rest.
    pub close: Vec<u32>,
    /// Scratch of [`close_neighbours`]: the neighbours between `2 h_mls` and `2h`.
    pub far: Vec<u32>,
    /// The density-diffusion terms ([`Diffusion::of_particle`]).
    pub terms: Vec<T>,
    /// How many of the neighbours in the MLS support are at least `min_mls_offset · h_mls`
    /// from the particle (set by [`close_neighbours`]).
    pub spread: usize,
}

impl<T: Real, const D: usize> Default for MlsScratch<T, D>
where
    Dim<D>: MlsDim<D>,
{
    fn default() -> Self {
        MlsScratch {
            pw: vec![<Dim<D> as MlsDim<D>>::zero_scratch(); 128],
            rows: vec![<Dim<D> as MlsDim<D>>::zero_row(); 128],
            close: Vec::with_capacity(128),
            far: Vec::with_capacity(128),
            terms: Vec::with_capacity(128),
            spread: 0,
        }
    }
}

/// The neighbours within `2h` of fluid particle `i` into `sc.close`, `i` itself left out:
/// first the `n` within the MLS support `2 h_mls`, in list order, then (only where
/// `h_mls < h`) those between `2 h_mls` and `2h`, whose MLS weights would be 0. Returns `n`;
/// `sc.spread` is set to how many of the `n` are at least `min_mls_offset · h_mls` from `i`.
/// (The Verlet list reaches `2h (1 + skin)`, and `h_mls ≤ h`.)
///
/// The centre would add nothing but a lane to the assembly (its offset is 0, so its basis
/// vector, its products in `M` and its row are all 0) and a test per neighbour to the
/// schemes' loops. The neighbours beyond the support would add lanes of zero weight: left out
/// of the assembly, a smaller support costs in proportion to its neighbours.
#[inline(always)]
pub fn close_neighbours<T: Real, const D: usize>(
    fp: &ForceParams<T>,
    parts: &Particles<T, D>,
    nl: &NeighborList,
    i: usize,
    sc: &mut MlsScratch<T, D>,
) -> usize
where
    Dim<D>: MlsDim<D>,
{
    let r2max = FluidKernel::radius(fp.h) * FluidKernel::radius(fp.h);
    let xi = parts.pos[i];
    // Keep the neighbours within 2h but the centre, without branches (the list's skin puts
    // about a third of them outside: an unpredictable test).
    let row = nl.neighbors(i);
    sc.close.resize(row.len(), 0);
    let mut m = 0;
    // The neighbours in the support not collapsed onto `i` (`min_mls_offset`).
    let r2off = fp.min_mls_offset2;
    let mut spread = 0;
    if fp.h_mls < fp.h {
        // Two lists, also without branches: within the support, and between it and 2h.
        let r2mls = FluidKernel::radius(fp.h_mls) * FluidKernel::radius(fp.h_mls);
        sc.far.resize(row.len(), 0);
        let mut f = 0;
        for &j in row {
            let d = super::forces::diff(&parts.pos[j as usize], &xi);
            let r2 = super::forces::dot(&d, &d);
            let inside = r2 < r2mls && j as usize != i;
            sc.close[m] = j;
            sc.far[f] = j;
            m += inside as usize;
            spread += (inside && r2 >= r2off) as usize;
            f += (r2 >= r2mls && r2 < r2max && j as usize != i) as usize;
        }
        sc.close.truncate(m);
        sc.close.extend_from_slice(&sc.far[..f]);
    } else {
        for &j in row {
            let d = super::forces::diff(&parts.pos[j as usize], &xi);
            let r2 = super::forces::dot(&d, &d);
            let inside = r2 < r2max && j as usize != i;
            sc.close[m] = j;
            m += inside as usize;
            spread += (inside && r2 >= r2off) as usize;
        }
        sc.close.truncate(m);
    }
    sc.spread = spread;
    m
}

/// The order-2 MLS gradient and Laplacian rows of fluid particle `i` over its neighbours
/// within the MLS support `2 h_mls`: afterwards `sc.close` holds the neighbours within `2h`
/// ([`close_neighbours`]), the first `n` of them (those within `2 h_mls`) with their rows in
/// `sc.rows[..n]`. Returns the rows' [`RowInfo`] and `n`.
#[inline(always)]
pub fn mls_rows<T: Real, const D: usize, S: SymSolver>(
    fp: &ForceParams<T>,
    parts: &Particles<T, D>,
    nl: &NeighborList,
    i: usize,
    sc: &mut MlsScratch<T, D>,
) -> Result<(RowInfo, usize), ForceError>
where
    Dim<D>: MlsDim<D>,
{
    let n = close_neighbours(fp, parts, nl, i, sc);
    Ok((rows_of::<T, D, S>(fp, parts, i, n, sc)?, n))
}

/// The rows of fluid particle `i` over the first `n` neighbours of `sc.close` into
/// `sc.rows[..n]`.
#[inline(always)]
fn rows_of<T: Real, const D: usize, S: SymSolver>(
    fp: &ForceParams<T>,
    parts: &Particles<T, D>,
    i: usize,
    n: usize,
    sc: &mut MlsScratch<T, D>,
) -> Result<RowInfo, ForceError>
where
    Dim<D>: MlsDim<D>,
{
    let nb = &sc.close[..n];
    if sc.pw.len() < n {
        sc.pw.resize(n, <Dim<D> as MlsDim<D>>::zero_scratch());
        sc.rows.resize(n, <Dim<D> as MlsDim<D>>::zero_row());
    }
    <Dim<D> as MlsDim<D>>::grad_lap_rows::<T, FluidKernel, S>(
        i,
        nb,
        &parts.pos,
        &parts.vol,
        fp.h_mls,
        fp.eps,
        &mut sc.pw,
        &mut sc.rows[..n],
    )
    .map_err(|source| ForceError::Singular {
        particle: i,
        x: parts.pos[i][0].f64(),
        y: parts.pos[i].get(1).map_or(0.0, |y| y.f64()),
        neighbors: n,
        source,
    })
}

/// The largest `|μ_ij|` of the artificial viscosity (`μ_ij = h v_ij·x_ij/(r_ij² + η²)` for
/// approaching pairs) over the neighbours `nb` of fluid particle `i`: the time step's
/// criterion over the neighbours within `2h` that the MLS rows leave out where `h_mls < h`.
#[inline(always)]
fn largest_mu<T: Real, const D: usize>(
    fp: &ForceParams<T>,
    parts: &Particles<T, D>,
    i: usize,
    nb: &[u32],
) -> T {
    let eta2 = T::c(crate::sph::MORRIS_EPS) * fp.h * fp.h;
    let (xi, vi) = (parts.pos[i], parts.vel[i]);
    let mut mu = T::zero();
    for &j in nb {
        let j = j as usize;
        let x = super::forces::diff(&xi, &parts.pos[j]);
        let v = super::forces::diff(&vi, &parts.vel[j]);
        let inv_e = T::one() / (super::forces::dot(&x, &x) + eta2);
        let m = super::forces::artificial_of(
            fp,
            T::zero(),
            super::forces::dot(&v, &x),
            inv_e,
            T::zero(),
        )
        .1;
        if m > mu {
            mu = m;
        }
    }
    mu
}

/// The row type of the MLS schemes in `D` dimensions.
pub type MlsRow<T, const D: usize> = <Dim<D> as MlsDim<D>>::Row<T>;

/// The interactions of a per-particle MLS scheme: for every fluid particle `i`, its rows
/// ([`mls_rows`]) and then `particle(i, neighbours, rows, info)`, the neighbours being those
/// within the MLS support `2 h_mls` (`2h` by default) but `i` itself; where `h_mls < h`, the
/// time step's `|μ|` of the pairs out to `2h` is added too. A particle with fewer than
/// `min_mls_neighbors` neighbours in the MLS support at `min_mls_offset · h_mls` or more from
/// it (a splash, a thin sheet, a droplet collapsed onto itself: too few for a trustworthy
/// quadratic fit) gets plain SPH instead, flagged as a fallback. The run's
/// density diffusion, if any, is added too, over the neighbours within `2h`, and
/// `out.diffusion_added` says so.
///
/// The loop runs in the copy compiled for AVX2 where the CPU has it ([`crate::wide`]). Make
/// `particle` a small closure that calls an `#[inline(always)]` function, as the built-in
/// schemes do, so that it is compiled into that copy: a closure the compiler leaves out of
/// line runs as baseline x86-64 code, whose `mul_add` is the C library's `fma` (the same
/// bits, several times slower).
pub fn mls_interactions<T, const D: usize, S, F>(
    fp: &ForceParams<T>,
    parts: &Particles<T, D>,
    nl: &NeighborList,
    out: &mut Derivs<T, D>,
    particle: F,
) -> Result<(), ForceError>
where
    T: Real,
    S: SymSolver,
    Dim<D>: MlsDim<D>,
    F: Fn(usize, &[u32], &[MlsRow<T, D>], RowInfo) -> One<T, D> + Sync + Send,
{
    let diffusion = Diffusion::of::<D>(fp);
    out.diffusion_added = diffusion.is_some();
    per_particle(parts.n_fluid, out, MlsScratch::<T, D>::default, |sc, i| {
        // Compiled for AVX2 where the CPU has it (`crate::wide`: the same bits either way).
        crate::wide::run(MlsParticle::<T, D, S, F> {
            fp,
            parts,
            nl,
            i,
            sc,
            diffusion: diffusion.as_ref(),
            particle: &particle,
            _s: std::marker::PhantomData,
        })
    })
}

/// One particle of [`mls_interactions`], as a [`crate::wide::Task`].
struct MlsParticle<'a, T: Real, const D: usize, S, F>
where
    Dim<D>: MlsDim<D>,
{
    fp: &'a ForceParams<T>,
    parts: &'a Particles<T, D>,
    nl: &'a NeighborList,
    i: usize,
    sc: &'a mut MlsScratch<T, D>,
    diffusion: Option<&'a Diffusion<T>>,
    particle: &'a F,
    _s: std::marker::PhantomData<S>,
}

impl<T, const D: usize, S, F> crate::wide::Task for MlsParticle<'_, T, D, S, F>
where
    T: Real,
    S: SymSolver,
    Dim<D>: MlsDim<D>,
    F: Fn(usize, &[u32], &[MlsRow<T, D>], RowInfo) -> One<T, D>,
{
    type Output = Result<One<T, D>, ForceError>;
    #[inline(always)]
    fn call(self) -> Self::Output {
        let MlsParticle {
            fp,
            parts,
            nl,
            i,
            sc,
            diffusion,
            particle,
            ..
        } = self;
        let n = close_neighbours(fp, parts, nl, i, sc);
        // A particle with fewer than `min_mls_neighbors` neighbours in the support, not
        // counting those within `min_mls_offset · h_mls` of it, takes plain SPH. Tested before
        // the rows, which it would not use: their assembly and solve (the pseudo-inverse's too,
        // where LDLᵀ fails) are skipped, and a singular matrix cannot stop the run. The rows'
        // own count (`RowInfo::in_support`, the support test on the scaled offsets of these
        // `n`) is tested afterwards too.
        let sparse = sc.spread < fp.min_mls_neighbors;
        let info = if sparse {
            None
        } else {
            Some(rows_of::<T, D, S>(fp, parts, i, n, sc)?)
        };
        let mut one = match info {
            Some(info) if info.in_support >= fp.min_mls_neighbors => {
                let mut one = particle(i, &sc.close[..n], &sc.rows[..n], info);
                // The pairs beyond the support (only where h_mls < h) have no terms, but they
                // keep the time step's criterion that of the neighbours within 2h.
                if n < sc.close.len() {
                    let far = largest_mu(fp, parts, i, &sc.close[n..]);
                    if far > one.mu {
                        one.mu = far;
                    }
                }
                one
            }
            _ => {
                let mut one = sph_particle(fp, parts, nl, i);
                one.sph_fallback = true;
                one
            }
        };
        // The density diffusion over the neighbours within 2h just selected (their data are
        // in the cache): the same terms in the same order as `evaluate`'s separate pass over
        // the whole list, whose other entries (the centre included) add nothing, so the same
        // bits.
        if let Some(dd) = diffusion {
            one.drho += dd.of_particle(parts, i, &sc.close, &mut sc.terms);
        }
        Ok(one)
    }
}
