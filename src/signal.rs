//! One name per signal: the sampled signals of a run ([`crate::sim::Trace`]) with the name, label and
//! unit every output takes from here: the CSV header and the JSON keys of `pfclab run`
//! ([`Signal::key`]), the Rerun entities `cases/<case>/signals/<name>` and the oscillation,
//! ripple and divergence reports ([`Signal::name`]), the legend and title texts
//! ([`Signal::label`], [`Signal::description`], [`Signal::unit`]: the recordings' series
//! names and view titles, the units line of the run report).
//!
//! The signals are those of the closed loop of §4: reference r, reference model output y_r,
//! the motor and load speeds φ̇₀ = φ̇(0, t) and φ̇_L = φ̇(L, t) of (1)-(3), the augmented
//! output ỹ = y + F u (25)-(26), the error e = y_r − ỹ, the control u and the adaptive gain
//! k(t) of λ-tracking (27).

/// A sampled signal of a run.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Signal {
    /// Reference r.
    R,
    /// Output of the reference model (precompensator T_p of (28)).
    Yr,
    /// Motor speed φ̇₀, the measured output y.
    Omega0,
    /// Load speed φ̇_L.
    OmegaL,
    /// Augmented output ỹ = φ̇₀ + F u (25)-(26).
    Ytilde,
    /// Error e = y_r − ỹ.
    E,
    /// Control torque u.
    U,
    /// Adaptive gain k(t) (27).
    K,
}

impl Signal {
    /// The signals of a [`Trace`](crate::sim::Trace), in the order of the CSV columns and of the recordings.
    pub const TRACE: [Signal; 8] =
        [Signal::R, Signal::Yr, Signal::Omega0, Signal::OmegaL, Signal::Ytilde, Signal::E, Signal::U, Signal::K];
    /// The speeds whose ripple the verdict measures, motor first.
    pub const SPEEDS: [Signal; 2] = [Signal::Omega0, Signal::OmegaL];

    /// Name, key, symbol, unit and legend text (see the accessors).
    const fn info(self) -> (&'static str, &'static str, &'static str, &'static str, &'static str) {
        match self {
            Signal::R => ("r", "r", "r", "rad/s", "r (reference)"),
            Signal::Yr => ("y_r", "yr", "y_r", "rad/s", "y_r (reference model)"),
            Signal::Omega0 => ("omega_0", "omega0", "φ̇₀", "rad/s", "φ̇₀ (motor)"),
            Signal::OmegaL => ("omega_L", "omegaL", "φ̇_L", "rad/s", "φ̇_L (load)"),
            Signal::Ytilde => ("ytilde", "ytilde", "ỹ", "rad/s", "ỹ = φ̇₀ + F u"),
            Signal::E => ("e", "e", "e", "rad/s", "e = y_r − ỹ"),
            Signal::U => ("u", "u", "u", "N m", "u (control torque)"),
            Signal::K => ("k", "k", "k", "N m s/rad", "k(t) (adaptive gain)"),
        }
    }

    /// The name: Rerun entity `cases/<case>/signals/<name>`, and the `signal` of oscillation,
    /// ripple and divergence reports (e.g. `omega_0`, `omega_L`).
    pub const fn name(self) -> &'static str {
        self.info().0
    }

    /// The key of the CSV column and of the JSON objects of `pfclab run` (`omega0`, `omegaL`,
    /// `yr`: the keys of the existing outputs, kept so that readers of them keep working).
    pub const fn key(self) -> &'static str {
        self.info().1
    }

    /// The symbol for texts and legends (e.g. `φ̇₀`).
    pub const fn label(self) -> &'static str {
        self.info().2
    }

    /// The unit: `rad/s` for the speeds, the reference and the error, `N m` for u, `N m s/rad`
    /// for k (u = ∓k e, like k0 and k_P in the scenario). Shown in brackets after the
    /// [`Signal::description`] in the recordings' legends and in their views' titles, and in
    /// the units line of the run report; never in a key or a name (the CSV header, the JSON
    /// keys and the entity paths stay plain identifiers).
    pub const fn unit(self) -> &'static str {
        self.info().3
    }

    /// What a legend says: the symbol and what it is (e.g. `φ̇₀ (motor)`), without the unit.
    pub const fn description(self) -> &'static str {
        self.info().4
    }

    /// The signal of a name ([`Signal::name`] or [`Signal::key`]); None for another text.
    pub fn from_name(s: &str) -> Option<Signal> {
        Signal::TRACE.into_iter().find(|x| x.name() == s || x.key() == s)
    }
}

impl std::fmt::Display for Signal {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_keys_and_samples_are_one_to_one() {
        let mut names: Vec<&str> = Signal::TRACE.iter().map(|s| s.name()).collect();
        let mut keys: Vec<&str> = Signal::TRACE.iter().map(|s| s.key()).collect();
        names.sort();
        names.dedup();
        keys.sort();
        keys.dedup();
        assert_eq!((names.len(), keys.len()), (8, 8));
        for s in Signal::TRACE {
            assert_eq!(Signal::from_name(s.name()), Some(s));
            assert_eq!(Signal::from_name(s.key()), Some(s));
        }
        assert_eq!(Signal::from_name("omega_l"), None);
        // the keys of the existing CSV header and JSON
        assert_eq!(Signal::TRACE.map(Signal::key).join(","), "r,yr,omega0,omegaL,ytilde,e,u,k");
        // units: the speeds, r and e in rad/s, u a torque, k = |u/e| (like k0 and k_P)
        assert_eq!(
            Signal::TRACE.map(Signal::unit),
            ["rad/s", "rad/s", "rad/s", "rad/s", "rad/s", "rad/s", "N m", "N m s/rad"]
        );
        assert!(Signal::TRACE.iter().all(|s| !s.description().contains('[')), "the unit is not in the description");
    }
}
