//! The axes of the study's tables: the operators, the regions of the domain and the precisions.

/// The operators of the study.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Operator {
    /// SPH gradient, Eq. 4 minus form.
    SphGrad,
    /// Order-1 MLS gradient.
    Mls1Grad,
    /// Order-2 MLS gradient.
    Mls2Grad,
    /// Morris SPH Laplacian (Eq. 14).
    SphLap,
    /// Morris Laplacian with order-1 corrected kernel gradients (Eq. 15).
    Mls1Lap,
    /// Order-2 MLS Laplacian (Eq. 17).
    Mls2Lap,
}

impl Operator {
    /// All operators, gradients first.
    pub const ALL: [Operator; 6] = [
        Operator::SphGrad,
        Operator::Mls1Grad,
        Operator::Mls2Grad,
        Operator::SphLap,
        Operator::Mls1Lap,
        Operator::Mls2Lap,
    ];
    /// Name used in reports.
    pub fn name(self) -> &'static str {
        match self {
            Operator::SphGrad => "sph_grad",
            Operator::Mls1Grad => "mls1_grad",
            Operator::Mls2Grad => "mls2_grad",
            Operator::SphLap => "sph_lap",
            Operator::Mls1Lap => "mls1_lap",
            Operator::Mls2Lap => "mls2_lap",
        }
    }
    /// The MLS order (0 for plain SPH).
    pub fn order(self) -> usize {
        match self {
            Operator::SphGrad | Operator::SphLap => 0,
            Operator::Mls1Grad | Operator::Mls1Lap => 1,
            Operator::Mls2Grad | Operator::Mls2Lap => 2,
        }
    }
    /// True for the gradients.
    pub fn is_gradient(self) -> bool {
        matches!(
            self,
            Operator::SphGrad | Operator::Mls1Grad | Operator::Mls2Grad
        )
    }
    /// The rate that truncation-error theory predicts with `h/Δp` fixed, on a disordered cloud,
    /// and the reason (`None`: no convergence expected).
    pub fn expected_rate(self) -> (Option<f64>, &'static str) {
        match self {
            Operator::SphGrad => (
                None,
                "the discrete first moment Σ V_j x_ji ⊗ ∇W ≠ I does not improve with h/Δp fixed",
            ),
            Operator::Mls1Grad => (Some(1.0), "exact for linear fields"),
            Operator::Mls2Grad => (Some(2.0), "exact for quadratic fields"),
            Operator::SphLap | Operator::Mls1Lap => (
                None,
                "the Morris form's first-moment term 2 ∇u · Σ_j V_j F_ij x_ij (F_ij = x_ij · \
                 ∇_i W_ij / r_ij², corrected or not) does not vanish on disordered points: an \
                 O(|∇u|/h) error, rate −1",
            ),
            Operator::Mls2Lap => (Some(1.0), "exact for quadratics: O(h³)/h²"),
        }
    }
    /// Parses a name.
    pub fn parse(s: &str) -> Option<Operator> {
        Operator::ALL.into_iter().find(|o| o.name() == s)
    }
}

/// Where a point lies.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Region {
    /// Farther than the SPH support radius `2h` from the edge of the domain.
    Interior,
    /// Within `2h` of the edge.
    Boundary,
    /// Every point (sweeps only).
    All,
}

impl Region {
    /// Name used in reports.
    pub fn name(self) -> &'static str {
        match self {
            Region::Interior => "interior",
            Region::Boundary => "boundary",
            Region::All => "all",
        }
    }
    /// True when a point labelled `r` belongs to this region.
    pub(super) fn contains(self, r: Region) -> bool {
        self == Region::All || self == r
    }
}

/// The scalar of a run.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Precision {
    /// Double precision.
    F64,
    /// Single precision.
    F32,
}

impl Precision {
    /// Name used in reports.
    pub fn name(self) -> &'static str {
        match self {
            Precision::F64 => "f64",
            Precision::F32 => "f32",
        }
    }
}
