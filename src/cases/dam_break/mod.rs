//! The paper's dam break (Section 4): a water column collapsing in a closed box, checked
//! against Martin & Moyce (1952), Tables 1–2.
//!
//! - [`validation`]: the experiment's and the paper's tables, and ours beside them;
//! - [`gauges`]: front, column and wall-layer measures;
//! - [`summary`]: `summary.json`, `series.csv`, `wall_profile.csv`;
//! - [`snapshots`]: density snapshots and VTU frames;
//! - [`resources`]: the memory a run will need, checked before it allocates;
//! - [`driver`]: the one loop that runs it on any backend ([`run`] on the CPU, [`drive`] on
//!   any [`crate::fluid::backend::Backend`]).
//!
//! A run writes, under `<out>/<method>/`:
//! - `summary.json`: method, backend, precision, sizes, steps, timings, the Table 1–2 crossing
//!   times, mass drift, the largest density ratio and the largest Mach number `|v|/c_s` with
//!   their times (`max_density_t`, `max_mach`, `max_mach_t`), `status` (`"completed"`,
//!   `"failed"` with the error, or `"interrupted"`), `warnings` and `trusted` (see [`trust_warnings`] and its
//!   [`bounds`]), `notes` (what the checks noticed short of a warning, [`fallback_note`]), the
//!   run's id and commit;
//! - `series.csv`: `t,step,dt,front_z,column_h,kinetic_energy,max_density_ratio,column_near,`
//!   `column_wall,density_noise,mean_density_dev` every `diag_every` steps and at the snapshot times
//!   (`front_z` = `Z/a`; `column_h`, `column_near`, `column_wall` = `H/H_0` from the gauge at
//!   `0.2 a`, the gauge at `2h` and the wall particle, see [`gauges`]);
//! - `density_t*.png`: density-coloured snapshots (fixed colour scale shared by all methods);
//! - `density_dev_t*.png`: the same snapshots coloured by `ρ − ρ_H`, the departure from the
//!   hydrostatic density below the local free surface ([`hydrostatic_deviation`]), on a
//!   symmetric scale shared by all methods ([`DEVIATION_SCALE`]);
//! - `wall_profile.csv`: `t,x,v_y,count`, the vertical velocity next to the left wall at the
//!   snapshot times ([`gauges::wall_profile`]); its layer thickness is
//!   `summary.json`'s `wall_layer`;
//! - `tables.md`: Tables 1 and 2 with the experiment's range, the paper's value and ours;
//! - with VTK on, `vtk/frame_*.vtu` and `dam_break.pvd` (ParaView).
//!
//! - `manifest.json`: the run id, the commit and every file with its size
//!   ([`crate::io::Manifest`]).
//!
//! The folder is written in a private staging folder and put in place whole when the run ends
//! ([`crate::io::RunFolder`]): a reader sees either the previous run or this one, never a mix,
//! and a failed or interrupted run is published whole with its `status`.

pub mod driver;
pub mod gauges;
pub mod geometry;
pub mod resources;
pub mod snapshots;
pub mod summary;
pub mod validation;

pub use driver::{
    Pace, PaceGuard, RunOptions, RunResult, drive, drive_with, methods_of, run, run_with,
};
pub use gauges::{GAUGE_X_OVER_A, Sample, layer_thickness, measure, reference_speed, wall_profile};
pub use geometry::{box_size, water_column};
pub use snapshots::{
    DENSITY_SCALE, DEVIATION_SCALE, hydrostatic_deviation, snapshot_png, write_snapshots,
    write_vtu_state,
};
pub use summary::{
    Crossing, LayerPoint, NoisePoint, RunRecord, Summary, TablesWindow, TimingsJson, WallProfiles,
    bounds, fallback_note, summary_of, trust_warnings, write_outputs, write_summary,
    write_wall_profile,
};
pub use validation::{TABLES_CSV, TableRow, table_rows, tables_markdown};
