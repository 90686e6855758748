//! Exports a user can open: 2D contours as SVG drawn over the particles (and, optionally, the
//! exact shape), 3D meshes as PLY ([`Mesh::write_ply`](super::marching_tetrahedra::Mesh)).
//!
//! Entry point: [`write_contours_svg`].

use super::marching_squares::Polyline;
use crate::math::Vector;
use std::fmt::Write as _;

/// An SVG picture of the particles (grey dots), reference outline (dashed, optional) and
/// extracted contours (blue), scaled to `width_px`.
pub fn write_contours_svg(
    particles: &[Vector<2>],
    contours: &[Polyline],
    reference: &[Polyline],
    title: &str,
    width_px: f64,
) -> String {
    let all = particles
        .iter()
        .chain(contours.iter().flat_map(|c| c.points.iter()));
    let (mut lo, mut hi) = (
        Vector::<2>::repeat(f64::INFINITY),
        Vector::<2>::repeat(f64::NEG_INFINITY),
    );
    for p in all {
        lo = lo.inf(p);
        hi = hi.sup(p);
    }
    let pad = 0.05 * (hi - lo).max();
    lo -= Vector::<2>::repeat(pad);
    hi += Vector::<2>::repeat(pad);
    let scale = width_px / (hi[0] - lo[0]);
    let height = (hi[1] - lo[1]) * scale;
    let map = |p: &Vector<2>| ((p[0] - lo[0]) * scale, (hi[1] - p[1]) * scale);
    let mut s = String::new();
    let _ = writeln!(
        s,
        r#"<svg xmlns="http://www.w3.org/2000/svg" width="{width_px:.0}" height="{:.0}" viewBox="0 0 {width_px:.1} {height:.1}">"#,
        height + 24.0
    );
    let _ = writeln!(s, r#"<rect width="100%" height="100%" fill="white"/>"#);
    let _ = writeln!(
        s,
        r#"<text x="6" y="{:.1}" font-family="sans-serif" font-size="13">{title}</text>"#,
        height + 18.0
    );
    let r = (0.25 * scale * spacing_hint(particles)).max(0.6);
    for p in particles {
        let (x, y) = map(p);
        let _ = writeln!(
            s,
            r##"<circle cx="{x:.2}" cy="{y:.2}" r="{r:.2}" fill="#999"/>"##
        );
    }
    let path = |c: &Polyline, style: &str| {
        let mut d = String::new();
        for (i, p) in c.points.iter().enumerate() {
            let (x, y) = map(p);
            let _ = write!(d, "{}{x:.2},{y:.2} ", if i == 0 { "M" } else { "L" });
        }
        if c.closed {
            d.push('Z');
        }
        format!(r#"<path d="{d}" fill="none" {style}/>"#)
    };
    for c in reference {
        let _ = writeln!(
            s,
            "{}",
            path(
                c,
                r##"stroke="#d62728" stroke-width="1.2" stroke-dasharray="5,3""##
            )
        );
    }
    for c in contours {
        let _ = writeln!(s, "{}", path(c, r##"stroke="#1f77b4" stroke-width="1.6""##));
    }
    s.push_str("</svg>\n");
    s
}

/// A typical particle spacing: the mean nearest-neighbour distance of the first few particles.
fn spacing_hint(particles: &[Vector<2>]) -> f64 {
    let take = particles.len().min(32);
    if take < 2 {
        return 0.0;
    }
    let mut sum = 0.0;
    for p in &particles[..take] {
        let nearest = particles
            .iter()
            .filter(|q| *q != p)
            .map(|q| (q - p).norm())
            .fold(f64::INFINITY, f64::min);
        sum += nearest;
    }
    sum / take as f64
}
