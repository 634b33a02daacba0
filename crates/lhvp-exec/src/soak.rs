//! Soak: the simulated patrol again and again with randomised faults in
//! the mock hardware, until a number of ticks, checking what must hold
//! every time — no setpoint beyond a limit (the mock arm's independent
//! check), every transient fault recovered from (the patrol finishes,
//! nothing latched), every driver death latched as `Faulted DriverDead` —
//! and that memory stays flat.

use std::io::Cursor;

use lhvp_hw::{ArmFault, BaseFault};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::Serialize;

use crate::sim::{Patrol, SimConfig, SimError, SimSinks, run_sim};
use crate::telemetry::{Latency, Percentiles};
use crate::tick::{FaultReason, Mode};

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
    /// Resident memory after the first quarter of the patrols (the
    /// allocator's arenas for the per-patrol threads are then in place),
    /// and the most it reached after that, KiB: flat when the second is
    /// not above the first by more than a patrol's recording.
    pub rss_warm_kib: u64,
    /// See `rss_warm_kib`.
    pub rss_max_after_warm_kib: u64,
    /// Tick compute over every patrol.
    pub tick_compute: Option<Percentiles>,
    /// Wall time, s.
    pub wall_s: f64,
    /// The seed.
    pub seed: u64,
}

/// Resident memory of this process, KiB (0 where /proc is not there).
pub fn rss_kib() -> u64 {
    std::fs::read_to_string("/proc/self/statm")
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
) -> Result<SoakReport, SimError> {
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
        rss_warm_kib: 0,
        rss_max_after_warm_kib: 0,
        tick_compute: None,
        wall_s: 0.0,
        seed,
    };
    let mut compute = Latency::new();
    let mut index = 0u64;
    let mut rss = Vec::new();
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
        rss.push(p.rss_kib);
        each(&p);
        index += 1;
    }
    let warm = rss.len() / 4;
    report.rss_warm_kib = rss.get(warm).copied().unwrap_or(0);
    report.rss_max_after_warm_kib = rss[warm..].iter().copied().max().unwrap_or(0);
    report.tick_compute = compute.percentiles();
    report.wall_s = t0.elapsed().as_secs_f64();
    Ok(report)
}
