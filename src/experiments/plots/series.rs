//! Plots over time: the state and control of a few runs, the value `V` along
//! the MPC closed loop, and the distribution of solve times per `N_c`.

use super::{color, draw_error, draw_legend, padded_range, PANEL_PX};
use crate::experiments::runs::{PolicyLabel, Run};
use plotters::prelude::*;
use std::path::Path;

/// `x`, `y`, `θ`, `u1`, `u2` against time for every policy from one state
/// under one disturbance (five stacked panels).
pub fn draw_state_and_control(
    path: &Path,
    state: &str,
    disturbance: &str,
    policies: &[PolicyLabel],
    runs: &[Run],
) -> anyhow::Result<()> {
    let chosen: Vec<&Run> = policies
        .iter()
        .filter_map(|p| {
            runs.iter().find(|r| {
                r.state.name == state && r.policy == *p && r.trace.report.disturbance == disturbance
            })
        })
        .collect();
    let t_end = chosen.iter().map(|r| r.trace.t_final_s).fold(0.1, f64::max);
    let root = SVGBackend::new(path, (2 * PANEL_PX.0, 5 * 160 + 30)).into_drawing_area();
    root.fill(&WHITE).map_err(draw_error)?;
    let (title, body) = root.split_vertically(30);
    title
        .titled(
            &format!("{state}, disturbance {disturbance}: state and control over time"),
            ("sans-serif", 16),
        )
        .map_err(draw_error)?;
    let panels = body.split_evenly((5, 1));
    let names = ["x [m]", "y [m]", "θ [rad]", "u1", "u2"];
    for (index, (panel, name)) in panels.iter().zip(names).enumerate() {
        let value = |run: &Run| -> Vec<(f64, f64)> {
            if index < 3 {
                run.trace.states().map(|(t, x)| (t, x[index])).collect()
            } else {
                // A zero-order hold: the control is constant over each interval.
                let delta = run.trace.report.delta_s;
                run.trace
                    .steps
                    .iter()
                    .flat_map(|s| [(s.t_s, s.u[index - 3]), (s.t_s + delta, s.u[index - 3])])
                    .collect()
            }
        };
        let y_range = if index < 3 {
            padded_range(chosen.iter().flat_map(|r| value(r)).map(|(_, v)| v))
        } else {
            -1.1..1.1
        };
        let mut chart = ChartBuilder::on(panel)
            .margin(5)
            .x_label_area_size(20)
            .y_label_area_size(45)
            .build_cartesian_2d(0.0..t_end, y_range)
            .map_err(draw_error)?;
        chart
            .configure_mesh()
            .y_desc(name)
            .x_labels(8)
            .y_labels(5)
            .max_light_lines(0)
            .draw()
            .map_err(draw_error)?;
        for run in &chosen {
            let style = color(run.policy).stroke_width(2);
            let points = value(run);
            // θ is wrapped into [−π, π): break the line where it wraps
            // instead of drawing a vertical jump across the panel.
            let mut pieces: Vec<Vec<(f64, f64)>> = vec![Vec::new()];
            for pair in points.windows(2) {
                if let Some(last) = pieces.last_mut() {
                    last.push(pair[0]);
                }
                if index == 2 && (pair[1].1 - pair[0].1).abs() > std::f64::consts::PI {
                    pieces.push(Vec::new());
                }
            }
            if let (Some(last), Some(end)) = (pieces.last_mut(), points.last()) {
                last.push(*end);
            }
            let (first, rest) = pieces
                .split_first()
                .map_or((Vec::new(), &[][..]), |(f, r)| (f.clone(), r));
            for piece in rest {
                chart
                    .draw_series(LineSeries::new(piece.iter().copied(), style))
                    .map_err(draw_error)?;
            }
            let series = chart
                .draw_series(LineSeries::new(first, style))
                .map_err(draw_error)?;
            if index == 0 {
                series
                    .label(run.policy.to_string())
                    .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 16, y)], style));
            }
        }
        if index == 0 {
            draw_legend(&mut chart, SeriesLabelPosition::UpperRight)?;
        }
    }
    root.present().map_err(draw_error)?;
    Ok(())
}

/// `(t_i, V(t_i), V(t_i) + ∫_0^{t_i} L)`.
type ValuePoint = (f64, f64, f64);

/// `V(t_i)` and `V(t_i) + ∫_0^{t_i} L` along the closed loop of every MPC
/// run from one state (Lemma 4.4: the second must not increase). Returns
/// `false` (and draws nothing) when there are no solves.
pub fn draw_value(
    path: &Path,
    state: &str,
    disturbance: &str,
    runs: &[Run],
) -> anyhow::Result<bool> {
    let chosen: Vec<&Run> = runs
        .iter()
        .filter(|r| {
            r.state.name == state
                && r.trace.report.disturbance == disturbance
                && r.trace.solves().next().is_some()
        })
        .collect();
    if chosen.is_empty() {
        return Ok(false);
    }
    // (t_i, V(t_i), V(t_i) + ∫_0^{t_i} L) per run.
    let curves: Vec<(PolicyLabel, Vec<ValuePoint>)> = chosen
        .iter()
        .map(|run| {
            let mut spent = 0.0;
            let points = run
                .trace
                .steps
                .iter()
                .filter_map(|step| {
                    let point = step
                        .solve
                        .as_ref()
                        .filter(|s| s.value.is_finite())
                        .map(|s| (step.t_s, s.value, s.value + spent));
                    spent += step.running_cost;
                    point
                })
                .collect();
            (run.policy, points)
        })
        .collect();
    let t_end = chosen.iter().map(|r| r.trace.t_final_s).fold(0.1, f64::max);
    let y_range = padded_range(
        curves
            .iter()
            .flat_map(|(_, c)| c.iter().flat_map(|p| [p.1, p.2]))
            .chain(std::iter::once(0.0)),
    );
    let root = SVGBackend::new(path, (2 * PANEL_PX.0, 400)).into_drawing_area();
    root.fill(&WHITE).map_err(draw_error)?;
    let mut chart = ChartBuilder::on(&root)
        .caption(
            format!("{state}, {disturbance}: V(t_i) (solid) and V(t_i) + ∫L so far (dashed, must not rise)"),
            ("sans-serif", 14),
        )
        .margin(8)
        .x_label_area_size(30)
        .y_label_area_size(50)
        .build_cartesian_2d(0.0..t_end, y_range)
        .map_err(draw_error)?;
    chart
        .configure_mesh()
        .x_desc("t [s]")
        .y_desc("value")
        .max_light_lines(0)
        .draw()
        .map_err(draw_error)?;
    for (policy, points) in &curves {
        let style = color(*policy).stroke_width(2);
        chart
            .draw_series(LineSeries::new(points.iter().map(|p| (p.0, p.1)), style))
            .map_err(draw_error)?
            .label(policy.to_string())
            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 16, y)], style));
        let dashed: Vec<PathElement<(f64, f64)>> = points
            .windows(2)
            .step_by(2)
            .map(|w| PathElement::new(vec![(w[0].0, w[0].2), (w[1].0, w[1].2)], color(*policy)))
            .collect();
        chart.draw_series(dashed).map_err(draw_error)?;
    }
    chart
        .configure_series_labels()
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .draw()
        .map_err(draw_error)?;
    root.present().map_err(draw_error)?;
    Ok(true)
}

/// Histogram of `log10(solve time / µs)` over all runs, one panel per MPC
/// policy. Returns `false` when there are no solves.
pub fn draw_solve_times(
    path: &Path,
    policies: &[PolicyLabel],
    runs: &[Run],
) -> anyhow::Result<bool> {
    let samples: Vec<(PolicyLabel, Vec<f64>)> = policies
        .iter()
        .map(|p| {
            let times: Vec<f64> = runs
                .iter()
                .filter(|r| r.policy == *p)
                .flat_map(|r| {
                    r.trace
                        .solves()
                        .map(|(_, s)| s.solve_time_us.max(1e-3).log10())
                })
                .collect();
            (*p, times)
        })
        .filter(|(_, times)| !times.is_empty())
        .collect();
    if samples.is_empty() {
        return Ok(false);
    }
    let range = padded_range(samples.iter().flat_map(|(_, t)| t.iter().copied()));
    const BINS: usize = 40;
    let width = (range.end - range.start) / BINS as f64;
    let root = SVGBackend::new(path, (2 * PANEL_PX.0, 200 * samples.len() as u32 + 30))
        .into_drawing_area();
    root.fill(&WHITE).map_err(draw_error)?;
    let (title, body) = root.split_vertically(30);
    title
        .titled(
            "Solve time per sampling instant, all runs (log10 µs)",
            ("sans-serif", 16),
        )
        .map_err(draw_error)?;
    for (panel, (policy, times)) in body.split_evenly((samples.len(), 1)).iter().zip(&samples) {
        let mut counts = [0usize; BINS];
        for t in times {
            let bin = (((t - range.start) / width) as usize).min(BINS - 1);
            counts[bin] += 1;
        }
        let top = counts.iter().copied().max().unwrap_or(1) as f64 * 1.1;
        let mut chart = ChartBuilder::on(panel)
            .caption(
                format!("{policy}: {} solves", times.len()),
                ("sans-serif", 13),
            )
            .margin(5)
            .x_label_area_size(35)
            .y_label_area_size(45)
            .build_cartesian_2d(range.clone(), 0.0..top)
            .map_err(draw_error)?;
        chart
            .configure_mesh()
            .x_desc("log10(solve time / µs)")
            .y_desc("solves")
            .y_label_formatter(&|v| format!("{v:.0}"))
            .max_light_lines(0)
            .draw()
            .map_err(draw_error)?;
        let style = color(*policy).mix(0.7).filled();
        chart
            .draw_series(counts.iter().enumerate().map(|(i, c)| {
                let x0 = range.start + i as f64 * width;
                Rectangle::new([(x0, 0.0), (x0 + width, *c as f64)], style)
            }))
            .map_err(draw_error)?;
    }
    root.present().map_err(draw_error)?;
    Ok(true)
}
