//! Axis-aligned boxes of states: the shape most designs give `X`, `Θ` and
//! `X0` (the double integrator's three are boxes).
//!
//! One type so a system writes each set once and gets the rest from it:
//! the membership test its [`crate::model::Model`] and
//! [`crate::model::BangBangDesign`] answer, the grid over `X0` that the
//! acceptance tests and `experiments` run from, the refusal of an `x0`
//! outside `X0` that names the set, the least value of a function on the
//! boundary (a sublevel set of `W` inside `X` is the usual `S`), and the
//! outline the 3D panel draws.

use crate::model::State;

/// `{x : lower ≤ x ≤ upper}` (componentwise, closed).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BoxSet<const N: usize> {
    /// The lower corner.
    pub lower: State<N>,
    /// The upper corner.
    pub upper: State<N>,
}

impl<const N: usize> BoxSet<N> {
    /// `{x : |x_i| ≤ half_widths[i]}`.
    pub fn symmetric(half_widths: [f64; N]) -> Self {
        let upper = State::<N>::from(half_widths);
        Self {
            lower: -upper,
            upper,
        }
    }

    /// `x` lies in the box (its boundary included).
    pub fn contains(&self, x: &State<N>) -> bool {
        (0..N).all(|i| self.lower[i] <= x[i] && x[i] <= self.upper[i])
    }

    /// The grid with `points[i]` evenly spaced values along axis `i`, both
    /// ends included (one point: the centre), in row-major order (the last
    /// axis fastest).
    pub fn grid(&self, points: [usize; N]) -> Vec<State<N>> {
        let axis = |i: usize, k: usize| match points[i] {
            0 | 1 => 0.5 * (self.lower[i] + self.upper[i]),
            n => self.lower[i] + (self.upper[i] - self.lower[i]) * k as f64 / (n - 1) as f64,
        };
        let total: usize = points.iter().map(|&n| n.max(1)).product();
        (0..total)
            .map(|mut index| {
                let mut x = State::<N>::zeros();
                for i in (0..N).rev() {
                    let n = points[i].max(1);
                    x[i] = axis(i, index % n);
                    index /= n;
                }
                x
            })
            .collect()
    }

    /// The least `f` over the boundary, sampled on every face with `points`
    /// values per axis (so `2N · points^(N−1)` evaluations).
    pub fn least_on_boundary(&self, points: usize, f: impl Fn(&State<N>) -> f64) -> f64 {
        let mut least = f64::INFINITY;
        for face_axis in 0..N {
            let mut counts = [points; N];
            counts[face_axis] = 1;
            for x in self.grid(counts) {
                for end in [self.lower[face_axis], self.upper[face_axis]] {
                    let mut on_face = x;
                    on_face[face_axis] = end;
                    least = least.min(f(&on_face));
                }
            }
        }
        least
    }

    /// `Err` naming `x`, the set and its bounds when `x` is outside:
    /// `(0, 1.4) is outside X0 = [-1.5, 1.5] x [-0.75, 0.75]`.
    pub fn check(&self, x: &State<N>, set: &str) -> Result<(), String> {
        if self.contains(x) {
            return Ok(());
        }
        let point: Vec<String> = x.iter().map(f64::to_string).collect();
        let sides: Vec<String> = (0..N)
            .map(|i| format!("[{}, {}]", self.lower[i], self.upper[i]))
            .collect();
        Err(format!(
            "({}) is outside {set} = {}",
            point.join(", "),
            sides.join(" x ")
        ))
    }

    /// The closed outline of the box projected on components `i` and `j`
    /// (five points, the first repeated), for a polyline.
    pub fn outline(&self, i: usize, j: usize) -> Vec<[f64; 2]> {
        let (x0, x1) = (self.lower[i], self.upper[i]);
        let (y0, y1) = (self.lower[j], self.upper[j]);
        vec![[x0, y0], [x1, y0], [x1, y1], [x0, y1], [x0, y0]]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_grid_covers_the_box_with_its_corners_and_the_last_axis_fastest() {
        let b = BoxSet::symmetric([1.5, 0.75]);
        let grid = b.grid([3, 2]);
        let pairs: Vec<(f64, f64)> = grid.iter().map(|x| (x[0], x[1])).collect();
        assert_eq!(
            pairs,
            [
                (-1.5, -0.75),
                (-1.5, 0.75),
                (0.0, -0.75),
                (0.0, 0.75),
                (1.5, -0.75),
                (1.5, 0.75)
            ]
        );
        assert!(grid.iter().all(|x| b.contains(x)));
        assert_eq!(b.grid([1, 1])[0], State::<2>::zeros());
    }

    #[test]
    fn membership_and_the_refusal_name_the_set() {
        let b = BoxSet::symmetric([1.5, 0.75]);
        assert!(b.contains(&State::<2>::from([1.5, -0.75])));
        assert!(!b.contains(&State::<2>::from([0.0, 0.76])));
        assert_eq!(
            b.check(&State::<2>::from([0.0, 1.4]), "X0").unwrap_err(),
            "(0, 1.4) is outside X0 = [-1.5, 1.5] x [-0.75, 0.75]"
        );
        assert!(b.check(&State::<2>::from([0.0, 0.5]), "X0").is_ok());
    }

    #[test]
    fn the_least_on_the_boundary_is_found_on_every_face() {
        let b = BoxSet::symmetric([2.0, 1.0, 3.0]);
        // |x|² is least at the middle of the faces nearest the origin.
        let least = b.least_on_boundary(5, |x| x.norm_squared());
        assert_eq!(least, 1.0);
        // A linear function is least at a corner.
        assert_eq!(b.least_on_boundary(3, |x| x[0] + x[1] + x[2]), -6.0);
        assert_eq!(b.outline(0, 2)[2], [2.0, 3.0]);
    }
}
