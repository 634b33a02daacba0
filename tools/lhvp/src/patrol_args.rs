//! What the real-clock commands share: the patrol every process of a HIL
//! setup walks, the schedule of its views, the stop signals and the exit.

use std::path::PathBuf;
use std::sync::Arc;
use std::sync::atomic::{AtomicUsize, Ordering};

use anyhow::{Context, Result, bail};
use clap::Args;
use lhvp_runtime::patrol::{Patrol, PatrolSpec};

/// What every process of a HIL setup shares.
#[derive(Args, Clone, Debug)]
pub struct Common {
    /// A scene file, or a built-in scene name (triangle, linear).
    #[arg(long, default_value = "triangle")]
    pub(crate) scene: String,
    /// The base path, by name.
    #[arg(long, default_value = "zigzag")]
    pub(crate) path: String,
    /// Walk the path this many times over (a long patrol from a short
    /// path); before --steps.
    #[arg(long, default_value_t = 1)]
    pub(crate) laps: usize,
    /// Walk only the first N steps of the path (N base poses after the start).
    #[arg(long)]
    pub(crate) steps: Option<usize>,
    /// Robot config (robot.toml, or the folder holding it); the built-in Spot when omitted.
    #[arg(long)]
    pub(crate) robot: Option<PathBuf>,
    /// Planner settings (config/planner.toml); the built-in defaults when omitted.
    #[arg(long)]
    pub(crate) planner: Option<PathBuf>,
    /// Service prefix (two robots on one host need two prefixes).
    #[arg(long, default_value = "lhvp")]
    pub(crate) prefix: String,
    /// Patrol start, CLOCK_MONOTONIC ns (now when omitted); `lhvp hil`
    /// gives all three processes the same.
    #[arg(long)]
    pub(crate) start_ns: Option<u64>,
    /// Candidates per step (M).
    #[arg(long)]
    pub(crate) candidates: Option<usize>,
    /// Executor tick rate, Hz (100 ..= 1000).
    #[arg(long, default_value_t = 500.0)]
    pub(crate) tick_hz: f64,
    /// The base stands still this many seconds at every base pose (0: it
    /// never stops); the planner gives the arm T_step + S to move.
    #[arg(long, default_value_t = 0.0, value_name = "S")]
    pub(crate) stop_at_poses: f64,
}

impl Common {
    /// `lhvp SUB` with the flags every process of the setup shares.
    pub(crate) fn command(&self, sub: &str) -> Vec<String> {
        let mut v = vec![sub.to_string()];
        v.extend(self.args());
        v
    }

    pub(crate) fn args(&self) -> Vec<String> {
        let mut v = vec![
            "--scene".into(),
            self.scene.clone(),
            "--path".into(),
            self.path.clone(),
            "--prefix".into(),
            self.prefix.clone(),
            "--tick-hz".into(),
            self.tick_hz.to_string(),
            "--stop-at-poses".into(),
            self.stop_at_poses.to_string(),
            "--laps".into(),
            self.laps.to_string(),
        ];
        if let Some(n) = self.steps {
            v.extend(["--steps".into(), n.to_string()]);
        }
        if let Some(r) = &self.robot {
            v.extend(["--robot".into(), r.display().to_string()]);
        }
        if let Some(c) = &self.planner {
            v.extend(["--planner".into(), c.display().to_string()]);
        }
        if let Some(s) = self.start_ns {
            v.extend(["--start-ns".into(), s.to_string()]);
        }
        if let Some(m) = self.candidates {
            v.extend(["--candidates".into(), m.to_string()]);
        }
        v
    }

    pub(crate) fn patrol(&self) -> Result<Patrol> {
        if !(100.0..=1000.0).contains(&self.tick_hz) {
            bail!("--tick-hz {}: allowed 100 ..= 1000", self.tick_hz);
        }
        let mut p = Patrol::load(&PatrolSpec {
            scene: self.scene.clone(),
            path: self.path.clone(),
            robot: self.robot.clone(),
            planner: self.planner.clone(),
        })?;
        if let Some(m) = self.candidates {
            if !(1..=MAX_CANDIDATES).contains(&m) {
                bail!("--candidates {m}: allowed 1 ..= {MAX_CANDIDATES}");
            }
            p.params.max_candidates = m;
        }
        p.set_stop_at_poses(self.stop_at_poses)?;
        if !(1..=MAX_LAPS).contains(&self.laps) {
            bail!(
                "--laps {}: allowed 1 ..= {MAX_LAPS} (a longer patrol: a longer path)",
                self.laps
            );
        }
        p.path = p.path.repeated(self.laps);
        if let Some(n) = self.steps {
            if n == 0 {
                bail!("--steps 0: allowed 1 or more");
            }
            p.path = p.path.truncated(n as f64 * p.params.spacing_m());
        }
        Ok(p)
    }

    pub(crate) fn patrol_s(&self, p: &Patrol) -> f64 {
        let poses = (p.path.length_m() / p.params.spacing_m()).ceil();
        p.path.length_m() / p.params.v_base_mps + poses * p.params.stop_s
    }
}

/// The most laps a patrol may walk: set up in about a second, a patrol
/// of days.
const MAX_LAPS: usize = 10_000;

/// The most candidates per step, as the planner file allows.
const MAX_CANDIDATES: usize = 1_000_000;

/// Set by `hil` for its children: its process id.
pub(crate) const PARENT_ENV: &str = "LHVP_HIL_PARENT";

/// A child of `hil` asks for SIGTERM when `hil` dies (and stops at once if
/// it already has).
fn follow_parent(stop: &AtomicUsize) {
    let Some(parent) = std::env::var(PARENT_ENV)
        .ok()
        .and_then(|v| v.parse::<i32>().ok())
    else {
        return;
    };
    let _ = rustix::process::set_parent_process_death_signal(Some(rustix::process::Signal::TERM));
    if rustix::process::getppid().map(|p| p.as_raw_nonzero().get()) != Some(parent) {
        stop.store(signal_hook::consts::SIGTERM as usize, Ordering::Release);
    }
}

/// The number of a signal of SIGINT, SIGTERM, SIGHUP and SIGQUIT that
/// arrived (0 until one does): each asks for a clean stop, the arm braked to
/// rest, everything written. The runtimes read it once, at the first.
pub(crate) fn stop_flag() -> Result<Arc<AtomicUsize>> {
    use signal_hook::consts::{SIGHUP, SIGINT, SIGQUIT, SIGTERM};
    let stop = Arc::new(AtomicUsize::new(0));
    for sig in [SIGINT, SIGTERM, SIGHUP, SIGQUIT] {
        signal_hook::flag::register_usize(sig, Arc::clone(&stop), sig as usize)
            .context("installing signal handlers")?;
    }
    follow_parent(&stop);
    Ok(stop)
}

/// When the executor plans each view (`lhvp run`, `hil` and `sim`).
#[derive(clap::Args, Clone, Debug)]
pub struct ScheduleArgs {
    /// When each view is planned: pipelined (while the arm travels to the
    /// view before; the arm has the whole step) or at-boundary (when the
    /// base reaches a pose; the arm has the step less the planning budget).
    #[arg(long, default_value = "pipelined", value_parser = crate::choices::ScheduleArg::parser())]
    pub schedule: lhvp_exec::Schedule,
    /// Pipelined: a view captured with the measured arm farther than this
    /// from its committed configuration (largest joint difference) is
    /// replanned from the measured state, rad.
    #[arg(long, default_value_t = lhvp_exec::ExecConfig::default().replan_deviation_rad)]
    pub replan_deviation_rad: f64,
}

impl ScheduleArgs {
    /// Set `exec`'s schedule, or say which value is out of range.
    pub fn apply(&self, exec: &mut lhvp_exec::ExecConfig) -> Result<()> {
        let d = self.replan_deviation_rad;
        if !(d.is_finite() && (0.0..=std::f64::consts::PI).contains(&d)) {
            bail!(
                "--replan-deviation-rad {d} (run file: replan_deviation_rad): allowed 0 ..= π rad"
            );
        }
        exec.schedule = self.schedule;
        exec.replan_deviation_rad = d;
        Ok(())
    }
}

/// Leave with `code` once everything printed is out.
pub(crate) fn exit_with(code: i32) -> Result<()> {
    if code == 0 {
        return Ok(());
    }
    use std::io::Write;
    let _ = std::io::stdout().flush();
    let _ = std::io::stderr().flush();
    std::process::exit(code)
}

/// The recording's Foxglove channels, and serving them live (`run`, `hil`
/// and `sim`).
#[derive(clap::Args, Clone, Debug)]
pub struct FoxgloveArgs {
    /// Also serve the Foxglove channels live on a local WebSocket, from
    /// the recorder's thread (never the tick): open the address in
    /// Foxglove (Open connection → Foxglove WebSocket).
    #[arg(long, value_name = "HOST:PORT", num_args = 0..=1,
          default_missing_value = "127.0.0.1:8765")]
    pub foxglove: Option<std::net::SocketAddr>,
    /// Leave the Foxglove channels out of recording.mcap (only the replay
    /// channels: a smaller file, which Foxglove cannot show).
    #[arg(long, conflicts_with = "foxglove")]
    pub no_foxglove_channels: bool,
}

impl FoxgloveArgs {
    /// The same flags for a process this one starts.
    pub fn command(&self) -> Vec<String> {
        let mut v = Vec::new();
        if let Some(a) = self.foxglove {
            v.push(format!("--foxglove={a}"));
        }
        if self.no_foxglove_channels {
            v.push("--no-foxglove-channels".into());
        }
        v
    }
}
