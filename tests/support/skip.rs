//! Tests that need what not every machine gives (root for a mount, strace
//! with ptrace rights): where it is missing they say so and pass, naming
//! themselves on the test run's own standard error (not the captured
//! output, which a passing test's is not shown), unless
//! `LHVP_REQUIRE_ALL_TESTS=1` is set, as CI sets it: then a missing
//! requirement fails the test.

#![allow(dead_code)]

use std::io::Write as _;

/// The variable that turns a skip into a failure.
pub const REQUIRE_ALL: &str = "LHVP_REQUIRE_ALL_TESTS";

/// Whether `test` can run: `Ok(())` from `needs`, or it is skipped (true
/// returned to the caller, which returns) with the reason shown; panics
/// instead when [`REQUIRE_ALL`] is `1`.
pub fn skipped(test: &str, needs: Result<(), String>) -> bool {
    let Err(why) = needs else {
        return false;
    };
    if std::env::var(REQUIRE_ALL).is_ok_and(|v| v == "1") {
        panic!("{test} cannot run ({why}), and {REQUIRE_ALL}=1 requires every test to");
    }
    let _ = writeln!(
        std::io::stderr().lock(),
        "SKIPPED {test}: {why} (set {REQUIRE_ALL}=1 to make this a failure)"
    );
    true
}

/// Root, for a mount.
pub fn root() -> Result<(), String> {
    root_to("mount a tmpfs")
}

/// Root, to do `what`.
pub fn root_to(what: &str) -> Result<(), String> {
    if rustix::process::geteuid().is_root() {
        Ok(())
    } else {
        Err(format!("needs root (to {what})"))
    }
}

/// strace on the PATH.
pub fn strace() -> Result<(), String> {
    match std::process::Command::new("strace").arg("-V").output() {
        Ok(o) if o.status.success() => Ok(()),
        Ok(o) => Err(format!("strace -V failed: {}", o.status)),
        Err(e) => Err(format!("needs strace (Debian's package strace): {e}")),
    }
}
