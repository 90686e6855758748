//! Marching cubes by tetrahedral decomposition ("marching tetrahedra"; Doi & Koide 1991,
//! Treece, Prager & Gee 1999): the iso-surface `φ = c` of a 3D grid as an indexed,
//! consistently oriented triangle mesh.
//!
//! Each grid cube is split into the six Kuhn tetrahedra around its main diagonal; the same
//! split in every cube makes neighbouring cubes agree on their shared face diagonals, so the
//! mesh has no cracks and no ambiguous cases (the 15-case cube table's face ambiguities do not
//! arise): wherever the surface is closed inside the grid the mesh is watertight, every edge
//! shared by exactly two triangles. Vertices sit on tetrahedron edges by linear
//! interpolation and are shared through a key per grid edge. Triangles are oriented with their
//! normal pointing out of the fluid (`φ > c` is inside), so [`Mesh::volume`] is the enclosed
//! volume by the divergence theorem.
//!
//! This replaces the classic 256-entry cube table: same inputs and outputs, a topologically
//! consistent mesh, about twice the triangles.
//!
//! Entry points: [`iso_surface`], [`Mesh::volume`], [`Mesh::boundary_edges`],
//! [`Mesh::write_ply`].

use super::grid::Grid;
use crate::math::Vector;
use std::collections::BTreeMap;
use std::io::Write;

/// An indexed triangle mesh.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Mesh {
    /// Vertex positions.
    pub vertices: Vec<Vector<3>>,
    /// Triangles as vertex indices, counter-clockwise seen from outside.
    pub triangles: Vec<[usize; 3]>,
}

/// The six tetrahedra of a cube around the diagonal 0–7 (corner bit 0: x, 1: y, 2: z).
const KUHN: [[usize; 4]; 6] = [
    [0, 1, 3, 7],
    [0, 3, 2, 7],
    [0, 2, 6, 7],
    [0, 6, 4, 7],
    [0, 4, 5, 7],
    [0, 5, 1, 7],
];

/// Extracts the iso-surface `φ = level` (inside: `φ > level`).
pub fn iso_surface(grid: &Grid<3>, level: f64) -> Mesh {
    let [nx, ny, nz] = grid.dims;
    let mut mesh = Mesh::default();
    let mut vertex_of: BTreeMap<(usize, usize), usize> = BTreeMap::new();
    for k in 0..nz.saturating_sub(1) {
        for j in 0..ny.saturating_sub(1) {
            for i in 0..nx.saturating_sub(1) {
                let corner = |c: usize| [i + (c & 1), j + (c >> 1 & 1), k + (c >> 2 & 1)];
                for tet in KUHN {
                    let nodes = tet.map(corner);
                    let phi = nodes.map(|n| grid.at(n));
                    let inside: Vec<usize> = (0..4).filter(|&v| phi[v] > level).collect();
                    let outside: Vec<usize> = (0..4).filter(|&v| phi[v] <= level).collect();
                    if inside.is_empty() || outside.is_empty() {
                        continue;
                    }
                    let mut vertex = |a: usize, b: usize| {
                        let (ia, ib) = (grid.index(nodes[a]), grid.index(nodes[b]));
                        let key = (ia.min(ib), ia.max(ib));
                        *vertex_of.entry(key).or_insert_with(|| {
                            let (lo, hi) = if ia < ib { (a, b) } else { (b, a) };
                            let t = (level - phi[lo]) / (phi[hi] - phi[lo]);
                            mesh.vertices
                                .push(grid.node(nodes[lo]) * (1.0 - t) + grid.node(nodes[hi]) * t);
                            mesh.vertices.len() - 1
                        })
                    };
                    let tris: Vec<[usize; 3]> = match (inside.len(), outside.len()) {
                        (1, 3) => {
                            let a = inside[0];
                            vec![[
                                vertex(a, outside[0]),
                                vertex(a, outside[1]),
                                vertex(a, outside[2]),
                            ]]
                        }
                        (3, 1) => {
                            let d = outside[0];
                            vec![[
                                vertex(inside[0], d),
                                vertex(inside[1], d),
                                vertex(inside[2], d),
                            ]]
                        }
                        _ => {
                            let (a, b) = (inside[0], inside[1]);
                            let (c, d) = (outside[0], outside[1]);
                            let (ac, ad, bd, bc) =
                                (vertex(a, c), vertex(a, d), vertex(b, d), vertex(b, c));
                            vec![[ac, ad, bd], [ac, bd, bc]]
                        }
                    };
                    let centroid = |set: &[usize]| {
                        set.iter().map(|&v| grid.node(nodes[v])).sum::<Vector<3>>()
                            / set.len() as f64
                    };
                    let outward = centroid(&outside) - centroid(&inside);
                    for t in tris {
                        mesh.push_oriented(t, &outward);
                    }
                }
            }
        }
    }
    mesh
}

impl Mesh {
    /// Adds a triangle, flipped if needed so that its normal has a positive component along
    /// `outward`; degenerate (zero-area) triangles are kept so that topology stays intact.
    fn push_oriented(&mut self, t: [usize; 3], outward: &Vector<3>) {
        let [a, b, c] = t.map(|i| self.vertices[i]);
        let n = (b - a).cross(&(c - a));
        self.triangles.push(if n.dot(outward) < 0.0 {
            [t[0], t[2], t[1]]
        } else {
            t
        });
    }

    /// Enclosed volume `Σ a·(b × c)/6` (divergence theorem), positive for outward triangles.
    pub fn volume(&self) -> f64 {
        self.triangles
            .iter()
            .map(|t| {
                let [a, b, c] = t.map(|i| self.vertices[i]);
                a.dot(&b.cross(&c)) / 6.0
            })
            .sum()
    }

    /// Edges not shared by exactly two triangles (empty for a watertight mesh), with the
    /// number of triangles that use each.
    pub fn boundary_edges(&self) -> Vec<((usize, usize), usize)> {
        let mut count: BTreeMap<(usize, usize), usize> = BTreeMap::new();
        for t in &self.triangles {
            for e in 0..3 {
                let (a, b) = (t[e], t[(e + 1) % 3]);
                *count.entry((a.min(b), a.max(b))).or_default() += 1;
            }
        }
        count.into_iter().filter(|&(_, c)| c != 2).collect()
    }

    /// Writes the mesh as ASCII PLY (opens in ParaView, MeshLab, Blender).
    pub fn write_ply(&self, out: &mut impl Write) -> std::io::Result<()> {
        writeln!(out, "ply\nformat ascii 1.0\ncomment esph iso-surface")?;
        writeln!(out, "element vertex {}", self.vertices.len())?;
        writeln!(
            out,
            "property double x\nproperty double y\nproperty double z"
        )?;
        writeln!(out, "element face {}", self.triangles.len())?;
        writeln!(out, "property list uchar int vertex_indices\nend_header")?;
        for v in &self.vertices {
            writeln!(out, "{} {} {}", v[0], v[1], v[2])?;
        }
        for t in &self.triangles {
            writeln!(out, "3 {} {} {}", t[0], t[1], t[2])?;
        }
        Ok(())
    }
}
