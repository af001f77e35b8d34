//! Floor 3, flying it: the scenario ([`scenario`], S1 and every default of a run), the
//! simulated sensors ([`sensors`]), the closed-loop runner ([`runner`]: plant RK4 ->
//! sensors -> controller -> actuator limits and rotor lag -> plant), the supervision that
//! ends a run when the vehicle is lost ([`monitor`]), the per-step log ([`log`]) and the
//! summary metrics computed from it ([`metrics`]).

pub mod log;
pub mod metrics;
pub mod monitor;
pub mod runner;
pub mod scenario;
pub mod sensors;

pub use log::{SimLog, SimResult};
pub use metrics::Metrics;
pub use monitor::{Loss, LossReason, MonitorSettings};
pub use runner::{simulate, simulate_with, Cancel};
pub use scenario::{Scenario, WindSpec, DIVERGENCE_RADIUS};
