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
        self.eval().pressure(rho)
    }
    /// The local speed of sound `c(ρ)`.
    #[inline]
    pub fn sound_speed(&self, rho: T) -> T {
        self.eval().sound_speed(rho)
    }
    /// `P` and `c` of many densities: the constants and the exponents' forms worked out once
    /// (the same values as [`pressure`](Self::pressure) and
    /// [`sound_speed`](Self::sound_speed)).
    #[inline]
    pub(crate) fn eval(&self) -> TaitEval<T> {
        TaitEval {
            stiffness: self.stiffness(),
            rho0: self.rho0,
            c0: self.c0,
            gamma: Power::of(self.gamma),
            sound: Power::of((self.gamma - T::one()) * T::c(0.5)),
        }
    }
    /// The density for a pressure (the inverse of [`Tait::pressure`]).
    #[inline]
    pub fn density(&self, p: T) -> T {
        self.rho0 * (T::one() + p / self.stiffness()).powf(T::one() / self.gamma)
    }
}

/// [`Tait`] with its constants worked out, for loops over particles.
#[derive(Clone, Copy, Debug)]
pub(crate) struct TaitEval<T> {
    stiffness: T,
    rho0: T,
    c0: T,
    gamma: Power<T>,
    sound: Power<T>,
}

impl<T: Real> TaitEval<T> {
    /// `P(ρ) = B ((ρ/ρ_0)^γ − 1)`.
    #[inline(always)]
    pub(crate) fn pressure(&self, rho: T) -> T {
        self.stiffness * (self.gamma.of_x(rho / self.rho0) - T::one())
    }
    /// `c(ρ) = c_s (ρ/ρ_0)^{(γ−1)/2}`.
    #[inline(always)]
    pub(crate) fn sound_speed(&self, rho: T) -> T {
        self.c0 * self.sound.of_x(rho / self.rho0)
    }
}

/// An exponent `e` of the equation of state: whether it is whole (0 to 16), decided once.
#[derive(Clone, Copy, Debug)]
struct Power<T> {
    e: T,
    /// `Some(e)` when `e` is a whole number from 0 to 16.
    whole: Option<u32>,
}

impl<T: Real> Power<T> {
    fn of(e: T) -> Self {
        let whole =
            (e >= T::zero() && e <= T::c(16.0) && e == e.floor()).then(|| e.to_u32().unwrap_or(0));
        Power { e, whole }
    }
    /// `x^e`: by repeated squaring when `e` is whole ([`whole_pow`]), else `powf`.
    #[inline(always)]
    fn of_x(&self, x: T) -> T {
        match self.whole {
            Some(n) => whole_pow(x, n),
            None => x.powf(self.e),
        }
    }
}

/// `x^n` for `n ≤ 16` by repeated squaring. Five bits cover 0..=16; a clear bit multiplies by
/// 1, which leaves the product as it is (exactly, NaN and infinities too): the value of
/// skipping it, without a branch per particle, so a loop over particles can run in vector
/// lanes.
#[inline(always)]
fn whole_pow<T: Real>(x: T, n: u32) -> T {
    let (mut acc, mut base) = (T::one(), x);
    for bit in 0..5 {
        acc *= if (n >> bit) & 1 == 1 { base } else { T::one() };
        base *= base;
    }
    acc
}

/// `x^e`: by repeated squaring when `e` is a whole number from 0 to 16 (the paper's `γ = 7`
/// and its `(γ − 1)/2 = 3`: a few multiplications instead of a `pow` call, within a few ulps of
/// it), else `powf`.
#[cfg(test)]
fn pow<T: Real>(x: T, e: T) -> T {
    Power::of(e).of_x(x)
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
