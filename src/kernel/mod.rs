//! The kernel library: radial smoothing kernels, generic over the dimension `D`.
//!
//! Every kernel is built from its **support radius** `h` (Müller et al. 2003 convention:
//! `W(r) = 0` for `r ≥ h`), whatever smoothing length its own paper uses; each kernel's doc
//! gives the conversion. This keeps all kernels, and the ellipsoidal shapes of eSPH whose
//! semi-axes are `a·h` and `b·h`, in one convention.
//!
//! Entry points: the [`Kernel`] trait (value, radial derivative, gradient, Laplacian,
//! normalisation), the kernels ([`Poly6`], [`Spiky`], [`MullerViscosity`],
//! [`ViscosityLaplacian`], [`CubicSpline`], [`WendlandC2`], [`QuinticSpline`]), and
//! [`KernelKind`], the serde name used in study files, which builds an [`AnyKernel`].
//!
//! Constants follow the table of `shared/design/esph-method.md` ("checked by symbolic
//! integration"); the conformance tests in `tests/integration/kernel_conformance.rs` re-derive them by
//! quadrature for every kernel and dimension.

mod cubic_spline;
mod muller_viscosity;
mod poly6;
mod quintic_spline;
mod spiky;
mod viscosity_laplacian;
mod wendland_c2;

pub use cubic_spline::CubicSpline;
pub use muller_viscosity::MullerViscosity;
pub use poly6::Poly6;
pub use quintic_spline::QuinticSpline;
pub use spiky::Spiky;
pub use viscosity_laplacian::ViscosityLaplacian;
pub use wendland_c2::WendlandC2;

use crate::math::Vector;
use serde::{Deserialize, Serialize};
use std::fmt;

/// What a kernel is normalised to.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Normalisation {
    /// `∫ W dV = 1`: a smoothing kernel.
    Unit,
    /// `∫ L(r) r² dV = 2D`: a Laplacian kernel `L ≈ ∇²W`, so that
    /// `Σ V_j (f_j − f_i) L(r_ij) → ∇²f` (Müller et al. 2003's viscosity Laplacian).
    SecondMoment,
}

/// A radial kernel in `D` dimensions with support radius `support()`.
pub trait Kernel<const D: usize>: Copy + Send + Sync {
    /// The kernel's name as used in study files.
    fn kind(&self) -> KernelKind;

    /// Support radius `h`: the kernel and its derivatives vanish for `r ≥ h`.
    fn support(&self) -> f64;

    /// `W(r)`.
    fn value(&self, r: f64) -> f64;

    /// `dW/dr` for `r > 0` (the one-sided limit at `r = 0`).
    fn derivative(&self, r: f64) -> f64;

    /// `(dW/dr)/r`, the factor that turns a distance vector into the gradient:
    /// `∇W(r) = (W′(r)/r) r`. At `r = 0` it returns the finite limit where it exists and
    /// 0 where it does not (spiky, viscosity), so that `∇W(0) = 0` by symmetry.
    fn derivative_over_r(&self, r: f64) -> f64 {
        if r > 0.0 { self.derivative(r) / r } else { 0.0 }
    }

    /// `∇²W(r) = W″(r) + (D − 1) W′(r)/r`, where it is bounded; `None` where the kernel is
    /// not meant for second derivatives (spiky: singular at the origin).
    fn laplacian(&self, r: f64) -> Option<f64>;

    /// What the kernel integrates to.
    fn normalisation(&self) -> Normalisation {
        Normalisation::Unit
    }

    /// `∇W(r)` with the sign convention `∇_i W(x_i − x_j)`.
    #[inline]
    fn gradient(&self, r: &Vector<D>) -> Vector<D> {
        r * self.derivative_over_r(r.norm())
    }
}

/// Why a kernel cannot be built.
#[derive(Clone, Debug, PartialEq)]
pub enum KernelError {
    /// The kernel has no normalisation in this dimension (e.g. Müller's viscosity kernel in 1D).
    UndefinedInDimension {
        /// The kernel.
        kind: KernelKind,
        /// The requested dimension.
        dim: usize,
    },
    /// The support radius must be finite and positive.
    BadSupport(f64),
}

impl fmt::Display for KernelError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            KernelError::UndefinedInDimension { kind, dim } => write!(
                f,
                "kernel `{}` is not defined in {dim}D (defined in: {:?})",
                kind.name(),
                kind.dimensions()
            ),
            KernelError::BadSupport(h) => {
                write!(f, "kernel support radius must be finite and > 0, got {h}")
            }
        }
    }
}

impl std::error::Error for KernelError {}

/// Checks a support radius and returns it.
pub(crate) fn checked_support(h: f64) -> Result<f64, KernelError> {
    if h.is_finite() && h > 0.0 {
        Ok(h)
    } else {
        Err(KernelError::BadSupport(h))
    }
}

/// Picks the per-dimension constant, or reports that the kernel is undefined in `D`.
pub(crate) fn per_dimension<const D: usize>(
    kind: KernelKind,
    constants: [Option<f64>; 3],
) -> Result<f64, KernelError> {
    match D {
        1..=3 => constants[D - 1].ok_or(KernelError::UndefinedInDimension { kind, dim: D }),
        _ => Err(KernelError::UndefinedInDimension { kind, dim: D }),
    }
}

/// A kernel chosen by name at run time (study files); see each variant's type for the formula.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum KernelKind {
    /// [`Poly6`]
    Poly6,
    /// [`Spiky`]
    Spiky,
    /// [`MullerViscosity`]
    MullerViscosity,
    /// [`ViscosityLaplacian`]
    ViscosityLaplacian,
    /// [`CubicSpline`]
    CubicSpline,
    /// [`WendlandC2`]
    WendlandC2,
    /// [`QuinticSpline`]
    QuinticSpline,
}

impl KernelKind {
    /// Every kernel, so that a new kernel inherits every conformance test.
    pub const ALL: [KernelKind; 7] = [
        KernelKind::Poly6,
        KernelKind::Spiky,
        KernelKind::MullerViscosity,
        KernelKind::ViscosityLaplacian,
        KernelKind::CubicSpline,
        KernelKind::WendlandC2,
        KernelKind::QuinticSpline,
    ];

    /// The snake_case name used in study files.
    pub fn name(self) -> &'static str {
        match self {
            KernelKind::Poly6 => "poly6",
            KernelKind::Spiky => "spiky",
            KernelKind::MullerViscosity => "muller_viscosity",
            KernelKind::ViscosityLaplacian => "viscosity_laplacian",
            KernelKind::CubicSpline => "cubic_spline",
            KernelKind::WendlandC2 => "wendland_c2",
            KernelKind::QuinticSpline => "quintic_spline",
        }
    }

    /// The dimensions in which the kernel is normalisable.
    pub fn dimensions(self) -> &'static [usize] {
        match self {
            KernelKind::MullerViscosity => &[2, 3],
            _ => &[1, 2, 3],
        }
    }

    /// Builds the kernel with support radius `h` in `D` dimensions.
    pub fn build<const D: usize>(self, h: f64) -> Result<AnyKernel<D>, KernelError> {
        Ok(match self {
            KernelKind::Poly6 => AnyKernel::Poly6(Poly6::new(h)?),
            KernelKind::Spiky => AnyKernel::Spiky(Spiky::new(h)?),
            KernelKind::MullerViscosity => AnyKernel::MullerViscosity(MullerViscosity::new(h)?),
            KernelKind::ViscosityLaplacian => {
                AnyKernel::ViscosityLaplacian(ViscosityLaplacian::new(h)?)
            }
            KernelKind::CubicSpline => AnyKernel::CubicSpline(CubicSpline::new(h)?),
            KernelKind::WendlandC2 => AnyKernel::WendlandC2(WendlandC2::new(h)?),
            KernelKind::QuinticSpline => AnyKernel::QuinticSpline(QuinticSpline::new(h)?),
        })
    }
}

impl fmt::Display for KernelKind {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

/// A kernel selected at run time. Hot loops that know their kernel should be generic over
/// [`Kernel`] instead; this enum costs one predictable branch per call.
#[derive(Clone, Copy, Debug)]
pub enum AnyKernel<const D: usize> {
    /// [`Poly6`]
    Poly6(Poly6<D>),
    /// [`Spiky`]
    Spiky(Spiky<D>),
    /// [`MullerViscosity`]
    MullerViscosity(MullerViscosity<D>),
    /// [`ViscosityLaplacian`]
    ViscosityLaplacian(ViscosityLaplacian<D>),
    /// [`CubicSpline`]
    CubicSpline(CubicSpline<D>),
    /// [`WendlandC2`]
    WendlandC2(WendlandC2<D>),
    /// [`QuinticSpline`]
    QuinticSpline(QuinticSpline<D>),
}

macro_rules! dispatch {
    ($self:expr, $k:ident => $body:expr) => {
        match $self {
            AnyKernel::Poly6($k) => $body,
            AnyKernel::Spiky($k) => $body,
            AnyKernel::MullerViscosity($k) => $body,
            AnyKernel::ViscosityLaplacian($k) => $body,
            AnyKernel::CubicSpline($k) => $body,
            AnyKernel::WendlandC2($k) => $body,
            AnyKernel::QuinticSpline($k) => $body,
        }
    };
}

impl<const D: usize> Kernel<D> for AnyKernel<D> {
    fn kind(&self) -> KernelKind {
        dispatch!(self, k => k.kind())
    }
    #[inline]
    fn support(&self) -> f64 {
        dispatch!(self, k => k.support())
    }
    #[inline]
    fn value(&self, r: f64) -> f64 {
        dispatch!(self, k => k.value(r))
    }
    #[inline]
    fn derivative(&self, r: f64) -> f64 {
        dispatch!(self, k => k.derivative(r))
    }
    #[inline]
    fn derivative_over_r(&self, r: f64) -> f64 {
        dispatch!(self, k => k.derivative_over_r(r))
    }
    fn laplacian(&self, r: f64) -> Option<f64> {
        dispatch!(self, k => k.laplacian(r))
    }
    fn normalisation(&self) -> Normalisation {
        dispatch!(self, k => k.normalisation())
    }
}
