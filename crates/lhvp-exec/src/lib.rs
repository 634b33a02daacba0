//! # lhvp-exec — the executor
//!
//! One job: the loop that runs on the robot.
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
//! - [`telemetry`], [`wire`], [`record`], [`replay`]: histograms, the exact
//!   binary encoding, MCAP recording off the tick, and bit-identical replay.
//! - [`sim`] and [`run_folder`]: the manual-clock runtime with the mock
//!   hardware, and the run folder it writes.
//! - [`ipc`]: the real-clock runtime on iceoryx2 (through `lhvp-msgs`), and
//!   the mock base and mock arm as processes.
//! - [`soak`]: the simulated patrol again and again with random faults.
//!
//! The tick thread's allocator is `lhvp-tick-alloc`'s.

pub mod executor;
pub mod ipc;
pub mod pass;
pub mod record;
pub mod replay;
pub mod run_folder;
pub mod sim;
pub mod soak;
pub mod telemetry;
pub mod tick;
pub mod wire;
pub mod worker;

pub use executor::{
    CommittedView, Delivery, ExecCounters, ExecOutput, ExecutedView, Executor, PlanRequest,
    PlanResult, PlanStatus, Trigger, ViewEvent, ViewOutcome,
};
pub use tick::{Core, ExecConfig, FaultReason, HoldReason, Mode, Schedule, TickInput, TickOutput};
