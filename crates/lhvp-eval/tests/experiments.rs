//! The experiment grid, the determinism of a run (for any thread count)
//! and the claims the report decides.

// A test reads as one story, from its setup to its last check.
#![allow(clippy::too_many_lines)]

use lhvp_eval::experiments::{
    EvalConfig, Experiment, Over, RunResult, RunSpec, distinct_runs, evaluators, run_all, run_one,
    runs,
};
use lhvp_eval::report::report;
use lhvp_plan::{IgWeighting, Method};

/// The quick grid under the per-target weighting: the coverage study then
/// has a row of the paper's gain (`voxels`, the default) beside it, and the
/// claims of both are decided.
fn quick() -> EvalConfig {
    EvalConfig {
        ig_weighting: IgWeighting::PerTarget,
        ..EvalConfig::quick()
    }
}

/// The paper's grid, as [`quick`].
fn paper() -> EvalConfig {
    EvalConfig {
        ig_weighting: IgWeighting::PerTarget,
        ..EvalConfig::paper()
    }
}

#[test]
fn under_the_papers_gain_the_coverage_study_has_no_second_row() {
    // The default weighting is the paper's: its runs are the study's own,
    // and none is added under another.
    assert_eq!(EvalConfig::quick().ig_weighting, IgWeighting::Voxels);
    let all = runs(&EvalConfig::quick());
    assert!(all.iter().all(|r| r.ig_weighting == "voxels"));
    // 12 fewer than under per-target: 2 seeds x 2 layouts x 3 paths.
    assert_eq!(all.len() + 12, runs(&quick()).len());
    // A run's label (its folder's name) names a weighting only when it is
    // not the default, and tells every run of a grid from the others.
    assert!(all.iter().all(|r| !r.label().contains("weighting")));
    for grid in [all, runs(&quick())] {
        let mut specs: Vec<&RunSpec> = Vec::new();
        for r in &grid {
            if !specs.contains(&r) {
                specs.push(r);
            }
        }
        let labels: std::collections::BTreeSet<String> = specs.iter().map(|r| r.label()).collect();
        assert_eq!(labels.len(), specs.len());
    }
    assert!(
        runs(&quick())
            .iter()
            .any(|r| r.label().ends_with("weighting per-target"))
    );
}

#[test]
fn the_grid_is_every_cell_over_every_seed() {
    let paper = paper();
    let all = runs(&paper);
    let count = |e: Experiment| all.iter().filter(|r| r.experiment == e).count();
    // 2 layouts x 3 paths x (3 methods + lhvp under the paper's gain);
    // 2 x 2; 2 x (4 + 4 + 3); 2 x 3 x 2; 2; 2 x 3 x 2 methods x 2 T_step.
    assert_eq!(count(Experiment::Coverage), 5 * 24);
    assert_eq!(
        all.iter()
            .filter(|r| r.experiment == Experiment::Coverage && r.ig_weighting == "voxels")
            .count(),
        5 * 6
    );
    assert_eq!(count(Experiment::Realworld), 5 * 24);
    assert!(
        all.iter()
            .filter(|r| r.experiment == Experiment::Realworld)
            .all(|r| r.v_base_mps == 0.35
                && r.v_eef_mps == 0.65
                && r.registration_m == 0.04
                && [1.0, 2.0].contains(&r.t_step_s)
                && ["lhvp", "nearest"].contains(&r.method))
    );
    assert_eq!(count(Experiment::Ablation), 5 * 4);
    assert_eq!(count(Experiment::Params), 5 * 22);
    assert_eq!(count(Experiment::Stopping), 5 * 12);
    assert_eq!(count(Experiment::Patrols), 5 * 2);
    assert!(
        all.iter()
            .filter(|r| r.experiment == Experiment::Patrols)
            .all(|r| r.patrols == 3)
    );
    assert!(paper.seeds.len() >= 5);
    // --only picks experiments; images alone runs the lhvp rows it needs.
    let only = EvalConfig {
        only: vec![Experiment::Images],
        ..quick()
    };
    let r = runs(&only);
    assert_eq!(r.len(), 2 * 2 * 3);
    assert!(r.iter().all(|s| s.method == "lhvp"));
}

fn tiny() -> EvalConfig {
    let mut c = quick();
    c.max_candidates = 60;
    c.coverage.pixel_stride = 16;
    c.coverage.density_per_m2 = 300.0;
    c.layouts = vec!["linear".into()];
    c
}

#[test]
fn a_setting_two_experiments_share_runs_once_and_both_get_its_result() {
    // The quick grid: 100 runs, of which the ablation's lhvp (4), the params
    // sweep's defaults (12) and the stopping experiment's no-stop runs (12)
    // are coverage-study runs again.
    assert_eq!(runs(&quick()).len(), 100);
    assert_eq!(distinct_runs(&runs(&quick())), 72);
    let cfg = EvalConfig {
        seeds: vec![0],
        paths: vec!["zigzag".into()],
        only: vec![Experiment::Ablation, Experiment::Stopping],
        ..tiny()
    };
    let specs = runs(&cfg);
    assert_eq!((specs.len(), distinct_runs(&specs)), (4, 3));
    let out = std::env::temp_dir().join(format!("lhvp-eval-share-{}", std::process::id()));
    let started = std::sync::atomic::AtomicUsize::new(0);
    let got = run_all(&cfg, &out, &|_, _| {
        started.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
    })
    .unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(started.into_inner(), 4, "every spec is reported");
    assert_eq!(
        got.iter().map(|r| &r.spec).collect::<Vec<_>>(),
        specs.iter().collect::<Vec<_>>()
    );
    // The ablation's lhvp and the stopping experiment's no-stop run are the
    // same setting: one result, each under its own spec, and it is what a
    // run of its own gives.
    let pick = |e: Experiment, method: &str, stop: f64| {
        got.iter()
            .find(|r| r.spec.experiment == e && r.spec.method == method && r.spec.stop_s == stop)
            .unwrap_or_else(|| panic!("no {e:?} {method} {stop}"))
    };
    let (a, b) = (
        pick(Experiment::Ablation, "lhvp", 0.0),
        pick(Experiment::Stopping, "lhvp", 0.0),
    );
    assert_eq!(a.dirs, b.dirs, "one run folder");
    assert_eq!(
        (a.all_images, a.viewpoint_images, a.views),
        (b.all_images, b.viewpoint_images, b.views)
    );
    let evs = evaluators(&cfg).unwrap_or_else(|e| panic!("{e}"));
    let alone = run_one(&b.spec, &cfg, &evs["linear"], &out.join("alone"))
        .unwrap_or_else(|e| panic!("{e}"));
    assert_eq!((alone.all_images, alone.views), (b.all_images, b.views));
    // The stop changes the run.
    assert_ne!(
        pick(Experiment::Stopping, "lhvp", cfg.stop_s).patrol_s,
        b.patrol_s
    );
    let _ = std::fs::remove_dir_all(&out);
}

#[test]
fn a_run_gives_the_same_result_again_and_for_any_thread_count() {
    let cfg = tiny();
    let spec = runs(&EvalConfig {
        only: vec![Experiment::Patrols],
        ..cfg.clone()
    })
    .remove(0);
    assert_eq!(spec.patrols, 2);
    let evs = evaluators(&cfg).unwrap_or_else(|e| panic!("{e}"));
    let ev = &evs["linear"];
    let out = std::env::temp_dir().join(format!("lhvp-eval-det-{}", std::process::id()));
    let go = |threads: usize, sub: &str| {
        rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap_or_else(|e| panic!("{e}"))
            .install(|| run_one(&spec, &cfg, ev, &out.join(sub)))
            .unwrap_or_else(|e| panic!("{e}"))
    };
    let (a, b) = (go(1, "a"), go(2, "b"));
    // Everything but where it was written and how long the planner took
    // on the wall clock (which it is measured to show).
    let strip = |r: &RunResult| RunResult {
        dirs: vec![],
        planner_ms: None,
        ..r.clone()
    };
    assert!(
        a.planner_ms
            .is_some_and(|[p50, p99]| 0.0 < p50 && p50 <= p99)
    );
    assert_eq!(strip(&a), strip(&b));
    // The second patrol starts from what the first saw: coverage grows.
    assert_eq!(a.after_patrol.len(), 2);
    assert!(
        a.after_patrol[1] > a.after_patrol[0],
        "{:?}",
        a.after_patrol
    );
    assert!(a.all_images.mean >= a.viewpoint_images.mean);
    assert!(a.views[0] > 0 && a.patrol_s > 10.0);
    let _ = std::fs::remove_dir_all(&out);
}

#[test]
fn the_lookaheads_window_and_beam_reach_its_runs() {
    // A window of one view and a beam of one is greedy: its one member is
    // greedy's own, drawn and chosen as greedy does. A longer window, a
    // wider beam and fewer candidates for the beam's other members plan
    // otherwise.
    let cfg = EvalConfig {
        seeds: vec![0],
        paths: vec!["zigzag".into()],
        only: vec![Experiment::Coverage],
        methods: vec![Method::Lhvp, Method::LhvpLookahead],
        ..tiny()
    };
    let specs = runs(&cfg);
    let spec = |method: &str| {
        specs
            .iter()
            .find(|s| s.method == method)
            .unwrap_or_else(|| panic!("no {method}"))
            .clone()
    };
    let evs = evaluators(&cfg).unwrap_or_else(|e| panic!("{e}"));
    let ev = &evs["linear"];
    let out = std::env::temp_dir().join(format!("lhvp-eval-window-{}", std::process::id()));
    let go = |c: &EvalConfig, method: &str, sub: &str| {
        let r = run_one(&spec(method), c, ev, &out.join(sub)).unwrap_or_else(|e| panic!("{e}"));
        (r.all_images.mean, r.viewpoint_images.mean, r.views)
    };
    let one = EvalConfig {
        window: 1,
        beam_width: 1,
        ..cfg.clone()
    };
    let greedy = go(&cfg, "lhvp", "greedy");
    assert_eq!(go(&one, "lhvp-lookahead", "one"), greedy);
    let longer = EvalConfig {
        window: 2,
        beam_width: 2,
        ..cfg.clone()
    };
    let w2 = go(&longer, "lhvp-lookahead", "longer");
    assert_ne!(w2, greedy);
    // A beam of one is greedy over any window.
    let narrow = EvalConfig {
        beam_width: 1,
        ..longer.clone()
    };
    assert_eq!(go(&narrow, "lhvp-lookahead", "narrow"), greedy);
    // And the window alone changes it: W 3 with the same beam plans
    // otherwise again.
    let w3 = EvalConfig {
        window: 3,
        ..longer.clone()
    };
    assert_ne!(go(&w3, "lhvp-lookahead", "w3"), w2);
    // Fewer candidates for the members but greedy's: otherwise again.
    let fewer = EvalConfig {
        beam_candidates: Some(cfg.max_candidates / 4),
        ..longer.clone()
    };
    assert_ne!(go(&fewer, "lhvp-lookahead", "fewer"), w2);
    let _ = std::fs::remove_dir_all(&out);
}

fn result(method: &'static str, path: &str, mean: f64) -> RunResult {
    let cfg = quick();
    let mut spec = runs(&cfg).remove(0);
    spec.method = method;
    spec.path = path.into();
    let o = Over {
        mean,
        max: mean,
        min: mean,
    };
    RunResult {
        spec,
        all_images: o,
        viewpoint_images: Over {
            mean: mean / 2.0,
            ..o
        },
        after_patrol: vec![mean],
        per_asset: Default::default(),
        views: [10, 10, 0, 0, 0],
        patrol_s: 40.0,
        planner_voxel_model: 0.3,
        max_late_s: 0.0,
        zero_gain: 0,
        kept_fraction: 0.6,
        planner_ms: Some([300.0, 500.0]),
        dirs: vec![],
        over_time: vec![(0.0, 0.0), (10.0, mean)],
        gazes: vec![[0.0, 0.0, 1.0, 1.0]],
        footprints: vec![vec![[0.0, 0.0], [1.0, 0.0], [1.0, 1.0]]],
    }
}

/// Every run of a one-layout, one-path quick grid, with the figures `f`
/// gives its spec: (all images, viewpoint images, patrol time).
fn synthetic(cfg: &EvalConfig, f: impl Fn(&RunSpec) -> (f64, f64, f64)) -> Vec<RunResult> {
    runs(cfg)
        .into_iter()
        .map(|spec| {
            let (all, vp, t) = f(&spec);
            let mut r = result("lhvp", "zigzag", all);
            r.viewpoint_images.mean = vp;
            r.patrol_s = t;
            r.spec = spec;
            r
        })
        .collect()
}

fn one_cell() -> EvalConfig {
    EvalConfig {
        layouts: vec!["triangle".into()],
        paths: vec!["zigzag".into()],
        only: Experiment::ALL.iter().map(|(_, e)| *e).collect(),
        ..quick()
    }
}

/// The figures of a grid on which every claim holds.
fn nominal(s: &RunSpec) -> (f64, f64, f64) {
    let all = match (s.experiment, s.method) {
        (Experiment::Coverage, "nearest") => 0.5,
        (Experiment::Realworld, "nearest") => 0.4,
        (Experiment::Ablation, "lhvp-nofilter") => 0.55,
        (Experiment::Params, _) => 0.7 - 0.1 * s.v_base_mps,
        (Experiment::Stopping, _) if s.stop_s > 0.0 => 0.62,
        _ => 0.6,
    };
    let vp: f64 = if s.method == "lhvp-nofilter" {
        0.3
    } else {
        0.5
    };
    let t = if s.stop_s > 0.0 { 50.0 } else { 40.0 };
    (all, vp.min(all), t)
}

/// The binary's verdict on the claim whose text has `words`.
fn verdict(cfg: &EvalConfig, rs: &[RunResult], words: &str) -> bool {
    let (md, claims) = report(cfg, rs, 1.0);
    let c: Vec<_> = claims.iter().filter(|c| c.claim.contains(words)).collect();
    assert_eq!(c.len(), 1, "{words}: {claims:?}\n{md}");
    c[0].holds
}

#[test]
fn every_claim_rule_holds_on_one_grid_and_not_on_another() {
    let cfg = one_cell();
    let ok = synthetic(&cfg, nominal);
    let (md, claims) = report(&cfg, &ok, 1.0);
    assert!(md.contains("| lhvp | zigzag | triangle |"), "{md}");
    assert!(
        md.contains("78.2% (91.5%, 59.3%)"),
        "the paper's number beside"
    );
    assert_eq!(claims.len(), 9, "{claims:?}");
    assert!(claims.iter().all(|c| c.holds), "{claims:?}");
    // The by-construction check is a sanity line, not a claim.
    assert!(
        claims
            .iter()
            .all(|c| !c.claim.contains("viewpoint images only"))
    );
    assert!(md.contains("in 38 of 38 runs"), "{md}");

    // Each rule broken alone: only its own verdict turns.
    type Break = fn(&RunSpec, (f64, f64, f64)) -> (f64, f64, f64);
    let cases: [(&str, Break); 9] = [
        (
            "LHVP covers more than see-nearest on every layout and path",
            |s, (a, v, t)| {
                let a = if s.experiment == Experiment::Coverage
                    && s.method == "lhvp"
                    && s.ig_weighting != "voxels"
                {
                    0.45
                } else {
                    a
                };
                (a, v.min(a), t)
            },
        ),
        ("(the paper's gain", |s, (a, v, t)| {
            let a = if s.experiment == Experiment::Coverage && s.ig_weighting == "voxels" {
                0.45
            } else {
                a
            };
            (a, v.min(a), t)
        }),
        ("real-world", |s, (a, v, t)| {
            let a = match (s.experiment, s.method, s.t_step_s) {
                (Experiment::Realworld, "lhvp", 1.0) => 0.35,
                _ => a,
            };
            (a, v.min(a), t)
        }),
        // The shortest step 1.1 points below the longest.
        ("shorter T_step", |s, (a, v, t)| {
            let a = match (s.experiment, s.t_step_s) {
                (Experiment::Params, 1.0) => 0.639,
                (Experiment::Params, 2.0) if s.v_base_mps == 0.5 && s.v_eef_mps == 0.4 => 0.65,
                _ => a,
            };
            (a, v, t)
        }),
        // The fastest end effector 1.1 points below the slowest.
        ("faster end effector", |s, (a, v, t)| {
            let a = match (s.experiment, s.v_eef_mps) {
                (Experiment::Params, 0.2) => 0.65,
                (Experiment::Params, 0.4) if s.v_base_mps == 0.5 && s.t_step_s == 2.0 => 0.639,
                _ => a,
            };
            (a, v, t)
        }),
        ("(all images)", |s, (a, v, t)| {
            let a = if s.method == "lhvp-nofilter" { 0.65 } else { a };
            (a, v, t)
        }),
        ("(viewpoint images)", |s, (a, v, t)| {
            let v = if s.method == "lhvp-nofilter" { 0.52 } else { v };
            (a, v, t)
        }),
        // The slowest base 1.1 points below the fastest: more than the
        // one point the rule allows.
        ("slower base", |s, (a, v, t)| {
            let a = match (s.experiment, s.v_base_mps) {
                (Experiment::Params, 0.25) => 0.589,
                (Experiment::Params, 1.0) => 0.6,
                _ => a,
            };
            (a, v, t)
        }),
        // Stopping: 0.8 in 50 s is 1.6 %/s against 0.6 in 40 s, 1.5 %/s.
        ("not stopping", |s, (a, v, t)| {
            let a = if s.experiment == Experiment::Stopping && s.stop_s > 0.0 {
                0.8
            } else {
                a
            };
            (a, v, t)
        }),
    ];
    for (words, brk) in cases {
        let bad = synthetic(&cfg, |s| brk(s, nominal(s)));
        assert!(!verdict(&cfg, &bad, words), "{words} should not hold");
        for (other, _) in cases.iter().filter(|(w, _)| *w != words) {
            assert!(verdict(&cfg, &bad, other), "{other} broken by {words}");
        }
    }
    // At its bound: the slowest base 0.9 points below the fastest holds.
    let edge = synthetic(&cfg, |s| match (s.experiment, s.v_base_mps) {
        (Experiment::Params, 0.25) => (0.591, 0.5, 40.0),
        (Experiment::Params, 1.0) => (0.6, 0.5, 40.0),
        _ => nominal(s),
    });
    assert!(verdict(&cfg, &edge, "slower base"));
    // Equal is not more: ties fail the strict rules.
    let tie = synthetic(&cfg, |s| {
        let (_, v, t) = nominal(s);
        (0.6, v.min(0.6), if s.stop_s > 0.0 { 40.0 } else { t })
    });
    for words in [
        "LHVP covers more than see-nearest on every layout and path",
        "(the paper's gain",
        "real-world",
        "(all images)",
        "not stopping",
    ] {
        assert!(!verdict(&cfg, &tie, words), "{words} on a tie");
    }
    let vp_tie = synthetic(&cfg, |s| {
        let (a, _, t) = nominal(s);
        (a, 0.5, t)
    });
    assert!(
        !verdict(&cfg, &vp_tie, "(viewpoint images)"),
        "a tie on viewpoint images"
    );
    // A sweep of one base speed decides nothing about a slower base.
    let one = EvalConfig {
        v_base_sweep: vec![0.5],
        ..one_cell()
    };
    let (_, claims) = report(&one, &synthetic(&one, nominal), 1.0);
    assert!(
        claims.iter().all(|c| !c.claim.contains("slower base")),
        "{claims:?}"
    );
    // The images table comes with either experiment alone.
    for only in [Experiment::Images, Experiment::Coverage] {
        let c = EvalConfig {
            only: vec![only],
            ..one_cell()
        };
        let (md, _) = report(&c, &synthetic(&c, nominal), 1.0);
        assert!(
            md.contains("## 5. All images against viewpoint images"),
            "{only:?}: {md}"
        );
    }
}

/// `mean% [lo–hi]` of two seeds' values, as the tables print a cell.
fn pct2(a: f64, b: f64) -> String {
    format!(
        "{:.1}% [{:.1}–{:.1}]",
        100.0 * (a + b) / 2.0,
        100.0 * a.min(b),
        100.0 * a.max(b)
    )
}

/// (all images, viewpoint images, patrol time, after each patrol).
type Figures = (f64, f64, f64, [f64; 2]);

/// Distinct figures for every setting of a grid.
fn figures(s: &RunSpec) -> Figures {
    let layout = if s.layout == "linear" { 1.0 } else { 0.0 };
    let path = match s.path.as_str() {
        "zigzag" => 0.0,
        "straight" => 1.0,
        _ => 2.0,
    };
    let method = match s.method {
        "lhvp" => 2.0,
        "lhvp-nofilter" => 1.0,
        _ => 0.0,
    };
    // The paper's gain a little above: a table that mixed its runs into
    // the configuration's would show it.
    let voxels = if s.ig_weighting == "voxels" { 1.0 } else { 0.0 };
    let all = 0.3
        + 0.01 * layout
        + 0.03 * path
        + 0.1 * method
        + 0.002 * s.seed as f64
        + 0.05 * (s.v_base_mps - 0.5)
        + 0.04 * s.stop_s
        + 0.007 * voxels;
    let t = 40.0 + 10.0 * s.stop_s + path;
    (all, all - 0.1, t, [all, all + 0.05])
}

/// The figures of seeds 0 and 1 of one setting (the other settings at the
/// defaults).
fn seed_figures(
    cfg: &EvalConfig,
    layout: &str,
    path: &str,
    method: &'static str,
    stop_s: f64,
) -> [Figures; 2] {
    [0, 1].map(|seed| {
        let mut s = runs(cfg).remove(0);
        s.layout = layout.into();
        s.path = path.into();
        s.method = method;
        s.seed = seed;
        s.stop_s = stop_s;
        figures(&s)
    })
}

#[test]
fn the_report_tables_show_every_cell_with_the_papers_numbers_beside() {
    let cfg = quick();
    let rs: Vec<RunResult> = runs(&cfg)
        .into_iter()
        .map(|spec| {
            let (all, vp, t, after) = figures(&spec);
            let mut r = result("lhvp", "zigzag", all);
            r.viewpoint_images.mean = vp;
            r.patrol_s = t;
            r.after_patrol = after.to_vec();
            r.views = [10, 7, 2, 1, 0];
            // How it executed, by seed (0 and 1).
            let k = spec.seed as f64;
            r.max_late_s = 0.1 * k;
            r.zero_gain = spec.seed as usize;
            r.kept_fraction = 0.5 + 0.1 * k;
            r.planner_ms = Some([100.0 + 10.0 * k, 200.0 + 50.0 * k]);
            r.spec = spec;
            r
        })
        .collect();
    let (md, _) = report(&cfg, &rs, 1.0);
    // How the runs executed: means over the two seeds, the latest, the
    // most gainless views, the kept range and the worst p99.
    for label in ["lhvp", "nearest", "lhvp, `voxels`"] {
        let row = format!(
            "| {label} | zigzag | triangle | 7.0 / 10.0 | 2.0 (0.10) | 0.5 (1) | 55.0% [50.0–60.0] | 105, 225 (250) |"
        );
        assert!(md.contains(&row), "missing `{row}` in:\n{md}");
    }
    let at = |layout: &str, path: &str, method: &'static str, f: fn(&Figures) -> f64| {
        let [a, b] = seed_figures(&cfg, layout, path, method, 0.0);
        pct2(f(&a), f(&b))
    };
    let mut want = Vec::new();
    for (layout, paper_l, paper_n) in [
        (
            "triangle",
            [
                "78.2% (91.5%, 59.3%)",
                "40.1% (53.1%, 9.6%)",
                "59.7% (81.3%, 33.2%)",
            ],
            "64.5% (70.3%, 56.1%)",
        ),
        (
            "linear",
            [
                "62.9% (77.5%, 30.7%)",
                "49.5% (55.1%, 31.4%)",
                "61.3% (74.7%, 51.9%)",
            ],
            "51.8% (64.4%, 25.9%)",
        ),
    ] {
        for (k, path) in ["zigzag", "straight", "loop"].iter().enumerate() {
            let a = at(layout, path, "lhvp", |f| f.0);
            let mean: f64 = [0.0, 1.0]
                .iter()
                .map(|seed| {
                    0.3 + if layout == "linear" { 0.01 } else { 0.0 }
                        + 0.03 * k as f64
                        + 0.2
                        + 0.002 * seed
                })
                .sum::<f64>()
                / 2.0;
            want.push(format!(
                "| lhvp | {path} | {layout} | {a} | ({:.1}%, {:.1}%) | {} |",
                100.0 * mean,
                100.0 * mean,
                paper_l[k]
            ));
            // All images against viewpoint images, the paper's beside.
            let v = at(layout, path, "lhvp", |f| f.1);
            let paper = ["78.25%, 69.8%", "40.1%, 23.41%", "59.7%, 47.3%"][k];
            want.push(format!("| {layout} | {path} | {a} | {v} | {paper} |"));
        }
        let n = at(layout, "zigzag", "nearest", |f| f.0);
        want.push(format!("| nearest | zigzag | {layout} | {n} | "));
        want.push(paper_n.to_string());
        // The ablation, with its view counts and the paper's figure.
        for (m, paper) in [
            (
                "lhvp",
                if layout == "linear" {
                    "62.85%"
                } else {
                    "78.25%"
                },
            ),
            (
                "lhvp-nofilter",
                if layout == "linear" {
                    "36.32%"
                } else {
                    "47.45%"
                },
            ),
        ] {
            want.push(format!(
                "| {layout} | {m} | {} | {} | 7.0 / 2.0 / 1.0 / 0.0 | {paper} |",
                at(layout, "zigzag", m, |f| f.0),
                at(layout, "zigzag", m, |f| f.1)
            ));
        }
        // Stopping: coverage, time and rate, with and without.
        for (path, paper) in [
            ("zigzag", "(1.49 %/s, 42 s), (1.34 %/s, 52 s)"),
            ("straight", "(2.72 %/s, 18 s), (2.34 %/s, 24 s)"),
            ("loop", "(1.27 %/s, 48 s), (1.14 %/s, 59 s)"),
        ] {
            let col = |stop: f64| {
                let v = seed_figures(&cfg, layout, path, "lhvp", stop).map(|f| (f.0, f.2));
                let rate = v.iter().map(|(a, t)| 100.0 * a / t).sum::<f64>() / 2.0;
                format!(
                    "{}, {:.0} s, {rate:.2} %/s",
                    pct2(v[0].0, v[1].0),
                    (v[0].1 + v[1].1) / 2.0
                )
            };
            want.push(format!(
                "| {layout} | {path} | {} | {} | {paper} |",
                col(0.0),
                col(cfg.stop_s)
            ));
        }
        // Multiple patrols: after the first and the second.
        let p1 = at(layout, "zigzag", "lhvp", |f| f.3[0]);
        let p2 = at(layout, "zigzag", "lhvp", |f| f.3[1]);
        want.push(format!("| {layout} | {p1} | {p2} |"));
    }
    for w in &want {
        assert!(md.contains(w.as_str()), "missing `{w}` in:\n{md}");
    }
    assert!(md.contains("in 100 of 100 runs"), "{md}");
    // The paper's gain, its own row.
    let mut vox = runs(&cfg).remove(0);
    vox.ig_weighting = "voxels";
    let v: Vec<f64> = [0, 1]
        .map(|seed| {
            figures(&RunSpec {
                seed,
                ..vox.clone()
            })
            .0
        })
        .to_vec();
    let row = format!(
        "| lhvp, `voxels` (the paper's gain) | zigzag | triangle | {} |",
        pct2(v[0], v[1])
    );
    assert!(md.contains(&row), "missing `{row}` in:\n{md}");
    // The stopping claim's numbers are the rates, to the hundredth.
    let (_, claims) = report(&cfg, &rs, 1.0);
    let stop = claims
        .iter()
        .find(|c| c.claim.contains("not stopping"))
        .unwrap_or_else(|| panic!("{claims:?}"));
    let rate = |a: f64, t: f64| 100.0 * a / t;
    let r0 = (rate(0.5, 40.0) + rate(0.502, 40.0)) / 2.0;
    let r1 = (rate(0.5 + 0.02, 45.0) + rate(0.502 + 0.02, 45.0)) / 2.0;
    assert!(
        stop.detail
            .starts_with(&format!("triangle/zigzag {r0:.2} vs {r1:.2} %/s")),
        "{} vs {r0:.2}, {r1:.2}",
        stop.detail
    );
}

/// `tools/claims_check.py`, the checker outside the binary, run on a
/// `results.json` written as `lhvp eval` writes it.
fn claims_check(doc: &serde_json::Value, args: &[&str]) -> (i32, String) {
    let dir = std::env::temp_dir().join(format!(
        "lhvp-claims-{}-{}",
        std::process::id(),
        args.join("_").replace(['-', ' '], "")
    ));
    std::fs::create_dir_all(&dir).unwrap_or_else(|e| panic!("{e}"));
    let f = dir.join("results.json");
    std::fs::write(&f, doc.to_string()).unwrap_or_else(|e| panic!("{e}"));
    let script =
        std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../tools/claims_check.py");
    let o = std::process::Command::new("python3")
        .arg(script)
        .arg(&f)
        .args(args)
        .output()
        .unwrap_or_else(|e| panic!("python3: {e}"));
    let _ = std::fs::remove_dir_all(&dir);
    (
        o.status.code().unwrap_or(-1),
        format!(
            "{}{}",
            String::from_utf8_lossy(&o.stdout),
            String::from_utf8_lossy(&o.stderr)
        ),
    )
}

#[test]
fn the_independent_checker_decides_the_claims_and_fails_on_an_edited_results_json() {
    let cfg = one_cell();
    let rs = synthetic(&cfg, nominal);
    let (_, claims) = report(&cfg, &rs, 1.0);
    let doc = lhvp_eval::report::results_json(&cfg, &rs, &claims, 1.0);
    let (code, out) = claims_check(&doc, &["--compare", "--min-claims", "9"]);
    assert_eq!(code, 0, "{out}");
    assert_eq!(out.matches(": holds").count(), 9, "{out}");

    // One run's figure edited: lhvp's coverage-study runs below
    // see-nearest. The checker decides from the runs, so it fails, even
    // though the binary's verdicts in the file still say it holds.
    let mut bad = doc.clone();
    for r in bad["runs"].as_array_mut().into_iter().flatten() {
        if r["spec"]["experiment"] == "coverage" && r["spec"]["method"] == "lhvp" {
            r["all_images"]["mean"] = 0.45.into();
            r["viewpoint_images"]["mean"] = 0.4.into();
        }
    }
    let (code, out) = claims_check(&bad, &[]);
    assert_eq!(code, 1, "{out}");
    assert!(out.contains("claim does not hold: see_nearest"), "{out}");
    // With --compare it also names the disagreement with the binary.
    let (code, out) = claims_check(&bad, &["--compare"]);
    assert_eq!(code, 1, "{out}");
    assert!(out.contains("disagreement: see_nearest"), "{out}");

    // The newer claims broken one at a time: the checker fails exactly that
    // one, and agrees with the binary's verdict on it.
    type Edit = fn(&RunSpec) -> Option<f64>;
    let edits: [(&str, Edit); 4] = [
        ("voxels_nearest", |s| {
            (s.experiment == Experiment::Coverage && s.ig_weighting == "voxels").then_some(0.45)
        }),
        ("shorter_step", |s| match (s.experiment, s.t_step_s) {
            (Experiment::Params, 1.0) => Some(0.5),
            _ => None,
        }),
        ("faster_eef", |s| match (s.experiment, s.v_eef_mps) {
            (Experiment::Params, 0.2) => Some(0.8),
            _ => None,
        }),
        ("realworld", |s| {
            (s.experiment == Experiment::Realworld && s.method == "lhvp" && s.t_step_s == 2.0)
                .then_some(0.3)
        }),
    ];
    for (id, edit) in edits {
        let rs = synthetic(&cfg, |s| {
            let (a, v, t) = nominal(s);
            let a = edit(s).unwrap_or(a);
            (a, v.min(a), t)
        });
        let (_, claims) = report(&cfg, &rs, 1.0);
        let doc = lhvp_eval::report::results_json(&cfg, &rs, &claims, 1.0);
        let (code, out) = claims_check(&doc, &["--compare"]);
        assert_eq!(code, 1, "{id}: {out}");
        assert!(
            out.contains(&format!("claim does not hold: {id} ")),
            "{id}: {out}"
        );
        assert_eq!(out.matches("claim does not hold").count(), 1, "{id}: {out}");
        assert!(!out.contains("disagreement"), "{id}: {out}");
    }

    // A claim reported as not reproduced is not asserted, but still decided.
    let mut nofilter = doc.clone();
    for r in nofilter["runs"].as_array_mut().into_iter().flatten() {
        if r["spec"]["method"] == "lhvp-nofilter" {
            r["all_images"]["mean"] = 0.9.into();
        }
    }
    let (code, out) = claims_check(&nofilter, &[]);
    assert_eq!(code, 1, "{out}");
    let (code, out) = claims_check(&nofilter, &["--unreproduced", "filter_all"]);
    assert_eq!(code, 0, "{out}");
    assert!(
        out.contains("DOES NOT HOLD (reported, not asserted)"),
        "{out}"
    );
    // Fewer claims than asked for fails.
    let (code, out) = claims_check(&doc, &["--min-claims", "10"]);
    assert_eq!(code, 1, "{out}");

    // The sanity check: a run whose viewpoint images cover more than all
    // images fails it.
    let mut insane = doc.clone();
    insane["runs"][0]["viewpoint_images"]["mean"] = 0.99.into();
    let (code, out) = claims_check(&insane, &[]);
    assert_eq!(code, 1, "{out}");
    assert!(out.contains("sanity check failed"), "{out}");
    // A file with no runs decides nothing: exit 2, not a pass.
    let mut empty = doc.clone();
    empty["runs"] = serde_json::json!([]);
    assert_eq!(claims_check(&empty, &[]).0, 2);
}

#[test]
fn the_plots_are_written_as_svg_and_png_with_their_labels() {
    let cfg = EvalConfig {
        only: vec![Experiment::Params, Experiment::Patrols],
        layouts: vec!["triangle".into()],
        ..quick()
    };
    let mut rs = Vec::new();
    for (k, spec) in runs(&cfg).into_iter().enumerate() {
        let mut r = result("lhvp", "zigzag", 0.3 + 0.01 * k as f64);
        r.after_patrol = vec![0.3, 0.4];
        r.spec = spec;
        rs.push(r);
    }
    let dir = std::env::temp_dir().join(format!("lhvp-eval-plots-{}", std::process::id()));
    let files = lhvp_eval::report::plots(&cfg, &rs, &dir).unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(files.len(), 8, "{files:?}");
    let svg = std::fs::read_to_string(dir.join("coverage_vs_v_base.svg")).unwrap_or_default();
    assert!(svg.contains("Coverage against v_base") && svg.contains("triangle/zigzag"));
    let png = std::fs::read(dir.join("coverage_vs_patrols.png")).unwrap_or_default();
    assert_eq!(&png[..8], b"\x89PNG\r\n\x1a\n");
    let _ = std::fs::remove_dir_all(&dir);
}
