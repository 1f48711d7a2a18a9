//! The boundary of the fluid as one pluggable part: the ghosts it adds around the fluid and
//! their state, what counts as inside, and the body force it exerts. The mirror box of
//! [`crate::fluid::walls`] ([`MirrorBox`](crate::fluid::walls::MirrorBox): mirror ghosts, and
//! Lennard-Jones wall particles as its body force) is the first implementation; a
//! dummy-particle or Adami-style wall, a periodic channel or a user's own (tests/extend.rs)
//! implements the same trait and is passed to
//! [`Simulation::with_model`](crate::fluid::Simulation::with_model).

use crate::Real;

/// A ghost: which fluid particle it images, and how (`mirror[a]`: −1 across the low wall of
/// axis `a`, +1 across the high wall, 0 not mirrored along it; a boundary may use the tag as it
/// likes).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Ghost<const D: usize = 2> {
    /// The fluid particle it images.
    pub source: u32,
    /// The image's tag per axis.
    pub mirror: [i8; D],
}

/// A boundary of the fluid domain.
pub trait Boundary<T: Real, const D: usize>: Send + Sync {
    /// A short name, as in "left the box" (`box` for the mirror box).
    fn name(&self) -> &'static str;
    /// Replaces `out` with the ghosts of the fluid particles at `pos` that a particle within
    /// `reach` of them needs (called at every neighbour-list build; the ghost set is kept while
    /// the list is, and its state refreshed with [`ghost_state`](Self::ghost_state)).
    fn ghosts(&self, pos: &[[T; D]], reach: T, out: &mut Vec<Ghost<D>>);
    /// The position and velocity of ghost `g`, from its source's position `x` and velocity
    /// `v` (it takes the source's mass and density).
    fn ghost_state(&self, g: &Ghost<D>, x: &[T; D], v: &[T; D]) -> ([T; D], [T; D]);
    /// [`ghost_state`](Self::ghost_state) of every ghost of `ghosts`, from its source's entry
    /// of `pos` and `vel`, into the same entry of `out_pos` and `out_vel` (as long as
    /// `ghosts`): one dynamic call for all of them, the per-ghost state inlined (the step
    /// refreshes the ghosts twice per step this way).
    fn ghost_states(
        &self,
        ghosts: &[Ghost<D>],
        pos: &[[T; D]],
        vel: &[[T; D]],
        out_pos: &mut [[T; D]],
        out_vel: &mut [[T; D]],
    ) {
        for ((g, xo), vo) in ghosts.iter().zip(out_pos).zip(out_vel) {
            let k = g.source as usize;
            (*xo, *vo) = self.ghost_state(g, &pos[k], &vel[k]);
        }
    }
    /// True when `x` is inside the domain (a particle outside stops the run).
    fn contains(&self, x: &[T; D]) -> bool;
    /// The index of the first of `pos` outside the domain ([`contains`](Self::contains)
    /// false), if any: one dynamic call for a whole slice, the test inlined (the check after
    /// each step calls it on chunks of the state).
    fn first_outside(&self, pos: &[[T; D]]) -> Option<usize> {
        // Branch-free over the slice, then the position only when something is outside.
        if pos.iter().fold(true, |all, x| all & self.contains(x)) {
            None
        } else {
            pos.iter().position(|x| !self.contains(x))
        }
    }
    /// The acceleration the boundary exerts on a fluid particle at `x` (zero by default).
    fn body_force(&self, x: &[T; D]) -> [T; D] {
        let _ = x;
        [T::zero(); D]
    }
    /// Adds [`body_force`](Self::body_force) at `pos[i]` to `acc[i]` for every fluid particle,
    /// in parallel: one dynamic call per evaluation, the per-particle force inlined.
    fn add_body_forces(&self, pos: &[[T; D]], acc: &mut [[T; D]]) {
        super::forces::add_field(pos, acc, |x| self.body_force(x));
    }
}
