//! Soak: the simulated patrol again and again with randomised faults in
//! the mock hardware, until a number of ticks, checking what must hold
//! every time — no setpoint beyond a limit (the mock arm's independent
//! check), every transient fault recovered from (the patrol finishes,
//! nothing latched), every driver death latched as `Faulted DriverDead` —
//! and that memory stays flat. The same for the real clock: the schedule
//! of process faults (`lhvp soak --real-s`, which injects them into the
//! HIL processes) and the judgement of what the executor did about each.

use std::io::Cursor;

use lhvp_hw::{ArmFault, BaseFault};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::Serialize;

use crate::patrol::{Patrol, RunError};
use crate::sim::{SimConfig, SimSinks, run_sim};
use lhvp_exec::telemetry::{Latency, Percentiles};
use lhvp_exec::tick::{FaultReason, Mode};

/// One patrol of a soak.
#[derive(Clone, Debug, Serialize)]
pub struct SoakPatrol {
    /// Its index.
    pub index: u64,
    /// The faults injected, in words.
    pub faults: Vec<String>,
    /// Ticks run.
    pub ticks: u64,
    /// Setpoints beyond a limit (must be 0).
    pub violations: usize,
    /// What was expected at the end: `recovered` or `latched`.
    pub expected: &'static str,
    /// Mode and fault at the end.
    pub ended: String,
    /// The expectation held.
    pub ok: bool,
    /// Resident memory after it, KiB.
    pub rss_kib: u64,
}

/// The whole soak.
#[derive(Clone, Debug, Serialize)]
pub struct SoakReport {
    /// Patrols run.
    pub patrols: u64,
    /// Ticks run in all.
    pub ticks: u64,
    /// Faults injected in all.
    pub faults: u64,
    /// Patrols with a transient fault only, all recovered.
    pub recovered: u64,
    /// Patrols with a driver death, latched.
    pub latched: u64,
    /// Patrols whose end was not the expected one (must be 0).
    pub unexpected: u64,
    /// Setpoints beyond a limit in all (must be 0).
    pub violations: u64,
    /// Resident memory after the first patrol and after the last, KiB.
    pub rss_start_kib: u64,
    /// See `rss_start_kib`.
    pub rss_end_kib: u64,
    /// Resident memory after the first patrol that ran to its end (one
    /// that latched early has not yet used all a patrol uses), KiB.
    pub rss_baseline_kib: u64,
    /// The most it reached after that, KiB.
    pub rss_max_after_baseline_kib: u64,
    /// `rss_max_after_baseline_kib - rss_baseline_kib`: flat when at most
    /// [`FLAT_WITHIN_KIB`].
    pub rss_growth_kib: u64,
    /// Tick compute over every patrol.
    pub tick_compute: Option<Percentiles>,
    /// Wall time, s.
    pub wall_s: f64,
    /// The seed.
    pub seed: u64,
}

/// How far resident memory may rise after the first patrol, KiB: a long
/// run is flat when within it (a soak fails otherwise).
pub const FLAT_WITHIN_KIB: u64 = 1024;

/// Resident memory of this process, KiB (0 where /proc is not there).
pub fn rss_kib() -> u64 {
    rss_kib_of("self")
}

/// Resident memory of process `pid` (a number, or `self`), KiB (0 where it
/// cannot be read).
pub fn rss_kib_of(pid: &str) -> u64 {
    std::fs::read_to_string(format!("/proc/{pid}/statm"))
        .ok()
        .and_then(|s| s.split_whitespace().nth(1)?.parse::<u64>().ok())
        .map(|pages| pages * (rustix::param::page_size() as u64) / 1024)
        .unwrap_or(0)
}

/// The faults of patrol `index`: one to three transient ones at random
/// times in its first `span_s` seconds — the base's feed stale, NaN, or
/// jumping; the arm reporting NaN — and, one patrol in six, the arm driver
/// dying for good.
fn draw_faults(rng: &mut ChaCha8Rng, span_s: f64, cfg: &mut SimConfig) -> (Vec<String>, bool) {
    let mut words = Vec::new();
    let n = rng.random_range(1..=3);
    for slot in 0..n {
        let at = rng.random_range(2.0..span_s.max(2.5));
        let kind = rng.random_range(0..4);
        match kind {
            0 => {
                let d = rng.random_range(0.2..1.0);
                cfg.base_faults[slot] = Some((at, at + d, BaseFault::Stale));
                words.push(format!("base stale {d:.2} s at {at:.1} s"));
            }
            1 => {
                let d = rng.random_range(0.1..0.5);
                cfg.base_faults[slot] = Some((at, at + d, BaseFault::NaN));
                words.push(format!("base NaN {d:.2} s at {at:.1} s"));
            }
            2 => {
                let dx = rng.random_range(0.5..1.5);
                cfg.base_faults[slot] = Some((at, at + 0.3, BaseFault::Jump(dx)));
                words.push(format!("base jump {dx:.2} m for 0.3 s at {at:.1} s"));
            }
            _ => {
                let d = rng.random_range(0.05..0.3);
                cfg.arm_faults[slot] = Some((at, at + d, ArmFault::NaN));
                words.push(format!("arm NaN {d:.2} s at {at:.1} s"));
            }
        }
    }
    let dies = rng.random_range(0..6) == 0;
    if dies {
        let at = rng.random_range(2.0..span_s.max(2.5));
        cfg.arm_faults[3] = Some((at, f64::MAX, ArmFault::Stall));
        words.push(format!("arm driver dies at {at:.1} s"));
    }
    (words, dies)
}

/// Run patrols with faults drawn from `seed` until `ticks` ticks, calling
/// `each` after every patrol.
pub fn soak_sim(
    patrol: &Patrol,
    base: &SimConfig,
    ticks: u64,
    seed: u64,
    each: &mut dyn FnMut(&SoakPatrol),
) -> Result<SoakReport, RunError> {
    let t0 = std::time::Instant::now();
    let span_s = patrol.path.length_m() / patrol.params.v_base_mps;
    let mut report = SoakReport {
        patrols: 0,
        ticks: 0,
        faults: 0,
        recovered: 0,
        latched: 0,
        unexpected: 0,
        violations: 0,
        rss_start_kib: 0,
        rss_end_kib: 0,
        rss_baseline_kib: 0,
        rss_max_after_baseline_kib: 0,
        rss_growth_kib: 0,
        tick_compute: None,
        wall_s: 0.0,
        seed,
    };
    let mut compute = Latency::new();
    let mut index = 0u64;
    let mut rss = AfterFirstFull::default();
    while report.ticks < ticks {
        let mut rng = ChaCha8Rng::seed_from_u64(seed ^ index.wrapping_mul(0x9e37_79b9_7f4a_7c15));
        let mut cfg = SimConfig {
            base_faults: [None; 4],
            arm_faults: [None; 4],
            ..*base
        };
        let (faults, dies) = draw_faults(&mut rng, span_s, &mut cfg);
        let sinks = SimSinks {
            mcap: Cursor::new(Vec::new()),
            setpoints: None,
            camera_poses: None,
            metadata: Default::default(),
            start_unix_ns: 0,
            foxglove: None,
        };
        let run = run_sim(patrol, &cfg, sinks)?;
        compute.merge(&run.telemetry.tick_compute);
        let latched = run.final_mode == Mode::Faulted && run.fault == FaultReason::DriverDead;
        let ok = if dies {
            latched
        } else {
            // Recovered: nothing latched, and every base pose's view fell
            // due (the patrol got to its end).
            run.final_mode != Mode::Faulted && run.views.len() + 1 >= run.poses.len()
        };
        let p = SoakPatrol {
            index,
            faults,
            ticks: run.ticks,
            violations: run.violations.len(),
            expected: if dies { "latched" } else { "recovered" },
            ended: format!("{:?} {:?}", run.final_mode, run.fault),
            ok,
            rss_kib: rss_kib(),
        };
        report.patrols += 1;
        report.ticks += run.ticks;
        report.faults += p.faults.len() as u64;
        report.violations += p.violations as u64;
        if !ok {
            report.unexpected += 1;
        } else if dies {
            report.latched += 1;
        } else {
            report.recovered += 1;
        }
        if index == 0 {
            report.rss_start_kib = p.rss_kib;
        }
        report.rss_end_kib = p.rss_kib;
        rss.push(p.rss_kib, ok && !dies);
        each(&p);
        index += 1;
    }
    (
        report.rss_baseline_kib,
        report.rss_max_after_baseline_kib,
        report.rss_growth_kib,
    ) = growth(&rss.0);
    report.tick_compute = compute.percentiles();
    report.wall_s = t0.elapsed().as_secs_f64();
    Ok(report)
}

/// Resident memory after each patrol, from the first that ran to its end
/// (one that latched early has not yet used all a patrol uses).
#[derive(Debug, Default)]
struct AfterFirstFull(Vec<u64>);

impl AfterFirstFull {
    fn push(&mut self, kib: u64, ran_to_end: bool) {
        if ran_to_end || !self.0.is_empty() {
            self.0.push(kib);
        }
    }
}

/// Of resident-memory samples in time order, the first (the baseline), the
/// most after it, and how far that is above the first (0 when below), KiB.
pub fn growth(samples: &[u64]) -> (u64, u64, u64) {
    let Some(&first) = samples.first() else {
        return (0, 0, 0);
    };
    let max = samples.iter().copied().max().unwrap_or(first);
    (first, max, max.saturating_sub(first))
}

/// A fault done to a HIL process in the real-clock soak.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum ProcessFault {
    /// The arm driver stopped (SIGSTOP, then SIGCONT) for `s`, shorter than
    /// the driver-dead timeout: the arm holds on stale joint state and
    /// resumes.
    ArmStall {
        /// Seconds stopped.
        s: f64,
    },
    /// The base stopped for `s`: the arm holds on stale odometry and
    /// resumes.
    BaseStall {
        /// Seconds stopped.
        s: f64,
    },
    /// The base killed (SIGKILL) and a new one started `after_s` later: the
    /// arm holds (BaseDead), the new writer is resynchronised, it resumes.
    BaseRestart {
        /// Seconds without a base.
        after_s: f64,
    },
    /// The arm driver stopped for `s`, longer than the driver-dead timeout:
    /// Faulted (DriverDead), latched, the arm braked to rest, the run ends
    /// (exit 3).
    ArmDies {
        /// Seconds stopped.
        s: f64,
    },
}

impl ProcessFault {
    /// Seconds from its start until the process is back (or would be).
    pub fn duration_s(&self) -> f64 {
        match *self {
            Self::ArmStall { s } | Self::BaseStall { s } | Self::ArmDies { s } => s,
            Self::BaseRestart { after_s } => after_s,
        }
    }
}

/// A fault at a time into the patrol.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Injection {
    /// Seconds after the patrol's start.
    pub at_s: f64,
    /// The fault.
    pub fault: ProcessFault,
}

/// The real-clock soak's schedule over a patrol of `span_s` seconds:
/// transient faults (arm stall, base stall, base restart) 8–20 s apart from
/// 10 s in, each stall shorter than `driver_dead_s`, and last, 8 s before
/// the end, the arm driver stopping for good (twice `driver_dead_s` plus a
/// second), which must latch.
pub fn draw_process_faults(seed: u64, span_s: f64, driver_dead_s: f64) -> Vec<Injection> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let end = span_s - 8.0;
    let mut out = Vec::new();
    let mut at = 10.0;
    while at + 8.0 < end {
        let fault = match rng.random_range(0..3) {
            0 => ProcessFault::ArmStall {
                s: rng.random_range(0.2..0.8) * driver_dead_s,
            },
            1 => ProcessFault::BaseStall {
                s: rng.random_range(0.2..1.5),
            },
            _ => ProcessFault::BaseRestart {
                after_s: rng.random_range(0.2..1.0),
            },
        };
        out.push(Injection { at_s: at, fault });
        at += rng.random_range(8.0..20.0);
    }
    out.push(Injection {
        at_s: end,
        fault: ProcessFault::ArmDies {
            s: 2.0 * driver_dead_s + 1.0,
        },
    });
    out
}

/// A status the executor published, seconds after the patrol's start.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SeenStatus {
    /// When it was received.
    pub t_s: f64,
    /// `Mode` as on the wire.
    pub mode: u8,
    /// `FaultReason` as on the wire.
    pub fault: u8,
}

/// What the executor did about one injection.
#[derive(Clone, Debug, Serialize)]
pub struct Judged {
    /// The injection.
    pub injection: Injection,
    /// Seconds from the fault to the first Holding (or, for `ArmDies`,
    /// Faulted) status after it.
    pub reacted_after_s: Option<f64>,
    /// Seconds from the process being back to the first Running status
    /// (transient faults).
    pub resumed_after_s: Option<f64>,
    /// Recovered or latched as specified.
    pub ok: bool,
}

/// Judge each injection from the statuses seen: a transient fault must
/// bring a Holding status between its start and a second after its end,
/// then a Running one before the next injection, and never a Faulted one;
/// the driver's death must bring Faulted (DriverDead) no sooner than
/// `driver_dead_s` after the stop, no later than a second after that.
pub fn judge(injections: &[Injection], seen: &[SeenStatus], driver_dead_s: f64) -> Vec<Judged> {
    let (holding, running, faulted) = (
        Mode::Holding as u8,
        Mode::Running as u8,
        Mode::Faulted as u8,
    );
    let driver_dead = FaultReason::DriverDead as u8;
    injections
        .iter()
        .enumerate()
        .map(|(i, inj)| {
            let back = inj.at_s + inj.fault.duration_s();
            let next = injections.get(i + 1).map_or(f64::INFINITY, |n| n.at_s);
            let first = |from: f64, to: f64, want: &dyn Fn(&SeenStatus) -> bool| {
                seen.iter()
                    .find(|s| s.t_s >= from && s.t_s < to && want(s))
                    .map(|s| s.t_s - from)
            };
            if let ProcessFault::ArmDies { .. } = inj.fault {
                let reacted = first(inj.at_s, f64::INFINITY, &|s| s.mode == faulted);
                let ok = seen
                    .iter()
                    .find(|s| s.t_s >= inj.at_s && s.mode == faulted)
                    .is_some_and(|s| s.fault == driver_dead)
                    && reacted
                        .is_some_and(|r| r >= driver_dead_s - 0.05 && r <= driver_dead_s + 1.0);
                return Judged {
                    injection: *inj,
                    reacted_after_s: reacted,
                    resumed_after_s: None,
                    ok,
                };
            }
            let reacted = first(inj.at_s, back + 1.0, &|s| s.mode == holding);
            let resumed = first(back, next, &|s| s.mode == running);
            let never_faulted = !seen
                .iter()
                .any(|s| s.t_s >= inj.at_s && s.t_s < next && s.mode == faulted);
            Judged {
                injection: *inj,
                reacted_after_s: reacted,
                resumed_after_s: resumed,
                ok: reacted.is_some() && resumed.is_some() && never_faulted,
            }
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn st(t_s: f64, mode: Mode, fault: FaultReason) -> SeenStatus {
        SeenStatus {
            t_s,
            mode: mode as u8,
            fault: fault as u8,
        }
    }

    #[test]
    fn growth_is_from_the_first_full_patrol_to_the_most_after_it() {
        assert_eq!(growth(&[]), (0, 0, 0));
        assert_eq!(growth(&[500, 300, 400]), (500, 500, 0), "below the first");
        assert_eq!(growth(&[500, 900, 700]), (500, 900, 400));
        let mut rss = AfterFirstFull::default();
        for (kib, full) in [
            (100, false),
            (120, false),
            (200, true),
            (150, false),
            (260, false),
        ] {
            rss.push(kib, full);
        }
        assert_eq!(rss.0, [200, 150, 260]);
        assert_eq!(growth(&rss.0), (200, 260, 60));
    }

    #[test]
    fn the_schedule_is_seeded_spaced_and_ends_with_the_drivers_death() {
        let a = draw_process_faults(7, 600.0, 0.5);
        assert_eq!(a, draw_process_faults(7, 600.0, 0.5));
        assert_ne!(a, draw_process_faults(8, 600.0, 0.5));
        assert!(a.len() > 25, "{}", a.len());
        assert!(a.windows(2).all(|w| w[1].at_s - w[0].at_s >= 8.0));
        let Some((last, transient)) = a.split_last() else {
            panic!("an empty schedule")
        };
        assert!(matches!(last.fault, ProcessFault::ArmDies { s } if s > 1.0));
        assert!((last.at_s - 592.0).abs() < 1e-9);
        for i in transient {
            if let ProcessFault::ArmStall { s } = i.fault {
                assert!(s < 0.5);
            }
            assert!(!matches!(i.fault, ProcessFault::ArmDies { .. }));
        }
    }

    #[test]
    fn a_transient_fault_must_hold_then_run_and_a_death_must_latch_in_time() {
        use FaultReason::{DriverDead, None as NoFault};
        use Mode::{Faulted, Holding, Running};
        let inj = [
            Injection {
                at_s: 10.0,
                fault: ProcessFault::BaseStall { s: 0.5 },
            },
            Injection {
                at_s: 20.0,
                fault: ProcessFault::ArmDies { s: 2.0 },
            },
        ];
        let good = [
            st(9.0, Running, NoFault),
            st(10.2, Holding, NoFault),
            st(12.0, Running, NoFault),
            st(20.55, Faulted, DriverDead),
        ];
        let j = judge(&inj, &good, 0.5);
        assert!(j.iter().all(|j| j.ok), "{j:?}");
        assert!(j[0].reacted_after_s.is_some_and(|s| (s - 0.2).abs() < 1e-9));
        assert!(j[0].resumed_after_s.is_some_and(|s| (s - 1.5).abs() < 1e-9));
        // Never resumed: not as specified.
        let stuck = [st(10.2, Holding, NoFault), st(20.55, Faulted, DriverDead)];
        assert!(!judge(&inj, &stuck, 0.5)[0].ok);
        // Never held (the fault went unnoticed).
        let unseen = [st(12.0, Running, NoFault), st(20.55, Faulted, DriverDead)];
        assert!(!judge(&inj, &unseen, 0.5)[0].ok);
        // Faulted too soon, or for another reason, or not at all.
        for bad in [
            st(20.1, Faulted, DriverDead),
            st(20.55, Faulted, FaultReason::LimitViolation),
            st(20.55, Holding, NoFault),
        ] {
            let seen = [good[0], good[1], good[2], bad];
            assert!(!judge(&inj, &seen, 0.5)[1].ok, "{bad:?}");
        }
    }
}
