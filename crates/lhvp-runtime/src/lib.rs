//! # lhvp-runtime — the executor's runtimes
//!
//! One job: run the executor core (`lhvp-exec`) against hardware, real or
//! mock, and leave a run folder.
//!
//! - [`sim`]: the manual-clock runtime with the mock hardware in one
//!   process, faster than real time and bit-for-bit repeatable.
//! - [`ipc`]: the real-clock runtime on iceoryx2 (through `lhvp-msgs`), and
//!   the mock base and mock arm as processes.
//! - [`run_folder`]: the run folder both write (summary, CSVs, plots, the
//!   recording).
//! - [`soak`]: the simulated patrol again and again with random faults.

pub mod ipc;
pub mod run_folder;
pub mod sim;
pub mod soak;
