//! Surface reconstruction against analytic fields and known shapes: marching squares and
//! marching tetrahedra on exact distance fields (area, volume, watertightness, orientation),
//! mean-curvature flow against the exact shrinking of a circle and a sphere, and the colour
//! field of sampled particles against the shape they fill.

use esph::kernel::KernelKind;
use esph::math::Vector;
use esph::surface::marching_squares::{contours, polygon_area};
use esph::surface::marching_tetrahedra::iso_surface;
use esph::surface::mean_curvature::{smooth, stable_step};
use esph::surface::{Grid, SurfaceKernel, TestShape, colour_field};
use std::f64::consts::PI;

fn distance_field<const D: usize>(radius: f64, dx: f64) -> Grid<D> {
    let ext = Vector::<D>::repeat(radius * 1.3);
    let mut g = Grid::covering(&-ext, &ext, dx);
    for idx in 0..g.len() {
        let x = g.node(g.node_of(idx));
        g.values[idx] = radius - x.norm();
    }
    g
}

#[test]
fn marching_squares_encloses_the_circle() {
    let (r, dx) = (1.0, 0.05);
    let lines = contours(&distance_field::<2>(r, dx), 0.0);
    assert_eq!(lines.len(), 1, "one closed loop");
    assert!(lines[0].closed);
    let area = polygon_area(&lines[0].points);
    // An inscribed polygon with vertices on the circle: error ≈ −(π/6)·(edge/R)²·πR²… well
    // below 1 % at R/Δx = 20.
    assert!(area > 0.0, "counter-clockwise around the inside");
    assert!((area / (PI * r * r) - 1.0).abs() < 5e-3, "area {area}");
    for p in &lines[0].points {
        assert!(
            (p.norm() - r).abs() < 1e-12 + 0.01 * dx,
            "vertex off the circle: {}",
            p.norm()
        );
    }
}

#[test]
fn marching_squares_resolves_saddles_into_closed_loops() {
    // Two discs whose fields meet in saddle cells.
    let dx = 0.1;
    let mut g = Grid::covering(
        &Vector::<2>::new(-2.0, -1.0),
        &Vector::<2>::new(2.0, 1.0),
        dx,
    );
    for idx in 0..g.len() {
        let x = g.node(g.node_of(idx));
        let d1 = (x - Vector::<2>::new(-0.52, 0.0)).norm();
        let d2 = (x - Vector::<2>::new(0.52, 0.0)).norm();
        g.values[idx] = (0.5 - d1).max(0.5 - d2);
    }
    for level in [-0.02, 0.0, 0.02] {
        let lines = contours(&g, level);
        assert!(
            lines.iter().all(|l| l.closed),
            "level {level}: every contour closes"
        );
        let area: f64 = lines.iter().map(|l| polygon_area(&l.points)).sum();
        assert!(area > 0.0);
    }
}

#[test]
fn marching_tetrahedra_mesh_is_watertight_with_the_right_volume() {
    let (r, dx) = (1.0, 0.1);
    let mesh = iso_surface(&distance_field::<3>(r, dx), 0.0);
    assert!(mesh.triangles.len() > 1000);
    assert!(
        mesh.boundary_edges().is_empty(),
        "edges not shared by two triangles"
    );
    let v = mesh.volume();
    let exact = 4.0 / 3.0 * PI * r.powi(3);
    assert!((v / exact - 1.0).abs() < 0.01, "volume {v} vs {exact}");
    let mut ply = Vec::new();
    mesh.write_ply(&mut ply).unwrap();
    let text = String::from_utf8(ply).unwrap();
    assert!(text.contains(&format!("element vertex {}", mesh.vertices.len())));
    assert_eq!(
        text.lines().count(),
        10 + mesh.vertices.len() + mesh.triangles.len()
    );
}

/// Radius of the area-equivalent circle / volume-equivalent sphere of the extracted surface.
fn radius_2d(g: &Grid<2>) -> f64 {
    let a: f64 = contours(g, 0.0)
        .iter()
        .map(|l| polygon_area(&l.points))
        .sum();
    (a / PI).sqrt()
}

#[test]
fn mean_curvature_flow_shrinks_a_circle_as_the_exact_solution() {
    let (r0, dx, beta) = (1.0, 0.04, 1.0);
    let g = distance_field::<2>(r0, dx);
    let iterations = 200;
    let tau = iterations as f64 * stable_step::<2>(dx, beta);
    let r = radius_2d(&smooth(&g, beta, iterations));
    let exact = (r0 * r0 - 2.0 * beta * tau).sqrt();
    println!("circle: R = {r:.5}, exact {exact:.5}, τ = {tau:.4}");
    assert!(
        (r - exact).abs() < 0.1 * (r0 - exact) + 0.2 * dx,
        "R = {r}, exact {exact}"
    );
}

#[test]
fn mean_curvature_flow_shrinks_a_sphere_as_the_exact_solution() {
    let (r0, dx, beta) = (1.0, 0.1, 1.0);
    let g = distance_field::<3>(r0, dx);
    let iterations = 30;
    let tau = iterations as f64 * stable_step::<3>(dx, beta);
    let v = iso_surface(&smooth(&g, beta, iterations), 0.0).volume();
    let r = (v * 3.0 / (4.0 * PI)).cbrt();
    let exact = (r0 * r0 - 4.0 * beta * tau).sqrt();
    println!("sphere: R = {r:.5}, exact {exact:.5}, τ = {tau:.4}");
    assert!(
        (r - exact).abs() < 0.1 * (r0 - exact) + 0.2 * dx,
        "R = {r}, exact {exact}"
    );
}

#[test]
fn colour_field_of_a_sampled_disc_recovers_its_radius() {
    let shape = TestShape::Disc { radius: 1.0 };
    let dx = 0.05;
    let x = shape.sample::<2>(dx, 0.0, 1);
    let v = vec![Vector::<2>::zeros(); x.len()];
    let unit = KernelKind::Poly6.build::<2>(1.0).unwrap();
    let t = SurfaceKernel::Isotropic.transforms(&x, &v, 3.0 * dx);
    let phi = colour_field(&unit, &t, dx * dx, dx / 2.0);
    let centre = phi.interpolate(&Vector::<2>::zeros());
    assert!((centre - 1.0).abs() < 0.01, "interior colour {centre}");
    let lines = contours(&phi, 0.5);
    let area: f64 = lines.iter().map(|l| polygon_area(&l.points)).sum();
    let r = (area / PI).sqrt();
    println!("disc from particles: R = {r:.4} (Δx = {dx})");
    assert!((r - 1.0).abs() < 0.25 * dx, "radius {r}");
}

#[test]
fn yu_turk_kernel_is_isotropic_inside_and_flat_at_the_surface() {
    let shape = TestShape::Disc { radius: 1.0 };
    let dx = 0.05;
    let x = shape.sample::<2>(dx, 0.0, 1);
    let v = vec![Vector::<2>::zeros(); x.len()];
    let h = 3.0 * dx;
    let yt = SurfaceKernel::YuTurk2013 {
        neighbourhood: 2.0,
        k_r: 4.0,
        k_n: 0.5,
        n_eps: 6,
        lambda: 0.9,
    };
    let t = yt.transforms(&x, &v, h);
    let (centre_idx, edge_idx) = {
        let mut by_r: Vec<usize> = (0..x.len()).collect();
        by_r.sort_by(|&a, &b| x[a].norm().total_cmp(&x[b].norm()));
        (by_r[0], *by_r.last().unwrap())
    };
    let g_in = t[centre_idx].1 * h;
    assert!(
        (g_in - esph::math::Tensor::<2>::identity()).norm() < 0.1,
        "interior G·h = {g_in}"
    );
    // At the rim the kernel is squeezed along the normal: G stretches the radial direction.
    let n = x[edge_idx] / x[edge_idx].norm();
    let tangent = Vector::<2>::new(-n[1], n[0]);
    let g_out = t[edge_idx].1;
    assert!(
        (g_out * n).norm() > 1.5 * (g_out * tangent).norm(),
        "rim G = {g_out}"
    );
}
