//! Trajectories in the plane: one panel per initial state, `k_aux` and the
//! MPCs overlaid, with the state constraint `X` (the `R`-circle), the target
//! `Θ` (the `ε1`-disk; the heading condition is not drawn) and the cone `S`
//! at the initial position (the rays at `φ_m` and `φ_M`: a robot heading
//! between them is in `S` and `k_aux` drives it straight in).

use super::{color, draw_error, draw_legend, PLANE_PANEL_PX as PANEL_PX};
use crate::experiments::runs::{PolicyLabel, Run};
use plotters::prelude::*;
use shared::unicycle::geometry::HeadingCone;
use shared::unicycle::UnicycleParams;
use std::f64::consts::TAU;
use std::path::Path;

/// Panels per row.
const COLUMNS: usize = 4;

/// Draws `path`: the runs under `disturbance`, one panel per state.
pub fn draw(
    path: &Path,
    params: &UnicycleParams,
    disturbance: &str,
    policies: &[PolicyLabel],
    runs: &[Run],
) -> anyhow::Result<()> {
    let mut names: Vec<&'static str> = Vec::new();
    for run in runs {
        if !names.contains(&run.state.name) {
            names.push(run.state.name);
        }
    }
    let rows = names.len().div_ceil(COLUMNS).max(1);
    let columns = names.len().clamp(1, COLUMNS);
    let size = (PANEL_PX.0 * columns as u32, PANEL_PX.1 * rows as u32 + 30);
    let root = SVGBackend::new(path, size).into_drawing_area();
    root.fill(&WHITE).map_err(draw_error)?;
    let (title, body) = root.split_vertically(30);
    title
        .titled(
            &format!("Closed-loop paths, disturbance {disturbance} (X: circle, Θ: green disk, S: dashed cone at x0)"),
            ("sans-serif", 16),
        )
        .map_err(draw_error)?;
    let panels = body.split_evenly((rows, columns));
    let r = params.radius * 1.08;
    for (index, (panel, name)) in panels.iter().zip(&names).enumerate() {
        let mut chart = ChartBuilder::on(panel)
            .caption(*name, ("sans-serif", 13))
            .margin(6)
            .x_label_area_size(22)
            .y_label_area_size(30)
            .build_cartesian_2d(-r..r, -r..r)
            .map_err(draw_error)?;
        chart
            .configure_mesh()
            .x_labels(5)
            .y_labels(5)
            .max_light_lines(0)
            .draw()
            .map_err(draw_error)?;
        draw_sets(&mut chart, params)?;
        let first = runs.iter().find(|run| run.state.name == *name);
        if let Some(run) = first {
            draw_cone(
                &mut chart,
                params,
                run.state.x,
                run.state.y,
                run.state.theta,
            )?;
        }
        for policy in policies {
            let Some(run) = runs.iter().find(|run| {
                run.state.name == *name
                    && run.policy == *policy
                    && run.trace.report.disturbance == disturbance
            }) else {
                continue;
            };
            let style = color(*policy).stroke_width(2);
            let points: Vec<(f64, f64)> = run.trace.states().map(|(_, x)| (x[0], x[1])).collect();
            let series = chart
                .draw_series(LineSeries::new(points, style))
                .map_err(draw_error)?;
            series
                .label(policy.to_string())
                .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 16, y)], style));
        }
        if index > 0 {
            continue; // one legend is enough: colours are the same in every panel
        }
        draw_legend(&mut chart, SeriesLabelPosition::LowerRight)?;
    }
    root.present().map_err(draw_error)?;
    Ok(())
}

type Chart<'a, 'b> = ChartContext<
    'a,
    SVGBackend<'b>,
    Cartesian2d<plotters::coord::types::RangedCoordf64, plotters::coord::types::RangedCoordf64>,
>;

/// `X` and `Θ`.
fn draw_sets(chart: &mut Chart<'_, '_>, params: &UnicycleParams) -> anyhow::Result<()> {
    let circle = |radius: f64| -> Vec<(f64, f64)> {
        (0..=120)
            .map(|i| {
                let a = TAU * i as f64 / 120.0;
                (radius * a.cos(), radius * a.sin())
            })
            .collect()
    };
    chart
        .draw_series(std::iter::once(Polygon::new(
            circle(params.eps1),
            RGBColor(120, 200, 120).mix(0.5).filled(),
        )))
        .map_err(draw_error)?;
    chart
        .draw_series(LineSeries::new(
            circle(params.radius),
            BLACK.stroke_width(1),
        ))
        .map_err(draw_error)?;
    Ok(())
}

/// The cone `[φ_m, φ_M]` at `(x, y)` as two dashed rays, and the initial
/// heading as a short arrow.
fn draw_cone(
    chart: &mut Chart<'_, '_>,
    params: &UnicycleParams,
    x: f64,
    y: f64,
    theta: f64,
) -> anyhow::Result<()> {
    let cone = HeadingCone::at(params, x, y);
    let length = x.hypot(y) + 0.15;
    let grey = RGBColor(110, 110, 110);
    for angle in [cone.phi_min, cone.phi_max] {
        let dashes: Vec<PathElement<(f64, f64)>> = (0..20)
            .step_by(2)
            .map(|i| {
                let a = length * i as f64 / 20.0;
                let b = length * (i + 1) as f64 / 20.0;
                PathElement::new(
                    vec![
                        (x + a * angle.cos(), y + a * angle.sin()),
                        (x + b * angle.cos(), y + b * angle.sin()),
                    ],
                    grey.stroke_width(1),
                )
            })
            .collect();
        chart.draw_series(dashes).map_err(draw_error)?;
    }
    let tip = (x + 0.18 * theta.cos(), y + 0.18 * theta.sin());
    chart
        .draw_series(std::iter::once(PathElement::new(
            vec![(x, y), tip],
            RGBColor(255, 127, 14).stroke_width(3),
        )))
        .map_err(draw_error)?;
    chart
        .draw_series(std::iter::once(Circle::new(
            (x, y),
            3,
            RGBColor(255, 127, 14).filled(),
        )))
        .map_err(draw_error)?;
    Ok(())
}
