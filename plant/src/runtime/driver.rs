//! The driver interface: the only part of a plant that knows the hardware.
//!
//! In the spirit of ros2_control's `SystemInterface`, a driver answers three
//! calls — read the state, apply a control for an interval, stop — plus
//! lifecycle hooks with no-op defaults. Everything safety-critical around
//! them (the watchdog, the command checks, the clock, liveness, statistics,
//! events, the end-of-run rules) belongs to the [`Runtime`](super::Runtime),
//! so a driver cannot get them wrong and every driver gets them the same.
//!
//! Why a [`DriverTiming`]: a simulator and a robot differ in *when* a control
//! can be applied. A simulator's time advances only when it integrates, so it
//! is told the control of interval `k` once the interval's command is known
//! (the sample-and-hold of the paper's CLSS, with the controller's compute
//! time not simulated). A robot moves on its own in wall time, so it is told
//! the control to hold *now*: at the start of every interval and again
//! whenever a newly accepted command changes it.
//!
//! ```
//! use plant::runtime::{DriverContext, DriverTiming, Measurement, PlantDriver};
//! use shared::unicycle::{UnicycleControl, UnicycleState};
//!
//! /// A robot that stands still (e.g. a test bench with its wheels off the ground).
//! struct Bench { held: UnicycleControl }
//!
//! impl PlantDriver for Bench {
//!     type Error = std::io::Error;
//!     const TIMING: DriverTiming = DriverTiming::WallClock;
//!     fn read_state(&mut self, _: &mut DriverContext<'_>) -> Result<Measurement, Self::Error> {
//!         Ok(Measurement::Fresh(UnicycleState::from([0.5, 0.0, 0.0])))
//!     }
//!     fn apply(&mut self, u: &UnicycleControl, _: &mut DriverContext<'_>)
//!         -> Result<Option<plant::runtime::IntervalTruth>, Self::Error> {
//!         self.held = *u;
//!         Ok(None)
//!     }
//!     fn stop(&mut self, _: &mut DriverContext<'_>) -> Result<(), Self::Error> {
//!         self.held = UnicycleControl::zeros();
//!         Ok(())
//!     }
//! }
//! ```

use shared::contract::{EventCode, EventLevel};
use shared::model::{Control, Disturbance, State};

/// When the runtime calls [`PlantDriver::apply`].
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum DriverTiming {
    /// Time advances only in `apply`, which integrates the whole interval
    /// `[t_k, t_k + δ)` with the control decided for it: once per interval,
    /// after the interval's command arrived (lockstep) or at `t_{k+1}` with
    /// what the watchdog held (realtime). Runs in both clock modes.
    Simulated,
    /// The plant moves by itself in wall time. `apply` means "hold this from
    /// now on": it is called at the start of every interval with the
    /// watchdog's decision and again when a newly accepted command changes
    /// it (so at least once per δ: a keep-alive for the robot's own
    /// watchdog). Realtime only: the world cannot wait for a lockstep answer.
    WallClock,
}

/// What one interval did, as only a simulator knows it (published as the
/// contract's ground truth; a robot returns `None` from `apply`). `P` is
/// the disturbance dimension.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct IntervalTruth<const P: usize = 1> {
    /// The disturbance `d` held over the interval.
    pub disturbance: Disturbance<P>,
    /// `∫ L` over the interval.
    pub running_cost: f64,
    /// `x(s) ∈ X` for the whole interval (not only at its ends).
    pub stayed_in_state_constraint: bool,
}

/// The outcome of one [`PlantDriver::read_state`] (`N`: the state dimension).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Measurement<const N: usize = 3> {
    /// `x(t_k)`, measured now. It need not be normalised (the runtime
    /// applies the model's `normalize_state`, e.g. wraps the unicycle's θ).
    Fresh(State<N>),
    /// No measurement for this sample (a lost packet, a sensor timeout).
    /// The runtime publishes no sample `k` (the sequence skips it), reports
    /// `measurement_lost` with `reason` and keeps the watchdog running, so
    /// commands age and `u = 0` follows after the timeout.
    Lost {
        /// Why, for the event text.
        reason: &'static str,
    },
}

/// What the runtime tells a driver on each call, and where a driver reports
/// what it noticed (as contract events of the current sample).
pub struct DriverContext<'a> {
    /// `k` of the current sample (the interval `[t_k, t_k + δ)`).
    pub sequence: u64,
    /// `t_k`, seconds of plant time.
    pub time_s: f64,
    /// δ, seconds.
    pub delta_s: f64,
    pub(crate) events: &'a mut dyn FnMut(EventLevel, EventCode, &str),
}

impl DriverContext<'_> {
    /// Publishes an event about the current sample (e.g.
    /// [`EventCode::ActuationLost`] when the hardware reports a missed
    /// command). Best effort, like every event.
    pub fn event(&mut self, level: EventLevel, code: EventCode, text: &str) {
        (self.events)(level, code, text);
    }
}

/// Who a driver is, for the plant's handshake report
/// ([`shared::contract::PlantReport`]), which the runtime publishes for
/// every driver before the first sample.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct DriverIdentity {
    /// The plant's name (at most 32 bytes are sent).
    pub name: String,
    /// A [`shared::contract::handshake::plant_kind`] value.
    pub kind: u32,
    /// The disturbance it applies (`none`, `const:0.1`, `unknown`); `None`:
    /// the scenario's for a simulator, `unknown` for hardware.
    pub disturbance: Option<String>,
}

impl DriverIdentity {
    /// The default of a driver with this timing: the project's simulator or
    /// unnamed hardware.
    pub fn by_timing(timing: DriverTiming) -> Self {
        use shared::contract::handshake::plant_kind;
        let (name, kind) = match timing {
            DriverTiming::Simulated => ("minmax-mpc plant", plant_kind::SIMULATOR),
            DriverTiming::WallClock => ("hardware", plant_kind::HARDWARE),
        };
        Self {
            name: name.to_string(),
            kind,
            disturbance: None,
        }
    }
}

/// A plant's hardware (or simulator) behind the runtime. `N`, `M`, `P`
/// are the model's state, control and disturbance dimensions (defaults:
/// the unicycle's).
///
/// The runtime calls, in order: [`on_start`](Self::on_start) once, then per
/// sample [`read_state`](Self::read_state) and [`apply`](Self::apply) (see
/// [`DriverTiming`] for when), and on *every* way out of the run — final
/// sample, termination signal, a port or driver error —
/// [`stop`](Self::stop), then [`on_shutdown`](Self::on_shutdown). Controls
/// passed to `apply` have been checked against `U` and through the
/// watchdog: a driver never sees a rejected, stale or non-finite command.
pub trait PlantDriver<const N: usize = 3, const M: usize = 2, const P: usize = 1> {
    /// A failure that ends the run (a closed device, a broken socket). A
    /// lost reading is not an error: return [`Measurement::Lost`].
    type Error: std::error::Error + Send + Sync + 'static;

    /// When `apply` is called.
    const TIMING: DriverTiming;

    /// Before the first sample: connect, home, enable. Default: nothing.
    fn on_start(&mut self, _context: &mut DriverContext<'_>) -> Result<(), Self::Error> {
        Ok(())
    }

    /// The state at the current sampling instant `t_k`.
    fn read_state(
        &mut self,
        context: &mut DriverContext<'_>,
    ) -> Result<Measurement<N>, Self::Error>;

    /// Holds `control` over the current interval (see [`DriverTiming`]).
    /// A simulator returns what the interval did; a robot returns `None`.
    fn apply(
        &mut self,
        control: &Control<M>,
        context: &mut DriverContext<'_>,
    ) -> Result<Option<IntervalTruth<P>>, Self::Error>;

    /// Hold `u = 0` from now on. Called on every exit path; must be safe to
    /// call more than once.
    fn stop(&mut self, context: &mut DriverContext<'_>) -> Result<(), Self::Error>;

    /// After `stop`: release the hardware. Default: nothing.
    fn on_shutdown(&mut self) {}

    /// Who this plant is, for its handshake report. Default:
    /// [`DriverIdentity::by_timing`].
    fn identity(&self) -> DriverIdentity {
        DriverIdentity::by_timing(Self::TIMING)
    }
}
