//! Run parameters of the weakly compressible model, with their validation.
//!
//! The parameters sit in six tables, as in the TOML file: `[case]` (box, column, end time),
//! `[physics]` (fluid, gravity), `[boundary]` (walls), `[numerics]` (method, resolution,
//! stabilisation, time step, neighbour list), `[mls]` (the MLS operators) and `[output]`.
//! [`Params::default`] is the shipped `experiments/dam_break.toml` (the paper's values, with the
//! solver settings the reproduction uses; a test proves they are equal); a TOML file or
//! command-line flags override them. [`Params::from_toml`] rejects unknown keys, names the line
//! and column of a syntax error and tells an old flat file what moved where;
//! [`Params::validate`] rejects values out of range with one sentence naming the key.

use crate::solve::SolverKind;
use serde::{Deserialize, Serialize};

/// The shipped configuration (`experiments/dam_break.toml`).
pub const SHIPPED_TOML: &str = include_str!("../../experiments/dam_break.toml");

/// The three force evaluations of the paper's Section 4.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub enum Method {
    /// Standard SPH: symmetric pressure gradient, artificial viscosity, Morris viscous term.
    #[default]
    #[serde(rename = "sph")]
    Sph,
    /// SPH with `∇_i W_ij` replaced by the order-2 corrected kernel gradient (Eq. 18) and the
    /// viscous term by the order-2 MLS Laplacian (Eq. 17).
    #[serde(rename = "mls-corr")]
    MlsCorr,
    /// Direct order-2 MLS discretisation of the continuity and momentum equations.
    #[serde(rename = "mls")]
    Mls,
}

impl Method {
    /// All methods, in the paper's order.
    pub const ALL: [Method; 3] = [Method::Sph, Method::MlsCorr, Method::Mls];
    /// The name used on the command line and in file names.
    pub fn name(self) -> &'static str {
        match self {
            Method::Sph => "sph",
            Method::MlsCorr => "mls-corr",
            Method::Mls => "mls",
        }
    }
    /// Parses `sph`, `mls-corr` or `mls`.
    pub fn parse(s: &str) -> Result<Self, String> {
        Method::ALL
            .into_iter()
            .find(|m| m.name() == s)
            .ok_or_else(|| format!("unknown method '{s}': use sph, mls-corr, mls or all"))
    }
}

/// Velocity of the mirror ghosts.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum WallSlip {
    /// Ghosts carry `−v` (the paper's choice).
    #[default]
    NoSlip,
    /// Ghosts reverse only the velocity component normal to the wall.
    FreeSlip,
}

/// The pressure gradient of direct MLS (`method = "mls"`).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum MlsPressure {
    /// `Σ_j α_ij (P_j − P_i)` in the interior, blended into `Σ_j α_ij (P_j + P_i)` at the free
    /// surface, where the anchor vector `h |Σ_j α_ij|` exceeds `surface_lo` (fully at
    /// `surface_hi`): see [`crate::fluid::schemes`]. Stable.
    #[default]
    SurfaceSwitch,
    /// `Σ_j α_ij (P_j − P_i)` everywhere, the paper's formula as written: unstable at the free
    /// surface (the run blows up within about 0.01 s), kept for the record.
    Difference,
}

/// A density-diffusion term added to the continuity equation (δ-SPH), see
/// [`crate::fluid::forces`] for the formulas.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum DensityDiffusion {
    /// The method's default: [`Fourtakas`](Self::Fourtakas) for direct MLS (`mls`), none for
    /// `sph` and `mls-corr`, which run as the paper ran them.
    #[default]
    Auto,
    /// No diffusion (the paper).
    None,
    /// Molteni & Colagrossi (2009): `δ h c₀ Σ_j 2 (ρ_j − ρ_i) (−F_ij) V_j`; drifts under gravity.
    Molteni,
    /// Molteni & Colagrossi with the hydrostatic part of `ρ_j − ρ_i` subtracted (after Fourtakas
    /// et al. 2019): zero, to second order in the pairs' height difference, for a fluid at rest
    /// in hydrostatic balance.
    Fourtakas,
}

impl DensityDiffusion {
    /// The name used in configs (`auto`, `none`, `molteni`, `fourtakas`).
    pub fn name(self) -> &'static str {
        match self {
            DensityDiffusion::Auto => "auto",
            DensityDiffusion::None => "none",
            DensityDiffusion::Molteni => "molteni",
            DensityDiffusion::Fourtakas => "fourtakas",
        }
    }
    /// Parses a config name.
    pub fn parse(s: &str) -> Result<Self, String> {
        [
            DensityDiffusion::Auto,
            DensityDiffusion::None,
            DensityDiffusion::Molteni,
            DensityDiffusion::Fourtakas,
        ]
        .into_iter()
        .find(|d| d.name() == s)
        .ok_or_else(|| {
            format!("unknown density diffusion '{s}': use auto, none, molteni or fourtakas")
        })
    }
}

/// The case: the box, the water column and the simulated time. (TOML table `[case]`.)
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct CaseParams {
    /// The dimension: 2 (the paper's case) or 3 (the column extruded across a walled channel
    /// of width `column_width`; CPU only).
    pub dim: usize,
    /// Box width (m).
    pub box_width: f64,
    /// Box height (m).
    pub box_height: f64,
    /// Initial fluid column width `a` (m), at the left wall.
    pub column_width: f64,
    /// Initial fluid column height `H_0` (m).
    pub column_height: f64,
    /// Simulated time (s).
    pub t_end: f64,
}

impl Default for CaseParams {
    fn default() -> Self {
        CaseParams {
            dim: 2,
            box_width: 4.0,
            box_height: 4.0,
            column_width: 1.0,
            column_height: 2.0,
            t_end: 1.6,
        }
    }
}

/// The fluid and gravity. (TOML table `[physics]`.)
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct PhysicsParams {
    /// Gravity `g` (m/s²); 0 switches it off.
    pub gravity: f64,
    /// Rest density `ρ_0` (kg/m³).
    pub rho0: f64,
    /// Kinematic viscosity `ν` (m²/s).
    pub nu: f64,
    /// Tait exponent `γ`.
    pub gamma: f64,
    /// Speed of sound `c_s` (m/s); when absent, `10 √(2 g H_0)`.
    pub sound_speed: Option<f64>,
}

impl Default for PhysicsParams {
    fn default() -> Self {
        PhysicsParams {
            gravity: 9.81,
            rho0: 1000.0,
            nu: 1e-6,
            gamma: 7.0,
            sound_speed: None,
        }
    }
}

/// The walls: mirror ghosts and Lennard-Jones wall particles (see [`crate::fluid::walls`]). (TOML table `[boundary]`.)
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct BoundaryParams {
    /// Mirror-ghost walls on (off: particles in free space, for conservation tests).
    pub walls: bool,
    /// Ghost velocity rule.
    pub wall_slip: WallSlip,
    /// Lennard-Jones strength `D_LJ` as a multiple of `g H_0`.
    pub lj_strength: f64,
    /// Lennard-Jones cut-off `r_0` as a multiple of `Δp`.
    pub lj_r0: f64,
}

impl Default for BoundaryParams {
    fn default() -> Self {
        BoundaryParams {
            walls: true,
            wall_slip: WallSlip::NoSlip,
            lj_strength: 5.0,
            lj_r0: 0.5,
        }
    }
}

/// The discretisation: force evaluation, resolution, stabilisation, time step and neighbour list. (TOML table `[numerics]`.)
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct NumericsParams {
    /// Force evaluation.
    pub method: Method,
    /// Initial particle spacing `Δp` (m).
    pub dp: f64,
    /// Smoothing length `h` (m); the kernel support is `2h`.
    pub h: f64,
    /// Artificial viscosity coefficient `α`.
    pub alpha: f64,
    /// CFL factor `k`.
    pub cfl: f64,
    /// Density diffusion in the continuity equation (`auto`: on, hydrostatically consistent,
    /// for `mls`; off for `sph` and `mls-corr`).
    pub density_diffusion: DensityDiffusion,
    /// The coefficient `δ` of the density diffusion (0.1, Molteni & Colagrossi's value).
    pub diffusion_delta: f64,
    /// Neighbour-list skin as a multiple of `h`: the list is built with radius `2h (1 + skin)`
    /// and kept, over steps, while no particle has moved more than `skin · h` since (the
    /// default 0.2 from measurement: [`crate::fluid::sim`]'s docs, "The skin").
    pub skin: f64,
    /// Particles are re-sorted by cell at the first list rebuild after this many steps (0: never).
    pub sort_every: usize,
}

impl Default for NumericsParams {
    fn default() -> Self {
        NumericsParams {
            method: Method::Sph,
            dp: 0.0125,
            h: 0.02,
            alpha: 0.2,
            cfl: 0.3,
            density_diffusion: DensityDiffusion::Auto,
            diffusion_delta: 0.1,
            skin: 0.2,
            sort_every: 20,
        }
    }
}

/// The MLS operators of `mls-corr` and `mls`. (TOML table `[mls]`.)
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct MlsParams {
    /// MLS support length as a multiple of `h` (`h_mls = h_mls_ratio · h`, ≤ 1; the paper's
    /// is 1). A smaller support is cheaper per step but not per run: see "Tried and not kept:
    /// a smaller MLS support" in [`crate::fluid::schemes`].
    pub h_mls_ratio: f64,
    /// Solver of the MLS systems.
    pub solver: SolverKind,
    /// Zero threshold of the solvers; when absent, the paper's `d_M ε_M`.
    pub epsilon: Option<f64>,
    /// A particle with fewer neighbours than this inside the MLS support (a splash, a thin
    /// sheet) uses the plain SPH formulas instead of MLS (Müller et al. 2004 ask for at least 10
    /// neighbours; the paper cites them). Its MLS matrix is then neither assembled nor solved,
    /// so a singular one (plain LDLᵀ) cannot stop the run. 0 disables the fallback.
    pub min_mls_neighbors: usize,
    /// Neighbours closer than `min_mls_offset · h_mls` to the particle do not count towards
    /// `min_mls_neighbors`. A splash fragment whose particles have collapsed onto one another
    /// (a clump of a dozen particles within a fifth of `h`, seen at the end of the paper's
    /// direct-MLS run) has enough neighbours but no spread: its MLS matrix is nearly
    /// singular at the scale `h_mls`, the pseudo-inverse's rows are large, and such a clump
    /// once drove a density negative. With this rule it takes plain SPH, whose artificial
    /// viscosity damps it. 0 counts every neighbour (the rule before this key). See
    /// "Collapsed neighbourhoods" in [`crate::fluid::schemes`].
    pub min_mls_offset: f64,
    /// Direct MLS: the pressure-gradient form.
    pub mls_pressure: MlsPressure,
    /// Direct MLS: the free-surface indicator `h |Σ_j α_ij|` below which a particle is interior
    /// (difference form).
    pub surface_lo: f64,
    /// Direct MLS: the indicator at and above which a particle is on the free surface (sum form).
    pub surface_hi: f64,
    /// Direct MLS: `ν_i = ν + mls_visc_factor · α c_s h` where `(∇·v)_i < 0`. Default 1/8, the
    /// effective kinematic viscosity of Monaghan's artificial term in 2D, `α c_s h/(2(d + 2))`
    /// (our reading of the paper's formula; 1 is the literal reading, eight times as viscous).
    pub mls_visc_factor: f64,
}

impl Default for MlsParams {
    fn default() -> Self {
        MlsParams {
            h_mls_ratio: 1.0,
            solver: SolverKind::Auto,
            epsilon: Some(1e-2),
            min_mls_neighbors: 10,
            min_mls_offset: 0.25,
            mls_pressure: MlsPressure::SurfaceSwitch,
            surface_lo: 0.05,
            surface_hi: 0.2,
            mls_visc_factor: 0.125,
        }
    }
}

/// What a run records. (TOML table `[output]`.)
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct OutputParams {
    /// Diagnostics (front, column, energy) every this many steps.
    pub diag_every: usize,
    /// Times (s) of the density snapshots.
    pub snapshot_times: Vec<f64>,
    /// Interval (s) between VTU frames when VTK output is on.
    pub vtk_interval: f64,
}

impl Default for OutputParams {
    fn default() -> Self {
        OutputParams {
            diag_every: 5,
            snapshot_times: vec![0.01, 0.4, 0.8, 1.6],
            vtk_interval: 0.02,
        }
    }
}

/// Parameters of a weakly compressible SPH run in a closed box, in the tables of the TOML file
/// (`experiments/dam_break.toml`): `[case]`, `[physics]`, `[boundary]`, `[numerics]`, `[mls]`,
/// `[output]`. [`Params::default`] equals that file (tests/fluid.rs proves it).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Params {
    /// The case: box, column, end time.
    pub case: CaseParams,
    /// The fluid and gravity.
    pub physics: PhysicsParams,
    /// The walls.
    pub boundary: BoundaryParams,
    /// The discretisation.
    pub numerics: NumericsParams,
    /// The MLS operators.
    pub mls: MlsParams,
    /// What a run records.
    pub output: OutputParams,
}

/// The table of every key (`(key, table)`), for the error that tells an old flat file what
/// moved where.
pub const KEY_TABLES: &[(&str, &str)] = &[
    ("dim", "case"),
    ("box_width", "case"),
    ("box_height", "case"),
    ("column_width", "case"),
    ("column_height", "case"),
    ("t_end", "case"),
    ("gravity", "physics"),
    ("rho0", "physics"),
    ("nu", "physics"),
    ("gamma", "physics"),
    ("sound_speed", "physics"),
    ("walls", "boundary"),
    ("wall_slip", "boundary"),
    ("lj_strength", "boundary"),
    ("lj_r0", "boundary"),
    ("method", "numerics"),
    ("dp", "numerics"),
    ("h", "numerics"),
    ("alpha", "numerics"),
    ("cfl", "numerics"),
    ("density_diffusion", "numerics"),
    ("diffusion_delta", "numerics"),
    ("skin", "numerics"),
    ("sort_every", "numerics"),
    ("h_mls_ratio", "mls"),
    ("solver", "mls"),
    ("epsilon", "mls"),
    ("min_mls_neighbors", "mls"),
    ("min_mls_offset", "mls"),
    ("mls_pressure", "mls"),
    ("surface_lo", "mls"),
    ("surface_hi", "mls"),
    ("mls_visc_factor", "mls"),
    ("diag_every", "output"),
    ("snapshot_times", "output"),
    ("vtk_interval", "output"),
];

/// The box's extent along each axis: `(W, H)` in 2D, `(W, H, a)` in 3D (the column extruded
/// across a channel as wide as the column).
pub fn box_size<const D: usize>(p: &Params) -> [f64; D] {
    std::array::from_fn(|a| match a {
        0 => p.case.box_width,
        1 => p.case.box_height,
        _ => p.case.column_width,
    })
}

/// A configuration value out of range (one sentence naming the key).
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[error("{}: {message}", subject(.key))]
pub struct ConfigError {
    /// The offending key, as `table.key` or a bare key (its table is then named in the
    /// message); `(file)` for an error of the file's syntax that no key is at.
    pub key: String,
    /// What is wrong and what to change.
    pub message: String,
}

/// `config key `k` in [table]`, or `the config file` when no key is at fault.
fn subject(key: &str) -> String {
    if key.is_empty() || key == "(file)" {
        "the config file".into()
    } else {
        format!("config key `{key}`{}", table_suffix(key))
    }
}

/// The key path (`table.key`) of the TOML line holding byte `at` of `text`: the key before
/// that line's `=`, and the last `[table]` header above it. None when the line has no key
/// before `at` (a header, a syntax error before any key).
fn key_path_at(text: &str, at: usize) -> Option<String> {
    let at = at.min(text.len());
    let start = text[..at].rfind('\n').map_or(0, |k| k + 1);
    let line = &text[start..];
    let line = &line[..line.find('\n').unwrap_or(line.len())];
    let eq = line.find('=')?;
    if start + eq > at {
        return None;
    }
    let key = line[..eq].trim().trim_matches('"').trim_matches('\'');
    if key.is_empty() || key.starts_with('[') || key.starts_with('#') {
        return None;
    }
    let table = text[..start].lines().rev().find_map(|l| {
        let l = l.trim();
        l.starts_with('[')
            .then(|| l.trim_matches(|c| c == '[' || c == ']').trim().to_string())
    });
    Some(match table {
        Some(t) if !t.is_empty() => format!("{t}.{key}"),
        _ => key.to_string(),
    })
}

/// ` in [table]` for a key of a table, empty otherwise.
fn table_suffix(key: &str) -> String {
    KEY_TABLES
        .iter()
        .find(|(k, _)| *k == key)
        .map(|(_, t)| format!(" in [{t}]"))
        .unwrap_or_default()
}

pub(crate) fn bad(key: &str, message: String) -> ConfigError {
    ConfigError {
        key: key.into(),
        message,
    }
}

impl Params {
    /// Reads a TOML file in tables (unknown keys are errors; keys absent keep their defaults).
    /// A file in the old flat layout gets an error naming, for each key, the table it moved to.
    /// Syntax and type errors name the line and column.
    pub fn from_toml(text: &str) -> Result<Self, ConfigError> {
        let located = |e: &toml::de::Error| -> String {
            match e.span() {
                Some(span) => {
                    let before = &text[..span.start.min(text.len())];
                    let line = before.matches('\n').count() + 1;
                    let col = before.rsplit('\n').next().map_or(0, |l| l.chars().count()) + 1;
                    format!("line {line}, column {col}: ")
                }
                None => String::new(),
            }
        };
        let key_of = |e: &toml::de::Error| {
            e.span()
                .and_then(|s| key_path_at(text, s.start))
                .unwrap_or_else(|| "(file)".to_string())
        };
        let table: toml::Table = toml::from_str(text).map_err(|e| {
            bad(
                &key_of(&e),
                format!("{}{} — fix the TOML syntax", located(&e), e.message()),
            )
        })?;
        let groups = ["case", "physics", "boundary", "numerics", "mls", "output"];
        let mut moved = vec![];
        for (k, v) in &table {
            if groups.contains(&k.as_str()) && v.is_table() {
                continue;
            }
            match KEY_TABLES.iter().find(|(key, _)| key == k) {
                Some((key, t)) => moved.push(format!("{key} → [{t}]")),
                None => {
                    return Err(bad(
                        k,
                        format!(
                            "unknown top-level key; the tables are [{}] (see experiments/dam_break.toml)",
                            groups.join("], [")
                        ),
                    ));
                }
            }
        }
        if let Some(first) = moved.first() {
            let key = first.split(' ').next().unwrap_or_default();
            return Err(bad(
                key,
                format!(
                    "this is the old flat layout: the keys now sit in tables. Moved: {}. Put each \
                     key under its table's header, as experiments/dam_break.toml does",
                    moved.join(", ")
                ),
            ));
        }
        toml::from_str::<Params>(text).map_err(|e| {
            let msg = e.message().to_string();
            // The key from the error's place in the file; else a key the message names (an
            // unknown field), never a value the message quotes.
            let key = e
                .span()
                .and_then(|s| key_path_at(text, s.start))
                .or_else(|| {
                    msg.split('`')
                        .nth(1)
                        .filter(|k| KEY_TABLES.iter().any(|(key, _)| key == k))
                        .map(str::to_string)
                })
                .unwrap_or_else(|| "(file)".to_string());
            bad(&key, format!("{}{msg} — fix the TOML file", located(&e)))
        })
    }

    /// The shipped configuration, `experiments/dam_break.toml` (the paper's case with the
    /// settings the reproduction uses); equal to [`Params::default`].
    pub fn shipped() -> Self {
        Self::from_toml(SHIPPED_TOML).expect("experiments/dam_break.toml parses")
    }

    /// The speed of sound `c_s` (given, or `10 √(2 g H_0)`).
    pub fn sound_speed(&self) -> f64 {
        self.physics.sound_speed.unwrap_or_else(|| {
            10.0 * (2.0 * self.physics.gravity.abs().max(1e-12) * self.case.column_height).sqrt()
        })
    }

    /// The Tait stiffness `B = c_s² ρ_0 / γ`.
    pub fn stiffness(&self) -> f64 {
        self.sound_speed().powi(2) * self.physics.rho0 / self.physics.gamma
    }

    /// The density diffusion this run uses (`auto` resolved for the method: never `Auto`).
    pub fn diffusion(&self) -> DensityDiffusion {
        match (self.numerics.density_diffusion, self.numerics.method) {
            (DensityDiffusion::Auto, Method::Mls) => DensityDiffusion::Fourtakas,
            (DensityDiffusion::Auto, _) => DensityDiffusion::None,
            (d, _) => d,
        }
    }

    /// The MLS support length `h_mls`.
    pub fn h_mls(&self) -> f64 {
        self.mls.h_mls_ratio * self.numerics.h
    }

    /// Checks every value; the error names the key and the accepted range.
    pub fn validate(&self) -> Result<(), ConfigError> {
        let pos = |key: &str, v: f64| -> Result<(), ConfigError> {
            if v.is_finite() && v > 0.0 {
                Ok(())
            } else {
                Err(bad(key, format!("must be a finite number > 0, got {v}")))
            }
        };
        let nonneg = |key: &str, v: f64| -> Result<(), ConfigError> {
            if v.is_finite() && v >= 0.0 {
                Ok(())
            } else {
                Err(bad(key, format!("must be a finite number ≥ 0, got {v}")))
            }
        };
        pos("dp", self.numerics.dp)?;
        pos("h", self.numerics.h)?;
        pos("t_end", self.case.t_end)?;
        pos("box_width", self.case.box_width)?;
        pos("box_height", self.case.box_height)?;
        pos("column_width", self.case.column_width)?;
        pos("column_height", self.case.column_height)?;
        pos("rho0", self.physics.rho0)?;
        pos("gamma", self.physics.gamma)?;
        pos("cfl", self.numerics.cfl)?;
        pos("vtk_interval", self.output.vtk_interval)?;
        nonneg("gravity", self.physics.gravity)?;
        nonneg("nu", self.physics.nu)?;
        nonneg("alpha", self.numerics.alpha)?;
        nonneg("lj_strength", self.boundary.lj_strength)?;
        nonneg("lj_r0", self.boundary.lj_r0)?;
        nonneg("skin", self.numerics.skin)?;
        if let Some(c) = self.physics.sound_speed {
            pos("sound_speed", c)?;
        }
        if self.physics.sound_speed.is_none() && self.physics.gravity == 0.0 {
            return Err(bad(
                "sound_speed",
                "must be given when gravity = 0 (the default 10 √(2 g H_0) would be 0)".into(),
            ));
        }
        if let Some(e) = self.mls.epsilon {
            nonneg("epsilon", e)?;
        }
        nonneg("surface_lo", self.mls.surface_lo)?;
        if !(self.mls.min_mls_offset >= 0.0 && self.mls.min_mls_offset < 1.0) {
            return Err(bad(
                "min_mls_offset",
                format!(
                    "must be in [0, 1) (a fraction of h_mls; the lattice's nearest neighbours \
                     are at dp ≈ 0.6 h), got {}",
                    self.mls.min_mls_offset
                ),
            ));
        }
        nonneg("mls_visc_factor", self.mls.mls_visc_factor)?;
        nonneg("diffusion_delta", self.numerics.diffusion_delta)?;
        if self.numerics.diffusion_delta > 1.0 {
            return Err(bad(
                "diffusion_delta",
                format!(
                    "{} is over 1 (the usual value is 0.1); a larger δ smears the density field",
                    self.numerics.diffusion_delta
                ),
            ));
        }
        if !(self.mls.surface_hi.is_finite() && self.mls.surface_hi > self.mls.surface_lo) {
            return Err(bad(
                "surface_hi",
                format!(
                    "must be a finite number > surface_lo = {}, got {}",
                    self.mls.surface_lo, self.mls.surface_hi
                ),
            ));
        }
        if !(self.mls.h_mls_ratio > 0.0 && self.mls.h_mls_ratio <= 1.0) {
            return Err(bad(
                "h_mls_ratio",
                format!(
                    "must be in (0, 1] (the neighbour list is built for the SPH support), got {}",
                    self.mls.h_mls_ratio
                ),
            ));
        }
        if self.numerics.h < self.numerics.dp {
            return Err(bad(
                "h",
                format!(
                    "must be at least dp = {} (got {}); the paper uses h = 1.6 dp",
                    self.numerics.dp, self.numerics.h
                ),
            ));
        }
        if self.numerics.h > 10.0 * self.numerics.dp {
            return Err(bad(
                "h",
                format!(
                    "{} is over 10 dp = {}: too many neighbours; use h ≈ 1.6 dp",
                    self.numerics.h,
                    10.0 * self.numerics.dp
                ),
            ));
        }
        if self.numerics.cfl > 1.0 {
            return Err(bad(
                "cfl",
                format!("must be ≤ 1, got {}", self.numerics.cfl),
            ));
        }
        if self.case.column_width > self.case.box_width {
            return Err(bad(
                "column_width",
                format!(
                    "{} exceeds box_width = {}",
                    self.case.column_width, self.case.box_width
                ),
            ));
        }
        if self.case.column_height > self.case.box_height {
            return Err(bad(
                "column_height",
                format!(
                    "{} exceeds box_height = {}",
                    self.case.column_height, self.case.box_height
                ),
            ));
        }
        if self.case.column_width < 2.0 * self.numerics.dp
            || self.case.column_height < 2.0 * self.numerics.dp
        {
            return Err(bad(
                "dp",
                format!(
                    "{} leaves fewer than two particles across the column; use a smaller dp",
                    self.numerics.dp
                ),
            ));
        }
        let mut n = (self.case.column_width / self.numerics.dp).round()
            * (self.case.column_height / self.numerics.dp).round();
        if self.case.dim == 3 {
            n *= (self.case.column_width / self.numerics.dp).round();
        }
        if n > 5e7 {
            return Err(bad(
                "dp",
                format!(
                    "{} gives {n:.0} particles, more than 5·10⁷",
                    self.numerics.dp
                ),
            ));
        }
        if !(self.case.dim == 2 || self.case.dim == 3) {
            return Err(bad("dim", format!("must be 2 or 3, got {}", self.case.dim)));
        }
        if self.output.diag_every == 0 {
            return Err(bad("diag_every", "must be ≥ 1".into()));
        }
        for &t in &self.output.snapshot_times {
            nonneg("snapshot_times", t)?;
        }
        Ok(())
    }
}
