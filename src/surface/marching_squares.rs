//! Marching squares: the iso-contour `φ = c` of a 2D grid as closed, oriented polylines.
//!
//! Each cell's crossings are found on its four edges by linear interpolation; walking the cell
//! boundary counter-clockwise, a crossing is an *exit* (inside → outside, inside meaning
//! `φ > c`) or an *entry*. Every exit is joined to the next entry (counter-clockwise) when the
//! cell centre (mean of the corners) is inside, to the previous one otherwise — this resolves
//! the two saddle cases consistently (Lorensen & Cline 1987; saddle rule as in Nielson &
//! Hamann 1991's asymptotic decider, with the mean instead of the bilinear saddle value).
//! Segments run with the inside on their left, so closed loops around the fluid are
//! counter-clockwise and their signed (shoelace) area is the enclosed area.
//!
//! Entry points: [`contours`], [`polygon_area`].

use super::grid::Grid;
use crate::math::Vector;
use std::collections::BTreeMap;

/// A polyline; `closed` when its last point joins its first.
#[derive(Clone, Debug, PartialEq)]
pub struct Polyline {
    /// Points in order, inside on the left.
    pub points: Vec<Vector<2>>,
    /// Whether the loop is closed.
    pub closed: bool,
}

/// Global key of a grid edge: (node index, axis).
type EdgeKey = (usize, usize);

/// Extracts the contours `φ = level` of `grid`.
pub fn contours(grid: &Grid<2>, level: f64) -> Vec<Polyline> {
    let [nx, ny] = grid.dims;
    let mut points: BTreeMap<EdgeKey, Vector<2>> = BTreeMap::new();
    let mut next: BTreeMap<EdgeKey, EdgeKey> = BTreeMap::new();
    for j in 0..ny.saturating_sub(1) {
        for i in 0..nx.saturating_sub(1) {
            let corners = [[i, j], [i + 1, j], [i + 1, j + 1], [i, j + 1]];
            let phi = corners.map(|c| grid.at(c));
            let inside = phi.map(|p| p > level);
            // Edge k runs from corner k to corner k+1 (counter-clockwise).
            let mut crossings: Vec<(EdgeKey, bool)> = Vec::with_capacity(4);
            for k in 0..4 {
                let (a, b) = (k, (k + 1) % 4);
                if inside[a] == inside[b] {
                    continue;
                }
                let (lo, hi) = if corners[a] < corners[b] {
                    (a, b)
                } else {
                    (b, a)
                };
                let (lo_n, hi_n) = (corners[lo], corners[hi]);
                let axis = if lo_n[0] != hi_n[0] { 0 } else { 1 };
                let key = (grid.index(lo_n), axis);
                points.entry(key).or_insert_with(|| {
                    let t = (level - phi[lo]) / (phi[hi] - phi[lo]);
                    grid.node(lo_n) * (1.0 - t) + grid.node(hi_n) * t
                });
                crossings.push((key, inside[a]));
            }
            let centre_inside = phi.iter().sum::<f64>() / 4.0 > level;
            let n = crossings.len();
            for (idx, &(key, is_exit)) in crossings.iter().enumerate() {
                if !is_exit {
                    continue;
                }
                let partner = if centre_inside {
                    (idx + 1) % n
                } else {
                    (idx + n - 1) % n
                };
                next.insert(key, crossings[partner].0);
            }
        }
    }
    chain(&points, next)
}

/// Joins segments `start → end` into polylines.
fn chain(
    points: &BTreeMap<EdgeKey, Vector<2>>,
    mut next: BTreeMap<EdgeKey, EdgeKey>,
) -> Vec<Polyline> {
    let ends: std::collections::BTreeSet<EdgeKey> = next.values().copied().collect();
    let mut lines = Vec::new();
    // Open chains first (starts that are nobody's end), then the closed loops.
    let starts: Vec<EdgeKey> = next.keys().filter(|k| !ends.contains(k)).copied().collect();
    for start in starts {
        lines.push(walk(points, &mut next, start));
    }
    while let Some((&start, _)) = next.iter().next() {
        let mut line = walk(points, &mut next, start);
        line.closed = true;
        line.points.pop();
        lines.push(line);
    }
    lines
}

fn walk(
    points: &BTreeMap<EdgeKey, Vector<2>>,
    next: &mut BTreeMap<EdgeKey, EdgeKey>,
    start: EdgeKey,
) -> Polyline {
    let mut line = Polyline {
        points: vec![points[&start]],
        closed: false,
    };
    let mut at = start;
    while let Some(to) = next.remove(&at) {
        line.points.push(points[&to]);
        at = to;
    }
    line
}

/// Signed area of a closed polyline (shoelace), positive for counter-clockwise loops.
pub fn polygon_area(points: &[Vector<2>]) -> f64 {
    let n = points.len();
    (0..n)
        .map(|i| {
            let (p, q) = (points[i], points[(i + 1) % n]);
            p[0] * q[1] - q[0] * p[1]
        })
        .sum::<f64>()
        * 0.5
}
