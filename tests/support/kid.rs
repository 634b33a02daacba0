//! A child process owned by the test that started it: killed and reaped
//! when the guard is dropped, so a test that fails (a panic unwinds
//! through it) leaves no executor or mock running to load the next test.

#![allow(dead_code)]

use std::ops::{Deref, DerefMut};
use std::process::Child;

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
