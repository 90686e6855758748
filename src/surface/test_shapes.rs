//! Known shapes for measuring surface reconstruction: signed distance (negative inside),
//! exact area or volume, exact curvature where it is constant, and particles sampled inside.
//!
//! Shapes: a disc and a square with rounded corners (2D), a sphere and a thin sheet (a slab
//! with rounded rim, 3D). Particles sit at the cell centres of a lattice of spacing `Δx`
//! (so each carries the volume `Δx^D`) whose centres lie inside the shape, optionally
//! jittered by a seeded uniform offset.
//!
//! Entry points: [`TestShape`], [`TestShape::sample`].

use crate::math::Vector;
use crate::rng::SplitMix64;
use serde::{Deserialize, Serialize};
use std::f64::consts::PI;

/// A shape with a known surface.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "shape", rename_all = "snake_case", deny_unknown_fields)]
pub enum TestShape {
    /// 2D disc of radius `radius` at the origin.
    Disc {
        /// Radius.
        radius: f64,
    },
    /// 2D square of half-side `half_side` with corners rounded to `corner_radius`.
    RoundedSquare {
        /// Half the side length.
        half_side: f64,
        /// Corner radius (≤ half_side).
        corner_radius: f64,
    },
    /// 3D sphere of radius `radius`.
    Sphere {
        /// Radius.
        radius: f64,
    },
    /// 3D thin sheet: points within `half_thickness` of a square of half-side `half_extent`
    /// in the z = 0 plane (a slab with a rounded rim).
    Sheet {
        /// Half the thickness.
        half_thickness: f64,
        /// Half the side of the mid-plane square.
        half_extent: f64,
    },
}

impl TestShape {
    /// The dimension the shape lives in.
    pub fn dimension(&self) -> usize {
        match self {
            TestShape::Disc { .. } | TestShape::RoundedSquare { .. } => 2,
            TestShape::Sphere { .. } | TestShape::Sheet { .. } => 3,
        }
    }

    /// The name used in reports.
    pub fn name(&self) -> &'static str {
        match self {
            TestShape::Disc { .. } => "disc",
            TestShape::RoundedSquare { .. } => "rounded_square",
            TestShape::Sphere { .. } => "sphere",
            TestShape::Sheet { .. } => "sheet",
        }
    }

    /// Signed distance to the surface, negative inside (only the first `dimension()`
    /// components of `x` are read).
    pub fn signed_distance<const D: usize>(&self, x: &Vector<D>) -> f64 {
        let c = |i: usize| if i < D { x[i] } else { 0.0 };
        match *self {
            TestShape::Disc { radius } => (c(0).hypot(c(1))) - radius,
            TestShape::RoundedSquare {
                half_side,
                corner_radius,
            } => {
                let inner = half_side - corner_radius;
                let (qx, qy) = (c(0).abs() - inner, c(1).abs() - inner);
                qx.max(0.0).hypot(qy.max(0.0)) + qx.max(qy).min(0.0) - corner_radius
            }
            TestShape::Sphere { radius } => {
                (c(0) * c(0) + c(1) * c(1) + c(2) * c(2)).sqrt() - radius
            }
            TestShape::Sheet {
                half_thickness,
                half_extent,
            } => {
                let (qx, qy) = (
                    (c(0).abs() - half_extent).max(0.0),
                    (c(1).abs() - half_extent).max(0.0),
                );
                (qx * qx + qy * qy + c(2) * c(2)).sqrt() - half_thickness
            }
        }
    }

    /// Exact enclosed area (2D) or volume (3D).
    pub fn measure(&self) -> f64 {
        match *self {
            TestShape::Disc { radius } => PI * radius * radius,
            TestShape::RoundedSquare {
                half_side,
                corner_radius,
            } => {
                let s = 2.0 * half_side;
                s * s - (4.0 - PI) * corner_radius * corner_radius
            }
            TestShape::Sphere { radius } => 4.0 / 3.0 * PI * radius.powi(3),
            TestShape::Sheet {
                half_thickness: t,
                half_extent: e,
            } => {
                // Slab, half-cylinders along the four edges, and a sphere split over the
                // four corners.
                let side = 2.0 * e;
                side * side * 2.0 * t + 4.0 * side * (PI * t * t / 2.0) + 4.0 / 3.0 * PI * t.powi(3)
            }
        }
    }

    /// The sum of principal curvatures where it is constant over the surface
    /// (`1/R` for the disc, `2/R` for the sphere).
    pub fn constant_curvature(&self) -> Option<f64> {
        match *self {
            TestShape::Disc { radius } => Some(1.0 / radius),
            TestShape::Sphere { radius } => Some(2.0 / radius),
            _ => None,
        }
    }

    /// Half the extent of a box that contains the shape.
    pub fn bounding_half_extent(&self) -> f64 {
        match *self {
            TestShape::Disc { radius } | TestShape::Sphere { radius } => radius,
            TestShape::RoundedSquare { half_side, .. } => half_side,
            TestShape::Sheet {
                half_thickness,
                half_extent,
            } => half_extent + half_thickness,
        }
    }

    /// Particles at the cell centres of a lattice of spacing `dx` inside the shape, each
    /// moved by a uniform offset in `[−jitter, jitter)·dx` per axis from `seed`.
    pub fn sample<const D: usize>(&self, dx: f64, jitter: f64, seed: u64) -> Vec<Vector<D>> {
        assert_eq!(
            D,
            self.dimension(),
            "{} is a {}D shape",
            self.name(),
            self.dimension()
        );
        let n = (self.bounding_half_extent() / dx).ceil() as i64 + 1;
        let mut rng = SplitMix64::new(seed);
        let mut out = Vec::new();
        let total = (2 * n) as usize;
        let count = total.pow(D as u32);
        for flat in 0..count {
            let mut rest = flat;
            let x = Vector::<D>::from_fn(|_, _| {
                let i = (rest % total) as i64 - n;
                rest /= total;
                (i as f64 + 0.5) * dx
            });
            if self.signed_distance(&x) < 0.0 {
                let offset = Vector::<D>::from_fn(|_, _| rng.range(-jitter, jitter) * dx);
                out.push(x + offset);
            }
        }
        out
    }
}
