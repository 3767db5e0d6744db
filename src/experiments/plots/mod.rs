//! SVG plots of the runs, drawn with `plotters`' SVG backend only (no font or
//! system libraries: text is left to the SVG viewer).
//!
//! * [`plane`]: trajectories in the plane with `X`, `Θ` and the cone `S` at
//!   the initial position, one panel per initial state, policies overlaid;
//! * [`series`]: `x`, `y`, `θ`, `u` over time; the value `V` along the
//!   closed loop (Lemma 4.4: `V(t_i) + ∫_0^{t_i} L` must not increase); the
//!   solve-time distribution per `N_c`.

pub mod plane;
pub mod series;

use super::runs::PolicyLabel;
use controller::policy::AdversaryKind;
use plotters::chart::{ChartContext, SeriesLabelPosition};
use plotters::coord::CoordTranslate;
use plotters::prelude::{DrawingBackend, BLACK, WHITE};
use plotters::style::{Color as _, RGBColor};

/// Pixel size of one panel.
pub const PANEL_PX: (u32, u32) = (360, 340);
/// Pixel size of one plane panel (taller, so the plot area is about square).
pub const PLANE_PANEL_PX: (u32, u32) = (360, 380);

/// The colour of a policy, the same in every plot.
pub fn color(policy: PolicyLabel) -> RGBColor {
    match policy {
        PolicyLabel::Kaux => RGBColor(20, 20, 20),
        PolicyLabel::Mpc {
            adversary: AdversaryKind::Strong,
            ..
        } => RGBColor(170, 0, 170),
        PolicyLabel::Mpc { nc: 1, .. } => RGBColor(31, 119, 180),
        PolicyLabel::Mpc { nc: 2, .. } => RGBColor(214, 39, 40),
        PolicyLabel::Mpc { nc: 3, .. } => RGBColor(44, 160, 44),
        PolicyLabel::Mpc { .. } => RGBColor(255, 127, 14),
    }
}

/// Converts a plotters drawing error (generic over the backend) to anyhow.
pub fn draw_error<E: std::fmt::Debug>(error: E) -> anyhow::Error {
    anyhow::anyhow!("drawing an SVG plot: {error:?}")
}

/// A `[lo, hi]` range covering `values` with 5 % padding (never empty).
pub fn padded_range(values: impl Iterator<Item = f64>) -> std::ops::Range<f64> {
    let (lo, hi) = values
        .filter(|v| v.is_finite())
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), v| {
            (lo.min(v), hi.max(v))
        });
    if !lo.is_finite() {
        return 0.0..1.0;
    }
    let pad = ((hi - lo) * 0.05).max(1e-3);
    (lo - pad)..(hi + pad)
}

/// Draws the legend of `chart` at `position`, in the one style every plot
/// uses (white translucent box, black border, 11 px labels).
pub fn draw_legend<'a, DB, CT>(
    chart: &mut ChartContext<'a, DB, CT>,
    position: SeriesLabelPosition,
) -> anyhow::Result<()>
where
    DB: DrawingBackend + 'a,
    CT: CoordTranslate,
{
    chart
        .configure_series_labels()
        .position(position)
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .label_font(("sans-serif", 11))
        .draw()
        .map_err(draw_error)
}
