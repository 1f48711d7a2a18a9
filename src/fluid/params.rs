//! Run parameters of the weakly compressible model, with their validation.
//!
//! Every field has the paper's value as its default (`experiments/dam_break.toml` spells them
//! out); a TOML file or command-line flags override them. [`Params::validate`] rejects values out
//! of range with one sentence naming the key.

use crate::solve::SolverKind;
use serde::{Deserialize, Serialize};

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
    /// `surface_hi`): see [`crate::fluid::forces`]. Stable.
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
    /// et al. 2019): exactly zero for a fluid at rest in hydrostatic balance.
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

/// Parameters of a weakly compressible SPH run in a closed 2D box.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Params {
    /// Force evaluation.
    pub method: Method,
    /// Initial particle spacing `Δp` (m).
    pub dp: f64,
    /// Smoothing length `h` (m); the kernel support is `2h`.
    pub h: f64,
    /// MLS support length as a multiple of `h` (`h_mls = h_mls_ratio · h`, ≤ 1).
    pub h_mls_ratio: f64,
    /// Simulated time (s).
    pub t_end: f64,
    /// Box width (m).
    pub box_width: f64,
    /// Box height (m).
    pub box_height: f64,
    /// Initial fluid column width `a` (m), at the left wall.
    pub column_width: f64,
    /// Initial fluid column height `H_0` (m).
    pub column_height: f64,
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
    /// Artificial viscosity coefficient `α`.
    pub alpha: f64,
    /// CFL factor `k`.
    pub cfl: f64,
    /// Mirror-ghost walls on (off: particles in free space, for conservation tests).
    pub walls: bool,
    /// Ghost velocity rule.
    pub wall_slip: WallSlip,
    /// Lennard-Jones strength `D_LJ` as a multiple of `g H_0`.
    pub lj_strength: f64,
    /// Lennard-Jones cut-off `r_0` as a multiple of `Δp`.
    pub lj_r0: f64,
    /// Solver of the MLS systems.
    pub solver: SolverKind,
    /// A particle with fewer neighbours than this inside the MLS support (a splash, a thin
    /// sheet) uses the plain SPH formulas instead of MLS (Müller et al. 2004 ask for at least 10
    /// neighbours; the paper cites them). 0 disables the fallback.
    pub min_mls_neighbors: usize,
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
    /// Density diffusion in the continuity equation (`auto`: on, hydrostatically consistent,
    /// for `mls`; off for `sph` and `mls-corr`).
    pub density_diffusion: DensityDiffusion,
    /// The coefficient `δ` of the density diffusion (0.1, Molteni & Colagrossi's value).
    pub diffusion_delta: f64,
    /// Zero threshold of the solvers; when absent, the paper's `d_M ε_M`.
    pub epsilon: Option<f64>,
    /// Neighbour-list skin as a multiple of `h`: the list is built with radius `2h (1 + skin)`
    /// and kept, over steps, while no particle has moved more than `skin · h` since.
    pub skin: f64,
    /// Particles are re-sorted by cell at the first list rebuild after this many steps (0: never).
    pub sort_every: usize,
    /// Diagnostics (front, column, energy) every this many steps.
    pub diag_every: usize,
    /// Times (s) of the density snapshots.
    pub snapshot_times: Vec<f64>,
    /// Interval (s) between VTU frames when VTK output is on.
    pub vtk_interval: f64,
}

impl Default for Params {
    fn default() -> Self {
        Params {
            method: Method::Sph,
            dp: 0.0125,
            h: 0.02,
            h_mls_ratio: 1.0,
            t_end: 1.6,
            box_width: 4.0,
            box_height: 4.0,
            column_width: 1.0,
            column_height: 2.0,
            gravity: 9.81,
            rho0: 1000.0,
            nu: 1e-6,
            gamma: 7.0,
            sound_speed: None,
            alpha: 0.2,
            cfl: 0.3,
            walls: true,
            wall_slip: WallSlip::NoSlip,
            lj_strength: 5.0,
            lj_r0: 0.5,
            solver: SolverKind::Ldlt,
            min_mls_neighbors: 10,
            mls_pressure: MlsPressure::SurfaceSwitch,
            surface_lo: 0.05,
            surface_hi: 0.2,
            mls_visc_factor: 0.125,
            density_diffusion: DensityDiffusion::Auto,
            diffusion_delta: 0.1,
            epsilon: None,
            skin: 0.2,
            sort_every: 20,
            diag_every: 5,
            snapshot_times: vec![0.01, 0.4, 0.8, 1.6],
            vtk_interval: 0.02,
        }
    }
}

/// A configuration value out of range (one sentence naming the key).
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[error("config key `{key}`: {message}")]
pub struct ConfigError {
    /// The offending key.
    pub key: String,
    /// What is wrong and what to change.
    pub message: String,
}

fn bad(key: &str, message: String) -> ConfigError {
    ConfigError {
        key: key.into(),
        message,
    }
}

impl Params {
    /// Reads a TOML file (unknown keys are errors); keys absent keep their defaults.
    pub fn from_toml(text: &str) -> Result<Self, ConfigError> {
        toml::from_str::<Params>(text).map_err(|e| {
            let msg = e.message().to_string();
            let key = msg
                .split('`')
                .nth(1)
                .map(str::to_string)
                .unwrap_or_else(|| "(file)".to_string());
            bad(&key, format!("{msg} — fix the TOML file"))
        })
    }

    /// The speed of sound `c_s` (given, or `10 √(2 g H_0)`).
    pub fn sound_speed(&self) -> f64 {
        self.sound_speed.unwrap_or_else(|| {
            10.0 * (2.0 * self.gravity.abs().max(1e-12) * self.column_height).sqrt()
        })
    }

    /// The Tait stiffness `B = c_s² ρ_0 / γ`.
    pub fn stiffness(&self) -> f64 {
        self.sound_speed().powi(2) * self.rho0 / self.gamma
    }

    /// The density diffusion this run uses (`auto` resolved for the method: never `Auto`).
    pub fn diffusion(&self) -> DensityDiffusion {
        match (self.density_diffusion, self.method) {
            (DensityDiffusion::Auto, Method::Mls) => DensityDiffusion::Fourtakas,
            (DensityDiffusion::Auto, _) => DensityDiffusion::None,
            (d, _) => d,
        }
    }

    /// The MLS support length `h_mls`.
    pub fn h_mls(&self) -> f64 {
        self.h_mls_ratio * self.h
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
        pos("dp", self.dp)?;
        pos("h", self.h)?;
        pos("t_end", self.t_end)?;
        pos("box_width", self.box_width)?;
        pos("box_height", self.box_height)?;
        pos("column_width", self.column_width)?;
        pos("column_height", self.column_height)?;
        pos("rho0", self.rho0)?;
        pos("gamma", self.gamma)?;
        pos("cfl", self.cfl)?;
        pos("vtk_interval", self.vtk_interval)?;
        nonneg("gravity", self.gravity)?;
        nonneg("nu", self.nu)?;
        nonneg("alpha", self.alpha)?;
        nonneg("lj_strength", self.lj_strength)?;
        nonneg("lj_r0", self.lj_r0)?;
        nonneg("skin", self.skin)?;
        if let Some(c) = self.sound_speed {
            pos("sound_speed", c)?;
        }
        if self.sound_speed.is_none() && self.gravity == 0.0 {
            return Err(bad(
                "sound_speed",
                "must be given when gravity = 0 (the default 10 √(2 g H_0) would be 0)".into(),
            ));
        }
        if let Some(e) = self.epsilon {
            nonneg("epsilon", e)?;
        }
        nonneg("surface_lo", self.surface_lo)?;
        nonneg("mls_visc_factor", self.mls_visc_factor)?;
        nonneg("diffusion_delta", self.diffusion_delta)?;
        if self.diffusion_delta > 1.0 {
            return Err(bad(
                "diffusion_delta",
                format!(
                    "{} is over 1 (the usual value is 0.1); a larger δ smears the density field",
                    self.diffusion_delta
                ),
            ));
        }
        if !(self.surface_hi.is_finite() && self.surface_hi > self.surface_lo) {
            return Err(bad(
                "surface_hi",
                format!(
                    "must be a finite number > surface_lo = {}, got {}",
                    self.surface_lo, self.surface_hi
                ),
            ));
        }
        if !(self.h_mls_ratio > 0.0 && self.h_mls_ratio <= 1.0) {
            return Err(bad(
                "h_mls_ratio",
                format!(
                    "must be in (0, 1] (the neighbour list is built for the SPH support), got {}",
                    self.h_mls_ratio
                ),
            ));
        }
        if self.h < self.dp {
            return Err(bad(
                "h",
                format!(
                    "must be at least dp = {} (got {}); the paper uses h = 1.6 dp",
                    self.dp, self.h
                ),
            ));
        }
        if self.h > 10.0 * self.dp {
            return Err(bad(
                "h",
                format!(
                    "{} is over 10 dp = {}: too many neighbours; use h ≈ 1.6 dp",
                    self.h,
                    10.0 * self.dp
                ),
            ));
        }
        if self.cfl > 1.0 {
            return Err(bad("cfl", format!("must be ≤ 1, got {}", self.cfl)));
        }
        if self.column_width > self.box_width {
            return Err(bad(
                "column_width",
                format!(
                    "{} exceeds box_width = {}",
                    self.column_width, self.box_width
                ),
            ));
        }
        if self.column_height > self.box_height {
            return Err(bad(
                "column_height",
                format!(
                    "{} exceeds box_height = {}",
                    self.column_height, self.box_height
                ),
            ));
        }
        if self.column_width < 2.0 * self.dp || self.column_height < 2.0 * self.dp {
            return Err(bad(
                "dp",
                format!(
                    "{} leaves fewer than two particles across the column; use a smaller dp",
                    self.dp
                ),
            ));
        }
        let n = (self.column_width / self.dp).round() * (self.column_height / self.dp).round();
        if n > 5e7 {
            return Err(bad(
                "dp",
                format!("{} gives {n:.0} particles, more than 5·10⁷", self.dp),
            ));
        }
        if self.diag_every == 0 {
            return Err(bad("diag_every", "must be ≥ 1".into()));
        }
        for &t in &self.snapshot_times {
            nonneg("snapshot_times", t)?;
        }
        Ok(())
    }
}
