//! The model and its choices: where pfclab departs from, completes or reads the paper in a
//! particular way, and why. (This module holds no code; it is the project's own account of
//! the model, referred to from the doc comments of the code that makes each choice.)
//!
//! The paper: *PFC-Based Control of Friction-Induced Instabilities in Drive Systems*,
//! Machines (MDPI) 9(7), 134, 2021, doi:10.3390/machines9070134. Equation, figure and table
//! numbers in pfclab refer to it.
//!
//! Every choice below is either an option with a default (a scenario key) or a value
//! written into a scenario file, never a silent constant.
//!
//! # The d1 form
//!
//! The motor end of the shaft, boundary condition (2), enters the discretized model (7)
//! through a damping coefficient d1 of the first node. The paper writes
//! d1 = b1 (2 ρ β h / (γ G) + 1). Discretizing (2) with a ghost node beyond the motor end
//! and eliminating it gives instead d1 = b1 (2 β / (γ h) + 1): the viscous motor friction β
//! divided by the structural damping of one interval, γ h, which is dimensionless as it must
//! be. The paper's expression is not dimensionless; it equals the derived one with β replaced
//! by an effective β ρ h² / G, which for Table 1 at n = 100 (h = 15 m) is about 0.045 N m s
//! instead of 2000 N m s. The motor is then almost undamped by its own bearing friction.
//!
//! pfclab's default is nevertheless the paper's form (`plant.motor_damping = "paper"`),
//! because the paper's design numbers come from it: the pole and zero frequencies that the
//! paper places in L_d of (23) and that appear in F(s) of (24) (near 0.59, 1.8, 6.7 and
//! 7.1 rad/s) are those of the model with the literal d1, not of the derived one. Reproducing
//! the paper needs the paper's model. `motor_damping = "derived"` (the bundled scenario
//! `derived-damping`) gives the physically consistent model; with it the motor feels its full
//! β, the real pole stays in the left half-plane over the whole k_fr sweep, and the picture
//! of Fig. 2 changes a lot. [`crate::model::shaft`] computes both.
//!
//! # Design slope and tanh steepness
//!
//! The paper uses the symbol k_fr for two different things:
//! - in the linearization (10)-(11) and in d2 = b2 (2 k_fr / (γ h) + 1), k_fr is the slope
//!   dτ_fr/dφ̇_L of the friction curve at the operating point [N m s]; Table 1's −75 is this
//!   design slope, negative because the operating point is meant to lie in the falling
//!   (Stribeck) part of the curve;
//! - in the friction curve (4), k_fr multiplies the speed inside tanh(k_fr φ̇_L), the
//!   smooth replacement of sign(φ̇_L) near zero speed [s/rad]. It must be positive: with a
//!   negative value the Coulomb and static parts would push the load in the direction it
//!   already moves, i.e. friction would feed energy in.
//!
//! pfclab keeps them apart: `design.design_slope` = −75 N m s and
//! `friction.tanh_steepness` = +75 s/rad. The linearization can also take the slope of (4)
//! itself at a chosen speed (`design.linearize = "operating_speed"`), which is a different
//! number (next section).
//!
//! # The friction curve as written
//!
//! pfclab implements (4) literally, with exp(−|φ̇_L / b_sb|), Table 1's values and
//! b_sb = 0.5 rad/s (Table 1 gives it without a unit; it divides a speed). Away from zero
//! speed, where tanh ≈ 1, its slope is τ_vi − (τ_st − τ_co)/b_sb · e^(−φ̇_L/b_sb):
//! - about −75 N m s near 1 rad/s (20 − 700 e⁻² ≈ −74.7), which is presumably where the
//!   design slope of Table 1 comes from;
//! - zero at φ̇_L = b_sb ln((τ_st − τ_co)/(τ_vi b_sb)) ≈ 1.78 rad/s, and positive above:
//!   at the paper's operating speed of 2 rad/s the slope is about +7.2 N m s.
//!
//! So the curve of Table 1 falls only between a few hundredths of a rad/s and about
//! 1.8 rad/s. The text around Fig. 2, a negative slope up to 5 rad/s and instability between
//! 0.1 and 4 rad/s, does not follow from the paper's own Table 1. pfclab does not adjust the
//! parameters to match that text: it reports the slope of (4) at any speed and its
//! negative-slope interval (`pfclab analyze`, the app's friction view) and keeps the design
//! slope a separate input. [`crate::model::friction`] computes both.
//!
//! # The angle mode
//!
//! The states of (8) are the node angles φ_i and speeds φ̇_i. Turning the whole shaft by a
//! constant angle changes nothing, so (10) has a pole at s = 0 (the rigid-body angle), and
//! the measured output y = φ̇₀ cannot see it: C (sI − A)⁻¹ B has a zero at s = 0 that cancels
//! that pole exactly. pfclab leaves this pair out everywhere: its working realization uses
//! the twists θ_i = φ_{i+1} − φ_i and the speeds instead of the angles (2n + 1 states instead
//! of 2n + 2, a tridiagonal state matrix), so the angle mode is not in its poles, zeros,
//! transfer functions or reduced models, and modal truncation can never pick it as a
//! "dominant" mode. Tests check that the paper's dense realization has exactly the same poles
//! and zeros plus this one pair at s = 0. See [`crate::model::shaft`].
//!
//! # The sign of the adaptive gain
//!
//! λ-tracking (26)-(27) needs a plant whose high-frequency gain has a known sign. The
//! augmented plant P̃ = P + F of the paper's design has a negative one (the leading
//! coefficient of F is negative and dominates), so the law is applied with an extra minus,
//! u = −k(t) e(t); the paper mentions this sign in words. pfclab does not hard-code it: the
//! sign is the sign of the high-frequency gain of the designed P̃ (reduced model), computed
//! with the design ([`crate::design::pfc::AsprCheck::feedback_sign`]) and printed by
//! `pfclab analyze`. A different L_d or plant that flips the sign flips the law with it.
//!
//! # What the paper leaves open
//!
//! The simulation section does not give everything a run needs. pfclab's choices are
//! written into the scenario files (comments and values), not into code, so that they can be
//! read with `pfclab scenarios show NAME` and changed in a copy:
//! - **pulse times** (scenario 1, Figs. 11-12): two 5 s pulses of 2 rad/s for the adaptation
//!   phase, then the step at 30 s. The start times of the pulses are not given; pfclab starts
//!   them at 0 s and 10 s (`scenario1-tracking`, and the default `[reference]`).
//! - **impulse torques** (Fig. 13): size and width are not given, and the times "0 s" and
//!   "30 s" refer to a time axis of their own. pfclab applies 1000 N m for 0.5 s (about twice
//!   the static friction torque) in the direction of rotation, to the load at 60 s and to the
//!   motor at 90 s of a run that first adapts and tracks (`scenario1-disturbance`).
//! - **noise sampling** (scenario 2, Fig. 14): only the variance 2.5·10⁻⁵ is given. pfclab
//!   draws a new Gaussian sample every 10 ms and holds it in between, from a seeded ChaCha8
//!   generator so that a run can be repeated (`scenario2-noise`, `[noise]`).
//! - **case numbering** (scenario 3, Figs. 15-16, Table 2): the ±50 % box of τ_st and J₂ is
//!   shown with case numbers in a figure whose numbering cannot be read from the text. pfclab
//!   takes case 1 as nominal and cases 2-9 as the other points of the 3 × 3 grid in the order
//!   written in `scenario3-robustness` (and [`crate::atlas::PAPER_CASES`]); Table 2's values
//!   are printed beside them by number, with the caveat that the paper's numbering may differ.
//!
//! The paper's Table 3 (measures of φ̇_L) has no values in the text; only Table 2 (φ̇₀) can be
//! compared. The paper's reported numbers live in [`crate::paper`] and are printed beside
//! pfclab's where a scenario declares which of the paper's runs it is (`paper_run`).
//!
//! # Numerical character of the loop
//!
//! The closed loop is stiff, and in more than one way:
//! - the discretized shaft's highest mode lies near 2c/h, with the shear wave speed
//!   c = √(G/ρ) ≈ 3.1 km/s: about 420 rad/s at n = 100 (h = 15 m), growing linearly with n,
//!   and with very little structural damping;
//! - once adapted, the gain puts a fast real closed-loop pole near −k·|hf gain of P̃|, of
//!   order 10² s⁻¹ (k ≈ 1.5·10⁴, |hf gain| ≈ 0.0077);
//! - tanh(75 φ̇_L) switches within about 0.01 rad/s of zero speed, which stick-slip passes
//!   through repeatedly;
//! - ξ = 10⁸ in (27) makes k(t) rise by thousands within milliseconds whenever |e| > λ.
//!
//! An explicit integrator would have to step at the pace of the fastest of these. pfclab's
//! default (`sim.method = "modal"`, [`crate::sim::modal`]) integrates the closed loop's modes
//! exactly and collocates only the friction, gain-mismatch and gain terms, so the fast and the
//! lightly damped modes cost nothing; Rodas4 ([`crate::sim::integrate`]), a linearly implicit
//! method whose solves exploit the structure of the Jacobian (tridiagonal shaft plus a
//! low-rank controller coupling, O(n) per solve), runs while the gain adapts fast and serves as
//! the reference method.
