//! The Tait equation of state (the paper's Eq. 20).
//!
//! `P(ρ) = B ((ρ/ρ_0)^γ − 1)` with `B = c_s² ρ_0 / γ`; the local speed of sound is
//! `c(ρ) = c_s (ρ/ρ_0)^{(γ−1)/2}`.

use crate::Real;

/// Tait's equation of state.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Tait<T> {
    /// Rest density `ρ_0`.
    pub rho0: T,
    /// Speed of sound at rest `c_s`.
    pub c0: T,
    /// Exponent `γ`.
    pub gamma: T,
}

impl<T: Real> Tait<T> {
    /// The stiffness `B = c_s² ρ_0 / γ`.
    #[inline]
    pub fn stiffness(&self) -> T {
        self.c0 * self.c0 * self.rho0 / self.gamma
    }
    /// `P(ρ)`.
    #[inline]
    pub fn pressure(&self, rho: T) -> T {
        self.stiffness() * ((rho / self.rho0).powf(self.gamma) - T::one())
    }
    /// The local speed of sound `c(ρ)`.
    #[inline]
    pub fn sound_speed(&self, rho: T) -> T {
        self.c0 * (rho / self.rho0).powf((self.gamma - T::one()) * T::c(0.5))
    }
    /// The density for a pressure (the inverse of [`Tait::pressure`]).
    #[inline]
    pub fn density(&self, p: T) -> T {
        self.rho0 * (T::one() + p / self.stiffness()).powf(T::one() / self.gamma)
    }
}
