//! The iceoryx2 runtime: the executor on the real clock between processes
//! (`lhvp run`), and the mock base and mock arm as processes of their own
//! (`lhvp mock-base`, `lhvp mock-arm`), all on the services of
//! [`lhvp_msgs`].
//!
//! Times: every process stamps with `CLOCK_MONOTONIC` (one clock per host);
//! the executor works, records and writes its run folder in time relative
//! to the patrol's start, `start_ns`, which all three processes are given.

mod bridge;
mod executor;
mod latency;
mod liveness;
mod mocks;
mod realtime;
mod stop;

use std::path::PathBuf;

use lhvp_exec::tick::ExecConfig;
use lhvp_plan::Method;

use crate::patrol::RunError;
use crate::summary::Runtime;

pub use executor::run_executor;
pub use latency::RunLatency;
pub use mocks::{ArmReport, MockConfig, run_mock_arm, run_mock_base};
pub use realtime::{RealTime, Severity, apply_realtime};
pub use stop::StopCause;

pub(crate) fn ipc(e: lhvp_msgs::IpcError) -> RunError {
    RunError::Ipc(e)
}

/// The role name of the arm driver's node, watched for liveness.
pub const ARM_ROLE: &str = "arm";
/// The role name of the base's node.
pub const BASE_ROLE: &str = "base";
/// The role name of the executor's node.
pub const EXECUTOR_ROLE: &str = "executor";

/// How the tick thread waits for its deadline.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Wakeup {
    /// `clock_nanosleep` to the absolute deadline.
    Sleep,
    /// Sleep to this many µs before the deadline, then busy-poll the clock
    /// (less jitter, one core busy for that margin every tick).
    SleepThenSpin {
        /// Margin, µs.
        spin_us: u64,
    },
}

impl Wakeup {
    /// Each by its name: `sleep`, and `spin` (sleep to 200 µs before the
    /// deadline, then busy-poll).
    pub const ALL: [(&'static str, Self); 2] = [
        ("sleep", Self::Sleep),
        ("spin", Self::SleepThenSpin { spin_us: 200 }),
    ];

    /// Its name in [`Wakeup::ALL`] (`spin` for any margin).
    pub fn name(&self) -> &'static str {
        match self {
            Self::Sleep => "sleep",
            Self::SleepThenSpin { .. } => "spin",
        }
    }

    /// Its name in reports.
    pub fn describe(&self) -> String {
        match self {
            Wakeup::Sleep => "sleep (clock_nanosleep to the absolute deadline)".into(),
            Wakeup::SleepThenSpin { spin_us } => format!(
                "sleep then spin (clock_nanosleep to {spin_us} us before the deadline, then busy poll)"
            ),
        }
    }
}

/// How the executor process runs.
#[derive(Clone, Debug)]
pub struct RunConfig {
    /// What the run is, for its summary and recording: `run`, or `hil`
    /// when its peers are the mock base and arm started with it.
    pub runtime: Runtime,
    /// Service prefix.
    pub prefix: String,
    /// Method.
    pub method: Method,
    /// Executor settings.
    pub exec: ExecConfig,
    /// Planning budget as a fraction of T_step (`None`: the schedule's
    /// default).
    pub budget_fraction: Option<f64>,
    /// The run folder.
    pub out: PathBuf,
    /// Patrol start, monotonic ns (now when `None`).
    pub start_ns: Option<u64>,
    /// Give up after this long, s.
    pub max_s: f64,
    /// Real-time requests.
    pub realtime: RealTime,
    /// How the tick waits.
    pub wakeup: Wakeup,
    /// Busy-poll `<prefix>/bench/ping` on a thread of its own and measure
    /// iceoryx2's raw publish→receive latency (the benchmark's reference).
    pub ping: bool,
    /// No valid joint state for this long after the start: give up
    /// ([`StopCause::NoDriver`]), s.
    pub init_timeout_s: f64,
    /// A tick waking this long after the one before stops the run
    /// ([`StopCause::Stalled`]): the process was stopped or starved, and the
    /// arm driver went that long without a setpoint, ns.
    pub max_tick_gap_ns: u64,
    /// Write the Foxglove channels into the recording.
    pub foxglove: bool,
    /// Serve them live on this address too (needs `foxglove`).
    pub foxglove_live: Option<std::net::SocketAddr>,
    /// Fault injection for tests: panic on this thread this many seconds
    /// into the patrol.
    pub inject_panic: Option<(PanicSite, f64)>,
    /// Called on the tick thread with `true` when a tick's work starts
    /// (after its wake-up) and `false` when it ends: tests count the
    /// allocations in between.
    pub tick_probe: Option<fn(bool)>,
}

/// Where [`RunConfig::inject_panic`] panics.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum PanicSite {
    /// The tick thread, inside the loop.
    Tick,
    /// The planner worker.
    Worker,
    /// The recorder (after it closed its file).
    Recorder,
    /// The liveness watch.
    Watch,
}

impl PanicSite {
    /// Its name: tick, worker, recorder or watch.
    pub fn name(&self) -> &'static str {
        match self {
            Self::Tick => "tick",
            Self::Worker => "worker",
            Self::Recorder => "recorder",
            Self::Watch => "watch",
        }
    }

    /// By name: tick, worker, recorder or watch.
    pub fn parse(name: &str) -> Result<Self, RunError> {
        match name {
            "tick" => Ok(Self::Tick),
            "worker" => Ok(Self::Worker),
            "recorder" => Ok(Self::Recorder),
            "watch" => Ok(Self::Watch),
            _ => Err(RunError::Invalid(format!(
                "panic site `{name}`: allowed tick, worker, recorder, watch"
            ))),
        }
    }
}
