//! # lhvp-runtime — the executor's runtimes
//!
//! One job: run the executor core (`lhvp-exec`) against hardware, real or
//! mock, and leave a run folder.
//!
//! - [`patrol`]: what both runtimes share — the patrol, the executor's
//!   setup from it, what a run did, why a run could not be set up or run.
//! - [`sim`]: the manual-clock runtime with the mock hardware in one
//!   process, faster than real time and bit-for-bit repeatable.
//! - [`ipc`]: the real-clock runtime on iceoryx2 (through `lhvp-msgs`), and
//!   the mock base and mock arm as processes.
//! - [`run_folder`]: the run folder both write (summary, CSVs, plots, the
//!   recording); [`summary`]: its `summary.json`, typed, and its one
//!   writer.
//! - [`run_file`]: `run.toml`, typed and checked, and the rule that lays
//!   it over a command line's flags.
//! - [`soak`]: the simulated patrol again and again with random faults.
//! - [`supervise`]: the processes of a real-clock setup started and stopped
//!   in the order that keeps the arm safe, and an outside observer on the
//!   bus.
//! - [`bus`], [`validate`], [`clock`]: the iceoryx2 side of the real-clock
//!   runtime on `lhvp-msgs`' contract — the node, the services opened with
//!   their one quality of service, the role a process claims — the
//!   validation of every payload from a peer into the executor's domain
//!   values (the only way in), and the monotonic clock.

pub mod bus;
pub mod clock;
pub mod foxglove;
pub mod ipc;
pub mod patrol;
pub mod run_file;
pub mod run_folder;
pub mod sim;
pub mod soak;
pub mod summary;
pub mod supervise;
pub mod validate;

pub use bus::Bus;
pub use clock::monotonic_ns;
pub use validate::{Reject, Rejected, Validator};
