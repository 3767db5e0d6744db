//! Realisability of a sign assignment: a tiny LP in one row of `Λ`.
//!
//! Component `j` of `k^Λ` is `u_j^max` at `x_k` iff
//! `σ_j(x_k) = σ_aux,j(x_k) + λ · [1; x_k] ≥ 0`. Given branch states `x_k`
//! and wanted signs `s_k ∈ {+1, −1}`, a row `λ ∈ ℝ^{N+1}` realising them
//! exists iff the LP
//!
//! ```text
//! max t   s.t.  s_k (c_k + z_k·λ) ≥ t  (all k),  |λ_i| ≤ B,  t ≤ 1
//! ```
//!
//! (with `c_k = σ_aux,j(x_k)`, `z_k = [1; x_k]`) has optimum `t* ≥ μ`, the
//! margin. Requiring `σ_j ≥ μ` also on the `≥ 0` side keeps the answer
//! robust to rounding; the caller verifies the row with `k^Λ` anyway. The
//! max-margin row is returned, so small perturbations of the branch states
//! do not flip a sign.
//!
//! Solved with a dense tableau simplex (Bland's rule, so it cannot cycle)
//! after shifting `λ = μ − B` and `t = τ − T0` so that the origin is a
//! feasible basis: no phase one is needed. With at most a few dozen points
//! the tableau has a few hundred entries; it lives in [`LpWorkspace`],
//! allocated once.

use shared::model::State;

/// Buffers of the LP, sized for `max_points` points.
#[derive(Debug, Clone)]
pub struct LpWorkspace {
    tableau: Vec<f64>,
    basis: Vec<usize>,
    max_points: usize,
}

/// Most simplex pivots before giving up (reported as "not realisable").
const MAX_PIVOTS: usize = 500;
/// Pivot tolerance.
const PIVOT_EPS: f64 = 1e-12;

impl LpWorkspace {
    /// Allocates `(K + N + 2) × (2K + 2N + 5)` floats for `K = max_points`.
    pub fn new(max_points: usize, n: usize) -> Self {
        let rows = max_points + n + 2;
        let cols = (n + 2) + rows + 1;
        Self {
            tableau: vec![0.0; (rows + 1) * cols],
            basis: vec![0; rows],
            max_points,
        }
    }

    /// Capacity of the tableau (for the allocation test).
    pub fn capacity(&self) -> usize {
        self.tableau.capacity() + self.basis.capacity()
    }

    /// Finds a row `(λ_0, λ_1..λ_N)` with `s_k (c_k + λ_0 + λ·x_k) ≥ margin`
    /// for every `k`, `|λ_i| ≤ bound`, or `None` if there is none (or the
    /// problem has more points than the workspace holds).
    pub fn separating_row<const N: usize>(
        &mut self,
        points: &[State<N>],
        aux: &[f64],
        signs: &[f64],
        margin: f64,
        bound: f64,
    ) -> Option<(f64, State<N>)> {
        let k = points.len();
        if k > self.max_points || aux.len() != k || signs.len() != k {
            return None;
        }
        let nv = N + 2; // μ_0..μ_N, τ
        let tau = N + 1;
        let rows = k + N + 2;
        let cols = nv + rows + 1;
        let rhs = cols - 1;
        let t = &mut self.tableau[..(rows + 1) * cols];
        t.fill(0.0);
        let mut t0: f64 = 1.0;
        for i in 0..k {
            let l1 = 1.0 + points[i].iter().map(|v| v.abs()).sum::<f64>();
            t0 = t0.max(aux[i].abs() + bound * l1 + 1.0);
        }
        // Point rows: τ − s (z·μ) ≤ s c − s B Σz + T0.
        for i in 0..k {
            let s = signs[i];
            let row = &mut t[i * cols..(i + 1) * cols];
            let sum_z = 1.0 + points[i].iter().sum::<f64>();
            row[0] = -s;
            for n in 0..N {
                row[n + 1] = -s * points[i][n];
            }
            row[tau] = 1.0;
            row[nv + i] = 1.0;
            row[rhs] = s * aux[i] - s * bound * sum_z + t0;
        }
        // μ_i ≤ 2B.
        for n in 0..=N {
            let r = k + n;
            let row = &mut t[r * cols..(r + 1) * cols];
            row[n] = 1.0;
            row[nv + r] = 1.0;
            row[rhs] = 2.0 * bound;
        }
        // τ ≤ T0 + 1.
        let r = k + N + 1;
        t[r * cols + tau] = 1.0;
        t[r * cols + nv + r] = 1.0;
        t[r * cols + rhs] = t0 + 1.0;
        // Objective row: maximise τ → reduced cost −1 on τ.
        t[rows * cols + tau] = -1.0;
        for (i, b) in self.basis[..rows].iter_mut().enumerate() {
            *b = nv + i;
        }
        let basis = &mut self.basis[..rows];
        for _ in 0..MAX_PIVOTS {
            let obj = &t[rows * cols..(rows + 1) * cols];
            let Some(enter) = (0..rhs).find(|&j| obj[j] < -PIVOT_EPS) else {
                return extract::<N>(t, basis, cols, rows, t0, bound, margin);
            };
            let mut leave: Option<(usize, f64)> = None;
            for i in 0..rows {
                let a = t[i * cols + enter];
                if a > PIVOT_EPS {
                    let ratio = t[i * cols + rhs] / a;
                    let better = match leave {
                        None => true,
                        Some((l, best)) => ratio < best || (ratio == best && basis[i] < basis[l]),
                    };
                    if better {
                        leave = Some((i, ratio));
                    }
                }
            }
            let (pr, _) = leave?; // unbounded cannot happen: every variable is capped
            let pivot = t[pr * cols + enter];
            for j in 0..cols {
                t[pr * cols + j] /= pivot;
            }
            for i in 0..=rows {
                if i == pr {
                    continue;
                }
                let factor = t[i * cols + enter];
                if factor != 0.0 {
                    for j in 0..cols {
                        t[i * cols + j] -= factor * t[pr * cols + j];
                    }
                }
            }
            basis[pr] = enter;
        }
        None
    }
}

/// Reads `λ` and `t` off an optimal tableau.
fn extract<const N: usize>(
    t: &[f64],
    basis: &[usize],
    cols: usize,
    rows: usize,
    t0: f64,
    bound: f64,
    margin: f64,
) -> Option<(f64, State<N>)> {
    let rhs = cols - 1;
    let mut mu0 = 0.0;
    let mut mus = State::<N>::zeros();
    let mut tau = 0.0;
    for (i, &b) in basis.iter().enumerate().take(rows) {
        let value = t[i * cols + rhs];
        if b == 0 {
            mu0 = value;
        } else if b <= N {
            mus[b - 1] = value;
        } else if b == N + 1 {
            tau = value;
        }
    }
    let gain = mus.map(|m| m - bound);
    (tau - t0 >= margin).then_some((mu0 - bound, gain))
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::SVector;

    #[test]
    fn collinear_points_cannot_alternate_signs() {
        // Three points on a line with c = 0: + − + is not realisable by an
        // affine function, + + − is.
        let mut lp = LpWorkspace::new(8, 3);
        let pts = [
            SVector::from([0.0, 0.0, 0.0]),
            SVector::from([0.1, 0.0, 0.0]),
            SVector::from([0.2, 0.0, 0.0]),
        ];
        let aux = [0.0; 3];
        assert!(lp
            .separating_row(&pts, &aux, &[1.0, -1.0, 1.0], 1e-7, 1e4)
            .is_none());
        let (o, g) = lp
            .separating_row(&pts, &aux, &[1.0, 1.0, -1.0], 1e-7, 1e4)
            .unwrap();
        for (p, s) in pts.iter().zip([1.0, 1.0, -1.0]) {
            assert!(s * (o + g.dot(p)) >= 1e-7);
        }
    }
}
