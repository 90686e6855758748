//! Ensemble members: the start-up perturbation that turns one flow case into an ensemble, so
//! that the regression gate can measure how far round-off-sized differences grow in it
//! (the statistical gate of [`crate::study::baseline`], issue 17).
//!
//! A flow case's reserved parameter `ensemble_member` (an integer in [0, [`MAX_MEMBER`]],
//! absent = 0) names the member. Member 0 is the case as specified, bit for bit. Member
//! m > 0 displaces every fluid particle of the initial scene by a vector uniform in
//! [−ε, ε)^D·Δx, ε = [`ENSEMBLE_JITTER`] = 1e-8, drawn from SplitMix64 seeded with m (the same
//! member is the same cloud in every version). That is eight orders of magnitude below
//! anything physical and eight above round-off: in a flow that damps perturbations it stays
//! ~1e-8 relative; in a chaotic one it grows the way a last-bit difference between two CPUs
//! does, only from a larger start, so it saturates no later. The ensemble's spread is
//! therefore an upper estimate of what another CPU or libm does to a metric, and a physical
//! change that stays inside it could not have been told from a CPU change anyway.
//!
//! A study's own ensemble, seen in its results (the stability map's cells, issue 14), uses a
//! second reserved parameter, `replica` (an integer in [0, [`MAX_REPLICA`]], absent = 0),
//! with the same perturbation: the start is displaced with the seed
//! [`seed`]`(m, r) = m + (MAX_MEMBER + 1)·r`, so replica 0 of member 0 is the case as
//! specified and no replica of one member draws the cloud of another member. A study sweeps
//! `replica`; the regression gate's `esph baseline ensemble` sets `ensemble_member`; the two
//! compose.
//!
//! Entry points: [`take`], [`take_replica`], [`replica_of`], [`seed`], [`perturb`], [`KEY`], [`REPLICA_KEY`],
//! [`ENSEMBLE_JITTER`].

use crate::scene::{self, Scene};
use toml::{Table, Value};

/// The reserved case parameter naming the member.
pub const KEY: &str = "ensemble_member";

/// Largest member index.
pub const MAX_MEMBER: i64 = 1000;

/// The reserved case parameter naming a study's own replica.
pub const REPLICA_KEY: &str = "replica";

/// Largest replica index.
pub const MAX_REPLICA: i64 = 99;

/// Half-width of a member's initial displacement, in units of Δx.
pub const ENSEMBLE_JITTER: f64 = 1e-8;

/// Removes `ensemble_member` from a case's parameters and returns it (0 when absent); `Err`
/// says what is allowed.
pub fn take(params: &mut Table) -> Result<u64, String> {
    params.remove(KEY).map_or(Ok(0), |v| member(&v))
}

/// The member a parameter value names.
pub fn member(v: &Value) -> Result<u64, String> {
    index(
        v,
        KEY,
        MAX_MEMBER,
        &format!(
            "m > 0: the ensemble member whose fluid starts displaced by ±{ENSEMBLE_JITTER}·Δx, \
             seeded with m"
        ),
    )
}

/// Removes `replica` from a case's parameters and returns it (0 when absent); `Err` says what
/// is allowed.
pub fn take_replica(params: &mut Table) -> Result<u64, String> {
    params.remove(REPLICA_KEY).map_or(Ok(0), |v| replica(&v))
}

/// The replica a case's parameters name (0 when absent); `Err` says what is allowed.
pub fn replica_of(params: &Table) -> Result<u64, String> {
    params.get(REPLICA_KEY).map_or(Ok(0), replica)
}

/// Whether a case's parameters name a replica r > 0: a statistical draw of its configuration,
/// which a study reports in its tables and metrics but leaves out of the figures and
/// resolution curves that show one run per configuration.
pub fn is_replica(params: &Table) -> bool {
    replica_of(params).is_ok_and(|r| r > 0)
}

/// The replica a parameter value names.
pub fn replica(v: &Value) -> Result<u64, String> {
    index(
        v,
        REPLICA_KEY,
        MAX_REPLICA,
        &format!("r > 0: a replica whose fluid starts displaced by ±{ENSEMBLE_JITTER}·Δx"),
    )
}

/// An integer parameter `key` in `[0, max]`; the error says what 0 and the others mean.
fn index(v: &Value, key: &str, max: i64, others: &str) -> Result<u64, String> {
    match v {
        Value::Integer(i) if (0..=max).contains(i) => Ok(*i as u64),
        other => Err(format!(
            "`{key}` = {other}: expected an integer in [0, {max}] (0: the case as specified; \
             {others})"
        )),
    }
}

/// The perturbation seed of member `m`, replica `r`: `m + (MAX_MEMBER + 1)·r` (0: none).
pub fn seed(member: u64, replica: u64) -> u64 {
    member + (MAX_MEMBER as u64 + 1) * replica
}

/// Displaces the fluid of `scene` with perturbation seed `m` ([`seed`]; nothing for 0).
pub fn perturb<const D: usize>(scene: &mut Scene<D>, m: u64) {
    if m == 0 {
        return;
    }
    let n = scene.particles.n_fluid();
    scene::jitter(&mut scene.particles.x[..n], ENSEMBLE_JITTER * scene.dx, m);
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::math::Vector;

    fn scene() -> Scene<2> {
        scene::periodic_box::<2>(&Vector::<2>::new(1.0, 1.0), 0.1, 0.3, 1.0, 0.0, 1)
    }

    #[test]
    fn member_zero_is_the_case_and_others_move_the_fluid_by_at_most_the_jitter() {
        let base = scene();
        let mut same = scene();
        perturb(&mut same, 0);
        assert_eq!(same.particles.x, base.particles.x);
        let mut one = scene();
        perturb(&mut one, 1);
        let mut two = scene();
        perturb(&mut two, 2);
        let bound = ENSEMBLE_JITTER * base.dx;
        let moved: Vec<f64> = one
            .particles
            .x
            .iter()
            .zip(&base.particles.x)
            .map(|(a, b)| (a - b).amax())
            .collect();
        assert!(moved.iter().all(|&d| d > 0.0 && d <= bound), "{moved:?}");
        assert_ne!(one.particles.x, two.particles.x, "members differ");
        let mut again = scene();
        perturb(&mut again, 1);
        assert_eq!(
            again.particles.x, one.particles.x,
            "a member is reproducible"
        );
    }

    #[test]
    fn the_parameter_is_an_integer_in_range() {
        let mut t: Table = toml::from_str("ensemble_member = 3\nre = 1.0").unwrap();
        assert_eq!(take(&mut t), Ok(3));
        assert!(!t.contains_key(KEY));
        assert_eq!(take(&mut t), Ok(0));
        for bad in [
            "ensemble_member = -1",
            "ensemble_member = 1001",
            "ensemble_member = 1.5",
        ] {
            let mut t: Table = toml::from_str(bad).unwrap();
            assert!(take(&mut t).unwrap_err().contains("[0, 1000]"), "{bad}");
        }
        let mut t: Table = toml::from_str("replica = 2\nensemble_member = 3").unwrap();
        assert!(is_replica(&t));
        assert!(!is_replica(&toml::from_str("replica = 0").unwrap()));
        assert!(!is_replica(&Table::new()));
        assert_eq!(take_replica(&mut t), Ok(2));
        assert!(!t.contains_key(REPLICA_KEY));
        for bad in ["replica = -1", "replica = 100", "replica = 0.5"] {
            let mut t: Table = toml::from_str(bad).unwrap();
            assert!(
                take_replica(&mut t).unwrap_err().contains("[0, 99]"),
                "{bad}"
            );
        }
    }

    #[test]
    fn replicas_and_members_draw_distinct_clouds() {
        assert_eq!(seed(0, 0), 0, "the case as specified");
        let mut seeds: Vec<u64> = (0..=MAX_MEMBER as u64)
            .flat_map(|m| (0..4).map(move |r| seed(m, r)))
            .collect();
        let n = seeds.len();
        seeds.sort_unstable();
        seeds.dedup();
        assert_eq!(seeds.len(), n);
        assert_eq!(seed(5, 0), 5, "a member alone keeps its seed");
    }
}
