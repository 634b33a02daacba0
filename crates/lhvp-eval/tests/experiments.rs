//! The experiment grid, the determinism of a run (for any thread count)
//! and the claims the report decides.

use lhvp_eval::experiments::{
    EvalConfig, Experiment, Over, RunResult, distinct_runs, evaluators, run_all, run_one, runs,
};
use lhvp_eval::report::report;

#[test]
fn the_grid_is_every_cell_over_every_seed() {
    let paper = EvalConfig::paper();
    let all = runs(&paper);
    let count = |e: Experiment| all.iter().filter(|r| r.experiment == e).count();
    // 2 layouts x 3 paths x 3 methods; 2 x 2; 2 x (4 + 4 + 3); 2 x 3 x 2; 2.
    assert_eq!(count(Experiment::Coverage), 5 * 18);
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
        ..EvalConfig::quick()
    };
    let r = runs(&only);
    assert_eq!(r.len(), 2 * 2 * 3);
    assert!(r.iter().all(|s| s.method == "lhvp"));
}

fn tiny() -> EvalConfig {
    let mut c = EvalConfig::quick();
    c.max_candidates = 60;
    c.coverage.pixel_stride = 16;
    c.coverage.density_per_m2 = 300.0;
    c.layouts = vec!["linear".into()];
    c
}

#[test]
fn a_setting_two_experiments_share_runs_once_and_both_get_its_result() {
    // The quick grid: 88 runs, of which the ablation's lhvp (4), the params
    // sweep's defaults (12) and the stopping experiment's no-stop runs (12)
    // are coverage-study runs again.
    assert_eq!(runs(&EvalConfig::quick()).len(), 88);
    assert_eq!(distinct_runs(&runs(&EvalConfig::quick())), 60);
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
    let strip = |r: &RunResult| RunResult {
        dirs: vec![],
        ..r.clone()
    };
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

fn result(method: &'static str, path: &str, mean: f64) -> RunResult {
    let cfg = EvalConfig::quick();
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
        dirs: vec![],
        over_time: vec![(0.0, 0.0), (10.0, mean)],
        gazes: vec![[0.0, 0.0, 1.0, 1.0]],
        footprints: vec![vec![[0.0, 0.0], [1.0, 0.0], [1.0, 1.0]]],
    }
}

#[test]
fn the_report_decides_each_claim_on_the_numbers() {
    let cfg = EvalConfig {
        only: vec![Experiment::Coverage],
        layouts: vec!["triangle".into()],
        paths: vec!["zigzag".into()],
        ..EvalConfig::quick()
    };
    let claim = |rs: &[RunResult]| {
        let (md, claims) = report(&cfg, rs, 1.0);
        assert!(md.contains("| lhvp | zigzag | triangle |"), "{md}");
        assert!(
            md.contains("78.2% (91.5%, 59.3%)"),
            "the paper's number beside"
        );
        claims
            .iter()
            .find(|c| c.claim.contains("see-nearest"))
            .map(|c| c.holds)
    };
    let better = [
        result("lhvp", "zigzag", 0.6),
        result("nearest", "zigzag", 0.5),
    ];
    let worse = [
        result("lhvp", "zigzag", 0.4),
        result("nearest", "zigzag", 0.5),
    ];
    assert_eq!(claim(&better), Some(true));
    assert_eq!(claim(&worse), Some(false));
}

#[test]
fn the_plots_are_written_as_svg_and_png_with_their_labels() {
    let cfg = EvalConfig {
        only: vec![Experiment::Params, Experiment::Patrols],
        layouts: vec!["triangle".into()],
        ..EvalConfig::quick()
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
