//! `lhvp robot check`.

use crate::output::out;
use std::path::Path;

use anyhow::Result;
use lhvp_kin::{IkParams, JointKind, JointVec, tvp_reach_rad};

/// The step time the TVP column is printed for (the paper's T_step).
const T_STEP_S: f64 = 2.0;

pub fn check(config: Option<&Path>, json: bool) -> Result<()> {
    crate::output::set_json(json);
    let loaded = lhvp_io::load_robot(config)?;
    let robot = &loaded.robot;
    let chain = &robot.chain;
    let mut doc = serde_json::json!({
        "files": {"robot": loaded.files[0], "urdf": loaded.files[1],
                  "limits": loaded.files[2], "camera": loaded.files[3]},
        "base_link": chain.base_link(),
        "tip_link": chain.tip_link(),
        "reach_bound_m": chain.reach_bound_m(),
        "collision_margin_m": loaded.collision_margin_m,
    });
    let mut joints = Vec::new();
    out!("robot config  {}", loaded.files[0]);
    out!("urdf          {}", loaded.files[1]);
    out!("limits        {}", loaded.files[2]);
    out!("camera        {}", loaded.files[3]);
    out!();
    out!(
        "chain {} -> {}: {} movable joints, {} links",
        chain.base_link(),
        chain.tip_link(),
        chain.dof(),
        chain.links().len()
    );
    out!(
        "  {:<3} {:<12} {:<10} {:<18} {:>9} {:>9}  {:>7} {:>8} {:>8}  {:>10}",
        "#",
        "joint",
        "kind",
        "axis",
        "lower",
        "upper",
        "v_max",
        "a_max",
        "j_max",
        "TVP(2 s)"
    );
    for (i, (j, l)) in chain.joints().iter().zip(&robot.limits).enumerate() {
        let kind = match j.kind {
            JointKind::Revolute => "revolute",
            JointKind::Continuous => "continuous",
            JointKind::Prismatic => "prismatic",
        };
        let d = &l.dynamics;
        joints.push(serde_json::json!({
            "name": j.name, "kind": kind, "axis": [j.axis.x, j.axis.y, j.axis.z],
            "lower": l.lower, "upper": l.upper, "max_velocity": d.max_velocity,
            "max_acceleration": d.max_acceleration, "max_jerk": d.max_jerk,
        }));
        out!(
            "  {:<3} {:<12} {:<10} [{:>4.1} {:>4.1} {:>4.1}]  {:>9.4} {:>9.4}  {:>7.2} {:>8.2} {:>8.2}  {:>10.3}",
            i,
            j.name,
            kind,
            j.axis.x,
            j.axis.y,
            j.axis.z,
            l.lower,
            l.upper,
            d.max_velocity,
            d.max_acceleration,
            d.max_jerk,
            tvp_reach_rad(d.max_velocity, d.max_acceleration, T_STEP_S)
        );
    }
    out!(
        "  position limits in rad (m for prismatic); v/a/j in rad/s, rad/s^2, rad/s^3; TVP reach in rad"
    );
    out!(
        "  reach bound from the first joint: {:.3} m",
        chain.reach_bound_m()
    );
    out!();
    let shapes = robot.collision.shapes();
    out!(
        "arm collision: {} shapes, margin {:.3} m",
        shapes.len(),
        loaded.collision_margin_m
    );
    let mut collision = Vec::new();
    for s in shapes {
        let shape = shape_text(&s.shape);
        out!("  {:<22} {shape}", chain.links()[s.link].name);
        collision.push(serde_json::json!({
            "link": chain.links()[s.link].name,
            "shape": shape,
        }));
    }
    doc["joints"] = joints.into();
    doc["collision"] = collision.into();
    out!();
    let cam = loaded.camera;
    doc["camera"] = serde_json::json!({
        "width_px": cam.width_px, "height_px": cam.height_px,
        "fx": cam.fx, "fy": cam.fy, "cx": cam.cx, "cy": cam.cy,
        "depth_min_m": cam.depth_min_m, "depth_max_m": cam.depth_max_m,
        "ray_downsample": loaded.ray_downsample, "rate_hz": loaded.camera_rate_hz,
    });
    out!(
        "camera: {}x{} px, fov {:.1}x{:.1} deg, depth {:.2}..{:.2} m, rays {}x{} (downsample {}), stream {} Hz",
        cam.width_px,
        cam.height_px,
        cam.hfov_deg(),
        cam.vfov_deg(),
        cam.depth_min_m,
        cam.depth_max_m,
        cam.width_px / loaded.ray_downsample,
        cam.height_px / loaded.ray_downsample,
        loaded.ray_downsample,
        loaded.camera_rate_hz
    );
    out!();

    doc["poses"] = print_poses(robot).into();
    // IK self-check between the named poses.
    if let (Some((from, q0)), Some((to, q1))) = (robot.poses.first(), robot.poses.last()) {
        let target = chain.fk(q1);
        out!();
        match robot.ik().solve(&target, q0, &IkParams::default()) {
            Ok(sol) => out!(
                "IK from `{from}` to FK(`{to}`): converged in {} iterations, residual {:.2e} m, {:.2e} rad",
                sol.iterations,
                sol.residual_m,
                sol.residual_rad
            ),
            Err(e) => out!("IK from `{from}` to FK(`{to}`): {e}"),
        }
    }
    crate::output::json(&doc);
    Ok(())
}

/// FK of the zero configuration and of every named pose, link by link,
/// with the tip's orientation and the manipulability.
fn print_poses(robot: &lhvp_kin::Robot) -> Vec<serde_json::Value> {
    let chain = &robot.chain;
    let mut poses_json = Vec::new();
    let mut poses: Vec<(String, JointVec)> = vec![("zero".into(), JointVec::zeros(chain.dof()))];
    poses.extend(robot.poses.iter().cloned());
    for (name, q) in &poses {
        let in_limits = if robot.within_limits(q) {
            ""
        } else {
            "  (outside the joint limits)"
        };
        out!("pose `{name}` q = {:?}{in_limits}", q.as_slice());
        let link_poses = chain.link_poses(q);
        for (l, p) in chain.links().iter().zip(&link_poses) {
            let t = p.translation.vector;
            out!(
                "  {:<22} xyz [{:>7.4} {:>7.4} {:>7.4}]",
                l.name,
                t.x,
                t.y,
                t.z
            );
        }
        let tip = chain.fk(q);
        let tt = tip.translation.vector;
        poses_json.push(serde_json::json!({
            "name": name, "q": q.as_slice(), "within_limits": robot.within_limits(q),
            "tip_xyz": [tt.x, tt.y, tt.z],
        }));
        let (r, p, y) = tip.rotation.euler_angles();
        let fwd = tip.rotation * lhvp_kin::Vec3::z();
        out!(
            "  tip rpy [{:>7.4} {:>7.4} {:>7.4}] rad; optical axis (z) looks along [{:>6.3} {:>6.3} {:>6.3}]",
            r,
            p,
            y,
            fwd.x,
            fwd.y,
            fwd.z
        );
        let (_, jac) = chain.jacobian(q);
        let m = jac.to_matrix();
        let manip = (m.clone() * m.transpose()).determinant().max(0.0).sqrt();
        out!(
            "  manipulability sqrt(det(J J^T)) = {manip:.5}{}",
            if manip < 1e-4 { "  (singular)" } else { "" }
        );
    }
    poses_json
}

/// A collision shape in a line: a primitive's fields, a hull's size.
fn shape_text(s: &lhvp_kin::CollisionShape) -> String {
    match s {
        lhvp_kin::CollisionShape::ConvexHull { points, file } => {
            let (mut lo, mut hi) = (
                lhvp_kin::Vec3::repeat(f64::MAX),
                lhvp_kin::Vec3::repeat(f64::MIN),
            );
            for p in points {
                lo = lo.inf(p);
                hi = hi.sup(p);
            }
            let e = hi - lo;
            format!(
                "convex hull of {} vertices, {:.3} x {:.3} x {:.3} m, from {file}",
                points.len(),
                e.x,
                e.y,
                e.z
            )
        }
        other => format!("{other:?}"),
    }
}
