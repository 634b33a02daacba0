//! # lhvp-exec — the executor core
//!
//! One job: the loop that runs on the robot, as state machines that are
//! handed the time and their inputs. No IO, no process or service: the
//! runtimes (`lhvp-runtime`) drive it, and `lhvp-record` records and
//! replays it. The tick runs on the time it is given; the planner worker
//! alone reads the monotonic clock, to hold its plans to their budget.
//!
//! - [`tick::Core`]: a deterministic state machine called at a fixed rate
//!   with the time and the latest inputs; it validates them, runs the safety
//!   supervisor (`Init → Ready → Running ⇄ Holding → Faulted`), streams the
//!   adopted jerk-limited trajectory (or brakes), and checks every setpoint
//!   before it leaves.
//! - [`executor::Executor`]: the core plus the patrol — progress along the
//!   path from odometry, requests to and results from the planner worker,
//!   adoption at a tick named in advance, and the account of every view.
//!   Its [`Executor::tick`] allocates nothing, locks nothing, never blocks
//!   and never logs.
//! - [`worker`]: the planner thread and its wait-free handoff.
//! - [`pass`]: the motion of a view passed through while the base walks.
//! - [`telemetry`]: the tick's and the planner's latency histograms.

pub mod executor;
pub mod pass;
pub mod telemetry;
pub mod tick;
pub mod worker;

pub use executor::{
    CommittedView, Delivery, ExecCounters, ExecOutput, ExecutedView, Executor, PlanRequest,
    PlanResult, PlanStatus, Trigger, ViewEvent, ViewOutcome,
};
pub use tick::{Core, ExecConfig, FaultReason, HoldReason, Mode, Schedule, TickInput, TickOutput};
