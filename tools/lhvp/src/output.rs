//! Where the command line's words go, and what its exit status says.
//!
//! - Results a person reads go to stdout through [`out!`]; under `--json`
//!   the one JSON document takes stdout, and those lines go to stderr.
//! - Warnings and diagnostics go to stderr through `tracing`
//!   (`-q`: errors only, `-v`: debug, `-vv`: trace; `RUST_LOG` wins).
//! - Errors say which exit status they are ([`Status`]): a plain error is
//!   bad input (2) unless an IO or IPC failure is among its causes (1).

use std::sync::atomic::{AtomicBool, Ordering};

static JSON: AtomicBool = AtomicBool::new(false);
static QUIET: AtomicBool = AtomicBool::new(false);

/// A line of human output: stdout, or stderr under `--json`.
macro_rules! out {
    () => { $crate::output::line(format_args!("")) };
    ($($t:tt)*) => { $crate::output::line(format_args!($($t)*)) };
}
pub(crate) use out;

pub(crate) fn line(args: std::fmt::Arguments<'_>) {
    if JSON.load(Ordering::Relaxed) {
        eprintln!("{args}");
    } else {
        println!("{args}");
    }
}

/// `--json`: stdout holds the one document [`json`] prints.
pub(crate) fn set_json(on: bool) {
    JSON.store(on, Ordering::Relaxed);
}

/// Print the command's JSON document on stdout, when asked for one.
pub(crate) fn json(v: &serde_json::Value) {
    if JSON.load(Ordering::Relaxed) {
        println!(
            "{}",
            serde_json::to_string_pretty(v).unwrap_or_else(|e| format!("{{\"error\": \"{e}\"}}"))
        );
    }
}

/// Diagnostics on stderr: warnings by default, `-q` errors only, each
/// `-v` a level more; `RUST_LOG` overrides.
pub(crate) fn init_tracing(verbose: u8, quiet: bool) {
    use tracing_subscriber::EnvFilter;
    QUIET.store(quiet, Ordering::Relaxed);
    let level = match (quiet, verbose) {
        (true, _) => "error",
        (false, 0) => "warn",
        (false, 1) => "info",
        (false, 2) => "debug",
        _ => "trace",
    };
    let filter = EnvFilter::try_from_default_env().unwrap_or_else(|_| EnvFilter::new(level));
    let _ = tracing_subscriber::fmt()
        .with_env_filter(filter)
        .with_writer(std::io::stderr)
        // Colours for a terminal only: a log file or a pipe gets plain text.
        .with_ansi(std::io::IsTerminal::is_terminal(&std::io::stderr()))
        .with_target(false)
        .without_time()
        .try_init();
}

/// A progress bar on stderr (`len` steps; a spinner when 0), hidden
/// under `-q` and when stderr is not a terminal (indicatif's rule).
pub(crate) fn progress(len: u64, template: &str) -> indicatif::ProgressBar {
    if QUIET.load(Ordering::Relaxed) {
        return indicatif::ProgressBar::hidden();
    }
    let bar = if len == 0 {
        indicatif::ProgressBar::new_spinner()
    } else {
        indicatif::ProgressBar::new(len)
    };
    bar.set_draw_target(indicatif::ProgressDrawTarget::stderr());
    bar.set_style(
        indicatif::ProgressStyle::with_template(template)
            .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
    );
    if len == 0 {
        bar.enable_steady_tick(std::time::Duration::from_millis(100));
    }
    bar
}

/// A line of human output above a progress bar (or alone, when the bar is
/// hidden: indicatif would drop it).
pub(crate) fn above(bar: &indicatif::ProgressBar, line: String) {
    if bar.is_hidden() {
        self::line(format_args!("{line}"));
    } else if JSON.load(Ordering::Relaxed) {
        bar.suspend(|| eprintln!("{line}"));
    } else {
        bar.println(line);
    }
}

/// The exit statuses of `lhvp`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Status {
    /// 1: the run failed (IO, IPC, a process died).
    Failure = 1,
    /// 2: usage or bad input (a flag, a file, a config key).
    BadInput = 2,
    /// 3: a check failed: a setpoint beyond a limit, a replay that is not
    /// bit-identical, a claim that does not hold, a soak that failed.
    CheckFailed = 3,
}

/// An error that names its exit status.
#[derive(Debug)]
pub(crate) struct Coded {
    pub code: i32,
    pub message: String,
}

impl std::fmt::Display for Coded {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.message)
    }
}

impl std::error::Error for Coded {}

/// An error with this status.
pub(crate) fn coded(status: Status, message: impl Into<String>) -> anyhow::Error {
    anyhow::Error::new(Coded {
        code: status as i32,
        message: message.into(),
    })
}

/// An error with an exit status of its own (another process's, passed
/// through).
pub(crate) fn with_code(code: i32, message: impl Into<String>) -> anyhow::Error {
    anyhow::Error::new(Coded {
        code,
        message: message.into(),
    })
}

/// A check failed (exit 3).
macro_rules! check_failed {
    ($($t:tt)*) => { return Err($crate::output::coded($crate::output::Status::CheckFailed, format!($($t)*))) };
}
pub(crate) use check_failed;

/// The run failed (exit 1).
macro_rules! failed {
    ($($t:tt)*) => { return Err($crate::output::coded($crate::output::Status::Failure, format!($($t)*))) };
}
pub(crate) use failed;

/// The exit status an error stands for.
pub(crate) fn status_of(e: &anyhow::Error) -> i32 {
    for c in e.chain() {
        if let Some(c) = c.downcast_ref::<Coded>() {
            return c.code;
        }
    }
    let runtime = e.chain().any(|c| {
        c.is::<std::io::Error>()
            || c.downcast_ref::<lhvp_runtime::patrol::RunError>()
                .is_some_and(|r| {
                    matches!(
                        r,
                        lhvp_runtime::patrol::RunError::Ipc(_)
                            | lhvp_runtime::patrol::RunError::Io { .. }
                            | lhvp_runtime::patrol::RunError::Record(_)
                            | lhvp_runtime::patrol::RunError::Thread(_)
                            | lhvp_runtime::patrol::RunError::Failed(_)
                    )
                })
    });
    if runtime {
        Status::Failure as i32
    } else {
        Status::BadInput as i32
    }
}
