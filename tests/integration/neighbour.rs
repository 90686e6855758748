//! The cell grid against the brute-force oracle: periodic and not, isotropic and ellipsoidal,
//! pruned and not, with restricted roles, and the degenerate cases; plus bit-identical lists
//! for 1 and 2 threads, the Verlet lists against a fresh search while particles move, and the
//! interior test that lets the refinement skip the minimum image, and nearly round shapes
//! through the refinement's thin-shell bounds.

use esph::math::Vector;
use esph::neighbour::{
    CellGrid, Domain, Neighbour, NeighbourError, NeighbourLists, Prune, Roles, brute_force,
};
use esph::rng::SplitMix64;
use esph::smoothing::{Ellipsoid, Isotropic, KernelShape};

fn cloud<const D: usize>(n: usize, domain: &Domain<D>, seed: u64) -> Vec<Vector<D>> {
    let mut g = SplitMix64::new(seed);
    (0..n)
        .map(|_| Vector::<D>::from_fn(|d, _| g.range(domain.lo[d], domain.hi[d])))
        .collect()
}

fn ellipsoids<const D: usize>(n: usize, a_max: f64, seed: u64) -> Vec<Ellipsoid<D>> {
    let mut g = SplitMix64::new(seed);
    (0..n)
        .map(|_| {
            let a = if g.uniform() < 0.2 {
                1.0
            } else {
                g.range(1.0, a_max)
            };
            let dir = Vector::<D>::from_fn(|_, _| g.range(-1.0, 1.0));
            Ellipsoid::from_axes(a, &dir)
        })
        .collect()
}

/// The grid's lists, sorted by `j`, must equal the oracle's exactly (same `r` bits).
fn check<const D: usize, S: KernelShape<D>>(
    domain: Domain<D>,
    x: &[Vector<D>],
    shapes: &[S],
    h: f64,
    roles: Roles,
    prune: Prune,
) -> usize {
    let mut grid = CellGrid::new(domain);
    let mut lists = NeighbourLists::default();
    grid.search(x, shapes, h, roles, prune, &mut lists).unwrap();
    let oracle = brute_force(&domain, x, shapes, h, roles, prune);
    assert_eq!(lists.len(), x.len());
    assert_equal_to_oracle(&lists, &oracle, "grid");
    oracle.iter().map(Vec::len).sum()
}

fn unit_box<const D: usize>() -> Domain<D> {
    Domain::new(Vector::<D>::zeros(), Vector::<D>::repeat(1.0))
}

/// The lists, each sorted by `j`, must equal the oracle's exactly.
fn assert_equal_to_oracle<const D: usize>(
    lists: &NeighbourLists<D>,
    oracle: &[Vec<Neighbour<D>>],
    context: &str,
) {
    for (i, expected) in oracle.iter().enumerate() {
        let mut got = lists.of(i).to_vec();
        got.sort_by_key(|n| n.j);
        assert_eq!(&got, expected, "{context}, particle {i}");
    }
}

/// Moves every point by up to ±1e-3 per direction (0.02 h at h = 0.05), wrapped if the
/// box is periodic.
fn jitter(x: &mut [Vector<2>], g: &mut SplitMix64, d: &Domain<2>, periodic: bool) {
    for p in x {
        *p += Vector::<2>::new(g.range(-1e-3, 1e-3), g.range(-1e-3, 1e-3));
        if periodic {
            *p = d.wrap(*p);
        }
    }
}

#[test]
fn isotropic_open_box_matches_brute_force_2d_and_3d() {
    let d2 = unit_box::<2>();
    let x = cloud(600, &d2, 1);
    assert!(
        check(
            d2,
            &x,
            &[Isotropic; 600],
            0.07,
            Roles::all(600),
            Prune::Ball
        ) > 1000
    );
    let d3 = unit_box::<3>();
    let x = cloud(800, &d3, 2);
    assert!(
        check(
            d3,
            &x,
            &[Isotropic; 800],
            0.15,
            Roles::all(800),
            Prune::Ball
        ) > 1000
    );
}

#[test]
fn periodic_boxes_match_brute_force() {
    for periodic in [[true, true], [true, false], [false, true]] {
        let d = unit_box::<2>().with_periodic(periodic);
        let x = cloud(500, &d, 3);
        let pairs = check(d, &x, &[Isotropic; 500], 0.08, Roles::all(500), Prune::Ball);
        assert!(pairs > 1000);
    }
    let d = unit_box::<3>().with_periodic([true, true, true]);
    let x = cloud(700, &d, 4);
    check(d, &x, &[Isotropic; 700], 0.16, Roles::all(700), Prune::Ball);
}

#[test]
fn periodic_wraparound_pairs_are_found() {
    let d = unit_box::<2>().with_periodic([true, false]);
    let x = vec![Vector::<2>::new(0.01, 0.5), Vector::<2>::new(0.99, 0.5)];
    let pairs = check(d, &x, &[Isotropic; 2], 0.05, Roles::all(2), Prune::Ball);
    assert_eq!(pairs, 2);
    let mut grid = CellGrid::new(d);
    let mut lists = NeighbourLists::default();
    grid.search(
        &x,
        &[Isotropic; 2],
        0.05,
        Roles::all(2),
        Prune::Ball,
        &mut lists,
    )
    .unwrap();
    assert!((lists.of(0)[0].r[0] - 0.02).abs() < 1e-12);
}

#[test]
fn ellipsoidal_shapes_match_brute_force_ball_and_support() {
    for periodic in [[false, false], [true, true]] {
        let d = unit_box::<2>().with_periodic(periodic);
        let x = cloud(700, &d, 5);
        let s = ellipsoids::<2>(700, 1.8, 6);
        let ball = check(d, &x, &s, 0.06, Roles::all(700), Prune::Ball);
        let support = check(d, &x, &s, 0.06, Roles::all(700), Prune::Support);
        let round = check(d, &x, &s, 0.06, Roles::all(700), Prune::SupportOrRound);
        assert!(
            support < round && round < ball,
            "pruning must remove pairs: {support} < {round} < {ball}"
        );
    }
    let d = unit_box::<3>().with_periodic([true, false, true]);
    let x = cloud(900, &d, 7);
    let s = ellipsoids::<3>(900, 1.8, 8);
    check(d, &x, &s, 0.12, Roles::all(900), Prune::Ball);
    check(d, &x, &s, 0.12, Roles::all(900), Prune::Support);
}

#[test]
fn support_or_round_is_the_support_pairs_and_the_ball_pairs_within_h() {
    let d = unit_box::<2>().with_periodic([true, false]);
    let x = cloud(600, &d, 11);
    let s = ellipsoids::<2>(600, 1.8, 12);
    let h = 0.06;
    let roles = Roles::all(600);
    let lists = |prune| brute_force(&d, &x, &s, h, roles, prune);
    let (ball, support, round) = (
        lists(Prune::Ball),
        lists(Prune::Support),
        lists(Prune::SupportOrRound),
    );
    let mut across = 0;
    for i in 0..x.len() {
        let expected: Vec<_> = ball[i]
            .iter()
            .filter(|n| support[i].contains(n) || n.r.norm() < h)
            .copied()
            .collect();
        across += expected.len() - support[i].len();
        assert_eq!(round[i], expected, "particle {i}");
    }
    assert!(
        across > 0,
        "some pairs lie within h but outside both stretched supports"
    );
}

#[test]
fn restricted_roles_match_brute_force() {
    let d = unit_box::<2>();
    let x = cloud(400, &d, 9);
    let roles = Roles {
        n_sources: 300,
        n_full: 200,
    };
    check(d, &x, &[Isotropic; 400], 0.1, roles, Prune::Ball);
    check(
        d,
        &x,
        &ellipsoids::<2>(400, 1.5, 10),
        0.1,
        roles,
        Prune::Support,
    );
}

#[test]
fn degenerate_cases() {
    let d = unit_box::<2>();
    // Empty.
    let mut grid = CellGrid::new(d);
    let mut lists = NeighbourLists::default();
    grid.search::<Isotropic>(&[], &[], 0.1, Roles::all(0), Prune::Ball, &mut lists)
        .unwrap();
    assert!(lists.is_empty());
    // Single particle.
    let x = vec![Vector::<2>::new(0.5, 0.5)];
    assert_eq!(
        check(d, &x, &[Isotropic], 0.1, Roles::all(1), Prune::Ball),
        0
    );
    // All in one cell.
    let x: Vec<_> = cloud(60, &d, 11).iter().map(|p| p * 0.01).collect();
    assert_eq!(
        check(d, &x, &[Isotropic; 60], 0.1, Roles::all(60), Prune::Ball),
        60 * 59
    );
    // On cell boundaries: a lattice with spacing exactly the reach, plus half spacing.
    let x: Vec<_> = (0..=20)
        .flat_map(|i| (0..=20).map(move |j| Vector::<2>::new(i as f64 * 0.05, j as f64 * 0.05)))
        .filter(|p| p[0] < 1.0 && p[1] < 1.0)
        .collect();
    let n = x.len();
    check(d, &x, &vec![Isotropic; n], 0.1, Roles::all(n), Prune::Ball);
    check(
        d.with_periodic([true, true]),
        &x,
        &vec![Isotropic; n],
        0.1,
        Roles::all(n),
        Prune::Ball,
    );
    check(d, &x, &vec![Isotropic; n], 0.05, Roles::all(n), Prune::Ball);
    // Outside the box in an open direction: clamped into the edge cells, still exact.
    let mut x = cloud(100, &d, 12);
    x.push(Vector::<2>::new(1.3, 0.5));
    x.push(Vector::<2>::new(-0.2, -0.3));
    check(d, &x, &[Isotropic; 102], 0.4, Roles::all(102), Prune::Ball);
    // Periodic box with only two and one cells per direction.
    let dp = d.with_periodic([true, true]);
    let x = cloud(80, &dp, 13);
    check(dp, &x, &[Isotropic; 80], 0.4, Roles::all(80), Prune::Ball);
    check(dp, &x, &[Isotropic; 80], 0.5, Roles::all(80), Prune::Ball);
}

#[test]
fn too_short_period_is_an_error() {
    let d = unit_box::<2>().with_periodic([true, false]);
    let mut grid = CellGrid::new(d);
    let mut lists = NeighbourLists::default();
    let err = grid
        .search(
            &cloud(10, &d, 14),
            &[Isotropic; 10],
            0.6,
            Roles::all(10),
            Prune::Ball,
            &mut lists,
        )
        .unwrap_err();
    assert!(matches!(err, NeighbourError::PeriodTooShort { dim: 0, .. }));
}

#[test]
fn one_and_two_threads_give_identical_lists() {
    let d = unit_box::<2>().with_periodic([true, false]);
    let x = cloud(5000, &d, 15);
    let s = ellipsoids::<2>(5000, 1.8, 16);
    let run = |threads: usize| {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        pool.install(|| {
            let mut grid = CellGrid::new(d);
            let mut lists = NeighbourLists::default();
            grid.search(&x, &s, 0.03, Roles::all(5000), Prune::Support, &mut lists)
                .unwrap();
            (0..5000).map(|i| lists.of(i).to_vec()).collect::<Vec<_>>()
        })
    };
    let (one, two) = (run(1), run(2));
    assert!(one.iter().map(Vec::len).sum::<usize>() > 10_000);
    assert_eq!(
        one, two,
        "lists (including order) must not depend on the thread count"
    );
}

#[test]
fn verlet_lists_equal_a_fresh_search_while_particles_move() {
    use esph::neighbour::VerletSearch;
    for periodic in [[false, false], [true, true]] {
        let d = unit_box::<2>().with_periodic(periodic);
        let mut x = cloud(800, &d, 17);
        let mut g = SplitMix64::new(18);
        let h = 0.05;
        let mut search = VerletSearch::new(d, 0.3);
        let mut lists = NeighbourLists::default();
        let steps = 40;
        for step in 0..steps {
            // Eccentric shapes that change every step, as eSPH's do.
            let s = ellipsoids::<2>(800, 1.6, 100 + step);
            let roles = Roles {
                n_sources: 700,
                n_full: 600,
            };
            search
                .update(&x, &s, h, roles, Prune::Support, &mut lists)
                .unwrap();
            let oracle = brute_force(&d, &x, &s, h, roles, Prune::Support);
            assert_equal_to_oracle(&lists, &oracle, &format!("step {step}"));
            // Moves of up to 0.02 h per step (a rebuild every few steps).
            jitter(&mut x, &mut g, &d, periodic[0]);
        }
        assert!(
            search.rebuilds() > 1 && search.rebuilds() < steps,
            "{}",
            search.rebuilds()
        );
    }
}

#[test]
fn a_drifting_stream_keeps_its_verlet_candidates_and_equals_a_fresh_search() {
    // The fluid drifts by (0.1, 0.05)·h per step with jitter of ±0.005 h in a periodic box,
    // past 100 fixed wall particles (as in the cylinder wake). The bound 2·max|d| would
    // rebuild about every second step (skin 0.3 h); the box of displacements, which holds the
    // walls' zero too, grows with the drift only when the fluid passes the walls. The lists
    // must equal the brute-force oracle at every step either way.
    use esph::neighbour::VerletSearch;
    let d = unit_box::<2>().with_periodic([true, true]);
    let n = 800;
    let mut x = cloud(n, &d, 23);
    let mut g = SplitMix64::new(24);
    let h = 0.05;
    let shapes = vec![Isotropic; n];
    let (n_fluid, n_walls) = (n - 100, 100);
    let roles = Roles {
        n_sources: n_fluid + n_walls,
        n_full: n_fluid,
    };
    let mut search = VerletSearch::new(d, 0.3);
    let mut lists = NeighbourLists::default();
    let steps = 40;
    for step in 0..steps {
        search
            .update(&x, &shapes, h, roles, Prune::Support, &mut lists)
            .unwrap();
        let oracle = brute_force(&d, &x, &shapes, h, roles, Prune::Support);
        assert_equal_to_oracle(&lists, &oracle, &format!("step {step}"));
        for p in &mut x[..n_fluid] {
            let jitter = Vector::<2>::new(g.range(-5e-3, 5e-3), g.range(-5e-3, 5e-3));
            *p = d.wrap(*p + (Vector::<2>::new(0.1, 0.05) + jitter) * h);
        }
    }
    // With fixed walls the box spans the drift: |(0.1, 0.05)|·h·k reaches the skin 0.3 h
    // after ~3 steps, as 2·max|d| reaches it after ~1.3 (14 rebuilds here; 20 with
    // 2·max|d| alone): fewer rebuilds, and still exact.
    assert!(
        (1..=15).contains(&search.rebuilds()),
        "{} rebuilds in {steps} steps of a drifting stream",
        search.rebuilds()
    );
}

#[test]
fn nearly_round_moving_shapes_equal_a_fresh_search() {
    // eSPH's literal stretch (a − 1 ≈ 1e-5) and a mild one (a < 1.02: the shell between
    // the shortest and the longest semi-axis 4 % wide) take the refinement's thin-shell
    // bounds, which decide by |r|² outside the shell; the lists must still equal the
    // brute-force oracle for every rule, periodic and not, while the particles move.
    use esph::neighbour::VerletSearch;
    for (a_max, periodic) in [
        (1.0 + 1e-5, [true, true]),
        (1.02, [false, false]),
        (1.02, [true, false]),
    ] {
        let d = unit_box::<2>().with_periodic(periodic);
        let mut x = cloud(800, &d, 41);
        let mut g = SplitMix64::new(42);
        let h = 0.05;
        let mut search = VerletSearch::new(d, 0.2);
        let mut lists = NeighbourLists::default();
        let roles = Roles {
            n_sources: 750,
            n_full: 700,
        };
        for step in 0..20 {
            let s = ellipsoids::<2>(800, a_max, 300 + step);
            for prune in [Prune::Ball, Prune::Support, Prune::SupportOrRound] {
                search.update(&x, &s, h, roles, prune, &mut lists).unwrap();
                let oracle = brute_force(&d, &x, &s, h, roles, prune);
                assert_equal_to_oracle(&lists, &oracle, &format!("a_max {a_max}, step {step}"));
            }
            jitter(&mut x, &mut g, &d, periodic[0]);
        }
    }
}

#[test]
fn interior_points_see_their_neighbours_unwrapped() {
    // `Domain::interior` lets the Verlet refinement skip the minimum image: for a point
    // farther than `margin` from every periodic face and any point of the box closer to it
    // than `margin`, the plain difference is its own minimum image, bit for bit. Faces of the
    // open direction do not count.
    let d = unit_box::<2>().with_periodic([true, false]);
    let mut g = SplitMix64::new(31);
    let margin = 0.2;
    let (mut inside, mut outside) = (0, 0);
    for _ in 0..20_000 {
        let x = Vector::<2>::new(g.range(0.0, 1.0), g.range(0.0, 1.0));
        let s = Vector::<2>::new(g.range(-0.7, 0.7), g.range(-0.7, 0.7)) * margin;
        let y = d.wrap(x - s);
        if d.interior(&x, margin) {
            inside += 1;
            assert!(x[0] > margin && x[0] < 1.0 - margin, "{x:?}");
            let r = x - y;
            assert_eq!(d.min_image(r), r, "x {x:?}, y {y:?}");
        } else {
            outside += 1;
            assert!(x[0] <= margin || x[0] >= 1.0 - margin, "{x:?}");
        }
    }
    assert!(
        inside > 10_000 && outside > 5_000,
        "{inside} inside, {outside} outside"
    );
    // Nothing is interior when no point is farther than the margin from both periodic faces,
    // and everything is in a box with no periodic direction.
    assert!(!d.interior(&Vector::<2>::new(0.5, 0.5), 0.5));
    assert!(unit_box::<2>().interior(&Vector::<2>::new(0.0, 0.0), 0.5));
}
