//! Method entries: the numerics of a method as data, and how a study's physics completes
//! them into the [`Method`] the solver runs.
//!
//! **Physics belongs to the study, numerics to the method.** An entry of
//! `studies/methods.toml` (merged with the study's overrides, see [`crate::study::methods`])
//! holds every [`Method`] field except the two that are physics, plus the numerics that are
//! not part of `Method`:
//!
//! | key | meaning | default |
//! | --- | --- | --- |
//! | `description` | what it is, with its citation (printed in reports) | required |
//! | `method`, `density`, `eos`, `pressure`, `viscosity`, eSPH options, stabilising terms … | the [`Method`] fields (any field `Method` has, with its own defaults and checks) | `Method`'s |
//! | `support_over_dx` | kernel support radius `h/Δx` (the field's convention: Wendland C2 at 3Δx, poly6/spiky at 2Δx) | required |
//! | `step` | the step rule ([`StepControl`]) | adaptive, CFL 0.25, viscous 0.125, force 0.25 |
//! | `integrator` | [`Integrator`] | symplectic Euler |
//! | `stretch` | eSPH only, instead of `gain`: `{ k = … }` (the gain that makes `k = gain·|u|Δt/(2h)` equal `k` at the study's reference speed with this entry's step) or `{ gain_times_mach = … }` (`gain = value/Ma`, `Ma = U_ref/c₀`, which keeps `k` comparable across Mach numbers) or `{ k_fixed_time = … }` (gain 1 and the fixed time scale `τ = 2kh/U_ref` of `time_scale`: `k` at the reference speed whatever the step, so sweeping the step does not change the shapes) | none |
//!
//! The study supplies [`Physics`]: the sound speed `c₀` goes into `eos.sound`, the
//! kinematic viscosity `ν` of a viscous fluid into `viscosity.nu`, `ρ₀` and `g` are in the
//! scene. An entry that sets `eos.sound` or `viscosity.nu` is refused (the study owns them),
//! and so is every mismatch that would leave a value unused: a viscous study (ν given) with
//! an entry whose viscosity has no `nu` (artificial viscosity, none), an inviscid study with
//! a physical viscosity, `gain` together with `stretch`, `stretch` on SPH. No value in a file
//! is silently ignored. An eSPH entry's `a_max` is bounded by [`A_MAX_LIMIT`] and its gain by
//! [`GAIN_LIMIT`], an ASPH entry's `a_max` by [`A_MAX_LIMIT`] and the rest of it by
//! [`AsphRun::new`](crate::method::asph::AsphRun::new) (checked in the validation phase, like a
//! study's `[ranges]`).
//!
//! Entry points: [`Physics`], [`MethodEntry`] (parse a table), [`MethodEntry::resolve`]
//! (physics in, [`ResolvedMethod`] out), [`StretchRule`].

use crate::method::{EsphTerms, Integrator, Method, RunConfig, StepControl};
use crate::smoothing::stretch::{short_axis, stretch_factor};
use crate::study::MethodRecord;
use serde::{Deserialize, Serialize};
use toml::{Table, Value};

/// The largest eSPH cap on `a` an entry may set (the paper's is 1.8; beyond 4 the short axis
/// `b = a^{-1/(D-1)}` is narrower than a quarter of the support and the neighbour search
/// reaches four times as far).
pub const A_MAX_LIMIT: f64 = 4.0;

/// The largest eSPH stretch gain an entry may set (the stability map sweeps up to 1e4,
/// where a sits at its cap wherever the flow moves).
pub const GAIN_LIMIT: f64 = 1e5;

/// What the study fixes: the fluid, not the method.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Physics {
    /// Kinematic viscosity `ν` (`None`: an inviscid fluid, e.g. a dam break).
    pub nu: Option<f64>,
    /// Sound speed `c₀` of the weakly compressible fluid.
    pub c0: f64,
    /// The flow's reference speed `U` (stretch rules: `k` at `U`, `Ma = U/c₀`).
    pub reference_speed: f64,
}

/// How an eSPH entry derives its gain from the flow instead of giving it.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct StretchRule {
    /// Target `k = gain·U·Δt/(2h)` at the reference speed `U` with the entry's step.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub k: Option<f64>,
    /// `gain·Ma`, with `Ma = U/c₀`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub gain_times_mach: Option<f64>,
    /// `k` at the reference speed `U` from a step-free rule: gain 1 and the time scale
    /// `τ = 2kh/U` ([`crate::method::EsphTerms::time_scale`]), so a particle at speed `u` gets
    /// `k·u/U` whatever the step.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub k_fixed_time: Option<f64>,
}

impl StretchRule {
    /// The gain for `physics` with support `h`, step `step` and cap `a_max`, in `D`
    /// dimensions. For `k`: the shape it asks for, `a_k = min(f_D(k), a_max)` (2D: `f_2(k) =
    /// sqrt((k² + sqrt(k⁴ + 4))/2)`, method note), the solver's step on that shape at speed `U`
    /// with no force limit, `Δt = step.dt(b(a_k)·h, c₀, U, 0, ν)`, and `gain = 2kh/(UΔt)`. The
    /// solver's stretched step ([`crate::method::integrator::stretched_dt`]) is then exactly
    /// that `Δt` when the fastest particle moves at `U`, so the flow at `U` gets `k`.
    pub fn gain<const D: usize>(
        &self,
        physics: &Physics,
        h: f64,
        step: &StepControl,
        a_max: f64,
    ) -> f64 {
        let speed = physics.reference_speed;
        match (self.k, self.gain_times_mach, self.k_fixed_time) {
            (Some(k), _, _) => {
                let b_k = short_axis::<D>(stretch_factor::<D>(k).min(a_max));
                let dt = step.dt(b_k * h, physics.c0, speed, 0.0, physics.nu.unwrap_or(0.0));
                k * 2.0 * h / (speed * dt)
            }
            (None, Some(g), _) => g / (speed / physics.c0),
            (None, None, Some(_)) => 1.0,
            (None, None, None) => f64::NAN,
        }
    }

    /// The fixed time scale `τ = 2kh/U` of `k_fixed_time` (`None` for the other rules, whose
    /// shapes follow the step).
    pub fn time_scale(&self, physics: &Physics, h: f64) -> Option<f64> {
        self.k_fixed_time
            .map(|k| 2.0 * k * h / physics.reference_speed)
    }

    fn check(&self) -> Result<(), String> {
        match (self.k, self.gain_times_mach, self.k_fixed_time) {
            (Some(v), None, None) | (None, Some(v), None) | (None, None, Some(v))
                if v.is_finite() && v > 0.0 =>
            {
                Ok(())
            }
            (Some(_), None, None) | (None, Some(_), None) | (None, None, Some(_)) => {
                Err("the stretch value must be > 0".into())
            }
            _ => Err("give exactly one of `k`, `gain_times_mach` and `k_fixed_time`".into()),
        }
    }
}

/// The keys of an entry that are not [`Method`] fields.
const NUMERICS_KEYS: [&str; 5] = [
    "description",
    "support_over_dx",
    "step",
    "integrator",
    "stretch",
];

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct Numerics {
    description: String,
    support_over_dx: f64,
    #[serde(default)]
    step: StepControl,
    #[serde(default)]
    integrator: Integrator,
    #[serde(default)]
    stretch: Option<StretchRule>,
}

/// One method entry, parsed but not yet completed by physics.
#[derive(Clone, Debug, PartialEq)]
pub struct MethodEntry {
    /// The library id.
    pub id: String,
    /// What it is.
    pub description: String,
    /// Support radius over particle spacing.
    pub support_over_dx: f64,
    /// Step rule.
    pub step: StepControl,
    /// Integrator.
    pub integrator: Integrator,
    /// eSPH gain rule, if the gain is derived.
    pub stretch: Option<StretchRule>,
    /// The [`Method`] fields, physics absent.
    terms: Table,
}

impl MethodEntry {
    /// Parses the entry `id`; `Err` says what is wrong (the caller adds file and key).
    pub fn parse(id: &str, table: &Table) -> Result<Self, String> {
        let mut terms = table.clone();
        let mut numerics = Table::new();
        for key in NUMERICS_KEYS {
            if let Some(v) = terms.remove(key) {
                numerics.insert(key.into(), v);
            }
        }
        let n: Numerics = Value::Table(numerics)
            .try_into()
            .map_err(|e: toml::de::Error| e.to_string().trim_end().to_string())?;
        if !(n.support_over_dx.is_finite() && n.support_over_dx > 0.0) {
            return Err(format!(
                "support_over_dx must be > 0, got {}",
                n.support_over_dx
            ));
        }
        for (table, key, what) in [
            ("eos", "sound", "c₀ (eos.sound)"),
            ("viscosity", "nu", "ν (viscosity.nu)"),
        ] {
            if terms
                .get(table)
                .and_then(Value::as_table)
                .is_some_and(|t| t.contains_key(key))
            {
                return Err(format!(
                    "`{table}.{key}` is the study's physics: the study sets {what}; remove it from the method entry"
                ));
            }
        }
        if let Some(rule) = &n.stretch {
            rule.check().map_err(|m| format!("stretch: {m}"))?;
            if terms.get("method").and_then(Value::as_str) != Some("esph") {
                return Err("`stretch` derives an eSPH gain: it needs method = \"esph\"".into());
            }
            if terms.contains_key("gain") {
                return Err("give `gain` or `stretch`, not both".into());
            }
            if rule.k_fixed_time.is_some() && terms.contains_key("time_scale") {
                return Err("give `time_scale` or `stretch = { k_fixed_time }`, not both".into());
            }
        }
        Ok(Self {
            id: id.to_string(),
            description: n.description,
            support_over_dx: n.support_over_dx,
            step: n.step,
            integrator: n.integrator,
            stretch: n.stretch,
            terms,
        })
    }

    /// Checks the [`Method`] fields without a study's physics (with a placeholder sound
    /// speed, and `viscosity.nu` present or absent, whichever the viscosity takes), so that
    /// a misspelled field of an entry no case of this profile runs is still an error.
    pub fn check_fields(&self) -> Result<(), String> {
        let with_nu = |nu: Option<f64>| {
            self.resolve::<2>(
                &Physics {
                    nu,
                    c0: 1.0,
                    reference_speed: 1.0,
                },
                1.0,
            )
            .map(|_| ())
        };
        with_nu(None).or_else(|e| with_nu(Some(1.0)).map_err(|_| e))
    }

    /// The method with the study's physics, in `D` dimensions at spacing `dx`.
    pub fn resolve<const D: usize>(
        &self,
        physics: &Physics,
        dx: f64,
    ) -> Result<ResolvedMethod, String> {
        let mut t = self.terms.clone();
        let Some(Value::Table(eos)) = t.get_mut("eos") else {
            return Err(
                "the entry must name its equation of state, e.g. eos = { kind = \"tait\" } (the study sets the sound speed)"
                    .into(),
            );
        };
        let mut sound = Table::new();
        sound.insert("c0".into(), Value::Float(physics.c0));
        eos.insert("sound".into(), Value::Table(sound));
        if let Some(nu) = physics.nu {
            let Some(Value::Table(visc)) = t.get_mut("viscosity") else {
                return Err(format!(
                    "this study's fluid is viscous (ν = {nu}) but the entry has no `viscosity`: give a physical viscosity (muller2003, morris1997)"
                ));
            };
            visc.insert("nu".into(), Value::Float(nu));
        }
        let mut method: Method = Value::Table(t).try_into().map_err(|e: toml::de::Error| {
            let physics_note = match physics.nu {
                Some(nu) => format!("the study sets eos.sound.c0 = {} and viscosity.nu = {nu}: a viscosity without `nu` (artificial, none) cannot run this viscous flow", physics.c0),
                None => format!("the study sets eos.sound.c0 = {}; its fluid is inviscid, so a viscosity that needs `nu` cannot run here", physics.c0),
            };
            format!("{} ({physics_note})", e.to_string().trim_end())
        })?;
        if let Method::Esph(e) = &method
            && !((1.0..=A_MAX_LIMIT).contains(&e.a_max) && (0.0..=GAIN_LIMIT).contains(&e.gain))
        {
            return Err(format!(
                "a_max = {} must be in [1, {A_MAX_LIMIT}] and gain = {} in [0, {GAIN_LIMIT:e}]",
                e.a_max, e.gain
            ));
        }
        if let Method::Asph(t) = &method {
            if !(1.0..=A_MAX_LIMIT).contains(&t.a_max) {
                return Err(format!("a_max = {} must be in [1, {A_MAX_LIMIT}]", t.a_max));
            }
            // The relaxation's range and the scale's viscosity rule: the solver's own checks.
            crate::method::asph::AsphRun::new(t)?;
        }
        let h = self.support_over_dx * dx;
        if let (Some(rule), Method::Esph(e)) = (&self.stretch, &mut method) {
            e.gain = rule.gain::<D>(physics, h, &self.step, e.a_max);
            if let Some(tau) = rule.time_scale(physics, h) {
                e.time_scale = Some(tau);
            }
            if !(e.gain.is_finite() && e.gain > 0.0) {
                return Err(format!(
                    "stretch {rule:?} gives gain {} (reference speed {}, c₀ {})",
                    e.gain, physics.reference_speed, physics.c0
                ));
            }
        }
        Ok(ResolvedMethod {
            id: self.id.clone(),
            description: self.description.clone(),
            method,
            support_over_dx: self.support_over_dx,
            step: self.step,
            integrator: self.integrator,
            stretch: self.stretch,
            start_seed: 0,
        })
    }
}

/// A method as a case runs it: the [`Method`] with physics, and the entry's numerics.
#[derive(Clone, Debug, PartialEq)]
pub struct ResolvedMethod {
    /// The library id.
    pub id: String,
    /// What it is.
    pub description: String,
    /// The solver's method spec.
    pub method: Method,
    /// Support radius over particle spacing.
    pub support_over_dx: f64,
    /// Step rule.
    pub step: StepControl,
    /// Integrator.
    pub integrator: Integrator,
    /// The gain rule, when the gain was derived.
    pub stretch: Option<StretchRule>,
    /// The seed of the case's start-up perturbation, from its ensemble member and replica
    /// ([`super::ensemble::seed`]; 0: the case as specified). Not a property of the method: it
    /// rides here because every flow run receives its resolved method, and
    /// [`super::FlowRun::new`] applies it to the scene.
    pub start_seed: u64,
}

impl ResolvedMethod {
    /// The support radius at spacing `dx`.
    pub fn h(&self, dx: f64) -> f64 {
        self.support_over_dx * dx
    }

    /// `base` (the study's run settings: walls, failure bounds, gravity ramp) with this
    /// method's step rule and integrator.
    pub fn run_config(&self, base: RunConfig) -> RunConfig {
        RunConfig {
            step: self.step,
            integrator: self.integrator,
            ..base
        }
    }

    /// The eSPH options, `None` for SPH.
    pub fn esph(&self) -> Option<&EsphTerms> {
        match &self.method {
            Method::Esph(e) => Some(e),
            Method::Sph(_) | Method::Asph(_) => None,
        }
    }

    /// The eSPH gain (0 for SPH).
    pub fn gain(&self) -> f64 {
        self.esph().map_or(0.0, |e| e.gain)
    }

    /// The cap on `a` (1 for SPH).
    pub fn a_max(&self) -> f64 {
        match &self.method {
            Method::Esph(e) => e.a_max,
            Method::Asph(t) => t.a_max,
            Method::Sph(_) => 1.0,
        }
    }

    /// The longest reach of a kernel, `a_max·h/Δx` (wall layers and periodic boxes must cover it).
    pub fn reach_over_dx(&self) -> f64 {
        self.a_max() * self.support_over_dx
    }

    /// The wall layers a kernel of this method needs: `⌈a·h/Δx⌉`, `a` the largest stretch
    /// the method can take ([`Method::kernel_reach`]); the solver refuses thinner walls.
    pub fn wall_layers_needed(&self) -> usize {
        crate::method::boundary::wall_layers_needed(
            self.method.kernel_reach() * self.support_over_dx,
            1.0,
        )
    }

    /// The full resolved spec as TOML: the entry's numerics and the method with its physics
    /// (a derived gain is written out, with the rule in a comment).
    pub fn record(&self) -> MethodRecord {
        let mut m = match Value::try_from(self.method) {
            Ok(Value::Table(m)) => m,
            _ => Table::new(),
        };
        let mut t = Table::new();
        if let Some(tag) = m.remove("method") {
            t.insert("method".into(), tag);
        }
        t.insert("support_over_dx".into(), Value::Float(self.support_over_dx));
        let integrator = Value::try_from(self.integrator).expect("an integrator serialises");
        t.insert("integrator".into(), integrator);
        let step = Value::try_from(self.step).expect("a step rule serialises");
        t.insert("step".into(), step);
        t.extend(m);
        let mut text = String::new();
        if let Some(rule) = &self.stretch {
            let rule = toml::to_string(rule).unwrap_or_default();
            text.push_str(&format!(
                "# gain derived from stretch = {{ {} }}\n",
                rule.trim().replace('\n', ", ")
            ));
        }
        text.push_str(&toml::to_string(&t).unwrap_or_default());
        MethodRecord {
            id: self.id.clone(),
            description: self.description.clone(),
            toml: text,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::method::{Eos, SoundSpeed, Viscosity};

    fn entry(text: &str) -> Result<MethodEntry, String> {
        MethodEntry::parse("m", &toml::from_str(text).unwrap())
    }

    const VISCOUS: Physics = Physics {
        nu: Some(0.01),
        c0: 10.0,
        reference_speed: 1.0,
    };
    const INVISCID: Physics = Physics {
        nu: None,
        c0: 20.0,
        reference_speed: 2.0,
    };

    #[test]
    fn the_study_fills_in_sound_speed_and_viscosity() {
        let e = entry(
            "description = \"d\"\nmethod = \"sph\"\nsupport_over_dx = 3.0\neos = { kind = \"linear\", clamp_negative = false }\nviscosity = { kind = \"muller2003\" }\n",
        )
        .unwrap();
        let r = e.resolve::<2>(&VISCOUS, 0.1).unwrap();
        let t = r.method.terms();
        assert_eq!(
            t.eos,
            Eos::Linear {
                sound: SoundSpeed::Given { c0: 10.0 },
                clamp_negative: false
            }
        );
        assert_eq!(t.viscosity, Viscosity::Muller2003 { nu: 0.01 });
        assert!((r.h(0.1) - 0.3).abs() < 1e-15);
        assert_eq!(r.gain(), 0.0);
        // The record is a complete spec: it parses back into the same method.
        let text = r.record().toml;
        let mut back: Table = toml::from_str(&text).unwrap();
        for k in ["support_over_dx", "step", "integrator"] {
            back.remove(k);
        }
        assert_eq!(Value::Table(back).try_into::<Method>().unwrap(), r.method);
        // Inviscid physics cannot run a physical viscosity, and vice versa.
        let err = e.resolve::<2>(&INVISCID, 0.1).unwrap_err();
        assert!(err.contains("inviscid"), "{err}");
        let av = entry(
            "description = \"d\"\nmethod = \"sph\"\nsupport_over_dx = 2.0\neos = { kind = \"tait\" }\nviscosity = { kind = \"monaghan1992\", alpha = 0.1 }\n",
        )
        .unwrap();
        assert!(av.resolve::<2>(&INVISCID, 0.1).is_ok());
        let err = av.resolve::<2>(&VISCOUS, 0.1).unwrap_err();
        assert!(err.contains("viscous"), "{err}");
    }

    #[test]
    fn entries_that_set_physics_or_conflict_are_refused() {
        let base = "description = \"d\"\nsupport_over_dx = 2.0\n";
        for (extra, needle) in [
            (
                "method = \"sph\"\neos = { kind = \"tait\", sound = { c0 = 3.0 } }",
                "eos.sound",
            ),
            (
                "method = \"sph\"\neos = { kind = \"tait\" }\nviscosity = { kind = \"muller2003\", nu = 1.0 }",
                "viscosity.nu",
            ),
            (
                "method = \"sph\"\neos = { kind = \"tait\" }\nstretch = { k = 0.5 }",
                "esph",
            ),
            (
                "method = \"esph\"\ngain = 2.0\neos = { kind = \"tait\" }\nstretch = { k = 0.5 }",
                "not both",
            ),
            (
                "method = \"esph\"\neos = { kind = \"tait\" }\nstretch = { k = 0.5, gain_times_mach = 1.0 }",
                "exactly one",
            ),
            (
                "method = \"sph\"\neos = { kind = \"tait\" }\nsuport = 1",
                "",
            ),
        ] {
            let text = format!("{base}{extra}\n");
            let r = entry(&text).and_then(|e| e.resolve::<2>(&INVISCID, 0.1).map(|_| ()));
            let err = r.expect_err(&text);
            assert!(err.contains(needle), "{text}: {err}");
        }
        let no_eos = entry(&format!("{base}method = \"sph\"\n")).unwrap();
        assert!(
            no_eos
                .resolve::<2>(&INVISCID, 0.1)
                .unwrap_err()
                .contains("equation of state")
        );
    }

    #[test]
    fn stretch_rules_derive_the_gain() {
        let e = entry(
            "description = \"d\"\nmethod = \"esph\"\nsupport_over_dx = 3.0\neos = { kind = \"linear\" }\nviscosity = { kind = \"muller2003\" }\nstretch = { k = 1.34 }\n",
        )
        .unwrap();
        let r = e.resolve::<2>(&VISCOUS, 0.05).unwrap();
        // At the reference speed with the derived gain and the solver's stretched step, k = 1.34.
        let h = r.h(0.05);
        let st = crate::smoothing::Stretch {
            gain: r.gain(),
            a_max: 1.8,
        };
        let limits = |l: f64| r.step.dt(l, 10.0, 1.0, 0.0, 0.01);
        let dt = crate::method::integrator::stretched_dt::<2>(limits, &st, h, 1.0);
        let k = r.gain() * 1.0 * dt / (2.0 * h);
        assert!((k - 1.34).abs() < 1e-9, "{k}");
        assert!(
            r.record()
                .toml
                .starts_with("# gain derived from stretch = { k = 1.34 }")
        );
        let m = entry(
            "description = \"d\"\nmethod = \"esph\"\nsupport_over_dx = 2.0\neos = { kind = \"tait\" }\nstretch = { gain_times_mach = 15.0 }\n",
        )
        .unwrap();
        // Ma = U/c₀ = 0.1: gain = 150.
        assert!((m.resolve::<2>(&INVISCID, 0.1).unwrap().gain() - 150.0).abs() < 1e-9);
    }

    #[test]
    fn a_fixed_time_scale_gives_k_at_the_reference_speed_whatever_the_step() {
        let e = entry(
            "description = \"d\"\nmethod = \"esph\"\nsupport_over_dx = 2.0\neos = { kind = \"tait\" }\nstretch = { k_fixed_time = 0.8 }\n",
        )
        .unwrap();
        // INVISCID's reference speed is 2: τ = 2kh/U = 2·0.8·0.2/2 = 0.16, gain 1.
        let r = e.resolve::<2>(&INVISCID, 0.1).unwrap();
        let Method::Esph(t) = r.method else {
            panic!("eSPH")
        };
        assert_eq!(t.gain, 1.0);
        let tau = t.time_scale.expect("a time scale");
        assert!((tau - 0.16).abs() < 1e-15, "{tau}");
        // The solver stretches with τ in place of Δt: k(U) = 0.8 at every step.
        assert!((t.stretch().k(2.0, tau, 0.2) - 0.8).abs() < 1e-12);
        assert!(
            r.record()
                .toml
                .starts_with("# gain derived from stretch = { k_fixed_time = 0.8 }")
        );
        let both = entry(
            "description = \"d\"\nmethod = \"esph\"\nsupport_over_dx = 2.0\neos = { kind = \"tait\" }\ntime_scale = 0.1\nstretch = { k_fixed_time = 0.8 }\n",
        );
        assert!(both.unwrap_err().contains("not both"));
    }
}
