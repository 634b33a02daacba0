//! A child process owned by the test that started it: killed and reaped
//! when the guard is dropped, so a test that fails (a panic unwinds
//! through it) leaves no executor or mock running to load the next test.

#![allow(dead_code)]

use std::ops::{Deref, DerefMut};
use std::process::{Child, Output};
use std::time::{Duration, Instant};

/// A [`Child`] that is killed on drop unless it was taken back with
/// [`Kid::into_inner`].
pub struct Kid(Option<Child>);

impl Kid {
    /// Own `c`.
    pub fn new(c: Child) -> Self {
        Self(Some(c))
    }

    /// The child, no longer killed on drop (for `wait_with_output`).
    pub fn into_inner(mut self) -> Child {
        self.0.take().unwrap_or_else(|| panic!("child taken twice"))
    }

    /// Wait for the child to exit, at most `limit`; after that, kill it and
    /// panic with its output, naming it `what`.
    pub fn wait_for(self, limit: Duration, what: &str) -> Output {
        let mut c = self.into_inner();
        let t0 = Instant::now();
        while matches!(c.try_wait(), Ok(None)) {
            if t0.elapsed() > limit {
                let _ = c.kill();
                let o = c.wait_with_output().unwrap_or_else(|e| panic!("{e}"));
                panic!(
                    "{what} still running after {limit:?}:\n{}{}",
                    String::from_utf8_lossy(&o.stdout),
                    String::from_utf8_lossy(&o.stderr)
                );
            }
            std::thread::sleep(Duration::from_millis(10));
        }
        c.wait_with_output().unwrap_or_else(|e| panic!("{e}"))
    }
}

impl Deref for Kid {
    type Target = Child;
    fn deref(&self) -> &Child {
        self.0.as_ref().unwrap_or_else(|| panic!("child taken"))
    }
}

impl DerefMut for Kid {
    fn deref_mut(&mut self) -> &mut Child {
        self.0.as_mut().unwrap_or_else(|| panic!("child taken"))
    }
}

impl Drop for Kid {
    fn drop(&mut self) {
        if let Some(mut c) = self.0.take() {
            let _ = c.kill();
            let _ = c.wait();
        }
    }
}
