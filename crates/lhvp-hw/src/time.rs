//! Monotonic time in nanoseconds.

/// A monotonic time stamp, nanoseconds since an arbitrary start.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub struct TimeNs(pub u64);

impl TimeNs {
    /// From seconds (negative and non-finite give 0).
    pub fn from_secs(s: f64) -> Self {
        if s.is_finite() && s > 0.0 {
            Self((s * 1e9).round() as u64)
        } else {
            Self(0)
        }
    }

    /// As seconds.
    pub fn secs(self) -> f64 {
        self.0 as f64 * 1e-9
    }

    /// `self − earlier`, 0 if `earlier` is later.
    pub fn since(self, earlier: Self) -> u64 {
        self.0.saturating_sub(earlier.0)
    }

    /// `self + ns`.
    pub fn plus_ns(self, ns: u64) -> Self {
        Self(self.0.saturating_add(ns))
    }
}
