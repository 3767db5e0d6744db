//! The generic model interface (Section II) and the bang–bang feedback
//! parameterisation (Section V, eq. 8–11).
//!
//! Two traits split what the paper calls the *system* from the *design
//! parameters*:
//!
//! * [`Model`] is the system (1): state dimension `N`, control dimension `M`,
//!   disturbance dimension `P`, the box sets `U` and `D`, the state constraint
//!   `X`, the running cost `L`, and a one-interval step `Φ(x_t, u, d)` that
//!   returns the state at `t + δ`, `∫ L` over the interval and whether `X`
//!   held along the *whole* interval (not just at its end). The default step
//!   is RK4 ([`crate::integrate`]); a model with a closed form overrides it.
//! * [`BangBangDesign`] adds what Section III calls the design parameters and
//!   the solver needs: the target set `Θ`, the terminal set `S`, the terminal
//!   cost `W`, the auxiliary switching function `σ_aux`, `δ` and `N_p`.
//!
//! The parameterised feedback `k^Λ` is a free function over any design:
//! `Λ = 0` gives `k_aux` by construction, as Section III requires.
//!
//! Dimensions are const generics so that states, controls and `Λ` live on the
//! stack and the solver's hot loop allocates nothing.

use nalgebra::{SMatrix, SVector};
use serde::{Deserialize, Serialize};

/// A state `x ∈ ℝ^N`.
pub type State<const N: usize> = SVector<f64, N>;
/// A control value `u ∈ ℝ^M`.
pub type Control<const M: usize> = SVector<f64, M>;
/// A disturbance value `d ∈ ℝ^P`.
pub type Disturbance<const P: usize> = SVector<f64, P>;

/// Largest control horizon `N_c` (intervals) the min–max solver accepts:
/// its scenario tree has `levels^{N_c}` leaves, so anything larger cannot
/// run every `δ`. The solver's settings check it
/// (`controller::solver::MAX_CONTROL_STEPS` is this constant), and the
/// scenario's limit is derived from it ([`crate::scenario::NC_MAX`]), so a
/// run is refused up front instead of by the controller after start.
pub const MAX_CONTROL_STEPS: usize = 6;

/// What one interval of the dynamics produced.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StepOutcome<const N: usize> {
    /// The state at the end of the interval (normalised, e.g. angles wrapped).
    pub state: State<N>,
    /// `∫ L(x(s), u) ds` over the interval.
    pub running_cost: f64,
    /// `true` when `x(s) ∈ X` for every `s` in the interval. Closed-form steps
    /// decide this exactly; the RK4 step checks the sub-step nodes.
    pub stayed_in_state_constraint: bool,
}

/// The system (1) of the paper: `ẋ = f(x, u, d)`, `u ∈ U`, `d ∈ D`, `x ∈ X`,
/// with running cost `L`.
pub trait Model<const N: usize, const M: usize, const P: usize> {
    /// Lower corner of the control box `U`. The default: `−control_max`
    /// (a box symmetric about 0).
    fn control_min(&self) -> Control<M> {
        -self.control_max()
    }
    /// Upper corner of the control box `U`.
    fn control_max(&self) -> Control<M>;
    /// Lower corner of the disturbance box `D`. The default:
    /// `−disturbance_max` (a box symmetric about 0).
    fn disturbance_min(&self) -> Disturbance<P> {
        -self.disturbance_max()
    }
    /// Upper corner of the disturbance box `D`.
    fn disturbance_max(&self) -> Disturbance<P>;
    /// The vector field `f(x, u, d)`.
    fn dynamics(&self, x: &State<N>, u: &Control<M>, d: &Disturbance<P>) -> State<N>;
    /// The running cost `L(x, u)`.
    fn running_cost(&self, x: &State<N>, u: &Control<M>) -> f64;
    /// `x ∈ X`.
    fn satisfies_state_constraint(&self, x: &State<N>) -> bool;
    /// Maps a state to its canonical representation (e.g. wraps angles).
    /// The default is the identity.
    fn normalize_state(&self, x: &State<N>) -> State<N> {
        *x
    }
    /// `x` is canonical already, so [`Model::normalize_state`] need not be
    /// applied (a plant keeps a measured state's bits as they are when it
    /// is). The default: always (the identity normalisation).
    fn is_normalized(&self, _x: &State<N>) -> bool {
        true
    }
    /// One interval `[t, t + dt]` with `u` and `d` held constant.
    ///
    /// The default integrates with RK4 ([`crate::integrate::rk4_step`]) using
    /// [`crate::integrate::DEFAULT_RK4_SUBSTEPS`] sub-steps; override it with a
    /// closed form where one exists.
    fn step(&self, x: &State<N>, u: &Control<M>, d: &Disturbance<P>, dt: f64) -> StepOutcome<N>
    where
        Self: Sized,
    {
        crate::integrate::rk4_step(self, x, u, d, dt, crate::integrate::DEFAULT_RK4_SUBSTEPS)
    }
}

/// The design parameters of Section III for a bang–bang MPC: `Θ`, `S`, `W`,
/// `σ_aux`, `δ`, `N_p`.
pub trait BangBangDesign<const N: usize, const M: usize, const P: usize>: Model<N, M, P> {
    /// `x ∈ Θ`, the target set, where the bang–bang law applies `u = 0`.
    fn in_target(&self, x: &State<N>) -> bool;
    /// `x ∈ S`, the terminal set of problem P (eq. 4).
    fn in_terminal_set(&self, x: &State<N>) -> bool;
    /// The terminal cost `W(x)`.
    fn terminal_cost(&self, x: &State<N>) -> f64;
    /// The fixed part `σ_aux(x)` of the switching function (eq. 9).
    fn sigma_aux(&self, x: &State<N>) -> Control<M>;
    /// The inter-sampling time `δ`, seconds.
    fn sampling_interval(&self) -> f64;
    /// `N_p`, the prediction horizon in intervals (`T_p = N_p δ`).
    fn prediction_steps(&self) -> usize;
}

/// The parameter matrix `Λ ∈ ℝ^{M×(N+1)}` of eq. (11), stored as its first
/// column (`offset`, the `λ_{j,0}`) and the remaining `M × N` block (`gain`),
/// so that `σ^Λ(x) = Λ [1; x] = offset + gain · x`.
///
/// (Stable Rust cannot name `N + 1` as a const generic, hence the split.)
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Lambda<const M: usize, const N: usize> {
    /// `λ_{j,0}` for each control component `j`.
    pub offset: SVector<f64, M>,
    /// `λ_{j,i}`, `i = 1..N`, for each control component `j`.
    pub gain: SMatrix<f64, M, N>,
}

impl<const M: usize, const N: usize> Lambda<M, N> {
    /// `Λ = 0`: the parameterised law is `k_aux`.
    pub fn zero() -> Self {
        Self {
            offset: SVector::zeros(),
            gain: SMatrix::zeros(),
        }
    }

    /// `σ^Λ(x) = Λ [1; x]` (eq. 11).
    #[inline]
    pub fn affine_part(&self, x: &SVector<f64, N>) -> SVector<f64, M> {
        self.offset + self.gain * x
    }
}

impl<const M: usize, const N: usize> Default for Lambda<M, N> {
    fn default() -> Self {
        Self::zero()
    }
}

/// The bang–bang value of eq. (8) for a given switching vector `σ`:
/// component `j` is `u_j^max` if `σ_j ≥ 0` and `u_j^min` if `σ_j < 0`.
/// (The `x ∈ Θ ⇒ 0` case is handled by [`k_lambda`].)
#[inline]
pub fn bang_bang<const M: usize>(
    sigma: &SVector<f64, M>,
    control_min: &Control<M>,
    control_max: &Control<M>,
) -> Control<M> {
    Control::<M>::from_fn(|j, _| {
        if sigma[j] >= 0.0 {
            control_max[j]
        } else {
            control_min[j]
        }
    })
}

/// The switching function `σ(x) = σ_aux(x) + Λ [1; x]` (eq. 9–11).
#[inline]
pub fn switching_function<D, const N: usize, const M: usize, const P: usize>(
    design: &D,
    lambda: &Lambda<M, N>,
    x: &State<N>,
) -> SVector<f64, M>
where
    D: BangBangDesign<N, M, P>,
{
    design.sigma_aux(x) + lambda.affine_part(x)
}

/// The parameterised bang–bang feedback `k^Λ(x)` of Section V:
/// `0` inside `Θ`, otherwise `u^max`/`u^min` by the sign of
/// `[σ_aux(x) + Λ [1; x]]_j`.
#[inline]
pub fn k_lambda<D, const N: usize, const M: usize, const P: usize>(
    design: &D,
    lambda: &Lambda<M, N>,
    x: &State<N>,
) -> Control<M>
where
    D: BangBangDesign<N, M, P>,
{
    if design.in_target(x) {
        return Control::<M>::zeros();
    }
    let sigma = switching_function(design, lambda, x);
    bang_bang(&sigma, &design.control_min(), &design.control_max())
}

/// The auxiliary feedback `k_aux = k^{Λ=0}`.
#[inline]
pub fn k_aux<D, const N: usize, const M: usize, const P: usize>(
    design: &D,
    x: &State<N>,
) -> Control<M>
where
    D: BangBangDesign<N, M, P>,
{
    k_lambda(design, &Lambda::zero(), x)
}
