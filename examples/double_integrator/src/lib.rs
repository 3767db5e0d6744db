//! The double integrator with a bounded disturbance, a user's own system
//! built only on the public APIs of `shared` and `controller`
//! (`docs/your-own-system.md` is the tutorial that builds it):
//!
//! ```text
//! ẋ1 = x2,  ẋ2 = u + d,   |u| ≤ u_max,  |d| ≤ d_max < u_max,
//! X = {|x1| ≤ position_limit, |x2| ≤ velocity_limit},  L(x, u) = x1² + x2²
//! ```
//!
//! n = 2, m = 1, p = 1: other dimensions than the unicycle's (3, 2, 1), so
//! nothing in the chain can lean on the unicycle's.
//!
//! # The design and how it meets the conditions of Section IV
//!
//! With `a = u_max − d_max` (the acceleration the control is sure of) and
//! `A = u_max + d_max` (the most it may get):
//!
//! * **`k_aux`** — the minimum-time law for the worst disturbance: brake on
//!   the switching curve `x1 = −x2|x2|/(2a)`, from which even the weakest
//!   braking `a` stops at the origin. `σ_aux` is `−s` of the state one
//!   interval ahead under `A` in the direction of motion
//!   (`BangBangDesign::sigma_aux` of [`DoubleIntegrator`]), so no held interval carries
//!   the state across the curve (see *Deviation 2*). `Λ = 0` gives `k_aux`,
//!   `σ = σ_aux + Λ[1; x]` (eq. 9–11).
//! * **`W = κ J`**, `κ = 2`, `J` the running cost of the nominal
//!   minimum-time trajectory for authority `a` — the paper's construction for
//!   the unicycle (Section VI-D). `J` is Lipschitz although the minimum time
//!   is not (RSC3), because `L` vanishes where the time is singular.
//! * **`S = {x ∈ X : W(x) ≤ w_S}`**, `w_S = 0.99 · min_{∂X} W` (the minimum
//!   over 4 × 4001 points of `∂X`). A sublevel set of a function that
//!   decreases along `k_aux` (RSC5a) is invariant (RSC5b), and lies inside
//!   `X` (RSC1). It holds 44 % of `X`; states outside it (e.g. fast towards
//!   a wall) are where the MPC must first reach `S`.
//! * **`Θ = {|x1| ≤ 0.1, |x2| ≤ 0.2}`**, **`δ = 0.05 s`**, **`T_p = 3 s`**
//!   (`N_p = 60`).
//!
//! Checked numerically (`tests/robust_stability.rs`): RSC1 and RSC2 on a
//! grid of `X`; RSC3 by `|ΔW|/|Δx|` not growing as `|Δx|` shrinks; RSC4 by
//! the solver's `V(0) < ∞` from every state of the X0 grid; RSC5a/b on 77 000
//! states of `S \ Θ` (a grid of `X`, a fine grid around `Θ`, the switching
//! curve) under five constant levels of `d`: worst RSC5a margin `+1.7e-4`
//! next to `Θ`. As for the unicycle, `d` is held constant per interval in
//! these checks (the solver's and the simulator's disturbances are too).
//! Along closed loops, with a shift-closed one-signal scenario set `V`
//! falls by `∫L` at every interval (`tests/value_decrease.rs`); what `sim`
//! counts as misses of Lemma 4.4's decrease comes from the finite scenario
//! set (docs/your-own-system.md, *Lemma 4.4 along the closed loop*).
//!
//! # Deviations from the paper's assumptions
//!
//! 1. **`Θ` is not robustly invariant under no control** (Section II
//!    assumes it is). Under `u = 0`, `ẋ2 = d`, so no bounded set is; and
//!    even with `d = 0` a state of `Θ` with `x2 ≠ 0` coasts out of it. (The
//!    unicycle is immune: with `u = 0` it does not move whatever `d` is.)
//!    What the library does with `Θ` is unchanged and is what makes this
//!    harmless for the task "reach `Θ`": a run ends at the first sample in
//!    `Θ` (the plant and `sim` stop there) and a prediction stops at the
//!    first sample in `Θ` (docs/solver.md §2), so no part of the proof
//!    evaluates the system inside `Θ`. A loop that keeps running after `Θ`
//!    does leave it, and comes back: `tests/closed_loop.rs` runs 60 s from x0
//!    without stopping at `Θ`; after the first entry the longest excursion is 15 intervals (`N_p` = 60)
//!    and the state stays within `|x1| ≤ 0.136`, `|x2| ≤ 0.319` (twice `Θ`).
//! 2. **`k_aux` decides one interval ahead.** With the continuous law
//!    `σ = −s(x)` held over `δ`, a state on the curve at speed 1.4 m/s
//!    accelerates for a whole interval past it and RSC5a fails by `−0.39`
//!    at `(−1.31, 1.4)` — for every `δ`, because the violation and the
//!    decrease both scale with `δ`. Deciding with the state one interval
//!    ahead under the largest acceleration is the sampled-and-held (CLSS)
//!    form of the same law, the analogue of the unicycle's bound on `δ`
//!    that keeps a rotation step from jumping over the cone
//!    (docs/paper-deviations.md D3).
//! 3. **`Θ` is sized to the sampling.** Near the origin one interval moves
//!    the state as far as it is from `Θ`; with `Θ = 0.05 × 0.1` RSC5a fails
//!    by `−1.1e-4` at `(−0.053, 0.03)`. `Θ = 0.1 × 0.2` passes.
#![warn(missing_docs)]
#![forbid(unsafe_code)]

pub mod design;
pub mod model;
pub mod params;
pub mod system;

pub use model::DoubleIntegrator;
pub use params::DoubleIntegratorParams;
pub use system::DoubleIntegratorSystem;
