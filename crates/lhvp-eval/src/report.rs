//! The evaluation's tables, beside the paper's numbers, and its claims.

use std::collections::BTreeMap;
use std::fmt::Write as _;

use serde::Serialize;

use lhvp_plan::IgWeighting;

use crate::experiments::{EvalConfig, Experiment, REALWORLD, RunResult, layout_label};

/// A cell over its seeds: the mean of the per-seed values and their range.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Cell {
    /// Seeds.
    pub n: usize,
    /// Mean over seeds.
    pub mean: f64,
    /// Lowest seed.
    pub lo: f64,
    /// Highest seed.
    pub hi: f64,
}

impl Cell {
    fn of(v: &[f64]) -> Option<Self> {
        if v.is_empty() {
            return None;
        }
        Some(Self {
            n: v.len(),
            mean: v.iter().sum::<f64>() / v.len() as f64,
            lo: v.iter().copied().fold(f64::INFINITY, f64::min),
            hi: v.iter().copied().fold(f64::NEG_INFINITY, f64::max),
        })
    }

    /// `mean% [lo–hi]`.
    fn pct(&self) -> String {
        format!(
            "{:.1}% [{:.1}–{:.1}]",
            100.0 * self.mean,
            100.0 * self.lo,
            100.0 * self.hi
        )
    }
}

/// A claim of the paper, checked on the results.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Claim {
    /// What the paper says.
    pub claim: String,
    /// Whether it holds here.
    pub holds: bool,
    /// The numbers it was decided on.
    pub detail: String,
}

/// The paper's coverage study (Table: coverage study): mean, max, min.
const PAPER_COVERAGE: [(&str, &str, &str, [f64; 3]); 12] = [
    ("triangle", "zigzag", "lhvp", [78.2, 91.5, 59.3]),
    ("triangle", "straight", "lhvp", [40.1, 53.1, 9.6]),
    ("triangle", "loop", "lhvp", [59.7, 81.3, 33.2]),
    ("linear", "zigzag", "lhvp", [62.9, 77.5, 30.7]),
    ("linear", "straight", "lhvp", [49.5, 55.1, 31.4]),
    ("linear", "loop", "lhvp", [61.3, 74.7, 51.9]),
    ("triangle", "zigzag", "nearest", [64.5, 70.3, 56.1]),
    ("triangle", "straight", "nearest", [31.8, 41.2, 15.5]),
    ("triangle", "loop", "nearest", [39.6, 56.2, 26.4]),
    ("linear", "zigzag", "nearest", [51.8, 64.4, 25.9]),
    ("linear", "straight", "nearest", [28.7, 36.1, 19.3]),
    ("linear", "loop", "nearest", [45.9, 70.2, 30.3]),
];

fn paper_coverage(layout: &str, path: &str, method: &str) -> Option<[f64; 3]> {
    PAPER_COVERAGE
        .iter()
        .find(|(l, p, m, _)| *l == layout && *p == path && *m == method)
        .map(|(_, _, _, v)| *v)
}

/// Results of one experiment, selected and grouped over seeds.
struct Pick<'a> {
    rs: &'a [RunResult],
}

impl Pick<'_> {
    fn cell(&self, f: impl Fn(&RunResult) -> bool, v: impl Fn(&RunResult) -> f64) -> Option<Cell> {
        let vals: Vec<f64> = self.rs.iter().filter(|r| f(r)).map(v).collect();
        Cell::of(&vals)
    }
}

/// A parameter the params experiment sweeps.
#[derive(Clone, Copy)]
enum Param {
    VBase,
    TStep,
    VEef,
}

impl Param {
    const ALL: [Self; 3] = [Self::VBase, Self::TStep, Self::VEef];

    /// Axis label and file stem.
    fn names(self) -> (&'static str, &'static str) {
        match self {
            Self::VBase => ("v_base (m/s)", "v_base"),
            Self::TStep => ("T_step (s)", "t_step"),
            Self::VEef => ("v_eef (m/s)", "v_eef"),
        }
    }

    fn values(self, cfg: &EvalConfig) -> &[f64] {
        match self {
            Self::VBase => &cfg.v_base_sweep,
            Self::TStep => &cfg.t_step_sweep,
            Self::VEef => &cfg.v_eef_sweep,
        }
    }

    /// (v_base, T_step, v_eef), this one first.
    fn order(self, b: f64, t: f64, e: f64) -> [f64; 3] {
        match self {
            Self::VBase => [b, t, e],
            Self::TStep => [t, b, e],
            Self::VEef => [e, b, t],
        }
    }

    /// Per swept value of `layout`'s params runs, the others at their
    /// defaults: (value, coverage over seeds, mean patrol time).
    fn cells(self, cfg: &EvalConfig, results: &[RunResult], layout: &str) -> Vec<(f64, Cell, f64)> {
        let defaults = self.order(cfg.v_base_mps, cfg.t_step_s, cfg.v_eef_mps);
        let p = Pick { rs: results };
        self.values(cfg)
            .iter()
            .filter_map(|&v| {
                let sel = |r: &RunResult| {
                    let x = self.order(r.spec.v_base_mps, r.spec.t_step_s, r.spec.v_eef_mps);
                    r.spec.experiment == Experiment::Params
                        && r.spec.layout == layout
                        && x[0] == v
                        && x[1..] == defaults[1..]
                };
                match (
                    p.cell(sel, |r| r.all_images.mean),
                    p.cell(sel, |r| r.patrol_s),
                ) {
                    (Some(c), Some(t)) => Some((v, c, t.mean)),
                    _ => None,
                }
            })
            .collect()
    }
}

/// The report: markdown tables (the paper's numbers beside), and the claims.
pub fn report(cfg: &EvalConfig, results: &[RunResult], wall_s: f64) -> (String, Vec<Claim>) {
    let mut r = Report {
        cfg,
        results,
        md: String::new(),
        claims: Vec::new(),
    };
    r.header(wall_s);
    r.coverage();
    r.ablation();
    r.params();
    r.stopping();
    r.images();
    r.patrols();
    r.realworld();
    r.claims_table();
    (r.md, r.claims)
}

/// A report being written: its markdown so far and its claims.
struct Report<'a> {
    cfg: &'a EvalConfig,
    results: &'a [RunResult],
    md: String,
    claims: Vec<Claim>,
}

/// Runs of experiment `e`.
fn is(e: Experiment) -> impl Fn(&RunResult) -> bool {
    move |r| r.spec.experiment == e
}

/// Runs with the configuration's weighting (the coverage study has a row
/// of the paper's, `voxels`, beside it).
fn main_weighting(cfg: &EvalConfig) -> impl Fn(&RunResult) -> bool + '_ {
    move |r| r.spec.ig_weighting == cfg.ig_weighting.name()
}

/// Runs at the configuration's v_base, T_step and v_eef, without stops, one patrol.
fn at_default_params(cfg: &EvalConfig) -> impl Fn(&RunResult) -> bool + '_ {
    move |r| {
        r.spec.v_base_mps == cfg.v_base_mps
            && r.spec.t_step_s == cfg.t_step_s
            && r.spec.v_eef_mps == cfg.v_eef_mps
            && r.spec.stop_s == 0.0
            && r.spec.patrols == 1
    }
}

impl Report<'_> {
    /// What the runs were.
    fn header(&mut self, wall_s: f64) {
        let (cfg, results, md) = (self.cfg, self.results, &mut self.md);
        let _ = writeln!(
            md,
            "# lhvp eval\n\nExact coverage of the executed camera stream (surface samples of the exact meshes captured within {:.0} cm of an observed point; {} samples per m²; every {} px of the {}-pixel-wide image cast), mean over targets, over {} seeds ({:?}): each cell is the mean over seeds with the lowest and highest seed in brackets. M = {}, v_base {} m/s, T_step {} s, v_eef {} m/s unless a table varies them; the planner's gain weighted by `{}`, its candidates drawn by the `{}` sampler, {}, each view planned `{}`, {}; `lhvp-lookahead` plans a window of {} views with a beam of {}. {} runs in {:.0} s.\n",
            100.0 * cfg.coverage.registration_m,
            cfg.coverage.density_per_m2,
            cfg.coverage.pixel_stride,
            640,
            cfg.seeds.len(),
            cfg.seeds,
            cfg.max_candidates,
            cfg.v_base_mps,
            cfg.t_step_s,
            cfg.v_eef_mps,
            cfg.ig_weighting.name(),
            cfg.sampler.name(),
            if cfg.transit_frames == 0 {
                "each scored by its view alone".to_string()
            } else {
                format!(
                    "the best {} by their view scored again with {} predicted frames along their moves",
                    cfg.transit_top_k, cfg.transit_frames
                )
            },
            cfg.schedule.name(),
            match (cfg.pass_max_speed_mps, cfg.pass_max_rate_radps) {
                (Some(v), Some(w)) => format!(
                    "views passed through with the camera under {v} m/s and {w} rad/s relative to the base (lhvp-nofilter stops at its views)"
                ),
                _ => "the arm at rest at every view".to_string(),
            },
            cfg.window,
            match cfg.beam_candidates {
                Some(n) => format!(
                    "{} (its members but greedy's drawing {n} candidates)",
                    cfg.beam_width
                ),
                None => cfg.beam_width.to_string(),
            },
            results.len(),
            wall_s
        );
    }

    /// Section 1. Coverage study.
    fn coverage(&mut self) {
        if !self.cfg.only.contains(&Experiment::Coverage) {
            return;
        }
        self.coverage_table();
        self.execution_table();
        self.coverage_claims();
        self.md.push('\n');
    }

    /// Coverage per method, path and layout, and the paper's gain in a row
    /// of its own.
    fn coverage_table(&mut self) {
        let cfg = self.cfg;
        let p = Pick { rs: self.results };
        let main_w = main_weighting(cfg);
        let voxels = IgWeighting::Voxels.name();
        let md = &mut self.md;
        let _ = writeln!(
            md,
            "## 1. Coverage study (all images)\n\n| method | path | layout | lhvp: mean | (max, min) | paper: mean (max, min) |\n|---|---|---|---|---|---|"
        );
        for m in &cfg.methods {
            for path in &cfg.paths {
                for layout in &cfg.layouts {
                    let sel = |r: &RunResult| {
                        is(Experiment::Coverage)(r)
                            && main_w(r)
                            && r.spec.method == m.name()
                            && &r.spec.path == path
                            && &r.spec.layout == layout
                    };
                    let (Some(mean), Some(max), Some(min)) = (
                        p.cell(sel, |r| r.all_images.mean),
                        p.cell(sel, |r| r.all_images.max),
                        p.cell(sel, |r| r.all_images.min),
                    ) else {
                        continue;
                    };
                    let paper = paper_coverage(layout, path, m.name())
                        .map(|v| format!("{:.1}% ({:.1}%, {:.1}%)", v[0], v[1], v[2]))
                        .unwrap_or_else(|| "—".into());
                    let _ = writeln!(
                        md,
                        "| {} | {path} | {layout} | {} | ({:.1}%, {:.1}%) | {paper} |",
                        m.name(),
                        mean.pct(),
                        100.0 * max.mean,
                        100.0 * min.mean
                    );
                }
            }
        }
        // The paper's gain, a row of its own.
        for path in &cfg.paths {
            for layout in &cfg.layouts {
                let sel = |r: &RunResult| {
                    is(Experiment::Coverage)(r)
                        && r.spec.ig_weighting == voxels
                        && !main_w(r)
                        && r.spec.method == "lhvp"
                        && &r.spec.path == path
                        && &r.spec.layout == layout
                };
                let (Some(mean), Some(max), Some(min)) = (
                    p.cell(sel, |r| r.all_images.mean),
                    p.cell(sel, |r| r.all_images.max),
                    p.cell(sel, |r| r.all_images.min),
                ) else {
                    continue;
                };
                let paper = paper_coverage(layout, path, "lhvp")
                    .map(|v| format!("{:.1}% ({:.1}%, {:.1}%)", v[0], v[1], v[2]))
                    .unwrap_or_else(|| "—".into());
                let _ = writeln!(
                    md,
                    "| lhvp, `voxels` (the paper's gain) | {path} | {layout} | {} | ({:.1}%, {:.1}%) | {paper} |",
                    mean.pct(),
                    100.0 * max.mean,
                    100.0 * min.mean
                );
            }
        }
    }

    /// How each method's runs executed.
    fn execution_table(&mut self) {
        let cfg = self.cfg;
        let p = Pick { rs: self.results };
        let voxels = IgWeighting::Voxels.name();
        let md = &mut self.md;
        // How each method's runs executed: views on time and late, gainless
        // views, the candidates the sampler kept, the planner's time.
        let _ = writeln!(
            md,
            "\nHow the runs executed (mean over seeds; the brackets and \"max\" over seeds). The planner's time is the wall clock of each step's plan with the runs side by side on the cores.\n\n| method | path | layout | views on time / due | late (latest, s) | zero-gain views (max) | candidates kept of M | planner per step, ms: p50, p99 (max) |\n|---|---|---|---|---|---|---|---|"
        );
        // (label, method, weighting)
        let mut rows: Vec<(String, &str, &str)> = cfg
            .methods
            .iter()
            .map(|m| (m.name().to_string(), m.name(), cfg.ig_weighting.name()))
            .collect();
        if cfg.ig_weighting != IgWeighting::Voxels {
            rows.push(("lhvp, `voxels`".into(), "lhvp", voxels));
        }
        for (label, method, w) in &rows {
            for path in &cfg.paths {
                for layout in &cfg.layouts {
                    let sel = |r: &RunResult| {
                        is(Experiment::Coverage)(r)
                            && r.spec.ig_weighting == *w
                            && r.spec.method == *method
                            && &r.spec.path == path
                            && &r.spec.layout == layout
                    };
                    let (Some(due), Some(on), Some(late), Some(latest), Some(zero), Some(kept)) = (
                        p.cell(sel, |r| r.views[0] as f64),
                        p.cell(sel, |r| r.views[1] as f64),
                        p.cell(sel, |r| r.views[2] as f64),
                        p.cell(sel, |r| r.max_late_s),
                        p.cell(sel, |r| r.zero_gain as f64),
                        p.cell(sel, |r| r.kept_fraction),
                    ) else {
                        continue;
                    };
                    let p50 = p.cell(
                        |r| sel(r) && r.planner_ms.is_some(),
                        |r| r.planner_ms.map_or(0.0, |t| t[0]),
                    );
                    let p99 = p.cell(
                        |r| sel(r) && r.planner_ms.is_some(),
                        |r| r.planner_ms.map_or(0.0, |t| t[1]),
                    );
                    let planner = match (p50, p99) {
                        (Some(a), Some(b)) => {
                            format!("{:.0}, {:.0} ({:.0})", a.mean, b.mean, b.hi)
                        }
                        _ => "—".into(),
                    };
                    let _ = writeln!(
                        md,
                        "| {label} | {path} | {layout} | {:.1} / {:.1} | {:.1} ({:.2}) | {:.1} ({:.0}) | {:.1}% [{:.1}–{:.1}] | {planner} |",
                        on.mean,
                        due.mean,
                        late.mean,
                        latest.hi,
                        zero.mean,
                        zero.hi,
                        100.0 * kept.mean,
                        100.0 * kept.lo,
                        100.0 * kept.hi,
                    );
                }
            }
        }
    }

    /// The coverage study's claims.
    fn coverage_claims(&mut self) {
        let cfg = self.cfg;
        let p = Pick { rs: self.results };
        let voxels = IgWeighting::Voxels.name();
        let claims = &mut self.claims;
        // The claim: lhvp above see-nearest in every cell, under the
        // configuration's weighting and under the paper's.
        let mut weightings = vec![(cfg.ig_weighting.name(), String::new())];
        if cfg.ig_weighting != IgWeighting::Voxels {
            weightings.push((voxels, format!(" (the paper's gain, `{voxels}`)")));
        }
        for (weighting, words) in weightings {
            let mut worst = Vec::new();
            let mut holds = true;
            for path in &cfg.paths {
                for layout in &cfg.layouts {
                    let c = |name: &str, w: &str| {
                        p.cell(
                            |r| {
                                is(Experiment::Coverage)(r)
                                    && r.spec.ig_weighting == w
                                    && r.spec.method == name
                                    && &r.spec.path == path
                                    && &r.spec.layout == layout
                            },
                            |r| r.all_images.mean,
                        )
                    };
                    let nearest = c("nearest", cfg.ig_weighting.name());
                    if let (Some(a), Some(b)) = (c("lhvp", weighting), nearest) {
                        holds &= a.mean > b.mean;
                        worst.push(format!(
                            "{layout}/{path} {:.1} vs {:.1}",
                            100.0 * a.mean,
                            100.0 * b.mean
                        ));
                    }
                }
            }
            if !worst.is_empty() {
                claims.push(Claim {
                    claim: format!(
                        "LHVP{words} covers more than see-nearest on every layout and path"
                    ),
                    holds,
                    detail: worst.join("; "),
                });
            }
        }
    }

    /// Section 2. Ablation.
    fn ablation(&mut self) {
        let cfg = self.cfg;
        let p = Pick { rs: self.results };
        let (md, claims) = (&mut self.md, &mut self.claims);
        if cfg.only.contains(&Experiment::Ablation) {
            let _ = writeln!(
                md,
                "## 2. Ablation of the joint reach filter ({}, executed)\n\n| layout | method | coverage, all images | coverage, viewpoint images | views on time / late / overtaken / not adopted (mean) | paper |\n|---|---|---|---|---|---|",
                cfg.main_path()
            );
            let paper = |layout: &str, m: &str| match (layout, m) {
                ("triangle", "lhvp") => "78.25%",
                ("triangle", _) => "47.45%",
                ("linear", "lhvp") => "62.85%",
                ("linear", _) => "36.32%",
                _ => "—",
            };
            for layout in &cfg.layouts {
                let mut means = BTreeMap::new();
                for m in ["lhvp", "lhvp-nofilter"] {
                    let sel = |r: &RunResult| {
                        is(Experiment::Ablation)(r)
                            && r.spec.method == m
                            && &r.spec.layout == layout
                    };
                    let (Some(c), Some(cv)) = (
                        p.cell(sel, |r| r.all_images.mean),
                        p.cell(sel, |r| r.viewpoint_images.mean),
                    ) else {
                        continue;
                    };
                    let v = |k: usize| {
                        p.cell(sel, |r| r.views[k] as f64)
                            .map(|c| c.mean)
                            .unwrap_or(0.0)
                    };
                    let _ = writeln!(
                        md,
                        "| {layout} | {m} | {} | {} | {:.1} / {:.1} / {:.1} / {:.1} | {} |",
                        c.pct(),
                        cv.pct(),
                        v(1),
                        v(2),
                        v(3),
                        v(4),
                        paper(layout, m)
                    );
                    means.insert(m, (c.mean, cv.mean));
                }
                if let (Some(a), Some(b)) = (means.get("lhvp"), means.get("lhvp-nofilter")) {
                    claims.push(Claim {
                        claim: format!(
                            "{layout}: the reach filter raises executed coverage (all images)"
                        ),
                        holds: a.0 > b.0,
                        detail: format!(
                            "lhvp {:.1}% vs lhvp-nofilter {:.1}%",
                            100.0 * a.0,
                            100.0 * b.0
                        ),
                    });
                    claims.push(Claim {
                        claim: format!(
                            "{layout}: the reach filter raises executed coverage (viewpoint images)"
                        ),
                        holds: a.1 > b.1,
                        detail: format!(
                            "lhvp {:.1}% vs lhvp-nofilter {:.1}%",
                            100.0 * a.1,
                            100.0 * b.1
                        ),
                    });
                }
            }
            md.push('\n');
        }
    }

    /// Section 3. Parameters.
    fn params(&mut self) {
        let cfg = self.cfg;
        let results = self.results;
        let (md, claims) = (&mut self.md, &mut self.claims);
        if cfg.only.contains(&Experiment::Params) {
            let _ = writeln!(
                md,
                "## 3. Effect of v_base, T_step and v_eef ({}, lhvp)\n\n| layout | varied | value | coverage | patrol time |\n|---|---|---|---|---|",
                cfg.main_path()
            );
            for layout in &cfg.layouts {
                for param in Param::ALL {
                    let name = param.names().0;
                    for (v, c, t) in param.cells(cfg, results, layout) {
                        let _ =
                            writeln!(md, "| {layout} | {name} | {v} | {} | {t:.0} s |", c.pct());
                    }
                }
                let vb = Param::VBase.cells(cfg, results, layout);
                if let (Some(slow), Some(fast)) = (vb.first(), vb.last())
                    && slow.0 < fast.0
                {
                    claims.push(Claim {
                        claim: format!(
                            "{layout}: a slower base covers at least as much (within one point)"
                        ),
                        holds: slow.1.mean >= fast.1.mean - 0.01,
                        detail: format!(
                            "v_base {} m/s: {:.1}%, {} m/s: {:.1}%",
                            slow.0,
                            100.0 * slow.1.mean,
                            fast.0,
                            100.0 * fast.1.mean
                        ),
                    });
                }
                // The paper's other two trends: a shorter step covers more (more
                // views), a faster end effector covers more (a larger region).
                // Each between the ends of its sweep, within one point.
                let ends = |param: Param| {
                    let cells = param.cells(cfg, results, layout);
                    let lo = cells.iter().min_by(|a, b| a.0.total_cmp(&b.0)).cloned();
                    let hi = cells.iter().max_by(|a, b| a.0.total_cmp(&b.0)).cloned();
                    lo.zip(hi).filter(|(lo, hi)| lo.0 < hi.0)
                };
                if let Some((short, long)) = ends(Param::TStep) {
                    claims.push(Claim {
                        claim: format!(
                            "{layout}: a shorter T_step covers at least as much (within one point)"
                        ),
                        holds: short.1.mean >= long.1.mean - 0.01,
                        detail: format!(
                            "T_step {} s: {:.1}%, {} s: {:.1}%",
                            short.0,
                            100.0 * short.1.mean,
                            long.0,
                            100.0 * long.1.mean
                        ),
                    });
                }
                if let Some((slow, fast)) = ends(Param::VEef) {
                    claims.push(Claim {
                        claim: format!(
                            "{layout}: a faster end effector covers at least as much (within one point)"
                        ),
                        holds: fast.1.mean >= slow.1.mean - 0.01,
                        detail: format!(
                            "v_eef {} m/s: {:.1}%, {} m/s: {:.1}%",
                            fast.0,
                            100.0 * fast.1.mean,
                            slow.0,
                            100.0 * slow.1.mean
                        ),
                    });
                }
            }
            md.push('\n');
        }
    }

    /// Section 4. Stopping.
    fn stopping(&mut self) {
        let cfg = self.cfg;
        let p = Pick { rs: self.results };
        let (md, claims) = (&mut self.md, &mut self.claims);
        if cfg.only.contains(&Experiment::Stopping) {
            let _ = writeln!(
                md,
                "## 4. Stopping {} s at every base pose, or not (lhvp)\n\n| layout | path | without stopping: coverage, time, rate | with stopping: coverage, time, rate | paper (linear?): without, with |\n|---|---|---|---|---|",
                cfg.stop_s
            );
            let paper = |path: &str| match path {
                "zigzag" => "(1.49 %/s, 42 s), (1.34 %/s, 52 s)",
                "straight" => "(2.72 %/s, 18 s), (2.34 %/s, 24 s)",
                "loop" => "(1.27 %/s, 48 s), (1.14 %/s, 59 s)",
                _ => "—",
            };
            let mut rate_holds = true;
            let mut details = Vec::new();
            for layout in &cfg.layouts {
                for path in &cfg.paths {
                    let mut cols = Vec::new();
                    let mut rates = Vec::new();
                    for stop in [0.0, cfg.stop_s] {
                        let sel = |r: &RunResult| {
                            is(Experiment::Stopping)(r)
                                && &r.spec.layout == layout
                                && &r.spec.path == path
                                && r.spec.stop_s == stop
                        };
                        let (Some(c), Some(t), Some(rate)) = (
                            p.cell(sel, |r| r.all_images.mean),
                            p.cell(sel, |r| r.patrol_s),
                            p.cell(sel, |r| 100.0 * r.all_images.mean / r.patrol_s),
                        ) else {
                            continue;
                        };
                        cols.push(format!(
                            "{}, {:.0} s, {:.2} %/s",
                            c.pct(),
                            t.mean,
                            rate.mean
                        ));
                        rates.push(rate.mean);
                    }
                    if cols.len() == 2 {
                        let _ = writeln!(
                            md,
                            "| {layout} | {path} | {} | {} | {} |",
                            cols[0],
                            cols[1],
                            paper(path)
                        );
                        rate_holds &= rates[0] > rates[1];
                        details.push(format!(
                            "{layout}/{path} {:.2} vs {:.2} %/s",
                            rates[0], rates[1]
                        ));
                    }
                }
            }
            if !details.is_empty() {
                claims.push(Claim {
                    claim: "not stopping covers faster (higher coverage rate)".into(),
                    holds: rate_holds,
                    detail: details.join("; "),
                });
            }
            md.push('\n');
        }
    }

    /// Section 5. All images against viewpoint images.
    fn images(&mut self) {
        let cfg = self.cfg;
        let p = Pick { rs: self.results };
        let results = self.results;
        let md = &mut self.md;
        let main_w = main_weighting(cfg);
        let default_params = at_default_params(cfg);
        if cfg.only.contains(&Experiment::Images) || cfg.only.contains(&Experiment::Coverage) {
            let _ = writeln!(
                md,
                "## 5. All images against viewpoint images only (lhvp)\n\n| layout | path | all images | viewpoint images | paper (triangle): all, viewpoint |\n|---|---|---|---|---|"
            );
            let paper = |path: &str| match path {
                "zigzag" => "78.25%, 69.8%",
                "straight" => "40.1%, 23.41%",
                "loop" => "59.7%, 47.3%",
                _ => "—",
            };
            for layout in &cfg.layouts {
                for path in &cfg.paths {
                    let sel = |r: &RunResult| {
                        is(Experiment::Coverage)(r)
                            && main_w(r)
                            && r.spec.method == "lhvp"
                            && &r.spec.layout == layout
                            && &r.spec.path == path
                            && default_params(r)
                    };
                    if let (Some(a), Some(v)) = (
                        p.cell(sel, |r| r.all_images.mean),
                        p.cell(sel, |r| r.viewpoint_images.mean),
                    ) {
                        let _ = writeln!(
                            md,
                            "| {layout} | {path} | {} | {} | {} |",
                            a.pct(),
                            v.pct(),
                            paper(path)
                        );
                    }
                }
            }
            // Viewpoint frames are a subset of all frames, so this holds by
            // construction: a sanity check of the evaluator, not a claim of
            // the paper.
            let below = results
                .iter()
                .filter(|r| r.all_images.mean < r.viewpoint_images.mean)
                .count();
            let _ = writeln!(
                md,
                "\nSanity check (true by construction, no claim of the paper): all images cover at least as much as viewpoint images only in {} of {} runs.",
                results.len() - below,
                results.len()
            );
            md.push('\n');
        }
    }

    /// Section 6. Multiple patrols.
    fn patrols(&mut self) {
        let cfg = self.cfg;
        let p = Pick { rs: self.results };
        let md = &mut self.md;
        if cfg.only.contains(&Experiment::Patrols) {
            let _ = writeln!(
                md,
                "## 6. Multiple patrols, the seen state carried over ({}, lhvp)\n\n| layout | {} |\n|---|{}",
                cfg.main_path(),
                (1..=cfg.patrols)
                    .map(|k| format!("after patrol {k}"))
                    .collect::<Vec<_>>()
                    .join(" | "),
                "---|".repeat(cfg.patrols)
            );
            for layout in &cfg.layouts {
                let sel = |r: &RunResult| is(Experiment::Patrols)(r) && &r.spec.layout == layout;
                let cols: Vec<String> = (0..cfg.patrols)
                    .filter_map(|k| p.cell(sel, |r| r.after_patrol.get(k).copied().unwrap_or(0.0)))
                    .map(|c| c.pct())
                    .collect();
                let _ = writeln!(md, "| {layout} | {} |", cols.join(" | "));
            }
            md.push('\n');
        }
    }

    /// Section 7. The paper's real-world settings.
    fn realworld(&mut self) {
        let cfg = self.cfg;
        let p = Pick { rs: self.results };
        let (md, claims) = (&mut self.md, &mut self.claims);
        if cfg.only.contains(&Experiment::Realworld) {
            let [t1, t2] = REALWORLD.t_steps_s;
            let _ = writeln!(
                md,
                "## 7. The paper's real-world settings (v_base {} m/s, v_eef {} m/s, {:.0} cm registration)\n\n| layout | path | lhvp, T_step {t1} s | lhvp, T_step {t2} s | nearest, T_step {t1} s | nearest, T_step {t2} s | views on time / due, mean (lhvp, {t1} s; {t2} s) | paper (its lab): lhvp, nearest |\n|---|---|---|---|---|---|---|---|",
                REALWORLD.v_base_mps,
                REALWORLD.v_eef_mps,
                100.0 * REALWORLD.registration_m
            );
            let paper = |path: &str| match path {
                "zigzag" => "57.8 / 50.6 %, 32.4 / 29.9 %",
                "straight" => "20.48 / 19.32 %, 16.7 / 18.2 %",
                "loop" => "47.4 / 48.5 %, 30.2 / 31.4 %",
                _ => "—",
            };
            let mut holds = true;
            let mut details = Vec::new();
            for layout in &cfg.layouts {
                for path in &cfg.paths {
                    let sel = |m: &'static str, t: f64| {
                        move |r: &RunResult| {
                            is(Experiment::Realworld)(r)
                                && r.spec.method == m
                                && &r.spec.layout == layout
                                && &r.spec.path == path
                                && r.spec.t_step_s == t
                        }
                    };
                    let cov = |m, t| p.cell(sel(m, t), |r| r.all_images.mean);
                    let on_time = |t| {
                        let due = p.cell(sel("lhvp", t), |r| r.views[0] as f64);
                        let on = p.cell(sel("lhvp", t), |r| r.views[1] as f64);
                        match (on, due) {
                            (Some(on), Some(due)) => format!("{:.1} / {:.1}", on.mean, due.mean),
                            _ => "—".into(),
                        }
                    };
                    let cells = [
                        cov("lhvp", t1),
                        cov("lhvp", t2),
                        cov("nearest", t1),
                        cov("nearest", t2),
                    ];
                    if cells.iter().all(|c| c.is_none()) {
                        continue;
                    }
                    let text: Vec<String> = cells
                        .iter()
                        .map(|c| c.as_ref().map_or("—".into(), |c| c.pct()))
                        .collect();
                    let _ = writeln!(
                        md,
                        "| {layout} | {path} | {} | {}; {} | {} |",
                        text.join(" | "),
                        on_time(t1),
                        on_time(t2),
                        paper(path)
                    );
                    for (k, t) in [t1, t2].into_iter().enumerate() {
                        if let (Some(a), Some(b)) = (&cells[k], &cells[k + 2]) {
                            holds &= a.mean > b.mean;
                            details.push(format!(
                                "{layout}/{path} {t} s {:.1} vs {:.1}",
                                100.0 * a.mean,
                                100.0 * b.mean
                            ));
                        }
                    }
                }
            }
            if !details.is_empty() {
                claims.push(Claim {
                    claim: "real-world settings: LHVP covers more than see-nearest on every layout, path and T_step".into(),
                    holds,
                    detail: details.join("; "),
                });
            }
            md.push('\n');
        }
    }

    /// The claims, decided.
    fn claims_table(&mut self) {
        let (md, claims) = (&mut self.md, &self.claims);
        let _ = writeln!(
            md,
            "## Claims\n\n| claim | holds | numbers |\n|---|---|---|"
        );
        for c in claims {
            let _ = writeln!(
                md,
                "| {} | {} | {} |",
                c.claim,
                if c.holds { "yes" } else { "**no**" },
                c.detail
            );
        }
    }
}

/// The curves of the params and patrols experiments, as SVG and PNG under
/// `dir`: coverage against v_base, T_step and v_eef (one line per layout,
/// the seeds' range as error bars), and coverage after each patrol.
pub fn plots(
    cfg: &EvalConfig,
    results: &[RunResult],
    dir: &std::path::Path,
) -> Result<Vec<std::path::PathBuf>, String> {
    use crate::plots::{Series, line_chart};
    std::fs::create_dir_all(dir).map_err(|e| format!("{}: {e}", dir.display()))?;
    let mut out = Vec::new();
    if cfg.only.contains(&Experiment::Params) {
        for param in Param::ALL {
            let (x_desc, stem) = param.names();
            let series: Vec<Series> = cfg
                .layouts
                .iter()
                .map(|layout| Series {
                    name: format!("{}/{}", layout_label(layout), cfg.main_path()),
                    points: param
                        .cells(cfg, results, layout)
                        .into_iter()
                        .map(|(v, c, _)| (v, c.mean, c.lo, c.hi))
                        .collect(),
                })
                .collect();
            out.extend(line_chart(
                &dir.join(format!("coverage_vs_{stem}")),
                &format!("Coverage against {x_desc} (lhvp, executed)"),
                x_desc,
                &series,
            )?);
        }
    }
    if cfg.only.contains(&Experiment::Patrols) {
        let series: Vec<Series> = cfg
            .layouts
            .iter()
            .map(|layout| Series {
                name: format!("{}/{}", layout_label(layout), cfg.main_path()),
                points: (0..cfg.patrols)
                    .filter_map(|k| {
                        let sel: Vec<f64> = results
                            .iter()
                            .filter(|r| {
                                r.spec.experiment == Experiment::Patrols && &r.spec.layout == layout
                            })
                            .filter_map(|r| r.after_patrol.get(k).copied())
                            .collect();
                        Cell::of(&sel).map(|c| ((k + 1) as f64, c.mean, c.lo, c.hi))
                    })
                    .collect(),
            })
            .collect();
        out.extend(line_chart(
            &dir.join("coverage_vs_patrols"),
            "Coverage after each patrol, the seen state carried over",
            "patrols",
            &series,
        )?);
    }
    Ok(out)
}

/// Colour of a method in the maps.
fn method_colour(m: &str) -> (u8, u8, u8) {
    match m {
        "lhvp" => (20, 90, 220),
        "nearest" => (230, 120, 20),
        "lhvp-lookahead" => (30, 160, 60),
        _ => (120, 120, 120),
    }
}

/// Coverage over the patrol's time per method, and a top-down map per
/// layout and path with every viewpoint image's footprint (what it
/// observed, seen from above) and gaze (camera to where its optical axis
/// meets the scene), coloured by method: first seed, coverage study.
pub fn study_plots(
    cfg: &EvalConfig,
    results: &[RunResult],
    dir: &std::path::Path,
) -> Result<Vec<std::path::PathBuf>, String> {
    use crate::plots::{Series, line_chart};
    let mut out = Vec::new();
    if !cfg.only.contains(&Experiment::Coverage) {
        return Ok(out);
    }
    std::fs::create_dir_all(dir).map_err(|e| format!("{}: {e}", dir.display()))?;
    let Some(&seed) = cfg.seeds.first() else {
        return Ok(out);
    };
    for layout in &cfg.layouts {
        let scene = lhvp_io::load_scene(layout)
            .map_err(|e| e.to_string())?
            .scene;
        for path in &cfg.paths {
            let runs: Vec<&RunResult> = results
                .iter()
                .filter(|r| {
                    r.spec.experiment == Experiment::Coverage
                        && r.spec.ig_weighting == cfg.ig_weighting.name()
                        && &r.spec.layout == layout
                        && &r.spec.path == path
                        && r.spec.seed == seed
                })
                .collect();
            if runs.is_empty() {
                continue;
            }
            let series: Vec<Series> = runs
                .iter()
                .map(|r| Series {
                    name: r.spec.method.to_string(),
                    points: r.over_time.iter().map(|&(t, c)| (t, c, c, c)).collect(),
                })
                .collect();
            out.extend(line_chart(
                &dir.join(format!(
                    "coverage_over_time_{}_{path}",
                    layout_label(layout)
                )),
                &format!("Coverage over the patrol, {layout}/{path} (seed {seed})"),
                "time (s)",
                &series,
            )?);
            let mut overlay = lhvp_io::Overlay::default();
            if let Some(pi) = scene.paths.iter().position(|p| &p.name == path) {
                let poses = scene.paths[pi].discretize(cfg.v_base_mps * cfg.t_step_s);
                overlay.paths.push((pi, poses));
            }
            for r in &runs {
                let c = method_colour(r.spec.method);
                overlay
                    .legend
                    .push((format!("{} (footprint, gaze)", r.spec.method), c));
                for f in &r.footprints {
                    overlay.polygons.push((f.clone(), c));
                }
                for g in &r.gazes {
                    overlay
                        .polylines
                        .push((vec![[g[0], g[1]], [g[2], g[3]]], c));
                    overlay.points.push(([g[2], g[3]], c));
                }
            }
            for ext in ["png", "svg"] {
                let f = dir.join(format!("gazes_{}_{path}.{ext}", layout_label(layout)));
                lhvp_io::render_top_down(&scene, &overlay, &f).map_err(|e| e.to_string())?;
                out.push(f);
            }
        }
    }
    Ok(out)
}

/// `results.json`: the configuration, the wall time, the binary's claims
/// and every run's figures. `tools/claims_check.py` decides the claims
/// again from `config` and `runs` alone.
pub fn results_json(
    cfg: &EvalConfig,
    results: &[RunResult],
    claims: &[Claim],
    wall_s: f64,
) -> serde_json::Value {
    serde_json::json!({
        "config": cfg,
        "wall_s": wall_s,
        "claims": claims,
        "runs": results,
    })
}
