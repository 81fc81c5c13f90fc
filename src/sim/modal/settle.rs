//! The decision to make a new decomposition once the gain has settled: a basis made while
//! the gain still adapts leaves the mismatch μ to carry the loop's ripple, and a basis at the
//! settled gain makes μ ≡ 0, at the price of a decomposition.

/// A decomposition made while the gain still adapts serves at a κ_ref that the gain leaves
/// behind (scenario 1: k = 8 010 at the handover, t = 0.30 s, then 15 255 from t = 3.94 s on,
/// κ 0.905 away). The mismatch μ = (κ(k) − κ_ref)·w then carries the loop's ripple, and its
/// collocation sets the step: its error term is 10 to 100 times the friction's (n = 100,
/// rtol 1e-6, 0.01–0.02 s steps to the end). Once k has held for [`SETTLE_HOLD`] and κ is more
/// than this far from κ_ref, a new decomposition at the settled k makes μ ≡ 0, if it pays
/// (see [`settle_cost`]). Smaller moves of the gain save fewer steps: a smaller threshold
/// makes more decompositions for less saving each, a larger one leaves the run longer on a
/// drifted basis. The work over the 400 s of `scenarios/scenario1-long.toml` at n = 50, 100
/// and 200 is measured by `pfclab bench --sim scenarios/scenario1-long.toml --n 50,100,200`
/// (the steps; the decompositions are debug events of [`super`]).
pub const SETTLE_DRIFT: f64 = 0.5;
/// How long k must have held \[s\] before a decomposition is made for it.
pub const SETTLE_HOLD: f64 = 1.0;

/// What a decomposition costs, counted in modal steps, for the decision to make one once the
/// gain has settled: it is made when half the steps expected to the end at the current rate
/// (a settled basis about halves the rate on scenario 1) exceed this. A step is O(dim), a
/// decomposition O(dim) + O(dim²) (the QL and the eigenvectors), so the cost is a + b·dim
/// steps per state, fitted to the time of a decomposition and of a step at n = 100 and 400 on
/// one core (`pfclab bench --sim scenarios/scenario1-long.toml --n 100,200,400` with one
/// rayon thread, the decompositions' times from their debug events); it predicts n = 200,
/// which is not fitted. A count, not a timing: the same run makes the same decompositions on
/// any machine. The fit counts the QL's eigenvalues, which cost more than those of
/// [`crate::linear::periodic`]: a cost fitted to the cheaper ones would give n = 200 a settled
/// basis too, and no shorter run, as the longer steps carry more output samples each.
pub fn settle_cost(dim: usize) -> f64 {
    let d = dim as f64;
    d * (3.5 + 0.0097 * d)
}

/// Whether a decomposition at the settled gain pays ([`SETTLE_DRIFT`], [`settle_cost`]): κ is
/// `drift` from κ_ref, k has held for `held` seconds over `steps` modal steps, the last
/// decomposition is `age` seconds old and `rest` seconds of the run are left.
fn settled_pays(drift: f64, held: f64, age: f64, steps: usize, rest: f64, dim: usize) -> bool {
    if !(drift > SETTLE_DRIFT && held >= SETTLE_HOLD && age >= SETTLE_HOLD && rest > 0.0) {
        return false;
    }
    let rate = steps as f64 / held;
    0.5 * rate * rest > settle_cost(dim)
}

/// The gain as the modal steps leave it: when it last moved, the modal steps taken since, and
/// whether a decomposition for it is due or has been refused.
#[derive(Debug, Clone)]
pub(super) struct SettleWatch {
    /// the gain after the last modal step
    gain_seen: f64,
    /// when it last moved \[s\]
    pub(super) moved_at: f64,
    /// modal steps since then
    steps_since_move: usize,
    /// a decomposition for the settled gain is due (taken by the next decomposition)
    pub(super) due: bool,
    /// a decomposition for this gain has been refused: no other is attempted until k moves
    pub(super) refused: bool,
}

impl SettleWatch {
    pub(super) fn new() -> Self {
        SettleWatch { gain_seen: f64::NAN, moved_at: 0.0, steps_since_move: 0, due: false, refused: false }
    }

    /// After a modal step to t with the gain `gain`, κ `drift` from the basis's, the basis
    /// `age` seconds old, `rest` seconds of the run left and `dim` states: whether a
    /// decomposition at this gain pays at t.
    pub(super) fn after_step(&mut self, gain: f64, t: f64, drift: f64, age: f64, rest: f64, dim: usize) -> bool {
        self.steps_since_move += 1;
        if gain != self.gain_seen {
            (self.gain_seen, self.moved_at, self.steps_since_move, self.refused) = (gain, t, 0, false);
        }
        !self.refused && settled_pays(drift, t - self.moved_at, age, self.steps_since_move, rest, dim)
    }
}
