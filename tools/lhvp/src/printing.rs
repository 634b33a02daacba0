//! What the patrol commands print of a run: its summary and its exact
//! coverage.

use crate::output::out;
use lhvp_runtime::summary::Summary;

/// Print a run's exact coverage.
pub fn print_coverage(c: &lhvp_eval::RunCoverage) {
    let s = &c.spec;
    out!(
        "coverage (exact meshes, executed camera): registration {:.3} m, {} samples ({} per m^2), {}x{} px image{}, {:.1} s",
        s.registration_m,
        c.samples,
        s.density_per_m2,
        c.image_px[0],
        c.image_px[1],
        if s.pixel_stride > 1 {
            format!(" cast every {} px", s.pixel_stride)
        } else {
            " cast in full".to_string()
        },
        c.wall_s
    );
    for r in [&c.all_images, &c.viewpoint_images] {
        let name = match r.images {
            lhvp_eval::Images::All => "all images",
            lhvp_eval::Images::Viewpoints => "viewpoint images",
        };
        let per: Vec<String> = r
            .per_asset
            .iter()
            .map(|a| format!("{} {:.1}%", a.name, 100.0 * a.fraction))
            .collect();
        out!(
            "  {name:>16} ({} frames): mean {:.2}% (max {:.2}%, min {:.2}%): {}",
            r.frames,
            100.0 * r.mean,
            100.0 * r.max,
            100.0 * r.min,
            per.join(", ")
        );
    }
}

/// Print a run's summary.
pub fn print_summary(s: &Summary) {
    let v = &s.views;
    let p = &s.plans;
    let f = &s.safety;
    out!(
        "{} base poses; views: {} due, {} on time, {} late (max {:.3} s), {} not adopted, {} overtaken; max joint error at a view {:.4} rad",
        s.base_poses,
        v.due,
        v.on_time,
        v.late,
        v.max_late_s,
        v.not_adopted,
        v.overtaken,
        v.max_q_err_rad
    );
    for m in &v.misses {
        out!("  {m}");
    }
    out!(
        "plans: {} requested, {} adopted ({} pipelined), {} refused, {} late, {} over the {:.0} ms budget (wall clock), {} empty, {} skipped, {} replanned for a deviation",
        p.requests,
        p.adopted,
        p.pipelined,
        p.refused,
        p.late,
        p.over_budget,
        s.params.budget_s * 1e3,
        p.empty,
        p.skipped,
        p.replans
    );
    let arm = if s.runtime == lhvp_runtime::summary::Runtime::Sim {
        format!(
            "{} setpoints checked on the arm, {} beyond a limit",
            f.setpoints_checked, f.limit_violations
        )
    } else {
        "the arm driver checks the setpoints it receives".to_string()
    };
    out!(
        "safety: final mode {:?}, fault {:?}, {} ticks holding, {} odometry and {} joint states rejected; {arm}",
        f.final_mode,
        f.fault,
        f.holding_ticks,
        f.odom_rejected,
        f.joints_rejected
    );
    let show = |name: &str, p: &Option<lhvp_exec::telemetry::Percentiles>| match p {
        Some(p) => out!("{name:>16}: {p}"),
        None => out!("{name:>16}: none"),
    };
    show("tick compute", &s.timing.tick_compute);
    show("tick jitter", &s.timing.tick_jitter);
    show("planner", &s.timing.planner);
    show("over budget by", &s.timing.plan_over_budget);
    out!(
        "coverage (the planner's own voxel model): planned {:.2}%, executed {:.2}%; {} ticks, {:.1} s simulated in {:.1} s",
        100.0 * s.coverage_voxel.planned,
        100.0 * s.coverage_voxel.executed,
        s.ticks,
        s.sim_s,
        s.wall_s
    );
}
