//! The vorticity of a 2D particle flow on a regular grid over a (periodic) box.
//!
//! The velocity is interpolated to the grid nodes with Shepard-normalised kernel weights,
//! `u(x_g) = Σ_j u_j W(x_g − x_j) / Σ_j W(x_g − x_j)` (Shepard 1968; the zeroth-order
//! consistent SPH interpolant), using the minimum-image distance in periodic directions.
//! The vorticity is then the central difference `ω = ∂v/∂x − ∂u/∂y` on the grid (periodic
//! wrap at the box edges). Nodes whose number-density estimate `Σ_j W V₀` (with the lattice
//! volume `V₀ = Δx²`) falls below one half are empty (inside a body or a void): their
//! velocity and every difference touching them are NaN.
//!
//! Entry points: [`VorticityGrid`], [`VorticityGrid::sample`].

use crate::kernel::Kernel;
use crate::math::Vector;
use crate::neighbour::Domain;

/// Node `(i, j)` of the grid with lower corner `lo`: `lo + (i + ½, j + ½)·spacing`.
fn node_at(lo: &Vector<2>, spacing: f64, i: usize, j: usize) -> Vector<2> {
    Vector::<2>::new(
        lo[0] + (i as f64 + 0.5) * spacing,
        lo[1] + (j as f64 + 0.5) * spacing,
    )
}

/// A node-centred grid over a periodic 2D box with the sampled velocity and vorticity.
#[derive(Clone, Debug, PartialEq)]
pub struct VorticityGrid {
    /// Node spacing.
    pub spacing: f64,
    /// Nodes along x and y.
    pub n: [usize; 2],
    /// Lower corner (node `(0, 0)` is at `lo + spacing/2`).
    pub lo: Vector<2>,
    /// Velocity per node, x fastest (NaN where empty).
    pub velocity: Vec<Vector<2>>,
    /// Vorticity per node (NaN where a difference touches an empty node).
    pub omega: Vec<f64>,
}

impl VorticityGrid {
    /// Samples the fluid particles `x`, `v` (lattice volume `volume = Δx²`) with `kernel`
    /// on a grid of `spacing` covering `domain`.
    ///
    /// # Panics
    ///
    /// If `spacing` does not divide the box lengths (the periodic differences assume it).
    pub fn sample<K: Kernel<2>>(
        x: &[Vector<2>],
        v: &[Vector<2>],
        volume: f64,
        kernel: &K,
        domain: &Domain<2>,
        spacing: f64,
    ) -> Self {
        let lo = domain.lo;
        let n = [0, 1].map(|d| ((domain.length(d) / spacing).round() as usize).max(1));
        for (d, nd) in n.iter().enumerate() {
            let l = domain.length(d);
            assert!(
                (*nd as f64 * spacing - l).abs() <= 1e-9 * l,
                "grid spacing {spacing} does not divide the box length {l}"
            );
        }
        let h = kernel.support();
        // Bin the particles in cells of at least h.
        let nc = [0, 1].map(|d| ((domain.length(d) / h).floor() as usize).max(1));
        let cell = |p: &Vector<2>| {
            [0, 1].map(|d| {
                let s = (p[d] - lo[d]) / domain.length(d) * nc[d] as f64;
                (s.floor().max(0.0) as usize).min(nc[d] - 1)
            })
        };
        let mut bins: Vec<Vec<u32>> = vec![Vec::new(); nc[0] * nc[1]];
        for (i, p) in x.iter().enumerate() {
            let c = cell(p);
            bins[c[1] * nc[0] + c[0]].push(i as u32);
        }
        let node = |i, j| node_at(&lo, spacing, i, j);
        let mut velocity = vec![Vector::<2>::repeat(f64::NAN); n[0] * n[1]];
        for j in 0..n[1] {
            for i in 0..n[0] {
                let g = node(i, j);
                let c = cell(&g);
                let (mut sw, mut su) = (0.0, Vector::<2>::zeros());
                for dy in -1i64..=1 {
                    for dx in -1i64..=1 {
                        let cx = c[0] as i64 + dx;
                        let cy = c[1] as i64 + dy;
                        let wrap = |k: i64, m: usize, periodic: bool| {
                            if periodic {
                                Some(k.rem_euclid(m as i64) as usize)
                            } else if k < 0 || k >= m as i64 {
                                None
                            } else {
                                Some(k as usize)
                            }
                        };
                        let (Some(cx), Some(cy)) = (
                            wrap(cx, nc[0], domain.periodic[0]),
                            wrap(cy, nc[1], domain.periodic[1]),
                        ) else {
                            continue;
                        };
                        for &p in &bins[cy * nc[0] + cx] {
                            let r = domain.min_image(g - x[p as usize]).norm();
                            if r < h {
                                let w = kernel.value(r);
                                sw += w;
                                su += v[p as usize] * w;
                            }
                        }
                    }
                }
                if sw * volume >= 0.5 {
                    velocity[j * n[0] + i] = su / sw;
                }
            }
        }
        let at = |i: i64, j: i64| {
            let i = i.rem_euclid(n[0] as i64) as usize;
            let j = j.rem_euclid(n[1] as i64) as usize;
            velocity[j * n[0] + i]
        };
        let mut omega = vec![f64::NAN; n[0] * n[1]];
        for j in 0..n[1] as i64 {
            for i in 0..n[0] as i64 {
                let dvdx = (at(i + 1, j)[1] - at(i - 1, j)[1]) / (2.0 * spacing);
                let dudy = (at(i, j + 1)[0] - at(i, j - 1)[0]) / (2.0 * spacing);
                omega[j as usize * n[0] + i as usize] = dvdx - dudy;
            }
        }
        Self {
            spacing,
            n,
            lo,
            velocity,
            omega,
        }
    }

    /// The position of node `(i, j)`.
    pub fn node(&self, i: usize, j: usize) -> Vector<2> {
        node_at(&self.lo, self.spacing, i, j)
    }

    /// Vorticity at node `(i, j)`.
    pub fn omega_at(&self, i: usize, j: usize) -> f64 {
        self.omega[j * self.n[0] + i]
    }

    /// The largest `|ω|` on the grid column nearest `x` within `|y − y_c| ≤ half_width`
    /// (NaN nodes skipped; 0 if none).
    pub fn column_peak(&self, x: f64, y_c: f64, half_width: f64) -> f64 {
        let i =
            (((x - self.lo[0]) / self.spacing - 0.5).round().max(0.0) as usize).min(self.n[0] - 1);
        (0..self.n[1])
            .filter(|&j| (self.node(i, j)[1] - y_c).abs() <= half_width)
            .map(|j| self.omega_at(i, j).abs())
            .filter(|w| w.is_finite())
            .fold(0.0, f64::max)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::kernel::WendlandC2;
    use crate::scene::lattice;
    use std::f64::consts::PI;

    /// Solid-body rotation has ω = 2Ω; a periodic shear wave u = sin(2πy/L) has
    /// ω = −(2π/L) cos(2πy/L).
    #[test]
    fn vorticity_of_a_periodic_shear_wave() {
        let l = 1.0;
        let dx = 0.02;
        let domain =
            Domain::new(Vector::<2>::zeros(), Vector::<2>::repeat(l)).with_periodic([true, true]);
        let x = lattice(&Vector::<2>::zeros(), &Vector::<2>::repeat(l), dx);
        let v: Vec<Vector<2>> = x
            .iter()
            .map(|p| Vector::<2>::new((2.0 * PI * p[1] / l).sin(), 0.0))
            .collect();
        let k = WendlandC2::<2>::new(3.0 * dx).unwrap();
        let g = VorticityGrid::sample(&x, &v, dx * dx, &k, &domain, 0.05);
        assert_eq!(g.n, [20, 20]);
        let mut err: f64 = 0.0;
        for j in 0..20 {
            for i in 0..20 {
                let y = g.node(i, j)[1];
                let exact = -(2.0 * PI / l) * (2.0 * PI * y / l).cos();
                err = err.max((g.omega_at(i, j) - exact).abs());
            }
        }
        // Central differences at spacing 0.05: relative error (2π·0.05)²/6 ≈ 1.6 %, plus the
        // kernel smoothing of the interpolant (second moment ~ (h/L)²): a few per cent of 2π.
        assert!(err < 0.05 * 2.0 * PI, "{err}");
        let peak = g.column_peak(0.5, 0.5, 0.5);
        assert!((peak - 2.0 * PI).abs() < 0.05 * 2.0 * PI, "{peak}");
    }

    /// The binned Shepard sum equals the brute-force sum over all particles (minimum image)
    /// on a jittered cloud in a periodic box, including nodes near the box edges.
    #[test]
    fn binned_interpolation_matches_brute_force() {
        let dx = 0.05;
        let size = Vector::<2>::new(1.0, 0.7);
        let domain = Domain::new(Vector::<2>::zeros(), size).with_periodic([true, true]);
        let mut x = lattice(&Vector::<2>::zeros(), &size, dx);
        crate::scene::jitter(&mut x, 0.3 * dx, 11);
        for p in &mut x {
            *p = domain.wrap(*p);
        }
        let v: Vec<Vector<2>> = x
            .iter()
            .map(|p| Vector::<2>::new(p[1].sin(), (3.0 * p[0]).cos()))
            .collect();
        let k = WendlandC2::<2>::new(3.0 * dx).unwrap();
        let g = VorticityGrid::sample(&x, &v, dx * dx, &k, &domain, 0.1);
        assert_eq!(g.n, [10, 7]);
        for j in 0..g.n[1] {
            for i in 0..g.n[0] {
                let node = g.node(i, j);
                let (mut sw, mut su) = (0.0, Vector::<2>::zeros());
                for (p, u) in x.iter().zip(&v) {
                    let w = k.value(domain.min_image(node - p).norm());
                    sw += w;
                    su += u * w;
                }
                let brute = su / sw;
                let got = g.velocity[j * g.n[0] + i];
                assert!(
                    (got - brute).norm() < 1e-12,
                    "({i}, {j}): {got:?} vs {brute:?}"
                );
            }
        }
    }

    #[test]
    fn nodes_without_particles_are_empty() {
        let dx = 0.02;
        let domain =
            Domain::new(Vector::<2>::zeros(), Vector::<2>::repeat(1.0)).with_periodic([true, true]);
        let x: Vec<Vector<2>> = lattice(&Vector::<2>::zeros(), &Vector::<2>::repeat(1.0), dx)
            .into_iter()
            .filter(|p| (p - Vector::<2>::repeat(0.5)).norm() > 0.2)
            .collect();
        let v = vec![Vector::<2>::new(1.0, 0.0); x.len()];
        let k = WendlandC2::<2>::new(3.0 * dx).unwrap();
        let g = VorticityGrid::sample(&x, &v, dx * dx, &k, &domain, 0.05);
        assert!(g.omega_at(10, 10).is_nan());
        assert!(g.omega_at(0, 0).abs() < 1e-9);
    }
}
