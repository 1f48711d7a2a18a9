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
        self.stiffness() * (pow(rho / self.rho0, self.gamma) - T::one())
    }
    /// The local speed of sound `c(ρ)`.
    #[inline]
    pub fn sound_speed(&self, rho: T) -> T {
        self.c0 * pow(rho / self.rho0, (self.gamma - T::one()) * T::c(0.5))
    }
    /// The density for a pressure (the inverse of [`Tait::pressure`]).
    #[inline]
    pub fn density(&self, p: T) -> T {
        self.rho0 * (T::one() + p / self.stiffness()).powf(T::one() / self.gamma)
    }
}

/// `x^e`: by repeated squaring when `e` is a whole number from 0 to 16 (the paper's `γ = 7`
/// and its `(γ − 1)/2 = 3`: a few multiplications instead of a `pow` call, within a few ulps of
/// it), else `powf`.
#[inline(always)]
fn pow<T: Real>(x: T, e: T) -> T {
    if e >= T::zero() && e <= T::c(16.0) && e == e.floor() {
        let mut n = e.to_usize().unwrap_or(0);
        let (mut acc, mut base) = (T::one(), x);
        while n > 0 {
            if n & 1 == 1 {
                acc *= base;
            }
            base *= base;
            n >>= 1;
        }
        acc
    } else {
        x.powf(e)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Whole exponents by squaring agree with `powf` to a few ulps (the products round up to
    /// once each: 4 multiplications for `x^7`, so ≤ 4 ulps; 8 ulps allowed, i.e. 2e-15).
    #[test]
    fn whole_powers_match_powf() {
        for &x in &[0.5f64, 0.97, 1.0, 1.003, 1.3, 2.0] {
            for e in 0..=16 {
                let a = pow(x, e as f64);
                let b = x.powf(e as f64);
                assert!(
                    (a - b).abs() <= 8.0 * f64::EPSILON * b.abs(),
                    "{x}^{e}: {a} vs {b}"
                );
            }
            assert_eq!(pow(x, 7.5), x.powf(7.5));
        }
    }
}
