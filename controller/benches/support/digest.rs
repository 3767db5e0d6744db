//! What the solver benches share (the controller's and the double
//! integrator's, included with `#[path]`): the result digest, so two
//! builds' rows compare bit for bit, and the percentile rule.

use controller::solver::SolveResult;

/// FNV-1a over 64-bit words.
#[derive(Clone, Copy)]
pub struct Digest(pub u64);

impl Digest {
    pub fn new() -> Self {
        Self(0xcbf2_9ce4_8422_2325)
    }

    pub fn word(&mut self, w: u64) {
        for byte in w.to_le_bytes() {
            self.0 ^= byte as u64;
            self.0 = self.0.wrapping_mul(0x100_0000_01b3);
        }
    }

    /// Value, `Λ`, control and status of one solve.
    pub fn result<const N: usize, const M: usize, const P: usize>(
        &mut self,
        r: &SolveResult<N, M, P>,
    ) {
        self.word(r.value.to_bits());
        for lambda in &r.lambdas {
            lambda.offset.iter().for_each(|v| self.word(v.to_bits()));
            lambda.gain.iter().for_each(|v| self.word(v.to_bits()));
        }
        r.control.iter().for_each(|v| self.word(v.to_bits()));
        self.word(r.status.name().len() as u64);
        self.word(r.status.name().as_bytes()[0] as u64);
    }
}

/// The `q` quantile of `sorted` (nearest rank).
pub fn percentile(sorted: &[f64], q: f64) -> f64 {
    sorted[((sorted.len() - 1) as f64 * q).round() as usize]
}
