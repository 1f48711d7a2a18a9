//! The `flags` buffer read back: the counters and the recorded error of a run (slots
//! [`flag`], codes [`error`]), turned into a [`FluidError`].

use super::device::GpuError;
use super::shared::{error, flag};
use crate::fluid::forces::ForceError;
use crate::fluid::sim::FluidError;
use crate::solve::SolveError;

/// The `flags` buffer as read back, by slot ([`flag`]).
pub(crate) struct Flags(pub Vec<u32>);

impl Flags {
    /// The value in `slot`.
    pub fn get(&self, slot: u32) -> u32 {
        self.0[slot as usize]
    }

    /// A slot holding `f32` bits.
    pub fn float(&self, slot: u32) -> f64 {
        f32::from_bits(self.get(slot)) as f64
    }

    /// Whether an error was raised.
    pub fn failed(&self) -> bool {
        self.get(flag::ERRORS) != 0
    }

    /// The recorded error, at simulated time `time` with the MLS threshold `eps`. A collapsed
    /// time step names the particle with the largest acceleration, from `rates` (the rates of
    /// the failing evaluation, read from the device only then).
    pub fn error(
        &self,
        time: f64,
        eps: f32,
        rates: impl FnOnce() -> Result<Vec<[f32; 4]>, GpuError>,
    ) -> Result<FluidError, GpuError> {
        let flags = self;
        let f = |slot: u32| flags.float(slot);
        let (x, y) = (f(flag::X), f(flag::Y));
        let (step, time, particle) = (
            flags.get(flag::STEP) as usize,
            time,
            flags.get(flag::PARTICLE),
        );
        let blow = |cause: String| FluidError::BlowUp {
            step,
            time,
            particle,
            cause,
        };
        let code = flags.get(flag::CODE);
        Ok(match code {
            error::SINGULAR | error::NONFINITE_MATRIX => {
                let pivot = flags.get(flag::PIVOT);
                FluidError::Force {
                    step,
                    time,
                    source: ForceError::Singular {
                        particle: particle as usize,
                        x,
                        y,
                        neighbors: flags.get(flag::NEIGHBORS) as usize,
                        source: if code == error::SINGULAR {
                            SolveError::ZeroPivot {
                                index: pivot as usize,
                                value: f(flag::PIVOT_VALUE),
                                epsilon: eps as f64,
                            }
                        } else {
                            SolveError::NonFinite {
                                row: (pivot / 8) as usize,
                                col: (pivot % 8) as usize,
                            }
                        },
                    },
                }
            }
            error::POSITION => blow(format!("has a non-finite position {:?}", [x, y])),
            error::VELOCITY => blow(format!("has a non-finite velocity {:?}", [x, y])),
            error::DENSITY => blow(format!("has density {x} (not finite and positive)")),
            error::LEFT_BOX => blow(format!("left the box at ({x:.4}, {y:.4}) m")),
            _ => {
                let acc = rates()?;
                let k = (0..acc.len())
                    .max_by(|&a, &b| {
                        let na = acc[a][0].hypot(acc[a][1]);
                        let nb = acc[b][0].hypot(acc[b][1]);
                        na.partial_cmp(&nb).unwrap_or(std::cmp::Ordering::Equal)
                    })
                    .unwrap_or(0);
                FluidError::BlowUp {
                    step,
                    time,
                    particle: k as u32,
                    cause: format!(
                        "has the largest acceleration and the time step collapsed to {x:e} s"
                    ),
                }
            }
        })
    }
}
