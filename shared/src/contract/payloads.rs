//! The payloads of the state, command, diagnostics and ground-truth services.
//!
//! All are `#[repr(C)]`, 8-byte aligned, with every padding byte spelled out
//! as a `_reserved` field (written as zero) so the layout is the same in any
//! language. The frame of every state vector is the model's own: for the
//! unicycle of Section VI, `[x, y, θ]` in the world frame, metres, metres,
//! radians (θ wrapped to `[−π, π)`), origin at the centre of `Θ`.

use iceoryx2::prelude::ZeroCopySend;
use thiserror::Error;

/// Capacity of a state vector, `f64`s (the unicycle uses 3).
pub const STATE_CAPACITY: usize = 8;
/// Capacity of a control vector, `f64`s (the unicycle uses 2).
pub const CONTROL_CAPACITY: usize = 4;
/// Capacity of a disturbance vector, `f64`s (the unicycle uses 1).
pub const DISTURBANCE_CAPACITY: usize = 4;
/// Capacity of the Λ array of [`Diagnostics`], `f64`s (unicycle: 8 per
/// interval, so `N_c ≤ 8`).
pub const LAMBDA_CAPACITY: usize = 64;
/// Number of predicted states [`Diagnostics`] can carry.
pub const PREDICTION_CAPACITY: usize = 16;
/// Bytes of the solve-status text of [`Diagnostics`].
pub const SOLVE_STATUS_CAPACITY: usize = 32;

/// A vector does not fit its fixed-capacity field.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Error)]
#[error("{field}: {len} values do not fit the capacity {capacity}")]
pub struct DimensionError {
    /// Which field.
    pub field: &'static str,
    /// The length given.
    pub len: usize,
    /// The capacity.
    pub capacity: usize,
}

fn fill<const C: usize>(field: &'static str, values: &[f64]) -> Result<[f64; C], DimensionError> {
    if values.len() > C {
        return Err(DimensionError {
            field,
            len: values.len(),
            capacity: C,
        });
    }
    let mut out = [0.0; C];
    out[..values.len()].copy_from_slice(values);
    Ok(out)
}

/// The valid prefix of a fixed array, clamped to its capacity so that a bad
/// `*_dim` from a peer can never index out of bounds.
fn prefix<const C: usize>(values: &[f64; C], dim: u32) -> &[f64] {
    &values[..(dim as usize).min(C)]
}

/// Bits of [`StateSample::flags`].
pub mod state_flags {
    /// `x(t_k) ∈ Θ`: the run has reached the target.
    pub const IN_TARGET: u32 = 1 << 0;
    /// The state left `X` during the previous interval.
    pub const LEFT_X: u32 = 1 << 1;
    /// The last sample of the run: the plant will not advance any more.
    pub const FINAL: u32 = 1 << 2;
    /// The control held over the previous interval was `u = 0` because no
    /// fresh command arrived in time (watchdog).
    pub const WATCHDOG: u32 = 1 << 3;
    /// The control held over the previous interval was `u = 0` because the
    /// plant rejected a command or the controller sent a stop command.
    pub const STOPPED: u32 = 1 << 4;
    /// The plant runs in lockstep mode (it waits for each answer).
    pub const LOCKSTEP: u32 = 1 << 5;
    /// `t_k ≥ t_max`: the run's time limit is reached.
    pub const TIME_LIMIT: u32 = 1 << 6;
}

/// `x(t_k)`, published by the plant at each sampling instant `t_k = k δ`.
/// Type name `mmpc.StateSample.v1`, 96 bytes, alignment 8.
#[derive(Debug, Clone, Copy, PartialEq, ZeroCopySend)]
#[repr(C)]
#[type_name("mmpc.StateSample.v1")]
pub struct StateSample {
    /// `k`, the sample number: 0 at the first sample, +1 per interval,
    /// never repeated within a run.
    pub sequence: u64,
    /// `t_k`, seconds since the plant's first sample (plant clock).
    pub time_s: f64,
    /// `x(t_k)`, first `state_dim` entries valid, the rest zero. Unicycle:
    /// `[x m, y m, θ rad]` in the world frame.
    pub state: [f64; STATE_CAPACITY],
    /// Number of valid entries of `state`.
    pub state_dim: u32,
    /// Plant status, bits of [`state_flags`].
    pub flags: u32,
    /// Deadline overruns counted by the plant so far (realtime mode).
    pub overruns: u64,
}

impl StateSample {
    /// A sample with `state` copied into the fixed array.
    pub fn new(
        sequence: u64,
        time_s: f64,
        state: &[f64],
        flags: u32,
    ) -> Result<Self, DimensionError> {
        Ok(Self {
            sequence,
            time_s,
            state: fill("state", state)?,
            state_dim: state.len() as u32,
            flags,
            overruns: 0,
        })
    }

    /// The valid part of `state` (clamped to the capacity).
    pub fn state(&self) -> &[f64] {
        prefix(&self.state, self.state_dim)
    }

    /// `flags` has every bit of `bits` set.
    pub fn has(&self, bits: u32) -> bool {
        self.flags & bits == bits
    }
}

/// Values of [`Command::status`].
pub mod command_status {
    /// Apply `control` over the interval that starts at the answered sample.
    pub const APPLY: u32 = 0;
    /// Stop: hold `u = 0`. Sent when the controller rejects a sample (the
    /// reason is in [`super::Command::reason`]) or shuts down.
    pub const STOP: u32 = 1;
}

/// The control to hold over `[t_k, t_k + δ)`, published by the controller in
/// answer to sample `k`. Type name `mmpc.Command.v1`, 72 bytes, alignment 8.
#[derive(Debug, Clone, Copy, PartialEq, ZeroCopySend)]
#[repr(C)]
#[type_name("mmpc.Command.v1")]
pub struct Command {
    /// `k` of the [`StateSample`] this command answers.
    pub answers_sequence: u64,
    /// `u`, first `control_dim` entries valid. Unicycle: `[u1, u2]`,
    /// dimensionless wheel commands in `[−1, 1]` (body frame).
    pub control: [f64; CONTROL_CAPACITY],
    /// Number of valid entries of `control`.
    pub control_dim: u32,
    /// [`command_status`] value.
    pub status: u32,
    /// Controller time from receiving the sample to publishing this
    /// command, microseconds (the plant subtracts it to get IPC latency).
    pub compute_time_us: f64,
    /// Commands published by this controller so far, starting at 0.
    pub command_sequence: u64,
    /// For a stop command, the [`super::EventCode`] of the reason (0: none).
    pub reason: u32,
    /// Zero.
    pub _reserved: u32,
}

impl Command {
    /// An `APPLY` command.
    pub fn apply(answers_sequence: u64, control: &[f64]) -> Result<Self, DimensionError> {
        Ok(Self {
            answers_sequence,
            control: fill("control", control)?,
            control_dim: control.len() as u32,
            status: command_status::APPLY,
            compute_time_us: 0.0,
            command_sequence: 0,
            reason: 0,
            _reserved: 0,
        })
    }

    /// A `STOP` command (`u = 0`) of dimension `control_dim`.
    pub fn stop(answers_sequence: u64, control_dim: usize, reason: u32) -> Self {
        Self {
            answers_sequence,
            control: [0.0; CONTROL_CAPACITY],
            control_dim: control_dim.min(CONTROL_CAPACITY) as u32,
            status: command_status::STOP,
            compute_time_us: 0.0,
            command_sequence: 0,
            reason,
            _reserved: 0,
        }
    }

    /// The valid part of `control` (clamped to the capacity).
    pub fn control(&self) -> &[f64] {
        prefix(&self.control, self.control_dim)
    }
}

/// What the controller computed for sample `k`, published after the command.
/// Type name `mmpc.Diagnostics.v1`, 1632 bytes, alignment 8.
#[derive(Debug, Clone, Copy, PartialEq, ZeroCopySend)]
#[repr(C)]
#[type_name("mmpc.Diagnostics.v1")]
pub struct Diagnostics {
    /// `k` of the answered sample.
    pub answers_sequence: u64,
    /// `t_k` of the answered sample, seconds (plant clock).
    pub time_s: f64,
    /// `V(x_{t_k})`, the min–max value of the applied strategy (NaN for
    /// `k_aux`, `+∞` if no feasible strategy).
    pub value: f64,
    /// `V` with `Λ = 0` (`k_aux` throughout); NaN for `k_aux`.
    pub value_kaux: f64,
    /// Wall time of the solve, microseconds (0 for `k_aux`).
    pub solve_time_us: f64,
    /// 0 `k_aux`, 1 MPC.
    pub policy: u32,
    /// `N_c` the Λ array holds (0 if none).
    pub lambda_intervals: u32,
    /// `f64`s per control component per interval in `lambda`
    /// (`1 + state_dim`: offset `λ_{j,0}` then gains `λ_{j,1..N}`).
    pub lambda_row_len: u32,
    /// Control dimension `M` (rows per interval in `lambda`).
    pub control_dim: u32,
    /// State dimension `N` of `prediction`.
    pub state_dim: u32,
    /// Number of valid states in `prediction`.
    pub prediction_len: u32,
    /// Λ of each interval of the horizon, interval-major then row-major:
    /// `lambda[(i·M + j)·lambda_row_len + c]`.
    pub lambda: [f64; LAMBDA_CAPACITY],
    /// Worst-case predicted states `x(t_k + i δ)`, `i = 0..prediction_len`,
    /// state `i` at `prediction[i·STATE_CAPACITY ..][..state_dim]`; same
    /// units and frame as [`StateSample::state`].
    pub prediction: [f64; PREDICTION_CAPACITY * STATE_CAPACITY],
    /// Solve status as UTF-8, zero-padded: a [`super::SolveStatusWord`]
    /// name (`kaux`, `optimal`, `bounded`, `infeasible`, `deadline_reached`).
    pub solve_status: [u8; SOLVE_STATUS_CAPACITY],
}

impl Diagnostics {
    /// Diagnostics with no Λ, no prediction and NaN values.
    pub fn empty(answers_sequence: u64, time_s: f64) -> Self {
        Self {
            answers_sequence,
            time_s,
            value: f64::NAN,
            value_kaux: f64::NAN,
            solve_time_us: 0.0,
            policy: 0,
            lambda_intervals: 0,
            lambda_row_len: 0,
            control_dim: 0,
            state_dim: 0,
            prediction_len: 0,
            lambda: [0.0; LAMBDA_CAPACITY],
            prediction: [0.0; PREDICTION_CAPACITY * STATE_CAPACITY],
            solve_status: [0; SOLVE_STATUS_CAPACITY],
        }
    }

    /// Writes the name of `status` into `solve_status`.
    pub fn set_solve_status(&mut self, status: super::SolveStatusWord) {
        self.solve_status = [0; SOLVE_STATUS_CAPACITY];
        let bytes = truncate_utf8(status.name(), SOLVE_STATUS_CAPACITY);
        self.solve_status[..bytes.len()].copy_from_slice(bytes);
    }

    /// The solve status text as received (invalid UTF-8 from a peer reads
    /// as "").
    pub fn solve_status(&self) -> &str {
        text_of(&self.solve_status)
    }

    /// The solve status, if the text is one of [`super::SolveStatusWord`]'s.
    pub fn solve_status_word(&self) -> Option<super::SolveStatusWord> {
        super::SolveStatusWord::from_name(self.solve_status())
    }

    /// Predicted state `i`, if `i < prediction_len`.
    pub fn predicted_state(&self, i: usize) -> Option<&[f64]> {
        if i >= (self.prediction_len as usize).min(PREDICTION_CAPACITY) {
            return None;
        }
        let dim = (self.state_dim as usize).min(STATE_CAPACITY);
        Some(&self.prediction[i * STATE_CAPACITY..i * STATE_CAPACITY + dim])
    }
}

/// The longest prefix of `text` of at most `max` bytes ending at a char
/// boundary.
pub(crate) fn truncate_utf8(text: &str, max: usize) -> &[u8] {
    let mut end = text.len().min(max);
    while !text.is_char_boundary(end) {
        end -= 1;
    }
    &text.as_bytes()[..end]
}

/// The text before the first zero byte, or "" if it is not UTF-8.
pub(crate) fn text_of(bytes: &[u8]) -> &str {
    let end = bytes.iter().position(|&b| b == 0).unwrap_or(bytes.len());
    std::str::from_utf8(&bytes[..end]).unwrap_or("")
}

/// What the simulated plant actually applied over `[t_k, t_k + δ)`.
/// Published by the simulator only. Type name `mmpc.GroundTruth.v1`,
/// 96 bytes, alignment 8.
#[derive(Debug, Clone, Copy, PartialEq, ZeroCopySend)]
#[repr(C)]
#[type_name("mmpc.GroundTruth.v1")]
pub struct GroundTruth {
    /// `k`: the interval starts at sample `k`.
    pub sequence: u64,
    /// `t_k`, seconds (plant clock).
    pub time_s: f64,
    /// `d` held over the interval, first `disturbance_dim` valid. Unicycle:
    /// one dimensionless wheel disturbance in `[−d_max, d_max]`.
    pub disturbance: [f64; DISTURBANCE_CAPACITY],
    /// Number of valid entries of `disturbance`.
    pub disturbance_dim: u32,
    /// Number of valid entries of `control_applied`.
    pub control_dim: u32,
    /// `u` actually held (after watchdog and command checks).
    pub control_applied: [f64; CONTROL_CAPACITY],
    /// `∫ L` over the interval.
    pub running_cost: f64,
}

impl GroundTruth {
    /// A record of one interval.
    pub fn new(
        sequence: u64,
        time_s: f64,
        disturbance: &[f64],
        control_applied: &[f64],
        running_cost: f64,
    ) -> Result<Self, DimensionError> {
        Ok(Self {
            sequence,
            time_s,
            disturbance: fill("disturbance", disturbance)?,
            disturbance_dim: disturbance.len() as u32,
            control_dim: control_applied.len() as u32,
            control_applied: fill("control_applied", control_applied)?,
            running_cost,
        })
    }

    /// The valid part of `disturbance`.
    pub fn disturbance(&self) -> &[f64] {
        prefix(&self.disturbance, self.disturbance_dim)
    }

    /// The valid part of `control_applied`.
    pub fn control_applied(&self) -> &[f64] {
        prefix(&self.control_applied, self.control_dim)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn accessors_clamp_a_bad_dimension_from_a_peer() {
        let mut sample = StateSample::new(0, 0.0, &[1.0, 2.0, 3.0], 0).unwrap();
        sample.state_dim = 1000;
        assert_eq!(sample.state().len(), STATE_CAPACITY);
        let mut command = Command::apply(0, &[1.0, -1.0]).unwrap();
        command.control_dim = u32::MAX;
        assert_eq!(command.control().len(), CONTROL_CAPACITY);
    }

    #[test]
    fn oversized_vectors_are_rejected_with_the_field_name() {
        let error = StateSample::new(0, 0.0, &[0.0; 9], 0).unwrap_err();
        assert_eq!(error.field, "state");
        assert_eq!(error.capacity, STATE_CAPACITY);
    }
}
