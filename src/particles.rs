//! Particle state as a struct of arrays, generic over the dimension `D`.
//!
//! Every per-particle quantity is its own `Vec`, so hot loops stream only the fields they
//! read. Particles are stored in three contiguous ranges, fluid first, then wall particles,
//! then probes, so that each solver pass loops over one range without a branch on the kind:
//!
//! ```text
//! [0, n_fluid)            fluid: moved by the solver
//! [n_fluid, n_sources)    wall: fixed or moving with a prescribed velocity (Adami et al. 2012)
//! [n_sources, len)        probe: passive sampling points, not seen by other particles
//! ```
//!
//! Entry points: [`Particles`], [`Kind`], [`Particles::push`], [`Particles::permute_range`].

use crate::math::Vector;

/// What a particle is.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Kind {
    /// Fluid: density, pressure and motion from the governing equations.
    Fluid,
    /// Wall: prescribed position and velocity; its pressure is extrapolated from the fluid.
    Wall,
    /// Probe: samples the fluid by Shepard interpolation; does not move or act.
    Probe,
}

/// Struct-of-arrays particle state.
#[derive(Clone, Debug, Default)]
pub struct Particles<const D: usize> {
    /// Positions `x`.
    pub x: Vec<Vector<D>>,
    /// Velocities `v` (prescribed for walls).
    pub v: Vec<Vector<D>>,
    /// Masses `m`.
    pub m: Vec<f64>,
    /// Densities `ρ`.
    pub rho: Vec<f64>,
    /// Pressures `p`.
    pub p: Vec<f64>,
    /// Long semi-axis factor `a` of the kernel shape this step (1 for SPH).
    pub a: Vec<f64>,
    /// Stable identity: the particle's index at creation (particles are reordered by cell).
    pub id: Vec<u32>,
    n_fluid: usize,
    n_wall: usize,
}

impl<const D: usize> Particles<D> {
    /// No particles.
    pub fn new() -> Self {
        Self {
            x: Vec::new(),
            v: Vec::new(),
            m: Vec::new(),
            rho: Vec::new(),
            p: Vec::new(),
            a: Vec::new(),
            id: Vec::new(),
            n_fluid: 0,
            n_wall: 0,
        }
    }

    /// Adds a particle at the end of its kind's range. Push fluid, then walls, then probes to
    /// keep this O(1); pushing into an earlier range shifts the later ones.
    pub fn push(&mut self, kind: Kind, x: Vector<D>, v: Vector<D>, m: f64, rho: f64) {
        let at = match kind {
            Kind::Fluid => {
                self.n_fluid += 1;
                self.n_fluid - 1
            }
            Kind::Wall => {
                self.n_wall += 1;
                self.n_fluid + self.n_wall - 1
            }
            Kind::Probe => self.len(),
        };
        self.x.insert(at, x);
        self.v.insert(at, v);
        self.m.insert(at, m);
        self.rho.insert(at, rho);
        self.p.insert(at, 0.0);
        self.a.insert(at, 1.0);
        let id = self.id.len() as u32;
        self.id.insert(at, id);
    }

    /// Number of particles of every kind.
    pub fn len(&self) -> usize {
        self.x.len()
    }

    /// Whether there are no particles.
    pub fn is_empty(&self) -> bool {
        self.x.is_empty()
    }

    /// Number of fluid particles, `[0, n_fluid)`.
    pub fn n_fluid(&self) -> usize {
        self.n_fluid
    }

    /// Number of wall particles, `[n_fluid, n_sources)`.
    pub fn n_wall(&self) -> usize {
        self.n_wall
    }

    /// Fluid and wall particles: the ones other particles interact with.
    pub fn n_sources(&self) -> usize {
        self.n_fluid + self.n_wall
    }

    /// Number of probes, `[n_sources, len)`.
    pub fn n_probe(&self) -> usize {
        self.len() - self.n_sources()
    }

    /// The kind of particle `i`.
    pub fn kind(&self, i: usize) -> Kind {
        if i < self.n_fluid {
            Kind::Fluid
        } else if i < self.n_sources() {
            Kind::Wall
        } else {
            Kind::Probe
        }
    }

    /// Reorders particles `start..start + order.len()` so that new position `k` holds old
    /// particle `start + order[k]`; `order` must be a permutation of `0..order.len()` and the
    /// range must lie within one kind. `scratch` buffers are reused (no allocation once warm).
    pub fn permute_range(&mut self, start: usize, order: &[u32], scratch: &mut PermuteScratch<D>) {
        fn apply<T: Copy>(data: &mut [T], start: usize, order: &[u32], tmp: &mut Vec<T>) {
            tmp.clear();
            tmp.extend(order.iter().map(|&k| data[start + k as usize]));
            data[start..start + order.len()].copy_from_slice(tmp);
        }
        apply(&mut self.x, start, order, &mut scratch.vectors);
        apply(&mut self.v, start, order, &mut scratch.vectors);
        apply(&mut self.m, start, order, &mut scratch.scalars);
        apply(&mut self.rho, start, order, &mut scratch.scalars);
        apply(&mut self.p, start, order, &mut scratch.scalars);
        apply(&mut self.a, start, order, &mut scratch.scalars);
        apply(&mut self.id, start, order, &mut scratch.ids);
    }

    /// Heap bytes held by the particle arrays.
    pub fn heap_bytes(&self) -> usize {
        let v = std::mem::size_of::<Vector<D>>();
        let s = std::mem::size_of::<f64>();
        (self.x.capacity() + self.v.capacity()) * v
            + (self.m.capacity() + self.rho.capacity() + self.p.capacity() + self.a.capacity()) * s
            + self.id.capacity() * 4
    }
}

/// Reusable buffers for [`Particles::permute_range`].
#[derive(Clone, Debug, Default)]
pub struct PermuteScratch<const D: usize> {
    vectors: Vec<Vector<D>>,
    scalars: Vec<f64>,
    ids: Vec<u32>,
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn kinds_are_kept_in_ranges() {
        let mut p = Particles::<2>::new();
        let z = Vector::<2>::zeros();
        p.push(Kind::Wall, Vector::<2>::new(1.0, 0.0), z, 1.0, 1.0);
        p.push(Kind::Probe, Vector::<2>::new(2.0, 0.0), z, 0.0, 0.0);
        p.push(Kind::Fluid, Vector::<2>::new(3.0, 0.0), z, 1.0, 1.0);
        p.push(Kind::Fluid, Vector::<2>::new(4.0, 0.0), z, 1.0, 1.0);
        assert_eq!((p.n_fluid(), p.n_wall(), p.n_probe()), (2, 1, 1));
        let xs: Vec<f64> = p.x.iter().map(|x| x[0]).collect();
        assert_eq!(xs, vec![3.0, 4.0, 1.0, 2.0]);
        assert_eq!(p.id, vec![2, 3, 0, 1]);
        assert_eq!(p.kind(0), Kind::Fluid);
        assert_eq!(p.kind(2), Kind::Wall);
        assert_eq!(p.kind(3), Kind::Probe);
        let mut scratch = PermuteScratch::default();
        p.permute_range(0, &[1, 0], &mut scratch);
        assert_eq!(p.x[0][0], 4.0);
        assert_eq!(p.x[1][0], 3.0);
        assert_eq!(&p.id[..2], &[3, 2]);
    }
}
