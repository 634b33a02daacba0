//! What `lhvp plan` prints and writes once the patrol is planned: its
//! figures, and `views.csv` and `views.png`.

use crate::output::out;
use anyhow::Result;
use lhvp_world::VoxelGrid;

/// The patrol's figures: coverage, step times, per target, the filters.
pub(crate) fn print_summary(
    scene: &lhvp_world::Scene,
    grid: &VoxelGrid,
    plan: &lhvp_plan::ViewPlan,
    mut step_ms: Vec<f64>,
    setup_s: f64,
    plan_s: f64,
) {
    let mut totals = lhvp_plan::FilterCounts::default();
    for v in &plan.views {
        totals.add(&v.counts);
    }
    step_ms.sort_by(f64::total_cmp);
    let med = step_ms.get(step_ms.len() / 2).copied().unwrap_or(0.0);
    let max = step_ms.last().copied().unwrap_or(0.0);
    out!(
        "planned coverage {:.2}% of {} target surface voxels; {} views, {} held; step time median {:.0} ms, max {:.0} ms; setup {:.2} s, plan {:.2} s",
        100.0 * plan.coverage(),
        grid.surface_count(),
        plan.views.len(),
        plan.views.iter().filter(|v| v.held).count(),
        med,
        max,
        setup_s,
        plan_s
    );
    let per_target: Vec<String> = scene
        .targets()
        .map(|t| {
            let r = grid.target_surface(t.target_id.unwrap_or(0));
            format!("{} {:.1}%", t.name, 100.0 * plan.seen.share_of(r))
        })
        .collect();
    out!("per target: {}", per_target.join(", "));
    out!(
        "filters over the patrol: sampled {}, camera in occupied space {}, looking outside the elevation band {}, IK failed {}, beyond TVP reach {}, joint limits {}, collision {}, kept {}",
        totals.sampled,
        totals.occupied,
        totals.elevation,
        totals.ik_failed,
        totals.reach,
        totals.limits,
        totals.collision,
        totals.kept
    );
    out!("golden hash {:016x}", plan.golden_hash());
}

/// `views.csv` and `views.png` (the views from above: the path and its
/// poses, each camera position with a short stroke along its gaze) in
/// `dir`.
pub(crate) fn write_views(
    dir: &std::path::Path,
    scene: &lhvp_world::Scene,
    path: &lhvp_world::BasePath,
    poses: &[lhvp_world::Pose2],
    plan: &lhvp_plan::ViewPlan,
    t_step_s: f64,
) -> Result<()> {
    std::fs::create_dir_all(dir).map_err(|e| {
        crate::output::coded(
            crate::output::Status::Failure,
            format!("creating {}: {e}", dir.display()),
        )
    })?;
    let file = dir.join("views.csv");
    lhvp_io::views::write_views_csv(&file, plan, t_step_s)?;
    out!("wrote {}", file.display());
    // The views from above: the path and its poses, each camera position
    // with a short stroke along its gaze.
    let mut overlay = lhvp_io::Overlay::default();
    if let Some(pi) = scene.paths.iter().position(|p| p.name == path.name) {
        overlay.paths.push((pi, poses.to_vec()));
    }
    for v in &plan.views {
        let t = v.camera.translation.vector;
        let g = v.camera.rotation * lhvp_kin::Vec3::z();
        let colour = if v.held { (200, 0, 0) } else { (20, 20, 20) };
        overlay.points.push(([t.x, t.y], colour));
        overlay
            .polylines
            .push((vec![[t.x, t.y], [t.x + 0.6 * g.x, t.y + 0.6 * g.y]], colour));
    }
    overlay.legend = vec![
        ("views: camera and gaze".into(), (20, 20, 20)),
        ("held (no feasible view)".into(), (200, 0, 0)),
    ];
    let picture = dir.join("views.png");
    lhvp_io::render_top_down(scene, &overlay, &picture)?;
    out!("wrote {}", picture.display());
    Ok(())
}
