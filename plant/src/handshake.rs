//! The plant's side of the handshake (`shared::contract::handshake`): the
//! simulator reports what it will do — its mode, δ, x0, watchdog timeout
//! and disturbance, taken from its own scenario — and keeps the report
//! available to a controller or recorder that starts later. The controller
//! compares the report with the scenario it announced and refuses the run
//! on a mismatch; the plant itself needs nothing from the announcement,
//! because the launcher hands both the same scenario file.
//!
//! One call from the plant's start phase, before the first sample:
//! [`confirm`]. Keep the returned guard alive until the plant exits.

use shared::contract::handshake::{plant_kind, PlantReport, ReportPublisher};
use shared::contract::ports::PortOpenError;
use shared::scenario::Scenario;

/// Publishes the simulator's report for `scenario`; the guard keeps it
/// published.
pub fn confirm(scenario: &Scenario) -> Result<ReportPublisher, PortOpenError> {
    let report = PlantReport::new(
        "minmax-mpc plant",
        plant_kind::SIMULATOR,
        scenario.mode,
        scenario.params().delta,
        &scenario.x0,
        scenario.watchdog_timeout_s(),
        &scenario.disturbance,
    );
    ReportPublisher::start(&scenario.run_id, report)
}
