//! `run.toml`: the settings of a real-clock run in a file, read and checked
//! into typed values (every key known, every value within its bounds, the
//! error naming the file and the key), and the one rule that lays them over
//! a command line's: a flag given wins over the file, the file over the
//! flag's default ([`layer`]).

use std::path::{Path, PathBuf};

use lhvp_exec::{ExecConfig, Schedule};
use lhvp_plan::Method;

use crate::ipc::Wakeup;

/// A run file that did not read, or a key of it that is not allowed.
#[derive(Debug, thiserror::Error)]
#[error("{file}: {why}")]
pub struct RunFileError {
    /// The file.
    pub file: String,
    /// What is wrong, naming the key and what is allowed.
    pub why: String,
}

/// `run.toml`, checked. Paths are resolved against the file's folder; a
/// scene is a file there, or else a built-in scene's name.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct RunFile {
    /// Service prefix.
    pub prefix: Option<String>,
    /// Scene: a file, or a built-in name.
    pub scene: Option<String>,
    /// Path name.
    pub path: Option<String>,
    /// Laps of the path.
    pub laps: Option<usize>,
    /// The first N steps only.
    pub steps: Option<usize>,
    /// Planning method.
    pub method: Option<Method>,
    /// robot.toml.
    pub robot: Option<PathBuf>,
    /// planner.toml.
    pub planner: Option<PathBuf>,
    /// Tick rate, Hz.
    pub tick_hz: Option<f64>,
    /// The base stops this long at each pose, s.
    pub stop_at_poses_s: Option<f64>,
    /// When each view is planned.
    pub schedule: Option<Schedule>,
    /// Pipelined: replan a capture farther than this from its view, rad.
    pub replan_deviation_rad: Option<f64>,
    /// How the tick waits.
    pub wakeup: Option<Wakeup>,
    /// The run folder.
    pub out: Option<PathBuf>,
    /// `[realtime] fifo_priority`.
    pub fifo_priority: Option<i32>,
    /// `[realtime] lock_memory`.
    pub lock_memory: Option<bool>,
    /// `[realtime] cpu`.
    pub cpu: Option<usize>,
    /// `[supervision]`.
    pub supervision: Supervision,
}

/// `[supervision]`: the thresholds of input and base supervision, checked
/// (a watchdog that never fires is not one); `ExecConfig`'s defaults where
/// omitted.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Supervision {
    /// Odometry older than this holds, ns.
    pub odom_timeout_ns: Option<u64>,
    /// Joint state older than this holds, ns.
    pub joints_timeout_ns: Option<u64>,
    /// No joint state for this long: the driver is dead, Faulted, ns.
    pub driver_dead_ns: Option<u64>,
    /// The base farther than this from the path holds, m.
    pub max_lateral_m: Option<f64>,
    /// Progress faster than this is a jump and holds, m/s.
    pub max_base_speed_mps: Option<f64>,
    /// A tick waking this long after the one before stops the run, ns.
    pub max_tick_gap_ns: Option<u64>,
}

impl Supervision {
    /// Laid over `c`.
    pub fn apply(&self, c: &mut ExecConfig) {
        let set = |to: &mut u64, v: Option<u64>| *to = v.unwrap_or(*to);
        set(&mut c.odom_timeout_ns, self.odom_timeout_ns);
        set(&mut c.joints_timeout_ns, self.joints_timeout_ns);
        set(&mut c.driver_dead_ns, self.driver_dead_ns);
        c.max_lateral_m = self.max_lateral_m.unwrap_or(c.max_lateral_m);
        c.max_base_speed_mps = self.max_base_speed_mps.unwrap_or(c.max_base_speed_mps);
    }
}

/// A setting from three sources: the flag's value when it was `given` on
/// the command line, else the file's, else the flag's default (`flag`).
pub fn layer<T>(flag: T, given: bool, file: Option<T>) -> T {
    match file {
        Some(v) if !given => v,
        _ => flag,
    }
}

#[derive(serde::Deserialize)]
#[serde(deny_unknown_fields)]
struct Raw {
    prefix: Option<String>,
    scene: Option<String>,
    path: Option<String>,
    laps: Option<usize>,
    steps: Option<usize>,
    method: Option<String>,
    robot: Option<PathBuf>,
    planner: Option<PathBuf>,
    tick_hz: Option<f64>,
    stop_at_poses_s: Option<f64>,
    schedule: Option<String>,
    replan_deviation_rad: Option<f64>,
    wakeup: Option<String>,
    out: Option<PathBuf>,
    realtime: Option<RawRealTime>,
    supervision: Option<RawSupervision>,
}

#[derive(serde::Deserialize)]
#[serde(deny_unknown_fields)]
struct RawRealTime {
    fifo_priority: Option<i32>,
    lock_memory: Option<bool>,
    cpu: Option<usize>,
}

#[derive(serde::Deserialize)]
#[serde(deny_unknown_fields)]
struct RawSupervision {
    odom_timeout_ms: Option<f64>,
    joints_timeout_ms: Option<f64>,
    driver_dead_ms: Option<f64>,
    max_lateral_m: Option<f64>,
    max_base_speed_mps: Option<f64>,
    max_tick_gap_ms: Option<f64>,
}

impl RunFile {
    /// Read and check `file`.
    pub fn read(file: &Path) -> Result<Self, RunFileError> {
        let err = |why: String| RunFileError {
            file: file.display().to_string(),
            why,
        };
        let text = std::fs::read_to_string(file).map_err(|e| err(format!("reading: {e}")))?;
        Self::parse(&text, file.parent().unwrap_or(Path::new("."))).map_err(err)
    }

    /// Check a run file's `text`; its paths are relative to `base`.
    pub fn parse(text: &str, base: &Path) -> Result<Self, String> {
        let raw: Raw = toml::from_str(text).map_err(|e| e.to_string().trim_end().to_string())?;
        let rel = |p: PathBuf| if p.is_absolute() { p } else { base.join(p) };
        let rt = raw.realtime.unwrap_or(RawRealTime {
            fifo_priority: None,
            lock_memory: None,
            cpu: None,
        });
        Ok(Self {
            prefix: raw.prefix,
            // A built-in name stays a name; a file is relative to the run
            // file.
            scene: raw.scene.map(|v| {
                let f = base.join(&v);
                if f.is_file() {
                    f.display().to_string()
                } else {
                    v
                }
            }),
            path: raw.path,
            laps: raw.laps,
            steps: raw.steps,
            method: raw
                .method
                .map(|v| named("method", &v, &Method::ALL))
                .transpose()?,
            robot: raw.robot.map(rel),
            planner: raw.planner.map(rel),
            tick_hz: raw.tick_hz,
            stop_at_poses_s: raw.stop_at_poses_s,
            schedule: raw
                .schedule
                .map(|v| named("schedule", &v, &Schedule::ALL.map(|s| (s.name(), s))))
                .transpose()?,
            replan_deviation_rad: raw.replan_deviation_rad,
            wakeup: raw
                .wakeup
                .map(|v| named("wakeup", &v, &Wakeup::ALL))
                .transpose()?,
            out: raw.out.map(rel),
            fifo_priority: rt.fifo_priority,
            lock_memory: rt.lock_memory,
            cpu: rt.cpu,
            supervision: raw
                .supervision
                .map(supervision)
                .transpose()?
                .unwrap_or_default(),
        })
    }
}

/// `v` of `key`, one of `allowed`'s names.
fn named<T: Copy>(key: &str, v: &str, allowed: &[(&str, T)]) -> Result<T, String> {
    allowed
        .iter()
        .find(|(n, _)| *n == v)
        .map(|(_, t)| *t)
        .ok_or_else(|| {
            let names: Vec<&str> = allowed.iter().map(|(n, _)| *n).collect();
            format!("{key} = \"{v}\": allowed: {}", names.join(", "))
        })
}

fn supervision(s: RawSupervision) -> Result<Supervision, String> {
    // `[supervision] key`'s value within (0, max].
    let bounded = |key: &str, v: Option<f64>, max: f64| -> Result<Option<f64>, String> {
        match v {
            Some(v) if !(v.is_finite() && v > 0.0 && v <= max) => Err(format!(
                "[supervision] {key} = {v}: allowed a number > 0 and at most {max}"
            )),
            v => Ok(v),
        }
    };
    let ns = |v: Option<f64>| v.map(|v| (v * 1e6).round() as u64);
    Ok(Supervision {
        odom_timeout_ns: ns(bounded("odom_timeout_ms", s.odom_timeout_ms, 10_000.0)?),
        joints_timeout_ns: ns(bounded("joints_timeout_ms", s.joints_timeout_ms, 10_000.0)?),
        driver_dead_ns: ns(bounded("driver_dead_ms", s.driver_dead_ms, 60_000.0)?),
        max_lateral_m: bounded("max_lateral_m", s.max_lateral_m, 10.0)?,
        max_base_speed_mps: bounded("max_base_speed_mps", s.max_base_speed_mps, 10.0)?,
        max_tick_gap_ns: ns(bounded("max_tick_gap_ms", s.max_tick_gap_ms, 10_000.0)?),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_flag_given_wins_over_the_file_and_the_file_over_the_default() {
        assert_eq!(layer(1, true, Some(2)), 1);
        assert_eq!(layer(1, false, Some(2)), 2);
        assert_eq!(layer(1, false, None), 1);
        assert_eq!(layer(1, true, None), 1);
    }

    #[test]
    fn every_key_is_read_into_its_type_and_paths_are_the_files_folders() {
        let text = r#"
prefix = "p"
scene = "linear"
path = "loop"
laps = 2
steps = 7
method = "nearest"
robot = "robot.toml"
planner = "/abs/planner.toml"
tick_hz = 250.0
stop_at_poses_s = 0.5
schedule = "at-boundary"
replan_deviation_rad = 0.1
wakeup = "spin"
out = "runs/x"
[realtime]
fifo_priority = 80
lock_memory = true
cpu = 1
[supervision]
odom_timeout_ms = 150
joints_timeout_ms = 120.5
driver_dead_ms = 900
max_lateral_m = 1.5
max_base_speed_mps = 2.5
max_tick_gap_ms = 300
"#;
        let f = RunFile::parse(text, Path::new("/cfg")).unwrap_or_else(|e| panic!("{e}"));
        let want = RunFile {
            prefix: Some("p".into()),
            scene: Some("linear".into()),
            path: Some("loop".into()),
            laps: Some(2),
            steps: Some(7),
            method: Some(Method::Nearest),
            robot: Some("/cfg/robot.toml".into()),
            planner: Some("/abs/planner.toml".into()),
            tick_hz: Some(250.0),
            stop_at_poses_s: Some(0.5),
            schedule: Some(Schedule::AtBoundary),
            replan_deviation_rad: Some(0.1),
            wakeup: Some(Wakeup::SleepThenSpin { spin_us: 200 }),
            out: Some("/cfg/runs/x".into()),
            fifo_priority: Some(80),
            lock_memory: Some(true),
            cpu: Some(1),
            supervision: Supervision {
                odom_timeout_ns: Some(150_000_000),
                joints_timeout_ns: Some(120_500_000),
                driver_dead_ns: Some(900_000_000),
                max_lateral_m: Some(1.5),
                max_base_speed_mps: Some(2.5),
                max_tick_gap_ns: Some(300_000_000),
            },
        };
        assert_eq!(f, want);
        let mut c = ExecConfig::default();
        f.supervision.apply(&mut c);
        assert_eq!(
            (c.odom_timeout_ns, c.joints_timeout_ns, c.driver_dead_ns),
            (150_000_000, 120_500_000, 900_000_000)
        );
        assert_eq!((c.max_lateral_m, c.max_base_speed_mps), (1.5, 2.5));
        // An empty file changes nothing.
        let empty = RunFile::parse("", Path::new("/cfg")).unwrap_or_else(|e| panic!("{e}"));
        assert_eq!(empty, RunFile::default());
        let mut d = ExecConfig::default();
        empty.supervision.apply(&mut d);
        assert_eq!(d, ExecConfig::default());
    }

    #[test]
    fn a_bad_key_or_value_is_refused_naming_it_and_what_is_allowed() {
        for (text, says) in [
            ("metod = \"lhvp\"", "metod"),
            ("method = \"fast\"", "method = \"fast\": allowed: lhvp"),
            (
                "wakeup = \"busy\"",
                "wakeup = \"busy\": allowed: sleep, spin",
            ),
            (
                "schedule = \"never\"",
                "schedule = \"never\": allowed: pipelined, at-boundary",
            ),
            ("laps = -1", "laps"),
            (
                "[supervision]\ndriver_dead_ms = 0",
                "[supervision] driver_dead_ms = 0: allowed a number > 0 and at most 60000",
            ),
            (
                "[supervision]\nmax_lateral_m = 11",
                "[supervision] max_lateral_m = 11: allowed a number > 0 and at most 10",
            ),
            (
                "[supervision]\nmax_tick_gap_ms = nan",
                "[supervision] max_tick_gap_ms = NaN",
            ),
            ("[realtime]\ncores = 2", "cores"),
        ] {
            let e = RunFile::parse(text, Path::new(".")).err();
            assert!(
                e.as_deref().is_some_and(|e| e.contains(says)),
                "{text:?}: {e:?}"
            );
        }
        let missing = RunFile::read(Path::new("/no/such/run.toml"));
        assert!(
            missing
                .as_ref()
                .is_err_and(|e| e.to_string().starts_with("/no/such/run.toml: reading")),
            "{missing:?}"
        );
    }
}
