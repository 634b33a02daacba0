//! Pinhole camera in the REP-103 optical frame (z forward, x right, y down),
//! and the bundle of rays information gain casts.

use crate::math::Vec3;

/// Pinhole intrinsics and depth range.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Camera {
    /// Image width, pixels.
    pub width_px: u32,
    /// Image height, pixels.
    pub height_px: u32,
    /// Focal length along x, pixels.
    pub fx: f32,
    /// Focal length along y, pixels.
    pub fy: f32,
    /// Principal point x, pixels.
    pub cx: f32,
    /// Principal point y, pixels.
    pub cy: f32,
    /// Nearest usable depth, metres.
    pub depth_min_m: f32,
    /// Farthest usable depth, metres.
    pub depth_max_m: f32,
}

/// Invalid camera parameters.
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum CameraError {
    /// A value is out of range.
    #[error("`{field}` = {value} is out of range; allowed {allowed}")]
    OutOfRange {
        /// The field.
        field: &'static str,
        /// The value given.
        value: f64,
        /// What is allowed.
        allowed: &'static str,
    },
}

fn check(
    field: &'static str,
    value: f64,
    ok: bool,
    allowed: &'static str,
) -> Result<(), CameraError> {
    if ok && value.is_finite() {
        Ok(())
    } else {
        Err(CameraError::OutOfRange {
            field,
            value,
            allowed,
        })
    }
}

impl Camera {
    /// From image size and full fields of view (degrees), principal point at
    /// the image centre.
    pub fn from_fov(
        width_px: u32,
        height_px: u32,
        hfov_deg: f64,
        vfov_deg: f64,
        depth_min_m: f64,
        depth_max_m: f64,
    ) -> Result<Self, CameraError> {
        check(
            "width_px",
            width_px as f64,
            (1..=100_000).contains(&width_px),
            "1 ..= 100000",
        )?;
        check(
            "height_px",
            height_px as f64,
            (1..=100_000).contains(&height_px),
            "1 ..= 100000",
        )?;
        check(
            "hfov_deg",
            hfov_deg,
            hfov_deg > 0.0 && hfov_deg < 179.0,
            "(0, 179) degrees",
        )?;
        check(
            "vfov_deg",
            vfov_deg,
            vfov_deg > 0.0 && vfov_deg < 179.0,
            "(0, 179) degrees",
        )?;
        check("depth_min_m", depth_min_m, depth_min_m >= 0.0, ">= 0 m")?;
        check(
            "depth_max_m",
            depth_max_m,
            depth_max_m > depth_min_m && depth_max_m <= 100.0,
            "(depth_min_m, 100] m",
        )?;
        let fx = (width_px as f64 / 2.0) / (hfov_deg.to_radians() / 2.0).tan();
        let fy = (height_px as f64 / 2.0) / (vfov_deg.to_radians() / 2.0).tan();
        Ok(Self {
            width_px,
            height_px,
            fx: fx as f32,
            fy: fy as f32,
            cx: width_px as f32 / 2.0,
            cy: height_px as f32 / 2.0,
            depth_min_m: depth_min_m as f32,
            depth_max_m: depth_max_m as f32,
        })
    }

    /// The camera with its intrinsics divided by `factor` (64×48 rays from
    /// 640×480 at 10).
    pub fn downsampled(&self, factor: u32) -> Result<Self, CameraError> {
        check(
            "ray_downsample",
            factor as f64,
            factor >= 1 && factor <= self.width_px.min(self.height_px),
            "1 ..= the smaller image side",
        )?;
        let f = factor as f32;
        Ok(Self {
            width_px: self.width_px / factor,
            height_px: self.height_px / factor,
            fx: self.fx / f,
            fy: self.fy / f,
            cx: self.cx / f,
            cy: self.cy / f,
            ..*self
        })
    }

    /// Unit ray direction through pixel centres, in the optical frame,
    /// row-major (v outer, u inner).
    pub fn ray_directions(&self) -> Vec<Vec3> {
        let mut out = Vec::with_capacity((self.width_px * self.height_px) as usize);
        for v in 0..self.height_px {
            for u in 0..self.width_px {
                out.push(self.ray_through(u as f32 + 0.5, v as f32 + 0.5));
            }
        }
        out
    }

    /// Unit ray direction through image point (u, v), pixels, in the optical
    /// frame: the inverse of [`Camera::project`].
    pub fn ray_through(&self, u: f32, v: f32) -> Vec3 {
        Vec3::new((u - self.cx) / self.fx, (v - self.cy) / self.fy, 1.0).normalize()
    }

    /// Pixel of a point in the optical frame, if in front and in the image.
    pub fn project(&self, p: Vec3) -> Option<(f32, f32)> {
        if p.z <= 0.0 {
            return None;
        }
        let u = self.fx * p.x / p.z + self.cx;
        let v = self.fy * p.y / p.z + self.cy;
        (u >= 0.0 && v >= 0.0 && u < self.width_px as f32 && v < self.height_px as f32)
            .then_some((u, v))
    }

    /// Horizontal field of view, degrees.
    pub fn hfov_deg(&self) -> f32 {
        (2.0 * (self.width_px as f32 / 2.0 / self.fx).atan()).to_degrees()
    }

    /// Vertical field of view, degrees.
    pub fn vfov_deg(&self) -> f32 {
        (2.0 * (self.height_px as f32 / 2.0 / self.fy).atan()).to_degrees()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn spot() -> Camera {
        Camera::from_fov(640, 480, 60.2, 46.4, 0.1, 3.0).unwrap_or_else(|e| panic!("{e}"))
    }

    #[test]
    fn fov_round_trips_and_downsample_keeps_it() {
        let c = spot();
        assert!((c.hfov_deg() - 60.2).abs() < 1e-3);
        assert!((c.vfov_deg() - 46.4).abs() < 1e-3);
        let d = c.downsampled(10).unwrap_or(c);
        assert_eq!((d.width_px, d.height_px), (64, 48));
        assert!((d.hfov_deg() - 60.2).abs() < 1e-3);
        assert_eq!(d.ray_directions().len(), 64 * 48);
    }

    #[test]
    fn rays_project_back_to_their_pixels() {
        let c = spot().downsampled(10).unwrap_or(spot());
        for (k, d) in c.ray_directions().iter().enumerate() {
            let (u, v) = c.project(*d * 2.0).unwrap_or((-1.0, -1.0));
            assert!((u - ((k as u32 % 64) as f32 + 0.5)).abs() < 1e-3);
            assert!((v - ((k as u32 / 64) as f32 + 0.5)).abs() < 1e-3);
            assert!(d.z > 0.0);
        }
    }

    #[test]
    fn bad_parameters_are_named() {
        let e = Camera::from_fov(640, 480, 200.0, 46.4, 0.1, 3.0);
        assert!(matches!(
            e,
            Err(CameraError::OutOfRange {
                field: "hfov_deg",
                ..
            })
        ));
        let e = Camera::from_fov(640, 480, 60.0, 46.4, 1.0, 0.5);
        assert!(matches!(
            e,
            Err(CameraError::OutOfRange {
                field: "depth_max_m",
                ..
            })
        ));
        assert!(spot().downsampled(0).is_err());
    }
}
