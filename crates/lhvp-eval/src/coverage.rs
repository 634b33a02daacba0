//! Exact coverage: which target surface samples an executed camera stream
//! captured.
//!
//! The definition is the paper's reconstruction metric. Every camera frame
//! casts a ray through every `pixel_stride`-th pixel against the exact
//! triangle meshes of every asset and the floor (so every asset occludes);
//! the first hit between the camera's near and far depth is an *observed
//! point*. A target surface sample — area-uniform over each target's
//! visible surface, `density_per_m2` of them per square metre — is
//! *captured* when some observed point lies within `registration_m` of it.
//! Coverage of an asset is its captured fraction; a patrol is reported by
//! the mean, max and min over its targets.
//!
//! Nothing here is the planner's: no voxel grid, no ray bundle, no
//! information gain. Frames are cast in parallel (rayon); what a frame
//! captured is a set, and sets are merged by union, so the result does not
//! depend on the number of threads.

use std::ops::Range;

use glam::{Quat, Vec3};
use lhvp_world::{Camera, ExactScene, Scene, SurfaceSamples};
use rayon::prelude::*;
use rustc_hash::FxHashMap;

pub use lhvp_runtime::summary::{AssetCoverage, CoverageReport, CoverageSpec, Images, RunCoverage};

/// Invalid settings or input.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum CoverageError {
    /// A setting is out of range.
    #[error("coverage setting `{name}` = {value}: allowed {allowed}")]
    Setting {
        /// The setting.
        name: &'static str,
        /// Its value.
        value: f64,
        /// What is allowed.
        allowed: &'static str,
    },
    /// The scene has no target.
    #[error("the scene has no target to measure coverage of")]
    NoTargets,
    /// A file of the run folder cannot be read or written.
    #[error("{file}: {why}")]
    File {
        /// The file.
        file: String,
        /// What went wrong.
        why: String,
    },
    /// A line of `camera_poses.csv` is not a camera pose.
    #[error("camera_poses.csv line {line}: {why}")]
    Csv {
        /// Line number, from 1.
        line: usize,
        /// What is wrong.
        why: String,
    },
}

/// One camera frame: the optical frame (z forward, x right, y down) in
/// `map`, and whether it is a planned view's image.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CameraFrame {
    /// Time, s.
    pub t_s: f64,
    /// Optical centre in `map`, m.
    pub position: Vec3,
    /// Optical frame orientation in `map`.
    pub rotation: Quat,
    /// Taken at a planned view.
    pub viewpoint: bool,
}

/// The header `camera_poses.csv` starts with.
pub use lhvp_record::record::CAMERA_POSES_HEADER;

/// Read `camera_poses.csv` (`t_s,x_m,y_m,z_m,qw,qx,qy,qz,viewpoint`), with
/// the recorder's own reader ([`lhvp_record::record::read_camera_poses`]).
pub fn read_camera_poses(text: &str) -> Result<Vec<CameraFrame>, CoverageError> {
    let frames = lhvp_record::record::read_camera_poses(text).map_err(|e| CoverageError::Csv {
        line: e.line,
        why: e.why,
    })?;
    Ok(frames
        .iter()
        .map(|f| {
            let (p, r) = (f.pose.translation.vector, f.pose.rotation);
            CameraFrame {
                t_s: f.t_s,
                position: Vec3::new(p.x as f32, p.y as f32, p.z as f32),
                rotation: Quat::from_xyzw(r.i as f32, r.j as f32, r.k as f32, r.w as f32)
                    .normalize(),
                viewpoint: f.viewpoint,
            }
        })
        .collect())
}

/// The evaluator of one scene and camera.
pub struct Evaluator {
    spec: CoverageSpec,
    camera: Camera,
    exact: ExactScene,
    samples: Vec<Vec3>,
    ranges: Vec<Range<u32>>,
    names: Vec<String>,
    /// Each cell's samples, cells of edge `2 · registration_m`: the cell's
    /// `(start, len)` in `cell_samples`. Fx hashing, as the lookups are most
    /// of the casting's time and the keys are no attacker's.
    cells: FxHashMap<[i32; 3], (u32, u32)>,
    /// Samples (position and index), grouped by cell.
    cell_samples: Vec<(Vec3, u32)>,
    /// Ray directions of the strided image, optical frame.
    dirs: Vec<Vec3>,
}

impl Evaluator {
    /// Samples the scene's targets and builds the ray engine (parry3d BVH).
    pub fn new(scene: &Scene, camera: &Camera, spec: CoverageSpec) -> Result<Self, CoverageError> {
        let setting = |name, value: f64, ok: bool, allowed| {
            if ok && value.is_finite() {
                Ok(())
            } else {
                Err(CoverageError::Setting {
                    name,
                    value,
                    allowed,
                })
            }
        };
        setting(
            "registration_m",
            spec.registration_m as f64,
            spec.registration_m > 0.0 && spec.registration_m <= 1.0,
            "(0, 1] m",
        )?;
        setting(
            "density_per_m2",
            spec.density_per_m2 as f64,
            spec.density_per_m2 > 0.0 && spec.density_per_m2 <= 1e6,
            "(0, 1e6] per m²",
        )?;
        setting(
            "pixel_stride",
            spec.pixel_stride as f64,
            spec.pixel_stride >= 1 && spec.pixel_stride <= camera.width_px.min(camera.height_px),
            "1 ..= the image size",
        )?;
        if scene.target_count() == 0 {
            return Err(CoverageError::NoTargets);
        }
        let s = SurfaceSamples::new(scene, spec.density_per_m2, spec.sample_seed);
        let size = 2.0 * spec.registration_m;
        let mut keyed: Vec<([i32; 3], u32)> = (s.points.iter().enumerate())
            .map(|(i, p)| (cell(*p, size), i as u32))
            .collect();
        keyed.sort_unstable();
        let mut cells = FxHashMap::default();
        let mut cell_samples = Vec::with_capacity(keyed.len());
        for group in keyed.chunk_by(|a, b| a.0 == b.0) {
            cells.insert(group[0].0, (cell_samples.len() as u32, group.len() as u32));
            cell_samples.extend(group.iter().map(|k| (s.points[k.1 as usize], k.1)));
        }
        let stride = spec.pixel_stride;
        let mut dirs = Vec::new();
        // Pixel centres of every stride-th row and column, the first at the
        // middle of its stride block, so the strided image covers the same
        // field of view.
        let off = 0.5 * stride as f32;
        let mut v = off;
        while v < camera.height_px as f32 {
            let mut u = off;
            while u < camera.width_px as f32 {
                dirs.push(camera.ray_through(u, v));
                u += stride as f32;
            }
            v += stride as f32;
        }
        Ok(Self {
            spec,
            camera: *camera,
            exact: ExactScene::new(scene),
            samples: s.points,
            ranges: s.target_ranges,
            names: scene.targets().map(|a| a.name.clone()).collect(),
            cells,
            cell_samples,
            dirs,
        })
    }

    /// The settings.
    pub fn spec(&self) -> &CoverageSpec {
        &self.spec
    }

    /// Number of target surface samples.
    pub fn sample_count(&self) -> usize {
        self.samples.len()
    }

    /// Rays per frame.
    pub fn rays_per_frame(&self) -> usize {
        self.dirs.len()
    }

    /// The samples one frame captures, marked into `hit` (one flag per
    /// sample).
    fn frame_into(&self, f: &CameraFrame, hit: &mut [bool]) {
        self.frame_each(f, &mut |i| hit[i as usize] = true);
    }

    /// The samples one frame captures, each passed to `mark` (a sample may
    /// come more than once).
    fn frame_each(&self, f: &CameraFrame, mark: &mut dyn FnMut(u32)) {
        let r = self.spec.registration_m;
        let r2 = r * r;
        for d in &self.dirs {
            let dir = f.rotation * *d;
            let Some(h) = self.exact.cast(f.position, dir, self.camera.depth_max_m) else {
                continue;
            };
            if h.distance_m < self.camera.depth_min_m {
                continue;
            }
            // Every cell a sample within r of the hit can be in: cells are
            // 2r wide, so 2 per axis (3 when the 1 % margin for rounding
            // crosses a boundary).
            let reach = Vec3::splat(1.01 * r);
            let (lo, hi) = (
                cell(h.point - reach, 2.0 * r),
                cell(h.point + reach, 2.0 * r),
            );
            for x in lo[0]..=hi[0] {
                for y in lo[1]..=hi[1] {
                    for z in lo[2]..=hi[2] {
                        let Some(&(start, len)) = self.cells.get(&[x, y, z]) else {
                            continue;
                        };
                        let ids = &self.cell_samples[start as usize..(start + len) as usize];
                        for &(q, i) in ids {
                            if (q - h.point).length_squared() <= r2 {
                                mark(i);
                            }
                        }
                    }
                }
            }
        }
    }

    /// Which samples `frames` captured (the frames that `images` selects),
    /// cast in parallel.
    pub fn captured(&self, frames: &[CameraFrame], images: Images) -> Vec<bool> {
        let n = self.samples.len();
        frames
            .par_iter()
            .filter(|f| images == Images::All || f.viewpoint)
            .fold(
                || vec![false; n],
                |mut acc, f| {
                    self.frame_into(f, &mut acc);
                    acc
                },
            )
            .reduce(
                || vec![false; n],
                |mut a, b| {
                    for (x, y) in a.iter_mut().zip(b) {
                        *x |= y;
                    }
                    a
                },
            )
    }

    /// All images, viewpoint images and the coverage over time (all images,
    /// every `every_s`, as [`Evaluator::over_time`]) in one pass over the
    /// frames: each frame is cast once, in parallel over chunks of frames
    /// (so memory stays bounded on a long patrol), and merged in frame
    /// order, so the result does not depend on the thread count.
    pub fn measure(&self, frames: &[CameraFrame], every_s: f64) -> Measured {
        const CHUNK: usize = 64;
        let n = self.samples.len();
        let mut m = Measured {
            all: vec![false; n],
            viewpoints: vec![false; n],
            over_time: Vec::new(),
        };
        let mut next = 0.0;
        for (c, chunk) in frames.chunks(CHUNK).enumerate() {
            let ids: Vec<Vec<u32>> = chunk
                .par_iter()
                .map(|f| {
                    let mut v = Vec::new();
                    self.frame_each(f, &mut |i| v.push(i));
                    v
                })
                .collect();
            for (k, (f, ids)) in chunk.iter().zip(ids).enumerate() {
                for &i in &ids {
                    m.all[i as usize] = true;
                    if f.viewpoint {
                        m.viewpoints[i as usize] = true;
                    }
                }
                if f.t_s >= next || c * CHUNK + k + 1 == frames.len() {
                    let mean = self.report_of(&m.all, &[], Images::All).mean;
                    m.over_time.push((f.t_s, mean));
                    next = f.t_s + every_s;
                }
            }
        }
        m
    }

    /// The mean coverage over targets as the frames come in: after every
    /// frame whose time passes the next multiple of `every_s`, and after
    /// the last. Sequential (one frame after another).
    pub fn over_time(
        &self,
        frames: &[CameraFrame],
        images: Images,
        every_s: f64,
    ) -> Vec<(f64, f64)> {
        let mut hit = vec![false; self.samples.len()];
        let mut out = Vec::new();
        let mut next = 0.0;
        for (k, f) in frames.iter().enumerate() {
            if images == Images::All || f.viewpoint {
                self.frame_into(f, &mut hit);
            }
            if f.t_s >= next || k + 1 == frames.len() {
                out.push((f.t_s, self.report_of(&hit, &[], images).mean));
                next = f.t_s + every_s;
            }
        }
        out
    }

    /// Where the optical axis of `f` meets the scene (an asset or the
    /// floor), within the far depth.
    pub fn gaze_hit(&self, f: &CameraFrame) -> Option<Vec3> {
        let dir = f.rotation * Vec3::Z;
        self.exact
            .cast(f.position, dir, self.camera.depth_max_m)
            .map(|h| h.point)
    }

    /// The floor-plane footprint of what frame `f` observed: the convex hull,
    /// seen from above, of the points where an `n`×`n` grid of its pixels'
    /// rays first meets the scene (an asset or the floor) between the near
    /// and the far depth. Empty when fewer than three such points are not
    /// on one line.
    pub fn footprint(&self, f: &CameraFrame, n: u32) -> Vec<[f64; 2]> {
        let n = n.max(2);
        let mut pts = Vec::with_capacity((n * n) as usize);
        for i in 0..n {
            for j in 0..n {
                let u = (j as f32 + 0.5) / n as f32 * self.camera.width_px as f32;
                let v = (i as f32 + 0.5) / n as f32 * self.camera.height_px as f32;
                let d = self.camera.ray_through(u, v);
                if let Some(h) =
                    self.exact
                        .cast(f.position, f.rotation * d, self.camera.depth_max_m)
                    && (h.point - f.position).length() >= self.camera.depth_min_m
                {
                    pts.push([h.point.x as f64, h.point.y as f64]);
                }
            }
        }
        convex_hull(pts)
    }

    /// Coverage per target and over targets, of `frames`.
    pub fn report(&self, frames: &[CameraFrame], images: Images) -> CoverageReport {
        let hit = self.captured(frames, images);
        self.report_of(&hit, frames, images)
    }

    /// The report of a set of captured samples (as [`Evaluator::captured`]
    /// gives, possibly merged over several patrols).
    pub fn report_of(
        &self,
        hit: &[bool],
        frames: &[CameraFrame],
        images: Images,
    ) -> CoverageReport {
        let per_asset: Vec<AssetCoverage> = self
            .ranges
            .iter()
            .zip(&self.names)
            .map(|(r, name)| {
                let samples = r.end - r.start;
                let captured = hit[r.start as usize..r.end as usize]
                    .iter()
                    .filter(|x| **x)
                    .count() as u32;
                AssetCoverage {
                    name: name.clone(),
                    samples,
                    captured,
                    fraction: if samples == 0 {
                        0.0
                    } else {
                        captured as f64 / samples as f64
                    },
                }
            })
            .collect();
        let fr: Vec<f64> = per_asset.iter().map(|a| a.fraction).collect();
        let used = frames
            .iter()
            .filter(|f| images == Images::All || f.viewpoint)
            .count();
        CoverageReport {
            images,
            frames: used,
            rays: used as u64 * self.dirs.len() as u64,
            mean: fr.iter().sum::<f64>() / fr.len().max(1) as f64,
            max: fr.iter().copied().fold(0.0, f64::max),
            min: fr.iter().copied().fold(1.0, f64::min),
            per_asset,
        }
    }
}

fn cell(p: Vec3, size: f32) -> [i32; 3] {
    [
        (p.x / size).floor() as i32,
        (p.y / size).floor() as i32,
        (p.z / size).floor() as i32,
    ]
}

/// Measure the exact coverage of `dir/camera_poses.csv` over `scene`, and
/// add it to `dir/summary.json` as `coverage_exact` (when that file is
/// there).
pub fn measure_run_folder(
    dir: &std::path::Path,
    scene: &Scene,
    camera: &Camera,
    spec: CoverageSpec,
) -> Result<RunCoverage, CoverageError> {
    let t0 = std::time::Instant::now();
    let file_err = |f: &std::path::Path, why: String| CoverageError::File {
        file: f.display().to_string(),
        why,
    };
    let file = dir.join("camera_poses.csv");
    let text = std::fs::read_to_string(&file).map_err(|e| file_err(&file, e.to_string()))?;
    let frames = read_camera_poses(&text).map_err(|e| file_err(&file, e.to_string()))?;
    let ev = Evaluator::new(scene, camera, spec)?;
    let all = ev.report(&frames, Images::All);
    let vp = ev.report(&frames, Images::Viewpoints);
    let cov = RunCoverage {
        spec,
        image_px: [camera.width_px, camera.height_px],
        samples: ev.sample_count(),
        all_images: all,
        viewpoint_images: vp,
        wall_s: t0.elapsed().as_secs_f64(),
    };
    if dir.join("summary.json").is_file() {
        lhvp_runtime::summary::update(dir, |s| s.coverage_exact = Some(cov.clone())).map_err(
            |e| CoverageError::File {
                file: dir.join("summary.json").display().to_string(),
                why: e.to_string(),
            },
        )?;
    }
    Ok(cov)
}

/// What [`Evaluator::measure`] gives: the samples captured by all images
/// and by viewpoint images, and the mean coverage (all images) over time.
#[derive(Clone, Debug, PartialEq)]
pub struct Measured {
    /// Captured by any frame, one flag per sample.
    pub all: Vec<bool>,
    /// Captured by a viewpoint frame.
    pub viewpoints: Vec<bool>,
    /// (t, mean over targets), as [`Evaluator::over_time`] with all images.
    pub over_time: Vec<(f64, f64)>,
}

/// The convex hull of points in the plane, counter-clockwise, without
/// collinear points (Andrew's monotone chain: twenty lines, where a 2-D
/// geometry crate would be a dependency for one function). Empty when the
/// points span no area.
pub fn convex_hull(mut pts: Vec<[f64; 2]>) -> Vec<[f64; 2]> {
    pts.sort_by(|a, b| a[0].total_cmp(&b[0]).then(a[1].total_cmp(&b[1])));
    pts.dedup();
    if pts.len() < 3 {
        return Vec::new();
    }
    let cross = |o: [f64; 2], a: [f64; 2], b: [f64; 2]| {
        (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])
    };
    let mut hull: Vec<[f64; 2]> = Vec::with_capacity(2 * pts.len());
    for pass in 0..2 {
        let start = hull.len();
        let it: Box<dyn Iterator<Item = &[f64; 2]>> = if pass == 0 {
            Box::new(pts.iter())
        } else {
            Box::new(pts.iter().rev())
        };
        for &p in it {
            while hull.len() >= start + 2
                && cross(hull[hull.len() - 2], hull[hull.len() - 1], p) <= 0.0
            {
                hull.pop();
            }
            hull.push(p);
        }
        hull.pop();
    }
    if hull.len() < 3 { Vec::new() } else { hull }
}
