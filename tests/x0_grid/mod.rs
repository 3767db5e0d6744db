//! The grid of initial states over X0 and the disturbances the
//! single-process acceptance tests (`sim_kaux`, `sim_mpc`) run from.

use shared::disturbance::DisturbanceSpec;
use shared::unicycle::{Unicycle, UnicycleParams, UnicycleState};
use std::f64::consts::PI;

/// 8 position angles × 4 radii (r = R included) × 8 headings, plus states
/// in the ε1-disk, in the strip |x| < ε0 and with headings near ±π: 292
/// states.
pub fn grid(params: &UnicycleParams) -> Vec<UnicycleState> {
    let mut states = Vec::new();
    for radius in [0.2, 0.5, 0.8, params.radius] {
        for i in 0..8 {
            let position_angle = i as f64 * PI / 4.0 + 0.1;
            for h in 0..8 {
                let heading = -PI + h as f64 * PI / 4.0;
                states.push(Unicycle::state(
                    radius * position_angle.cos(),
                    radius * position_angle.sin(),
                    heading,
                ));
            }
        }
    }
    for &(x, y) in &[
        (0.02, 0.7),
        (-0.03, -0.9),
        (0.0, 1.0),
        (0.05, 0.0),
        (0.7, 0.0),
        (-1.0, 0.0),
    ] {
        for heading in [PI - 1e-9, -PI, 3.0, -3.0, 0.0, 1.0] {
            states.push(Unicycle::state(x, y, heading));
        }
    }
    states
}

/// None, constant ±d_max (d_max = 0.2) and a seeded random disturbance.
pub fn disturbances() -> [DisturbanceSpec; 4] {
    [
        DisturbanceSpec::None,
        DisturbanceSpec::Const { value: 0.2 },
        DisturbanceSpec::Const { value: -0.2 },
        DisturbanceSpec::Random { seed: 7 },
    ]
}
