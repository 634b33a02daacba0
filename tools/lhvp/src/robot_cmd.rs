//! `lhvp robot check`.

use std::path::Path;

use anyhow::Result;
use lhvp_kin::{IkParams, JointKind, JointVec, tvp_reach_rad};

/// The step time the TVP column is printed for (the paper's T_step).
const T_STEP_S: f64 = 2.0;

pub fn check(config: Option<&Path>) -> Result<()> {
    let loaded = lhvp_io::load_robot(config)?;
    let robot = &loaded.robot;
    let chain = &robot.chain;
    println!("robot config  {}", loaded.files[0]);
    println!("urdf          {}", loaded.files[1]);
    println!("limits        {}", loaded.files[2]);
    println!("camera        {}", loaded.files[3]);
    println!();
    println!(
        "chain {} -> {}: {} movable joints, {} links",
        chain.base_link(),
        chain.tip_link(),
        chain.dof(),
        chain.links().len()
    );
    println!(
        "  {:<3} {:<12} {:<10} {:<18} {:>9} {:>9}  {:>7} {:>8} {:>8}  {:>10}",
        "#", "joint", "kind", "axis", "lower", "upper", "v_max", "a_max", "j_max", "TVP(2 s)"
    );
    for (i, (j, l)) in chain.joints().iter().zip(&robot.limits).enumerate() {
        let kind = match j.kind {
            JointKind::Revolute => "revolute",
            JointKind::Continuous => "continuous",
            JointKind::Prismatic => "prismatic",
        };
        let d = &l.dynamics;
        println!(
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
    println!(
        "  position limits in rad (m for prismatic); v/a/j in rad/s, rad/s^2, rad/s^3; TVP reach in rad"
    );
    println!(
        "  reach bound from the first joint: {:.3} m",
        chain.reach_bound_m()
    );
    println!();
    let shapes = robot.collision.shapes();
    println!(
        "arm collision: {} shapes, margin {:.3} m",
        shapes.len(),
        loaded.collision_margin_m
    );
    for s in shapes {
        println!("  {:<22} {:?}", chain.links()[s.link].name, s.shape);
    }
    println!();
    let cam = loaded.camera;
    println!(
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
    println!();

    let mut poses: Vec<(String, JointVec)> = vec![("zero".into(), JointVec::zeros(chain.dof()))];
    poses.extend(robot.poses.iter().cloned());
    for (name, q) in &poses {
        let in_limits = if robot.within_limits(q) {
            ""
        } else {
            "  (outside the joint limits)"
        };
        println!("pose `{name}` q = {:?}{in_limits}", q.as_slice());
        let link_poses = chain.link_poses(q);
        for (l, p) in chain.links().iter().zip(&link_poses) {
            let t = p.translation.vector;
            println!(
                "  {:<22} xyz [{:>7.4} {:>7.4} {:>7.4}]",
                l.name, t.x, t.y, t.z
            );
        }
        let tip = chain.fk(q);
        let (r, p, y) = tip.rotation.euler_angles();
        let fwd = tip.rotation * lhvp_kin::Vec3::z();
        println!(
            "  tip rpy [{:>7.4} {:>7.4} {:>7.4}] rad; optical axis (z) looks along [{:>6.3} {:>6.3} {:>6.3}]",
            r, p, y, fwd.x, fwd.y, fwd.z
        );
        let (_, jac) = chain.jacobian(q);
        let m = jac.to_matrix();
        let manip = (m.clone() * m.transpose()).determinant().max(0.0).sqrt();
        println!(
            "  manipulability sqrt(det(J J^T)) = {manip:.5}{}",
            if manip < 1e-4 { "  (singular)" } else { "" }
        );
    }
    // IK self-check between the named poses.
    if let (Some((from, q0)), Some((to, q1))) = (robot.poses.first(), robot.poses.last()) {
        let target = chain.fk(q1);
        println!();
        match robot.ik().solve(&target, q0, &IkParams::default()) {
            Ok(sol) => println!(
                "IK from `{from}` to FK(`{to}`): converged in {} iterations, residual {:.2e} m, {:.2e} rad",
                sol.iterations, sol.residual_m, sol.residual_rad
            ),
            Err(e) => println!("IK from `{from}` to FK(`{to}`): {e}"),
        }
    }
    Ok(())
}
