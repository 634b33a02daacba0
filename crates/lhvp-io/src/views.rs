//! `views.csv`: the planned views, one row per base pose.

use std::io::Write;
use std::path::Path;

use lhvp_plan::ViewPlan;

use crate::error::{LoadError, LoadErrorKind};

/// The header of `views.csv` for a robot with `dof` joints.
pub fn header(dof: usize) -> String {
    let mut h = String::from(
        "step,t_s,base_x_m,base_y_m,base_yaw_rad,cam_x_m,cam_y_m,cam_z_m,qw,qx,qy,qz,ig,transit_ig,seen_total,coverage,held,out_of_time",
    );
    for i in 0..dof {
        h.push_str(&format!(",q{i}"));
    }
    h.push_str(",sampled,occupied,elevation,ik_failed,reach,limits,collision,kept");
    h
}

/// Write a plan as CSV; `t_step_s` turns steps into times.
pub fn write_views_csv(out: &Path, plan: &ViewPlan, t_step_s: f64) -> Result<(), LoadError> {
    let err = |e: std::io::Error| {
        LoadError::new(out.display().to_string(), LoadErrorKind::Io(e.to_string()))
    };
    let mut f = std::io::BufWriter::new(std::fs::File::create(out).map_err(err)?);
    let dof = plan.views.first().map(|v| v.q.len()).unwrap_or(0);
    writeln!(f, "{}", header(dof)).map_err(err)?;
    for v in &plan.views {
        let t = v.camera.translation.vector;
        let r = v.camera.rotation;
        let c = &v.counts;
        let cov = if plan.surface_total == 0 {
            0.0
        } else {
            v.seen_total as f64 / plan.surface_total as f64
        };
        write!(
            f,
            "{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{:.6},{},{}",
            v.step,
            v.step as f64 * t_step_s,
            v.base.x_m,
            v.base.y_m,
            v.base.yaw_rad,
            t.x,
            t.y,
            t.z,
            r.w,
            r.i,
            r.j,
            r.k,
            v.ig,
            v.transit_ig,
            v.seen_total,
            cov,
            v.held as u8,
            v.out_of_time as u8
        )
        .map_err(err)?;
        for q in v.q.as_slice() {
            write!(f, ",{q}").map_err(err)?;
        }
        writeln!(
            f,
            ",{},{},{},{},{},{},{},{}",
            c.sampled, c.occupied, c.elevation, c.ik_failed, c.reach, c.limits, c.collision, c.kept
        )
        .map_err(err)?;
    }
    f.flush().map_err(err)
}
