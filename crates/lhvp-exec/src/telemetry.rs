//! Telemetry: HDR histograms of tick compute time, tick jitter, planner
//! time and plan lateness, and their percentiles for the summary.
//!
//! Histograms are sized once with fixed bounds, so recording a value is an
//! index and an add: allocation-free, usable on the tick.

use hdrhistogram::Histogram;
use serde::Serialize;

/// One latency histogram, in nanoseconds, 1 ns to 100 s at 3 significant
/// digits.
pub struct Latency {
    h: Histogram<u64>,
}

impl Default for Latency {
    fn default() -> Self {
        Self::new()
    }
}

impl Latency {
    /// Empty. Allocates here, once.
    pub fn new() -> Self {
        // The bounds are constants that hdrhistogram accepts.
        let h = Histogram::new_with_bounds(1, 100_000_000_000, 3)
            .unwrap_or_else(|_| Histogram::new(3).unwrap_or_else(|_| unreachable!()));
        Self { h }
    }

    /// Record one value, ns (clamped into the bounds). Allocation-free.
    pub fn record(&mut self, ns: u64) {
        self.h.saturating_record(ns.max(1));
    }

    /// Add another histogram's samples.
    pub fn merge(&mut self, other: &Latency) {
        let _ = self.h.add(&other.h);
    }

    /// Samples recorded.
    pub fn count(&self) -> u64 {
        self.h.len()
    }

    /// Percentiles, µs; `None` when empty.
    pub fn percentiles(&self) -> Option<Percentiles> {
        if self.h.is_empty() {
            return None;
        }
        let us = |v: u64| v as f64 / 1000.0;
        Some(Percentiles {
            count: self.h.len(),
            p50_us: us(self.h.value_at_quantile(0.5)),
            p99_us: us(self.h.value_at_quantile(0.99)),
            p999_us: us(self.h.value_at_quantile(0.999)),
            max_us: us(self.h.max()),
        })
    }
}

/// Percentiles of a latency histogram.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, serde::Deserialize)]
pub struct Percentiles {
    /// Samples.
    pub count: u64,
    /// Median, µs.
    pub p50_us: f64,
    /// 99th percentile, µs.
    pub p99_us: f64,
    /// 99.9th percentile, µs.
    pub p999_us: f64,
    /// Largest, µs.
    pub max_us: f64,
}

impl std::fmt::Display for Percentiles {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let v = |us: f64| {
            if us >= 1000.0 {
                format!("{:.1} ms", us / 1000.0)
            } else {
                format!("{us:.1} µs")
            }
        };
        write!(
            f,
            "p50 {}  p99 {}  p99.9 {}  max {}  (n = {})",
            v(self.p50_us),
            v(self.p99_us),
            v(self.p999_us),
            v(self.max_us),
            self.count
        )
    }
}

/// The run's histograms.
#[derive(Default)]
pub struct Telemetry {
    /// Compute time of each tick, ns.
    pub tick_compute: Latency,
    /// Lateness of each tick's start against its deadline, ns (real clock
    /// only; on a manual clock there is no jitter to measure).
    pub tick_jitter: Latency,
    /// Planner time per request (views and motion), ns.
    pub planner: Latency,
    /// How far past its budget each plan took, ns (plans within budget are
    /// not recorded here).
    pub plan_lateness: Latency,
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn percentiles_follow_the_samples() {
        let mut l = Latency::new();
        assert!(l.percentiles().is_none());
        for v in 1..=1000u64 {
            l.record(v * 1000);
        }
        let p = l.percentiles().unwrap_or_else(|| panic!("samples"));
        assert_eq!(p.count, 1000);
        assert!((p.p50_us - 500.0).abs() < 1.0, "{p}");
        assert!((p.p99_us - 990.0).abs() < 1.0, "{p}");
        assert!((p.max_us - 1000.0).abs() < 1.0, "{p}");
        let mut m = Latency::new();
        m.record(5_000_000);
        m.merge(&l);
        assert_eq!(m.count(), 1001);
        assert!(
            m.percentiles()
                .is_some_and(|p| (p.max_us - 5000.0).abs() < 5.0)
        );
    }
}
