//! Resource estimates and budgets: what one case will take (particles, steps, bytes), computed
//! from its parameters by arithmetic alone before anything is allocated, and the limits a run
//! refuses cases beyond.
//!
//! Every study estimates each case ([`super::Study::estimate`]); the validation phase compares
//! the estimates with the [`Budget`] and refuses a run with a case beyond it (exit status 2),
//! printing the estimate. The default memory budget is what fits the machine: three quarters
//! of physical memory (`MemTotal` of `/proc/meminfo`, 8 GiB where it cannot be read) shared
//! by the cases that run at once (one per worker thread). The estimates are `f64` so that an
//! absurd input (`dx = 1e-9`) gives a huge number, never an overflow.
//!
//! Flow studies build their estimates with [`crate::harness::estimate`] (a particle
//! simulation: its particles, the steps of its method's step rule, and
//! [`flow_bytes_per_particle`]); the others with [`Estimate::new`] (a lattice or grid
//! evaluated once).
//!
//! Entry points: [`Estimate`], [`Budget`], [`Budget::check`],
//! [`flow_bytes_per_particle`], [`walled_box_2d`], [`physical_memory_bytes`], [`fmt_bytes`].

use std::fmt;

/// What one case is expected to take.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Estimate {
    /// Particles (fluid and wall) or lattice points held at once.
    pub particles: f64,
    /// Time steps (1 for a case that evaluates once).
    pub steps: f64,
    /// Peak heap bytes.
    pub bytes: f64,
}

impl Estimate {
    /// A case that holds `particles` points of `bytes_per_particle` bytes each, for `steps`
    /// steps.
    pub fn new(particles: f64, steps: f64, bytes_per_particle: f64) -> Self {
        Self {
            particles,
            steps,
            bytes: particles * bytes_per_particle,
        }
    }
}

impl fmt::Display for Estimate {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "{} particles, {} steps, {}",
            crate::report::fmt_sig(self.particles, 3),
            crate::report::fmt_sig(self.steps, 3),
            fmt_bytes(self.bytes)
        )
    }
}

/// Heap bytes per particle of a flow simulation whose neighbour search reaches
/// `reach_over_dx` lattice spacings (support radius × `a_max`) in `dim` dimensions: 1 KiB of
/// particle state, shapes and cell grid, 32 bytes per neighbour candidate of the Verlet
/// lists with their 20 % skin, and the pair-kernel cache (`w` and two gradients, 8(1 + 2·dim)
/// bytes per list entry, one entry per 1.2^dim candidates; on only when passes share a kernel,
/// counted always). `esph bench` (dam break, support 2Δx, a_max 1.8, no cache) measures
/// 0.9–1.0 kB of solver heap and 2.6 kB of peak resident memory per particle, where this
/// gives 4.5 kB.
pub fn flow_bytes_per_particle(dim: u32, reach_over_dx: f64) -> f64 {
    let r = 1.2 * reach_over_dx;
    let candidates = if dim == 3 {
        4.0 / 3.0 * std::f64::consts::PI * r.powi(3)
    } else {
        std::f64::consts::PI * r * r
    };
    let entries = candidates / 1.2f64.powi(dim as i32);
    1024.0 + 32.0 * candidates + 8.0 * (1 + 2 * dim) as f64 * entries
}

/// Particles of a 2D box `width × height` of fluid spacing `dx` (a lattice of
/// `(w/dx + 1)(h/dx + 1)`), surrounded by `layers` wall layers on every side.
pub fn walled_box_2d(fluid: (f64, f64), tank: (f64, f64), dx: f64, layers: f64) -> f64 {
    let t = layers * dx;
    let fluid_n = (fluid.0 / dx + 1.0) * (fluid.1 / dx + 1.0);
    let walls = ((tank.0 + 2.0 * t) * (tank.1 + 2.0 * t) - tank.0 * tank.1) / (dx * dx);
    fluid_n + walls
}

/// The limits of one case.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Budget {
    /// Largest particle count (`--max-particles`); `None`: memory alone decides.
    pub max_particles: Option<f64>,
    /// Largest peak heap of one case, bytes (`--max-memory`).
    pub max_bytes: f64,
}

impl Budget {
    /// The default for `threads` concurrent cases: 3/4 of physical memory shared by them.
    pub fn for_machine(threads: usize) -> Self {
        Self {
            max_particles: None,
            max_bytes: 0.75 * physical_memory_bytes() / threads.max(1) as f64,
        }
    }

    /// No limit, for commands that run no case (`esph cases`, `esph report`): the machine
    /// that runs a case checks its own budget then.
    pub fn unlimited() -> Self {
        Self {
            max_particles: None,
            max_bytes: f64::INFINITY,
        }
    }

    /// `Err` with what is exceeded, when `e` does not fit (a NaN estimate never fits).
    pub fn check(&self, e: &Estimate) -> Result<(), String> {
        let mut over = Vec::new();
        let fits = |v: f64, max: f64| v.partial_cmp(&max).is_some_and(|o| o.is_le());
        if let Some(max) = self.max_particles
            && !fits(e.particles, max)
        {
            over.push(format!(
                "more than --max-particles {}",
                crate::report::fmt_sig(max, 3)
            ));
        }
        if !fits(e.bytes, self.max_bytes) {
            over.push(format!(
                "more than the memory budget of {} per case (--max-memory)",
                fmt_bytes(self.max_bytes)
            ));
        }
        if !(e.steps.is_finite() && e.particles.is_finite()) {
            over.push("a count that is not finite".into());
        }
        if over.is_empty() {
            Ok(())
        } else {
            Err(format!("estimate {e}: {}", over.join(" and ")))
        }
    }
}

/// Physical memory in bytes (`MemTotal` of `/proc/meminfo`), or 8 GiB where it cannot be read.
pub fn physical_memory_bytes() -> f64 {
    std::fs::read_to_string("/proc/meminfo")
        .ok()
        .and_then(|text| {
            text.lines()
                .find_map(|l| l.strip_prefix("MemTotal:"))
                .and_then(|v| v.trim().strip_suffix("kB"))
                .and_then(|v| v.trim().parse::<f64>().ok())
        })
        .map_or(8.0 * GIB, |kib| kib * 1024.0)
}

const GIB: f64 = 1024.0 * 1024.0 * 1024.0;

/// Bytes for people: `512 B`, `3.2 MiB`, `1.5 GiB`, `2.0e9 GiB`.
pub fn fmt_bytes(b: f64) -> String {
    if !b.is_finite() {
        return format!("{b} bytes");
    }
    let units = [
        ("B", 1.0),
        ("KiB", 1024.0),
        ("MiB", 1024.0 * 1024.0),
        ("GiB", GIB),
    ];
    let (name, size) = units
        .iter()
        .rev()
        .find(|(_, s)| b >= *s)
        .copied()
        .unwrap_or(units[0]);
    format!("{} {name}", crate::report::fmt_sig(b / size, 2))
}

/// Parses a byte count: a number with an optional unit `K`, `M`, `G`, `T` (powers of 1024,
/// with or without `iB`), e.g. `4G`, `512MiB`, `1e9`.
pub fn parse_bytes(s: &str) -> Result<f64, String> {
    let t = s.trim();
    let split = t
        .find(|c: char| c.is_ascii_alphabetic() && c != 'e' && c != 'E')
        .unwrap_or(t.len());
    let (num, unit) = t.split_at(split);
    let scale = match unit.trim().trim_end_matches("iB").trim_end_matches('B') {
        "" => 1.0,
        "K" | "k" => 1024.0,
        "M" => 1024.0 * 1024.0,
        "G" => GIB,
        "T" => 1024.0 * GIB,
        other => return Err(format!("`{s}`: unknown unit `{other}` (use K, M, G or T)")),
    };
    let v: f64 = num
        .trim()
        .parse()
        .map_err(|_| format!("`{s}`: expected a number of bytes such as 4G or 512M"))?;
    if !(v.is_finite() && v > 0.0) {
        return Err(format!("`{s}`: must be a positive, finite size"));
    }
    Ok(v * scale)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn budgets_refuse_what_does_not_fit_and_nan() {
        let b = Budget {
            max_particles: Some(1e6),
            max_bytes: GIB,
        };
        assert!(b.check(&Estimate::new(1e5, 1e4, 1000.0)).is_ok());
        let e = b.check(&Estimate::new(1e7, 1e4, 10.0)).unwrap_err();
        assert!(e.contains("--max-particles"), "{e}");
        let e = b.check(&Estimate::new(1e5, 1e4, 1e5)).unwrap_err();
        assert!(e.contains("--max-memory") && e.contains("9.3 GiB"), "{e}");
        assert!(b.check(&Estimate::new(f64::NAN, 1.0, 1.0)).is_err());
        assert!(b.check(&Estimate::new(1.0, f64::INFINITY, 1.0)).is_err());
    }

    #[test]
    fn byte_sizes_parse_and_print() {
        assert_eq!(parse_bytes("4G").unwrap(), 4.0 * GIB);
        assert_eq!(parse_bytes("512MiB").unwrap(), 512.0 * 1024.0 * 1024.0);
        assert_eq!(parse_bytes("1e9").unwrap(), 1e9);
        for bad in ["", "-1G", "inf", "4Q", "G"] {
            assert!(parse_bytes(bad).is_err(), "{bad}");
        }
        assert_eq!(fmt_bytes(512.0), "512 B");
        assert_eq!(fmt_bytes(1.5 * GIB), "1.5 GiB");
        assert!(physical_memory_bytes() > 0.0);
    }
}
