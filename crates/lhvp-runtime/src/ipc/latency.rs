//! What the executor process measured beyond the summary: `latency.json`.

use lhvp_exec::telemetry::Percentiles;
use serde::Serialize;

/// What the executor process measured beyond the summary.
#[derive(Clone, Debug, Default, Serialize)]
pub struct RunLatency {
    /// Wake-up method of the tick.
    pub wakeup: String,
    /// Tick start against its deadline.
    pub tick_jitter: Option<Percentiles>,
    /// Tick compute.
    pub tick_compute: Option<Percentiles>,
    /// Odometry publish to the first setpoint publish that used it.
    pub e2e_odometry: Option<Percentiles>,
    /// Joint-state publish to the first setpoint publish that used it.
    pub e2e_joint_state: Option<Percentiles>,
    /// Ticks more than one period late.
    pub deadline_misses: u64,
    /// The longest time between two ticks' wake-ups, ns.
    pub max_tick_gap_ns: u64,
    /// Time from the liveness watch seeing the arm driver dead to Faulted,
    /// ms (if it died).
    pub driver_death_to_fault_ms: Option<f64>,
    /// When the executor went Faulted, CLOCK_MONOTONIC ns (0: never).
    pub faulted_at_ns: u64,
    /// Setpoints sent to the arm, the brake's included.
    pub setpoints_sent: u64,
    /// Of those, the rows in `setpoints.csv` (fewer only when the file's
    /// last line says where and why it ends).
    pub setpoints_in_file: u64,
    /// Brake setpoints published after the executor went Faulted, the last
    /// of them at rest.
    pub fault_brake_setpoints: u64,
    /// From Faulted to the brake's last setpoint (at rest), ms.
    pub fault_to_rest_ms: Option<f64>,
    /// Setpoints published once the fault brake had reached rest (must be 0).
    pub published_after_rest: u64,
    /// The executor's resident memory at the patrol's start, KiB (sampled
    /// off the tick, once a second, by the liveness watch).
    pub rss_at_start_kib: u64,
    /// The most it reached after that, KiB: flat when within a MiB of
    /// `rss_at_start_kib`.
    pub rss_max_kib: u64,
    /// Tick records the recorder could not take (ring full).
    pub recording_dropped: u64,
    /// iceoryx2's raw publish→receive latency between the mock arm and the
    /// executor processes (busy-polling receiver), if measured: in the
    /// seconds before the patrol starts, so the busy poll does not disturb
    /// the patrol's own figures.
    pub ipc_raw: Option<Percentiles>,
    /// Tick rate, Hz.
    pub tick_hz: f64,
    /// Odometry payloads rejected by validation (non-finite, sequence
    /// backwards, from the future).
    pub rejected_odometry: u64,
    /// Joint-state payloads rejected (also: wrong joint count).
    pub rejected_joint_state: u64,
    /// Times the odometry writer restarted (a new publisher on the stream;
    /// resynchronised, its sequence started afresh).
    pub restarts_odometry: u64,
    /// Times the joint-state writer restarted.
    pub restarts_joint_state: u64,
    /// Receive errors from iceoryx2 on the tick's subscribers.
    pub receive_errors: u64,
    /// Allocations on the tick thread its pool could not serve (0 when the
    /// binary installs `lhvp_tick_alloc::TickAlloc`, as `lhvp` does).
    pub tick_alloc_fallbacks: u64,
    /// Why streaming ended ([`StopCause`]).
    pub stop_cause: String,
    /// The exit status that says so.
    pub exit_code: i32,
}
