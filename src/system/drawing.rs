//! The drawing a system gets without writing one: what can be drawn of any
//! model from its description alone.
//!
//! The configuration frame sits at the first two state components (a
//! phase plane for a one-degree-of-freedom system; the recorder maps the
//! worst-case prediction the same way), `X` and `Θ` are outlined where the
//! system gives them as boxes ([`System::state_box`], [`System::target_box`]),
//! and the layout gets one plot of every state component and one of the
//! controls beside the disturbances, with the names of the components. A
//! system with more to show (a heading as yaw, a switching surface) starts
//! from [`default_drawing`] and adds to it.

use super::{Drawing, FrameFromState, Rgba, SceneShape, Shape, System};
use shared::box_set::BoxSet;

/// The colour of `X`.
pub const X_COLOR: Rgba = Rgba {
    r: 0.6,
    g: 0.6,
    b: 0.6,
    a: 1.0,
};
/// The colour of `Θ`.
pub const TARGET_COLOR: Rgba = Rgba {
    r: 0.1,
    g: 0.8,
    b: 0.3,
    a: 1.0,
};

/// The outline of `set` in the plane of the first two state components
/// (a segment on the x axis for a one-dimensional state).
fn outline<const N: usize>(set: &BoxSet<N>, color: Rgba) -> Shape {
    let points = if N >= 2 {
        set.outline(0, 1)
    } else {
        vec![[set.lower[0], 0.0], [set.upper[0], 0.0]]
    };
    Shape::Polyline { points, color }
}

/// The plots of the layout from the component names: the states in one
/// panel (`/plant/state.x1`, …), the controls and the disturbances the
/// plant applied in another (`/controller/command.u`,
/// `/plant/ground_truth.d`).
pub fn default_plots<S, const N: usize, const M: usize, const P: usize>(
    system: &S,
) -> Vec<Vec<String>>
where
    S: System<N, M, P> + ?Sized,
{
    let states = system.state_components();
    let controls = system.control_components();
    let disturbances = system.disturbance_components();
    vec![
        states
            .iter()
            .map(|c| format!("/plant/state.{}", c.name))
            .collect(),
        controls
            .iter()
            .map(|c| format!("/controller/command.{}", c.name))
            .chain(
                disturbances
                    .iter()
                    .map(|c| format!("/plant/ground_truth.{}", c.name)),
            )
            .collect(),
    ]
}

/// The drawing of [`System::drawing`]'s default (see the module docs).
pub fn default_drawing<S, const N: usize, const M: usize, const P: usize>(
    system: &S,
    design: &S::Design,
) -> Drawing
where
    S: System<N, M, P> + ?Sized,
{
    let mut static_shapes = Vec::new();
    if let Some(x) = system.state_box(design) {
        static_shapes.push(SceneShape {
            id: "X",
            shape: outline(&x, X_COLOR),
        });
    }
    if let Some(theta) = system.target_box(design) {
        static_shapes.push(SceneShape {
            id: "Theta",
            shape: outline(&theta, TARGET_COLOR),
        });
    }
    Drawing {
        frame: FrameFromState {
            x: Some(0),
            y: (N >= 2).then_some(1),
            yaw: None,
        },
        static_shapes,
        plots: default_plots(system),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::system::unicycle::UnicycleSystem;

    #[test]
    fn the_default_plots_name_every_component() {
        let plots = default_plots(&UnicycleSystem);
        assert_eq!(
            plots,
            [
                vec![
                    "/plant/state.x".to_string(),
                    "/plant/state.y".into(),
                    "/plant/state.theta".into()
                ],
                vec![
                    "/controller/command.u1".to_string(),
                    "/controller/command.u2".into(),
                    "/plant/ground_truth.d".into()
                ],
            ]
        );
    }

    #[test]
    fn the_default_drawing_has_no_sets_it_was_not_given() {
        let design = UnicycleSystem
            .design(&Default::default(), None)
            .expect("design");
        let drawing = default_drawing(&UnicycleSystem, &design);
        assert!(drawing.static_shapes.is_empty());
        assert_eq!(drawing.frame.y, Some(1));
        assert_eq!(drawing.frame.yaw, None);
    }
}
