//! The worst-case predicted trajectory of a solve against the trajectory the
//! closed loop then realised.
//!
//! Each solve of `P(x_t, T_c, T_p)` returns the trajectory its maximiser
//! found worst for the chosen strategy (`SolveResult::predicted_states`).
//! Plotting it from a few sampling instants next to what the plant actually
//! did shows how pessimistic the min–max prediction is: under `d = −d_max`
//! (slow wheels) the realised path should track the prediction closely,
//! under `d = 0` it runs ahead of it.

use super::plots::{draw_error, draw_legend, padded_range, PANEL_PX};
use anyhow::Context as _;
use controller::solver::{Solver, SolverSettings};
use plant::simulator::Simulator;
use plotters::prelude::*;
use shared::disturbance::DisturbanceSpec;
use shared::model::BangBangDesign;
use shared::unicycle::{Unicycle, UnicycleState};
use std::path::Path;

/// `N_c` of the plotted MPC.
pub const NC: usize = 2;
/// How many solves per run get their prediction drawn.
const SOLVES_SHOWN: usize = 4;

/// A realised closed loop and the predictions of a few of its solves.
#[derive(Debug, Clone)]
pub struct Predictions {
    /// Realised sampled states, `(t, x)`.
    pub realised: Vec<(f64, [f64; 3])>,
    /// `(t_i, predicted worst-case states from t_i at δ spacing)`.
    pub predicted: Vec<(f64, Vec<[f64; 3]>)>,
}

/// Runs the MPC (`N_c = 2`, default adversary) and keeps the predicted
/// worst case of the solves at evenly spaced instants.
pub fn collect(
    model: Unicycle,
    x0: UnicycleState,
    disturbance: DisturbanceSpec,
    t_max_s: f64,
) -> anyhow::Result<Predictions> {
    let mut solver = Solver::new(model, SolverSettings::default_adversary(NC))
        .context("building the solver for the worst-case plot")?;
    let mut plant = Simulator::new(model, disturbance, x0);
    let delta = model.params().delta;
    let max_steps = (t_max_s / delta).ceil() as u64;
    let mut realised = Vec::new();
    let mut all: Vec<(f64, Vec<[f64; 3]>)> = Vec::new();
    while plant.interval() < max_steps {
        let x = *plant.state();
        realised.push((plant.time_s(), [x[0], x[1], x[2]]));
        if model.in_target(&x) {
            break;
        }
        let result = solver.solve(&x, None)?;
        let path: Vec<[f64; 3]> = result
            .predicted_states
            .iter()
            .map(|s| [s[0], s[1], s[2]])
            .collect();
        let control = result.control;
        all.push((plant.time_s(), path));
        if !plant.advance(&control).stayed_in_state_constraint {
            break;
        }
    }
    let stride = (all.len() / SOLVES_SHOWN).max(1);
    let predicted = all.into_iter().step_by(stride).take(SOLVES_SHOWN).collect();
    Ok(Predictions {
        realised,
        predicted,
    })
}

/// Draws the predictions of one run: the plane (left) and the distance to
/// the origin over time (right).
pub fn draw(path: &Path, delta: f64, title: &str, data: &Predictions) -> anyhow::Result<()> {
    let root = SVGBackend::new(path, (2 * PANEL_PX.0 + 120, PANEL_PX.1 + 60)).into_drawing_area();
    root.fill(&WHITE).map_err(draw_error)?;
    let (header, body) = root.split_vertically(30);
    header
        .titled(
            &format!(
                "{title}: realised (thick black) vs worst-case predicted (thin) from a few solves"
            ),
            ("sans-serif", 15),
        )
        .map_err(draw_error)?;
    let (left, right) = body.split_horizontally(PANEL_PX.0 + 20);
    let colors = [
        RGBColor(31, 119, 180),
        RGBColor(214, 39, 40),
        RGBColor(44, 160, 44),
        RGBColor(255, 127, 14),
    ];
    let xs = data
        .realised
        .iter()
        .map(|p| p.1)
        .chain(data.predicted.iter().flat_map(|p| p.1.iter().copied()));
    let (range_x, range_y) = equal_aspect(
        padded_range(xs.clone().map(|s| s[0])),
        padded_range(xs.map(|s| s[1])),
    );
    let mut plane = ChartBuilder::on(&left)
        .margin(8)
        .x_label_area_size(35)
        .y_label_area_size(40)
        .build_cartesian_2d(range_x, range_y)
        .map_err(draw_error)?;
    plane
        .configure_mesh()
        .x_desc("x [m]")
        .y_desc("y [m]")
        .max_light_lines(0)
        .draw()
        .map_err(draw_error)?;
    plane
        .draw_series(LineSeries::new(
            data.realised.iter().map(|p| (p.1[0], p.1[1])),
            BLACK.stroke_width(2),
        ))
        .map_err(draw_error)?;
    let t_end = data
        .realised
        .iter()
        .map(|p| p.0)
        .chain(
            data.predicted
                .iter()
                .map(|p| p.0 + delta * p.1.len() as f64),
        )
        .fold(0.1, f64::max);
    let mut radius = ChartBuilder::on(&right)
        .margin(8)
        .x_label_area_size(35)
        .y_label_area_size(40)
        .build_cartesian_2d(0.0..t_end, 0.0..1.1)
        .map_err(draw_error)?;
    radius
        .configure_mesh()
        .x_desc("t [s]")
        .y_desc("‖(x, y)‖ [m]")
        .max_light_lines(0)
        .draw()
        .map_err(draw_error)?;
    radius
        .draw_series(LineSeries::new(
            data.realised.iter().map(|p| (p.0, p.1[0].hypot(p.1[1]))),
            BLACK.stroke_width(2),
        ))
        .map_err(draw_error)?
        .label("realised")
        .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 16, y)], BLACK.stroke_width(2)));
    for ((t0, states), color) in data.predicted.iter().zip(colors.iter().cycle()) {
        let color = *color;
        let thin = |points: Vec<(f64, f64)>| LineSeries::new(points, color.stroke_width(1));
        plane
            .draw_series(thin(states.iter().map(|s| (s[0], s[1])).collect()))
            .map_err(draw_error)?;
        if let Some(first) = states.first() {
            plane
                .draw_series(std::iter::once(Circle::new(
                    (first[0], first[1]),
                    4,
                    color.filled(),
                )))
                .map_err(draw_error)?;
        }
        radius
            .draw_series(thin(
                states
                    .iter()
                    .enumerate()
                    .map(|(k, s)| (t0 + delta * k as f64, s[0].hypot(s[1])))
                    .collect(),
            ))
            .map_err(draw_error)?
            .label(format!("predicted at t = {t0:.2} s"))
            .legend(move |(x, y)| {
                PathElement::new(vec![(x, y), (x + 16, y)], color.stroke_width(2))
            });
    }
    draw_legend(&mut radius, SeriesLabelPosition::LowerLeft)?;
    root.present().map_err(draw_error)?;
    Ok(())
}

/// Widens the shorter of two ranges so both span the same length (a square
/// panel then shows the plane undistorted).
fn equal_aspect(
    x: std::ops::Range<f64>,
    y: std::ops::Range<f64>,
) -> (std::ops::Range<f64>, std::ops::Range<f64>) {
    let span = (x.end - x.start).max(y.end - y.start);
    let centred = |r: std::ops::Range<f64>| {
        let mid = 0.5 * (r.start + r.end);
        (mid - 0.5 * span)..(mid + 0.5 * span)
    };
    (centred(x), centred(y))
}
