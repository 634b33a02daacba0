//! # lhvp-exec — the executor
//!
//! One job: the loop that runs on the robot. Built so far is its core, the
//! [`tick::Core`]: a deterministic state machine called at a fixed rate with
//! the time and the latest inputs, that validates them, runs the safety
//! supervisor (`Init → Ready → Running ⇄ Holding → Faulted`), streams the
//! adopted jerk-limited trajectory (or brakes), checks every setpoint before
//! it leaves, and raises camera triggers. It allocates nothing, locks
//! nothing, never blocks and never logs; trajectories are computed off the
//! tick into a preallocated slot and adopted at a tick named in advance.
//!
//! Next: the planner worker thread and its handoff, telemetry, recording
//! (MCAP) and replay, and the simulation and iceoryx2 runtimes.

pub mod executor;
pub mod record;
pub mod replay;
pub mod run_folder;
pub mod sim;
pub mod telemetry;
pub mod tick;
pub mod wire;
pub mod worker;

pub use executor::{
    Delivery, ExecCounters, ExecOutput, ExecutedView, Executor, PlanRequest, PlanResult,
    PlanStatus, Trigger, ViewEvent, ViewOutcome,
};
pub use tick::{Core, ExecConfig, FaultReason, HoldReason, Mode, TickInput, TickOutput};
