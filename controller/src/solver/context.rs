//! What a solver derives once from the design and the settings: the
//! bang–bang control values, the disturbance values of each level, and the
//! block and segment boundaries of the tail. Immutable during a solve.

use super::model::SolverModel;
use super::settings::SolverSettings;
use shared::model::{Control, Disturbance};

/// Index of a bang–bang control value: bit `j` set means `u_j = u_j^max`
/// (`σ_j ≥ 0`), clear means `u_j^min` (`σ_j < 0`).
pub(crate) type ControlIndex = u8;

/// Immutable data of one solver.
#[derive(Debug, Clone)]
pub(crate) struct Context<D, const N: usize, const M: usize, const P: usize> {
    /// The model and design parameters.
    pub design: D,
    /// `N_c`.
    pub nc: usize,
    /// `N_p`.
    pub np: usize,
    /// `δ`, seconds.
    pub delta: f64,
    /// `u^min`.
    pub u_min: Control<M>,
    /// `u^max`.
    pub u_max: Control<M>,
    /// The `2^M` bang–bang values, indexed by [`ControlIndex`].
    pub controls: Vec<Control<M>>,
    /// Disturbance values of the control-horizon branches.
    pub branch_d: Vec<Disturbance<P>>,
    /// Disturbance values a tail block can take.
    pub tail_d: Vec<Disturbance<P>>,
    /// Tail intervals, `N_p − N_c`.
    pub tail_len: usize,
    /// Block boundaries in tail intervals, `blocks + 1` entries.
    pub block_bounds: Vec<usize>,
    /// Local-search segment boundaries (empty: no local search).
    pub segment_bounds: Vec<usize>,
    /// Realisability margin `μ`.
    pub margin: f64,
    /// Bound on `|Λ|` entries in the LP.
    pub lambda_bound: f64,
    /// Never reorder the first controls by a guess (the test switch
    /// [`SolverSettings::natural_order`]).
    pub natural_order: bool,
}

/// `n` equal parts of `0..len` as `n + 1` boundaries.
fn split(len: usize, parts: usize) -> Vec<usize> {
    (0..=parts)
        .map(|i| (i * len + parts / 2) / parts.max(1))
        .map(|b| b.min(len))
        .collect()
}

/// The product of per-component levels as disturbance vectors.
fn disturbances<const P: usize>(
    levels: &[f64],
    d_min: &Disturbance<P>,
    d_max: &Disturbance<P>,
) -> Vec<Disturbance<P>> {
    let count = levels.len().pow(P as u32);
    (0..count)
        .map(|mut code| {
            Disturbance::<P>::from_fn(|i, _| {
                let level = levels[code % levels.len()];
                code /= levels.len();
                if level >= 0.0 {
                    level * d_max[i]
                } else {
                    -level * d_min[i]
                }
            })
        })
        .collect()
}

impl<D, const N: usize, const M: usize, const P: usize> Context<D, N, M, P>
where
    D: SolverModel<N, M, P>,
{
    /// Derives everything from validated settings.
    pub fn new(design: D, settings: &SolverSettings) -> Self {
        let np = design.prediction_steps();
        let nc = settings.control_steps;
        let (u_min, u_max) = (design.control_min(), design.control_max());
        let controls = (0..1usize << M)
            .map(|bits| {
                Control::<M>::from_fn(|j, _| {
                    if bits >> j & 1 == 1 {
                        u_max[j]
                    } else {
                        u_min[j]
                    }
                })
            })
            .collect();
        let (d_min, d_max) = (design.disturbance_min(), design.disturbance_max());
        let tail_len = np - nc;
        let blocks = settings.tail_blocks.min(tail_len.max(1));
        let segments = settings.local_search_segments.min(tail_len);
        Self {
            delta: design.sampling_interval(),
            branch_d: disturbances(&settings.branch_levels, &d_min, &d_max),
            tail_d: disturbances(&settings.tail_levels, &d_min, &d_max),
            block_bounds: split(tail_len, blocks),
            segment_bounds: if segments == 0 {
                Vec::new()
            } else {
                split(tail_len, segments)
            },
            controls,
            u_min,
            u_max,
            design,
            nc,
            np,
            tail_len,
            margin: settings.sign_margin,
            lambda_bound: settings.lambda_bound,
            natural_order: settings.natural_order,
        }
    }

    /// The index of a bang–bang control value (inverse of `controls`).
    pub fn index_of(&self, u: &Control<M>) -> Option<ControlIndex> {
        self.controls
            .iter()
            .position(|c| c == u)
            .map(|i| i as ControlIndex)
    }
}

impl<D, const N: usize, const M: usize, const P: usize> Context<D, N, M, P> {
    /// Number of tail blocks.
    pub fn blocks(&self) -> usize {
        self.block_bounds.len() - 1
    }

    /// The largest number of branch nodes at one stage, `|levels|^{N_c−1}`.
    pub fn max_stage_nodes(&self) -> usize {
        self.branch_d.len().pow(self.nc.saturating_sub(1) as u32)
    }
}
