//! Does a robot body fit along a path? The clearance between an oriented
//! footprint rectangle and the occupied columns of the voxel grid.

use crate::grid::VoxelGrid;
use crate::path::{BasePath, Pose2};

/// The columns of a grid occupied (by anything but the floor) between two
/// heights, in the floor plane.
#[derive(Clone, Debug)]
pub struct Occupancy2d {
    occupied: Vec<bool>,
    nx: usize,
    ny: usize,
    min: [f64; 2],
    s: f64,
}

impl Occupancy2d {
    /// Columns with a non-free voxel whose centre is within `[z_lo_m, z_hi_m]`.
    pub fn new(grid: &VoxelGrid, z_lo_m: f32, z_hi_m: f32) -> Self {
        let spec = grid.spec();
        let [nx, ny, nz] = spec.dims;
        let mut occupied = vec![false; nx as usize * ny as usize];
        for z in 1..nz {
            let zc = spec.min.z + (z as f32 + 0.5) * spec.voxel_size_m;
            if zc < z_lo_m || zc > z_hi_m {
                continue;
            }
            for y in 0..ny {
                for x in 0..nx {
                    if !grid.label(spec.index([x, y, z])).is_free() {
                        occupied[x as usize + nx as usize * y as usize] = true;
                    }
                }
            }
        }
        Self {
            occupied,
            nx: nx as usize,
            ny: ny as usize,
            min: [spec.min.x as f64, spec.min.y as f64],
            s: spec.voxel_size_m as f64,
        }
    }

    /// Distance from a rectangle of half extents `half_m` (x along the
    /// heading) at `pose` to the nearest occupied column (its voxel box, not
    /// its centre), looking `search_m` beyond the rectangle; negative when
    /// one is inside; `search_m` when none is near.
    pub fn clearance(&self, pose: &Pose2, half_m: [f64; 2], search_m: f64) -> f64 {
        let reach = half_m[0].hypot(half_m[1]) + search_m;
        let (c, sn) = (pose.yaw_rad.cos(), pose.yaw_rad.sin());
        let lo_x = (((pose.x_m - reach - self.min[0]) / self.s).floor().max(0.0)) as usize;
        let hi_x =
            (((pose.x_m + reach - self.min[0]) / self.s).ceil().max(0.0) as usize).min(self.nx);
        let lo_y = (((pose.y_m - reach - self.min[1]) / self.s).floor().max(0.0)) as usize;
        let hi_y =
            (((pose.y_m + reach - self.min[1]) / self.s).ceil().max(0.0) as usize).min(self.ny);
        let cell_r = self.s * std::f64::consts::FRAC_1_SQRT_2;
        let mut best = search_m;
        for y in lo_y..hi_y {
            for x in lo_x..hi_x {
                if !self.occupied[x + self.nx * y] {
                    continue;
                }
                let px = self.min[0] + (x as f64 + 0.5) * self.s - pose.x_m;
                let py = self.min[1] + (y as f64 + 0.5) * self.s - pose.y_m;
                let lx = (c * px + sn * py).abs() - half_m[0];
                let ly = (-sn * px + c * py).abs() - half_m[1];
                let d = if lx > 0.0 || ly > 0.0 {
                    lx.max(0.0).hypot(ly.max(0.0))
                } else {
                    lx.max(ly)
                };
                best = best.min(d - cell_r);
            }
        }
        best
    }

    /// The smallest clearance along a path sampled every `step_m`, and the
    /// pose where it occurs.
    pub fn path_clearance(&self, path: &BasePath, half_m: [f64; 2], step_m: f64) -> (f64, Pose2) {
        let mut worst = (f64::INFINITY, path.pose_at(0.0));
        let n = (path.length_m() / step_m).ceil() as usize;
        for k in 0..=n {
            let p = path.pose_at(k as f64 * step_m);
            let c = self.clearance(&p, half_m, 2.0);
            if c < worst.0 {
                worst = (c, p);
            }
        }
        worst
    }
}
