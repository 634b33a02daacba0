//! Information gain: which target surface voxels a camera pose sees.
//!
//! A ray of the (downsampled) camera bundle sees the first non-free voxel it
//! meets (occlusion-aware); it counts when that voxel is a target surface
//! voxel within the depth range. The marginal gain of a view is the number of
//! distinct such voxels that the views so far have not seen; the planner
//! scores it by [`IgWeights`].

use std::sync::Arc;

use glam::{Quat, Vec3};
use lhvp_world::{Camera, VoxelGrid};

use crate::params::IgWeighting;

/// What each target surface voxel is worth to the planner's score, by
/// surface id: 1 each ([`IgWeighting::Voxels`]), or ⌊2³² / n⌋ for a voxel of
/// a target of n surface voxels ([`IgWeighting::PerTarget`]), so that a
/// view's score is, up to rounding, 2³² times the sum over targets of the
/// fraction of each target it newly sees. Integers keep the score exact and
/// its ties as repeatable as the voxel count's.
///
/// Held as the site's weights (shared by every copy) times a scale, and a
/// window of ids with weights of their own ([`IgWeights::discounted`]): a
/// step's discounted weights cost the voxels its later poses see, not the
/// site's surface.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct IgWeights {
    /// The site's weights by surface id, and the largest of each
    /// [`WEIGHT_CHUNK`] of them.
    base: Arc<Vec<u64>>,
    chunk_max: Arc<Vec<u64>>,
    /// What every base weight is multiplied by outside the window.
    scale: u64,
    /// Ids `lo .. lo + window.len()` weigh `window[id − lo]` (its own
    /// allocation, shared only by copies: [`IgWeights::same`]).
    lo: u32,
    window: Arc<Vec<u64>>,
    max: u64,
}

/// Ids per chunk of [`IgWeights`]'s chunk maxima.
const WEIGHT_CHUNK: usize = 4096;

impl IgWeights {
    /// The weights of `grid`'s surface voxels under `weighting`.
    pub fn new(grid: &VoxelGrid, weighting: IgWeighting) -> Self {
        let mut by_surface = vec![1u64; grid.surface_count()];
        if weighting == IgWeighting::PerTarget {
            for t in 0..grid.target_count() {
                let r = grid.target_surface(t as u16);
                if let Some(w) = (1u64 << 32).checked_div(u64::from(r.end - r.start)) {
                    by_surface[r.start as usize..r.end as usize].fill(w.max(1));
                }
            }
        }
        Self::of_base(by_surface)
    }

    /// These weights, by surface id.
    fn of_base(base: Vec<u64>) -> Self {
        let chunk_max: Vec<u64> = base
            .chunks(WEIGHT_CHUNK)
            .map(|c| c.iter().copied().max().unwrap_or(0))
            .collect();
        let max = chunk_max.iter().copied().max().unwrap_or(1);
        Self {
            base: Arc::new(base),
            chunk_max: Arc::new(chunk_max),
            scale: 1,
            lo: 0,
            window: Arc::new(Vec::new()),
            max,
        }
    }

    /// The largest base weight of ids `a..b` (0 when there is none).
    fn base_max(&self, a: usize, b: usize) -> u64 {
        let (a, b) = (a.min(self.base.len()), b.min(self.base.len()));
        if a >= b {
            return 0;
        }
        let (ca, cb) = (a.div_ceil(WEIGHT_CHUNK), b / WEIGHT_CHUNK);
        if ca >= cb {
            return self.base[a..b].iter().copied().max().unwrap_or(0);
        }
        let edges = self.base[a..ca * WEIGHT_CHUNK]
            .iter()
            .chain(&self.base[cb * WEIGHT_CHUNK..b]);
        let whole = self.chunk_max[ca..cb].iter();
        edges.chain(whole).copied().max().unwrap_or(0)
    }

    /// These weights times `scale`, and the voxel of each `(id, n)` of
    /// `counts` (surface ids) times `(1 − discount)ⁿ` besides, rounded and
    /// at least 1 (a voxel is never worth nothing: a view that sees only
    /// such voxels still sees something new).
    pub fn discounted(&self, scale: u64, discount: f64, counts: &[(u32, u32)]) -> Self {
        let n = self.base.len();
        // The window: this one's and the counted ids', together.
        let counted = counts.iter().map(|c| c.0).filter(|&id| (id as usize) < n);
        let (mut lo, mut hi) = counted.fold((u32::MAX, 0u32), |(lo, hi), id| {
            (lo.min(id), hi.max(id + 1))
        });
        if !self.window.is_empty() {
            lo = lo.min(self.lo);
            hi = hi.max(self.lo + self.window.len() as u32);
        }
        lo = lo.min(hi);
        let mut window: Vec<u64> = (lo..hi).map(|id| self.of(id) * scale).collect();
        for &(id, k) in counts {
            if let Some(w) = id.checked_sub(lo).and_then(|i| window.get_mut(i as usize)) {
                let f = (1.0 - discount).powi(k.min(i32::MAX as u32) as i32);
                *w = ((*w as f64 * f).round() as u64).max(1);
            }
        }
        let scale = self.scale * scale;
        let outside = self
            .base_max(0, lo as usize)
            .max(self.base_max(hi as usize, n))
            * scale;
        let inside = window.iter().copied().max().unwrap_or(0);
        let max = if n == 0 { 1 } else { outside.max(inside) };
        Self {
            base: Arc::clone(&self.base),
            chunk_max: Arc::clone(&self.chunk_max),
            scale,
            lo,
            window: Arc::new(window),
            max,
        }
    }

    /// The weight of surface voxel `id` (0 for an id out of range).
    #[inline]
    pub fn of(&self, id: u32) -> u64 {
        if let Some(&w) = self.window.get(id.wrapping_sub(self.lo) as usize) {
            return w;
        }
        self.base.get(id as usize).map_or(0, |&w| w * self.scale)
    }

    /// The score of a set of surface ids: the sum of their weights.
    pub fn score(&self, ids: &[u32]) -> u64 {
        ids.iter().map(|&id| self.of(id)).sum()
    }

    /// The largest weight of any voxel.
    pub fn max(&self) -> u64 {
        self.max
    }

    /// True when `other` is these weights or a copy of them (false for
    /// equal weights made apart, which is all a check that must be cheap
    /// needs to know): each making of weights ([`IgWeights::new`],
    /// [`IgWeights::discounted`]) allocates a window of its own, and only
    /// a copy shares it.
    fn same(&self, other: &IgWeights) -> bool {
        Arc::ptr_eq(&self.window, &other.window)
    }
}

/// The rays of a camera in its optical frame, and its depth range.
#[derive(Clone, Debug, PartialEq)]
pub struct RayBundle {
    /// Unit directions, optical frame (z forward, x right, y down).
    pub dirs: Vec<Vec3>,
    /// Nearest depth that counts, metres.
    pub depth_min_m: f32,
    /// Farthest depth, metres (rays stop there).
    pub depth_max_m: f32,
    /// Half-angle of the narrowest cone about the optical axis that holds
    /// every ray, radians.
    pub cone_half_angle_rad: f32,
    /// The pixel grid the rays pass through, when they come from a camera:
    /// what lets a view cast only the rays that can meet unseen surface.
    pub pixels: Option<PixelGrid>,
}

/// The rays of a bundle as a pixel grid: row-major, `tan_x.len()` per row;
/// ray `(u, v)`'s direction has `x / z` within `tan_x[u]` and `y / z`
/// within `tan_y[v]` (each the range over its column or row, both
/// increasing).
#[derive(Clone, Debug, PartialEq)]
pub struct PixelGrid {
    tan_x: Tans,
    tan_y: Tans,
}

/// The tangent ranges of a pixel grid's columns (or rows), increasing, and
/// the line through their first and last starts, which finds a tangent's
/// column in a step or two on a pinhole camera's even spacing (and still
/// exactly, if more slowly, on any other).
#[derive(Clone, Debug, PartialEq)]
struct Tans {
    ranges: Vec<(f32, f32)>,
    first: f32,
    per_tan: f32,
}

impl Tans {
    fn new(ranges: Vec<(f32, f32)>) -> Self {
        let n = ranges.len();
        let (first, last) = match (ranges.first(), ranges.last()) {
            (Some(a), Some(b)) => (a.0, b.0),
            _ => (0.0, 0.0),
        };
        let per_tan = if n > 1 && last > first {
            (n - 1) as f32 / (last - first)
        } else {
            0.0
        };
        Self {
            ranges,
            first,
            per_tan,
        }
    }

    fn len(&self) -> usize {
        self.ranges.len()
    }

    /// The first index whose range fails `before` (which holds for a
    /// prefix of the ranges): `partition_point`, started from the line's
    /// guess at tangent `t`.
    #[inline(always)]
    fn point(&self, t: f32, before: impl Fn(&(f32, f32)) -> bool) -> usize {
        let r = &self.ranges;
        // A NaN or infinite guess casts to 0 or saturates, then is clamped.
        let mut i = (((t - self.first) * self.per_tan) as i64).clamp(0, r.len() as i64) as usize;
        while i > 0 && !before(&r[i - 1]) {
            i -= 1;
        }
        while i < r.len() && before(&r[i]) {
            i += 1;
        }
        i
    }

    /// The columns (or rows) whose range meets `[lo, hi]`.
    #[inline(always)]
    fn span(&self, lo: f32, hi: f32) -> std::ops::Range<usize> {
        let a = self.point(lo, |t| t.1 < lo);
        let b = self.point(hi, |t| t.0 <= hi);
        a..b.max(a)
    }
}

impl RayBundle {
    /// The bundle of a camera (already downsampled).
    pub fn new(camera: &Camera) -> Self {
        let dirs = camera.ray_directions();
        let min_cos = dirs.iter().map(|d| d.z).fold(1.0f32, f32::min);
        let (w, h) = (camera.width_px as usize, camera.height_px as usize);
        let range = |it: &mut dyn Iterator<Item = f32>| {
            it.fold((f32::INFINITY, f32::NEG_INFINITY), |(lo, hi), t| {
                (lo.min(t), hi.max(t))
            })
        };
        let tan_x = (0..w)
            .map(|u| range(&mut (0..h).map(|v| dirs[v * w + u].x / dirs[v * w + u].z)))
            .collect();
        let tan_y = (0..h)
            .map(|v| range(&mut (0..w).map(|u| dirs[v * w + u].y / dirs[v * w + u].z)))
            .collect();
        Self {
            dirs,
            depth_min_m: camera.depth_min_m,
            depth_max_m: camera.depth_max_m,
            cone_half_angle_rad: min_cos.clamp(-1.0, 1.0).acos(),
            pixels: (w * h > 0).then(|| PixelGrid {
                tan_x: Tans::new(tan_x),
                tan_y: Tans::new(tan_y),
            }),
        }
    }
}

/// A set of target surface voxels (by surface id), as a bitset.
#[derive(Clone, Debug, Default, PartialEq, Eq, Hash)]
pub struct SeenSet {
    bits: Vec<u64>,
    count: usize,
}

impl SeenSet {
    /// Empty, for `n` surface voxels.
    pub fn new(n: usize) -> Self {
        Self {
            bits: vec![0; n.div_ceil(64)],
            count: 0,
        }
    }

    /// True when `id` is in the set.
    #[inline]
    pub fn contains(&self, id: u32) -> bool {
        self.bits
            .get(id as usize / 64)
            .is_some_and(|w| w & (1 << (id % 64)) != 0)
    }

    /// Add `id`; true when it was new.
    #[inline]
    pub fn insert(&mut self, id: u32) -> bool {
        let Some(w) = self.bits.get_mut(id as usize / 64) else {
            return false;
        };
        let b = 1u64 << (id % 64);
        let new = *w & b == 0;
        *w |= b;
        self.count += new as usize;
        new
    }

    /// Number of members.
    pub fn len(&self) -> usize {
        self.count
    }

    /// True when empty.
    pub fn is_empty(&self) -> bool {
        self.count == 0
    }

    /// The share of the ids in `ids` that are members (0 for none): a
    /// target's coverage, for its range of surface ids
    /// ([`lhvp_world::VoxelGrid::target_surface`]).
    pub fn share_of(&self, ids: std::ops::Range<u32>) -> f64 {
        let n = ids.len();
        let hit = ids.filter(|&id| self.contains(id)).count();
        if n == 0 { 0.0 } else { hit as f64 / n as f64 }
    }

    /// Members in increasing order.
    pub fn iter(&self) -> impl Iterator<Item = u32> + '_ {
        self.bits.iter().enumerate().flat_map(|(k, &w)| {
            (0..64)
                .filter(move |b| w & (1 << b) != 0)
                .map(move |b| (k * 64 + b) as u32)
        })
    }
}

/// Reusable buffers for [`marginal_ig`], so that evaluating a candidate
/// allocates nothing.
#[derive(Clone, Debug)]
pub struct IgScratch {
    /// One bit per surface id: counted by the current evaluation (cleared
    /// through `new_ids` when the next one starts, so an evaluation costs
    /// what it finds, not the scene's size).
    marked: Vec<u64>,
    /// Surface ids seen by the last evaluation (new ones only).
    new_ids: Vec<u32>,
    /// Per ray of the bundle: how far it can meet unseen surface (0: it
    /// cannot), for [`marginal_ig_of_all_culled`].
    depth: Vec<f32>,
    /// Per row of the image: what the rays from it on can add
    /// ([`IgBound::ray_depths_and_rest`]), for [`marginal_score_culled`].
    rest: Vec<u64>,
}

impl IgScratch {
    /// The surface ids the last evaluation found (new ones only), in the
    /// order first seen.
    pub fn new_ids(&self) -> &[u32] {
        &self.new_ids
    }

    /// Start an evaluation: forget the last one's ids.
    #[inline]
    pub(crate) fn begin(&mut self) {
        for &id in &self.new_ids {
            self.marked[id as usize / 64] &= !(1 << (id % 64));
        }
        self.new_ids.clear();
    }

    /// Count `ids` (each not in the evaluation's seen-set) into the current
    /// evaluation, each once, in their order: as if the camera that found
    /// them were cast again after what it has counted so far.
    pub(crate) fn count_all(&mut self, ids: &[u32]) {
        for &id in ids {
            self.count(id);
        }
    }

    /// Count surface id `id`, once per evaluation; true when it is new to
    /// it.
    #[inline]
    fn count(&mut self, id: u32) -> bool {
        let (w, b) = (id as usize / 64, 1u64 << (id % 64));
        let new = self.marked[w] & b == 0;
        if new {
            self.marked[w] |= b;
            self.new_ids.push(id);
        }
        new
    }

    /// Buffers for a grid.
    pub fn new(grid: &VoxelGrid) -> Self {
        Self {
            marked: vec![0; grid.surface_count().div_ceil(64)],
            depth: Vec::new(),
            rest: Vec::new(),
            new_ids: Vec::with_capacity(4096),
        }
    }
}

/// The surface id a ray from `origin` along unit `dir` sees within `far`
/// metres (and not nearer than the bundle's nearest depth), if any.
#[inline]
fn seen_by_ray(
    grid: &VoxelGrid,
    bundle: &RayBundle,
    origin: Vec3,
    dir: Vec3,
    far: f32,
) -> Option<u32> {
    let hit = grid.cast(origin, dir, far)?;
    if hit.distance_m < bundle.depth_min_m {
        return None;
    }
    grid.surface_id_at(hit.coords)
}

/// Marginal information gain of a camera at `position` with orientation
/// `rotation` (optical frame in `map`): the distinct target surface voxels
/// it sees that are not in `seen`. Their ids are left in
/// `scratch.new_ids`, in the order first seen.
pub fn marginal_ig(
    grid: &VoxelGrid,
    bundle: &RayBundle,
    position: Vec3,
    rotation: Quat,
    seen: &SeenSet,
    scratch: &mut IgScratch,
) -> u32 {
    marginal_ig_of_all(grid, bundle, &[(position, rotation)], seen, scratch)
}

/// Like [`marginal_ig`], for several cameras together: the distinct
/// target voxels any of them sees that are not in `seen` (a voxel seen by
/// two counts once), left in `scratch.new_ids`.
pub fn marginal_ig_of_all(
    grid: &VoxelGrid,
    bundle: &RayBundle,
    cameras: &[(Vec3, Quat)],
    seen: &SeenSet,
    scratch: &mut IgScratch,
) -> u32 {
    scratch.begin();
    for &(position, rotation) in cameras {
        for d in &bundle.dirs {
            let Some(id) = seen_by_ray(grid, bundle, position, rotation * *d, bundle.depth_max_m)
            else {
                continue;
            };
            if seen.contains(id) {
                continue;
            }
            scratch.count(id);
        }
    }
    scratch.new_ids.len() as u32
}

/// [`marginal_ig_of_all`], casting only the rays that can meet a target
/// surface voxel not in `seen`, each only as far as it can meet one: the
/// same voxels, exactly, for less. `bound` must have been updated with
/// `seen` ([`IgBound::update`]); each camera's rays are culled by the
/// unseen clusters it can see ([`IgBound::ray_depths`]). Without a pixel
/// grid in the bundle, every ray is cast.
pub fn marginal_ig_of_all_culled(
    grid: &VoxelGrid,
    bundle: &RayBundle,
    bound: &IgBound,
    cameras: &[(Vec3, Quat)],
    seen: &SeenSet,
    scratch: &mut IgScratch,
) -> u32 {
    if bundle.pixels.is_none() {
        return marginal_ig_of_all(grid, bundle, cameras, seen, scratch);
    }
    scratch.begin();
    let mut depth = std::mem::take(&mut scratch.depth);
    for &(position, rotation) in cameras {
        if !bound.ray_depths(bundle, position, rotation, &mut depth) {
            continue;
        }
        for (d, &far) in bundle.dirs.iter().zip(&depth) {
            if far < bundle.depth_min_m {
                continue;
            }
            let Some(id) = seen_by_ray(grid, bundle, position, rotation * *d, far)
                .filter(|&id| !seen.contains(id))
            else {
                continue;
            };
            scratch.count(id);
        }
    }
    scratch.depth = depth;
    scratch.new_ids.len() as u32
}

/// The marginal score of one camera (its new voxels, each by its weight),
/// as [`marginal_ig_of_all_culled`] finds them, if it is at least `floor`;
/// `None` once the rays left to cast cannot bring it there (each meets at
/// most one voxel, worth at most the largest weight; and with `bound` last
/// updated under `weights`, the rows left meet only voxels of the clusters
/// whose boxes reach them: [`IgBound::ray_depths_and_rest`]), which is
/// what a scan for the best scores needs to know of the others. With `Some`, the ids
/// are left in `scratch.new_ids` as [`marginal_ig_of_all_culled`] leaves
/// them; with `None`, some of them.
#[allow(clippy::too_many_arguments)]
pub fn marginal_score_culled(
    grid: &VoxelGrid,
    bundle: &RayBundle,
    bound: &IgBound,
    weights: &IgWeights,
    position: Vec3,
    rotation: Quat,
    seen: &SeenSet,
    floor: u64,
    scratch: &mut IgScratch,
) -> Option<u64> {
    if bundle.pixels.is_none() {
        marginal_ig_of_all(grid, bundle, &[(position, rotation)], seen, scratch);
        let score = weights.score(scratch.new_ids());
        return (score >= floor).then_some(score);
    }
    scratch.begin();
    let mut depth = std::mem::take(&mut scratch.depth);
    let mut rest = std::mem::take(&mut scratch.rest);
    // The rows' sums only in the units of the bound's.
    let by_rows = bound.updated_with(weights);
    let mut score = 0u64;
    let mut out = false;
    if bound.ray_depths_and_rest(
        bundle,
        position,
        rotation,
        &mut depth,
        by_rows.then_some(&mut rest),
    ) {
        let mut left = depth.iter().filter(|&&f| f >= bundle.depth_min_m).count() as u64;
        let wmax = weights.max();
        let cols = bundle.pixels.as_ref().map_or(1, |px| px.tan_x.len()).max(1);
        // What the rays left can add: a voxel each at most, each worth at
        // most the largest weight; and at most the unseen weight of the
        // clusters whose boxes reach their rows.
        'rows: for (v, (dirs, depths)) in
            bundle.dirs.chunks(cols).zip(depth.chunks(cols)).enumerate()
        {
            let row_cap = if by_rows { rest[v] } else { u64::MAX };
            for (d, &far) in dirs.iter().zip(depths) {
                let can = left.saturating_mul(wmax).min(row_cap);
                if score.saturating_add(can) < floor {
                    out = true;
                    break 'rows;
                }
                if far < bundle.depth_min_m {
                    continue;
                }
                left -= 1;
                let Some(id) = seen_by_ray(grid, bundle, position, rotation * *d, far)
                    .filter(|&id| !seen.contains(id))
                else {
                    continue;
                };
                if scratch.count(id) {
                    score += weights.of(id);
                }
            }
        }
    }
    scratch.depth = depth;
    scratch.rest = rest;
    (!out && score >= floor).then_some(score)
}

/// An upper bound on any view's marginal score, for pruning: the target
/// surface voxels are grouped into small clusters of nearby voxels, and a
/// view can gain at most the unseen voxels of the clusters its ray cone
/// reaches (and at most one per ray, each worth at most the largest
/// weight). A candidate whose bound is below the best score found so far
/// cannot be the best, nor tie with it, so skipping it leaves the greedy
/// choice exactly as it was.
///
/// The clusters are held in groups (bigger cubes): a group's sphere holds
/// its clusters' spheres and its free faces are theirs together, so a
/// camera that cannot reach a group cannot reach any of its clusters, and
/// most clusters are passed over a group at a time. The bound and the cull
/// are those of the clusters alone.
#[derive(Clone, Debug)]
pub struct IgBound {
    // The clusters and groups, shared by every copy (a copy per step or
    // beam member costs its `unseen` and `near`, not the clusters).
    clusters: Arc<Spheres>,
    groups: Arc<Spheres>,
    /// Per group: its clusters, `first[g]..first[g + 1]`.
    first: Arc<Vec<u32>>,
    /// Per cluster: its voxels' surface ids, `members[start[k]..start[k + 1]]`.
    start: Arc<Vec<u32>>,
    members: Arc<Vec<u32>>,
    /// The groups a camera may see ([`IgBound::restricted`]; all at
    /// first), and the state below is of these alone, so that a step's
    /// copy costs what its cameras can see, not the site.
    near: Vec<u32>,
    /// Per near group: the summed weight of its clusters' voxels not yet
    /// seen; and where its clusters' sums start in `unseen`.
    group_unseen: Vec<u64>,
    near_first: Vec<u32>,
    /// Per cluster of a near group: the summed weight of its voxels not yet
    /// seen.
    unseen: Vec<u64>,
    /// The weights of the last [`IgBound::update`] (`None` before one:
    /// each voxel counts 1 until then).
    weights: Option<IgWeights>,
}

/// Bounding spheres, each with the faces through which its voxels can be
/// entered (bits +x, −x, +y, −y, +z, −z: the 6-neighbour there is free).
#[derive(Clone, Debug, Default)]
struct Spheres {
    /// Centre and radius, side by side (what a test reads).
    spheres: Vec<[f32; 4]>,
    faces: Vec<u8>,
}

/// A camera's view, as the bound and the cull test spheres against it.
struct Eye {
    position: Vec3,
    axis: Vec3,
    depth_max_m: f32,
    /// cos and sin of the cone's half-angle; `wide` when the cone is wider
    /// than a hemisphere (the cone test then keeps every sphere).
    cos_cone: f32,
    sin_cone: f32,
    wide: bool,
    /// With a pixel grid: the inward unit normals of the four planes
    /// through the eye that bound the image's rays (its first and last
    /// columns and rows), in the map frame. Every ray lies in the pyramid
    /// they enclose, which the cone only circumscribes.
    planes: Option<[Vec3; 4]>,
    /// How far a sphere may reach past a plane and still count, for
    /// rounding.
    pad: f32,
}

impl Eye {
    fn new(bundle: &RayBundle, position: Vec3, rotation: Quat) -> Self {
        let cone = bundle.cone_half_angle_rad;
        let planes = bundle.pixels.as_ref().and_then(|px| {
            let (x0, x1) = (px.tan_x.ranges.first()?.0, px.tan_x.ranges.last()?.1);
            let (y0, y1) = (px.tan_y.ranges.first()?.0, px.tan_y.ranges.last()?.1);
            // x / z >= x0 is x - x0 z >= 0, and so on.
            let n = [
                Vec3::new(1.0, 0.0, -x0),
                Vec3::new(-1.0, 0.0, x1),
                Vec3::new(0.0, 1.0, -y0),
                Vec3::new(0.0, -1.0, y1),
            ];
            (x1 > x0 && y1 > y0).then(|| n.map(|n| rotation * n.normalize()))
        });
        Self {
            position,
            axis: rotation * Vec3::Z,
            depth_max_m: bundle.depth_max_m,
            cos_cone: cone.cos(),
            sin_cone: cone.sin(),
            wide: cone >= std::f32::consts::FRAC_PI_2,
            planes,
            pad: 1e-4 * (1.0 + bundle.depth_max_m),
        }
    }
}

impl Spheres {
    fn len(&self) -> usize {
        self.spheres.len()
    }

    fn push(&mut self, centre: Vec3, radius: f32, faces: u8) {
        self.spheres.push([centre.x, centre.y, centre.z, radius]);
        self.faces.push(faces);
    }

    #[inline(always)]
    fn centre(&self, k: usize) -> Vec3 {
        let [x, y, z, _] = self.spheres[k];
        Vec3::new(x, y, z)
    }

    #[inline(always)]
    fn radius(&self, k: usize) -> f32 {
        self.spheres[k][3]
    }

    /// Can a ray of the camera `eye` reach a voxel in sphere `k` within the
    /// depth range through a free face that faces the camera, inside the
    /// cone that holds every ray (by more than the sphere's angular radius,
    /// on the cosines, padded so that rounding never leaves one out)?
    #[inline(always)]
    fn visible(&self, k: usize, eye: &Eye) -> bool {
        let [x, y, z, r] = self.spheres[k];
        let to = Vec3::new(x, y, z) - eye.position;
        let d2 = to.length_squared();
        let reach = eye.depth_max_m + r + 1e-4;
        if d2 > reach * reach {
            return false;
        }
        // A ray enters a voxel through a free face that faces the camera.
        let f = self.faces[k];
        let faces = (f & 1 != 0 && -to.x > -r)
            || (f & 2 != 0 && to.x > -r)
            || (f & 4 != 0 && -to.y > -r)
            || (f & 8 != 0 && to.y > -r)
            || (f & 16 != 0 && -to.z > -r)
            || (f & 32 != 0 && to.z > -r);
        if !faces {
            return false;
        }
        if let Some(planes) = &eye.planes {
            // A ray's point in the sphere lies in the pyramid, so the
            // sphere reaches into each plane's half-space.
            let reach = -(r + eye.pad);
            return planes.iter().all(|n| to.dot(*n) >= reach);
        }
        let d = d2.sqrt();
        if d <= r || eye.wide {
            return true;
        }
        // cos(cone + angular radius): the widest the axis may be off.
        let sin_r = r / d;
        let cos_r = (1.0 - sin_r * sin_r).max(0.0).sqrt();
        let widest = eye.cos_cone * cos_r - eye.sin_cone * sin_r;
        to.dot(eye.axis) >= (widest - 1e-4) * d
    }
}

impl IgBound {
    /// Cluster the grid's target surface voxels into cubes of `block`
    /// voxels on a side, and within a cube by the faces they expose; group
    /// the clusters by cubes of `group` voxels (rounded up to a multiple of
    /// `block`).
    pub fn new(grid: &VoxelGrid, block: u32, group: u32) -> Self {
        let spec = grid.spec();
        let b = block.max(1);
        let g = group.max(b).div_ceil(b) * b;
        let key = |c: [u32; 3], e: u32| {
            let n = spec.dims.map(|d| d.div_ceil(e) as u64);
            (c[0] / e) as u64 + n[0] * ((c[1] / e) as u64 + n[1] * (c[2] / e) as u64)
        };
        let free = |c: [u32; 3], k: usize| {
            let mut n = [c[0] as i64, c[1] as i64, c[2] as i64];
            n[k / 2] += if k.is_multiple_of(2) { 1 } else { -1 };
            (0..3).all(|a| n[a] >= 0 && n[a] < spec.dims[a] as i64)
                && grid
                    .label(spec.index([n[0] as u32, n[1] as u32, n[2] as u32]))
                    .is_free()
        };
        // By group, then cluster, then faces: each group's clusters are
        // contiguous.
        let mut by_key: std::collections::BTreeMap<(u64, u64, u8), Vec<u32>> =
            std::collections::BTreeMap::new();
        for (id, &v) in grid.surface_voxels().iter().enumerate() {
            let c = spec.coords(v as usize);
            let mask = (0..6)
                .filter(|&k| free(c, k))
                .fold(0u8, |m, k| m | (1 << k));
            by_key
                .entry((key(c, g), key(c, b), mask))
                .or_default()
                .push(id as u32);
        }
        let half_diag = 0.5 * spec.voxel_size_m * 3f32.sqrt();
        let centre_of = |pts: &mut dyn Iterator<Item = Vec3>| {
            let (sum, n) = pts.fold((Vec3::ZERO, 0usize), |(s, n), p| (s + p, n + 1));
            sum / n.max(1) as f32
        };
        let mut clusters = Spheres::default();
        let mut groups = Spheres::default();
        let (mut first, mut start, mut members) = (vec![0u32], vec![0u32], Vec::new());
        let mut unseen = Vec::new();
        let entries: Vec<_> = by_key.into_iter().collect();
        let mut i = 0;
        while i < entries.len() {
            let gk = entries[i].0.0;
            let j = i + entries[i..].partition_point(|e| e.0.0 == gk);
            let from = clusters.len();
            for ((_, _, mask), ids) in &entries[i..j] {
                let pts: Vec<Vec3> = ids
                    .iter()
                    .map(|&id| spec.center(grid.surface_voxels()[id as usize] as usize))
                    .collect();
                let centre = centre_of(&mut pts.iter().copied());
                let r = pts
                    .iter()
                    .map(|p| (*p - centre).length())
                    .fold(0.0f32, f32::max)
                    + half_diag;
                clusters.push(centre, r, *mask);
                unseen.push(ids.len() as u64);
                members.extend_from_slice(ids);
                start.push(members.len() as u32);
            }
            let to = clusters.len();
            let centre = centre_of(&mut (from..to).map(|k| clusters.centre(k)));
            // Holds every cluster's sphere (padded for rounding).
            let r = (from..to)
                .map(|k| clusters.centre(k).distance(centre) + clusters.radius(k))
                .fold(0.0f32, f32::max)
                * 1.0001
                + 1e-4;
            let faces = clusters.faces[from..to].iter().fold(0, |m, f| m | f);
            groups.push(centre, r, faces);
            first.push(to as u32);
            i = j;
        }
        let group_unseen = (0..groups.len())
            .map(|g| {
                unseen[first[g] as usize..first[g + 1] as usize]
                    .iter()
                    .sum()
            })
            .collect();
        Self {
            near: (0..groups.len() as u32).collect(),
            near_first: first.clone(),
            clusters: Arc::new(clusters),
            groups: Arc::new(groups),
            first: Arc::new(first),
            start: Arc::new(start),
            members: Arc::new(members),
            unseen,
            group_unseen,
            weights: None,
        }
    }

    /// The surface voxel not in `seen` whose centre is nearest to `p`
    /// (squared distance, `f32`), the lowest id on a tie, with that
    /// centre: what a scan of every surface voxel of `grid` (the grid this
    /// bound was made of) in id order finds, keeping the first strictly
    /// nearer one. Only the groups that can hold a voxel as near as the
    /// best found so far are searched, nearest first, so the cost is that
    /// of the neighbourhood, not of the site.
    pub fn nearest_unseen(&self, grid: &VoxelGrid, p: Vec3, seen: &SeenSet) -> Option<(u32, Vec3)> {
        let spec = grid.spec();
        let voxels = grid.surface_voxels();
        // The least squared distance from `p` to a voxel centre of group
        // `g`: its sphere holds them (with half a voxel's diagonal to
        // spare, and a millimetre more against rounding).
        let lower = |g: usize| {
            let d = self.groups.centre(g).distance(p) - self.groups.radius(g) - 1e-3;
            if d > 0.0 { d * d } else { 0.0 }
        };
        let mut order: Vec<(f32, u32)> = (0..self.groups.len())
            .map(|g| (lower(g), g as u32))
            .collect();
        order.sort_unstable_by(|a, b| a.0.total_cmp(&b.0));
        let mut best: Option<(f32, u32, Vec3)> = None;
        for &(near, g) in &order {
            if best.is_some_and(|(d, _, _)| near > d) {
                break;
            }
            let g = g as usize;
            let (from, to) = (self.first[g] as usize, self.first[g + 1] as usize);
            let ids = &self.members[self.start[from] as usize..self.start[to] as usize];
            for &id in ids {
                if seen.contains(id) {
                    continue;
                }
                let c = spec.center(voxels[id as usize] as usize);
                let d = c.distance_squared(p);
                if best.is_none_or(|(bd, bid, _)| d < bd || (d == bd && id < bid)) {
                    best = Some((d, id, c));
                }
            }
        }
        best.map(|(_, id, c)| (id, c))
    }

    /// The number of clusters and of groups.
    pub fn sizes(&self) -> (usize, usize) {
        (self.clusters.len(), self.groups.len())
    }

    /// The bound over only the clusters that a camera within `radius` of
    /// `centre` can see within `depth_max_m` (all others lie beyond its
    /// depth range, so bounds and culls over such cameras are unchanged),
    /// its clusters' voxels all unseen until [`IgBound::update`]. On a
    /// large site a step's cameras see a few of its clusters, and the copy
    /// holds the state of those alone.
    pub fn restricted(&self, centre: Vec3, radius: f32, depth_max_m: f32) -> Self {
        let reach = radius + depth_max_m + 1e-3;
        let near = (0..self.groups.len() as u32)
            .filter(|&g| {
                let g = g as usize;
                self.groups.centre(g).distance(centre) - self.groups.radius(g) <= reach
            })
            .collect();
        self.with_near(near)
    }

    /// The surface ids of the clusters it holds (every cluster, or those of
    /// [`IgBound::restricted`]), group by group, each with its voxel's free
    /// faces (bits +x, −x, +y, −y, +z, −z: the 6-neighbour there is free;
    /// a cluster's voxels share them).
    pub fn ids_and_faces(&self) -> impl Iterator<Item = (u32, u8)> + '_ {
        self.near.iter().flat_map(move |&g| {
            let g = g as usize;
            (self.first[g] as usize..self.first[g + 1] as usize).flat_map(move |k| {
                let faces = self.clusters.faces[k];
                self.members[self.start[k] as usize..self.start[k + 1] as usize]
                    .iter()
                    .map(move |&id| (id, faces))
            })
        })
    }

    /// The bound over every cluster, its voxels all unseen until
    /// [`IgBound::update`].
    pub fn unrestricted(&self) -> Self {
        self.with_near((0..self.groups.len() as u32).collect())
    }

    fn with_near(&self, near: Vec<u32>) -> Self {
        let mut near_first = Vec::with_capacity(near.len() + 1);
        near_first.push(0u32);
        let (mut unseen, mut group_unseen) = (Vec::new(), Vec::with_capacity(near.len()));
        for &g in &near {
            let g = g as usize;
            let mut sum = 0;
            for k in self.first[g] as usize..self.first[g + 1] as usize {
                let n = u64::from(self.start[k + 1] - self.start[k]);
                unseen.push(n);
                sum += n;
            }
            group_unseen.push(sum);
            near_first.push(unseen.len() as u32);
        }
        Self {
            clusters: Arc::clone(&self.clusters),
            groups: Arc::clone(&self.groups),
            first: Arc::clone(&self.first),
            start: Arc::clone(&self.start),
            members: Arc::clone(&self.members),
            near,
            group_unseen,
            near_first,
            unseen,
            weights: None,
        }
    }

    /// Re-add the weights of every considered cluster's voxels not in
    /// `seen`.
    pub fn update(&mut self, seen: &SeenSet, weights: &IgWeights) {
        for (i, &g) in self.near.iter().enumerate() {
            let g = g as usize;
            let base = self.near_first[i] as usize;
            let mut sum = 0;
            for k in self.first[g] as usize..self.first[g + 1] as usize {
                let ids = &self.members[self.start[k] as usize..self.start[k + 1] as usize];
                let u: u64 = ids
                    .iter()
                    .filter(|&&id| !seen.contains(id))
                    .map(|&id| weights.of(id))
                    .sum();
                self.unseen[base + k - self.first[g] as usize] = u;
                sum += u;
            }
            self.group_unseen[i] = sum;
        }
        self.weights = Some(weights.clone());
    }

    /// True when the last [`IgBound::update`] was under `weights` (or a
    /// copy of them): the clusters' unseen sums are then in their units.
    fn updated_with(&self, weights: &IgWeights) -> bool {
        self.weights.as_ref().is_some_and(|w| w.same(weights))
    }

    /// Calls `f` with every cluster with unseen voxels that a ray of `eye`
    /// may reach, by index, and the weight of its unseen voxels, group by
    /// group (the groups it cannot reach passed over whole).
    #[inline(always)]
    fn for_each_visible(&self, eye: &Eye, mut f: impl FnMut(usize, u64)) {
        for (i, &g) in self.near.iter().enumerate() {
            let g = g as usize;
            if self.group_unseen[i] == 0 || !self.groups.visible(g, eye) {
                continue;
            }
            let first = self.first[g] as usize;
            let unseen = &self.unseen[self.near_first[i] as usize..self.near_first[i + 1] as usize];
            for (j, &u) in unseen.iter().enumerate() {
                if u != 0 && self.clusters.visible(first + j, eye) {
                    f(first + j, u);
                }
            }
        }
    }

    /// Per ray of `bundle` for a camera at `position` with orientation
    /// `rotation`, into `depth`: how far along it the ray can meet a voxel
    /// of a cluster with unseen voxels (0 when it cannot meet one). A ray
    /// that meets such a voxel passes through its cluster's bounding
    /// sphere, so its direction lies in the sphere's silhouette, whose
    /// bounding box in the image is what is marked, out to the sphere's far
    /// side. False (and `depth` untouched) when the bundle has no pixel
    /// grid.
    pub fn ray_depths(
        &self,
        bundle: &RayBundle,
        position: Vec3,
        rotation: Quat,
        depth: &mut Vec<f32>,
    ) -> bool {
        self.ray_depths_and_rest(bundle, position, rotation, depth, None)
    }

    /// [`IgBound::ray_depths`], and with `rest`, per row `v` of the image
    /// (and one past the last, 0): the summed unseen weight of the
    /// clusters whose silhouette's box reaches row `v` or a later one. A
    /// ray meets a new voxel only within the box of its voxel's cluster
    /// (as its depth says), so what the rays of the rows from `v` on see
    /// that is new weighs at most `rest[v]`.
    pub fn ray_depths_and_rest(
        &self,
        bundle: &RayBundle,
        position: Vec3,
        rotation: Quat,
        depth: &mut Vec<f32>,
        mut rest: Option<&mut Vec<u64>>,
    ) -> bool {
        let Some(px) = &bundle.pixels else {
            return false;
        };
        let cols = px.tan_x.len();
        let rows = px.tan_y.len();
        depth.clear();
        depth.resize(bundle.dirs.len(), 0.0);
        // First per row, the clusters whose box ends there; summed from
        // the last row up at the end.
        if let Some(rest) = rest.as_deref_mut() {
            rest.clear();
            rest.resize(rows + 1, 0);
        }
        let to_cam = glam::Mat3::from_quat(rotation.inverse());
        let max = bundle.depth_max_m;
        let eye = Eye::new(bundle, position, rotation);
        self.for_each_visible(&eye, |k, unseen| {
            // Padded a little, so that rounding never leaves a ray out.
            let r = self.clusters.radius(k) * 1.001 + 1e-4;
            let to = self.clusters.centre(k) - position;
            let d = to.length();
            let c = to_cam * to;
            let far = (d + r).min(max);
            if c.z <= r {
                // The sphere reaches the image plane: every ray.
                depth.iter_mut().for_each(|d| *d = farther(*d, far));
                if let Some(rest) = rest.as_deref_mut() {
                    rest[rows.saturating_sub(1)] += unseen;
                }
                return;
            }
            // The tangents of the silhouette's extent in x and in y: the
            // tangent lines from the eye to the circle of radius r about
            // (a, z) in that plane, tan(θ ± β) with tan θ = a / z and
            // tan β = r / √(a² + z² − r²).
            let extent = |a: f32| {
                let (t, b) = (a / c.z, r / (a * a + c.z * c.z - r * r).max(1e-12).sqrt());
                let pad = 1e-4;
                let lo = if t * b > -1.0 {
                    (t - b) / (1.0 + t * b)
                } else {
                    f32::NEG_INFINITY
                };
                let hi = if t * b < 1.0 {
                    (t + b) / (1.0 - t * b)
                } else {
                    f32::INFINITY
                };
                (lo - pad * (1.0 + lo.abs()), hi + pad * (1.0 + hi.abs()))
            };
            let (x0, x1) = extent(c.x);
            let (y0, y1) = extent(c.y);
            let us = px.tan_x.span(x0, x1);
            let vs = px.tan_y.span(y0, y1);
            if let Some(rest) = rest.as_deref_mut()
                && !us.is_empty()
                && !vs.is_empty()
            {
                rest[vs.end - 1] += unseen;
            }
            for v in vs {
                for d in &mut depth[v * cols + us.start..v * cols + us.end] {
                    *d = farther(*d, far);
                }
            }
        });
        if let Some(rest) = rest {
            for v in (0..rows).rev() {
                rest[v] += rest[v + 1];
            }
        }
        true
    }

    /// The bound for a camera at `position` looking along `rotation`'s z,
    /// under the `weights` the last [`IgBound::update`] used.
    pub fn bound(
        &self,
        bundle: &RayBundle,
        weights: &IgWeights,
        position: Vec3,
        rotation: Quat,
    ) -> u64 {
        let eye = Eye::new(bundle, position, rotation);
        let mut total = 0u64;
        self.for_each_visible(&eye, |_, u| total += u);
        total.min(bundle.dirs.len() as u64 * weights.max())
    }
}

/// `depth.max(far)` for depths that are never NaN (they start at 0 and
/// take only a sphere's far side, finite): one comparison, which a loop
/// over a row of pixels does lane by lane, where `f32::max` must also
/// handle NaN.
#[inline(always)]
fn farther(depth: f32, far: f32) -> f32 {
    if far > depth { far } else { depth }
}

/// The naive reference of [`marginal_ig`]: every ray cast on its own into an
/// ordered set, no reuse. Faster implementations must match it exactly.
pub fn marginal_ig_reference(
    grid: &VoxelGrid,
    bundle: &RayBundle,
    position: Vec3,
    rotation: Quat,
    seen: &SeenSet,
) -> std::collections::BTreeSet<u32> {
    bundle
        .dirs
        .iter()
        .filter_map(|d| seen_by_ray(grid, bundle, position, rotation * *d, bundle.depth_max_m))
        .filter(|id| !seen.contains(*id))
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The largest base weight of a range of ids is the slice's largest:
    /// within a chunk of [`WEIGHT_CHUNK`] ids, across chunks, on their
    /// edges, empty, reversed and past the end (weights all different, so
    /// that a range one id too wide or too narrow shows).
    #[test]
    fn the_base_max_of_a_range_is_its_slices() {
        use rand::{Rng, SeedableRng, seq::SliceRandom};
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
        let n = 3 * WEIGHT_CHUNK + 123;
        let mut base: Vec<u64> = (0..n as u64).map(|w| w * 7 + 1).collect();
        base.shuffle(&mut rng);
        let w = IgWeights::of_base(base.clone());
        let naive = |a: usize, b: usize| {
            base.get(a.min(n)..b.min(n))
                .and_then(|s| s.iter().copied().max())
                .unwrap_or(0)
        };
        let c = WEIGHT_CHUNK;
        let edges = [
            0,
            1,
            c - 1,
            c,
            c + 1,
            2 * c - 1,
            2 * c,
            2 * c + 5,
            n - 1,
            n,
            n + 9,
        ];
        let mut pairs: Vec<(usize, usize)> = edges
            .iter()
            .flat_map(|&a| edges.iter().map(move |&b| (a, b)))
            .collect();
        pairs.extend((0..2000).map(|_| (rng.random_range(0..n + 10), rng.random_range(0..n + 10))));
        for (a, b) in pairs {
            assert_eq!(w.base_max(a, b), naive(a, b), "ids {a}..{b}");
        }
        assert_eq!(w.max(), *base.iter().max().unwrap_or(&0));
    }

    #[test]
    fn seen_set_basics() {
        let mut s = SeenSet::new(130);
        assert!(s.is_empty());
        assert!(s.insert(0) && s.insert(129) && !s.insert(129));
        assert!(!s.is_empty());
        assert!(!s.insert(500), "out of range ids are ignored");
        assert_eq!(s.len(), 2);
        assert_eq!(s.iter().collect::<Vec<_>>(), vec![0, 129]);
        assert_eq!(s.share_of(0..4), 0.25);
        assert_eq!(s.share_of(128..130), 0.5);
        assert_eq!(s.share_of(1..129), 0.0);
        assert_eq!(s.share_of(7..7), 0.0);
    }

    /// One target voxel whose only free face is +x (obstacles on its five
    /// other sides), in a 4 x 4 x 2 m grid of 0.1 m voxels; the bound over
    /// it, and the voxel's centre.
    fn walled_voxel() -> (IgBound, IgWeights, Vec3) {
        use lhvp_world::{GridSpec, Label};
        let spec = GridSpec {
            voxel_size_m: 0.1,
            min: Vec3::ZERO,
            dims: [40, 40, 20],
        };
        let mut labels = vec![Label::FREE; spec.voxel_count()];
        let c = [20u32, 20, 10];
        labels[spec.index(c)] = Label::target(0);
        for (dx, dy, dz) in [(-1, 0, 0), (0, 1, 0), (0, -1, 0), (0, 0, 1), (0, 0, -1)] {
            let n = [
                (c[0] as i32 + dx) as u32,
                (c[1] as i32 + dy) as u32,
                (c[2] as i32 + dz) as u32,
            ];
            labels[spec.index(n)] = Label::OBSTACLE;
        }
        let grid = VoxelGrid::from_labels(spec, labels, 1);
        assert_eq!(grid.surface_count(), 1);
        let weights = IgWeights::new(&grid, IgWeighting::Voxels);
        let mut bound = IgBound::new(&grid, 8, 8);
        bound.update(&SeenSet::new(1), &weights);
        (bound, weights, spec.center(spec.index(c)))
    }

    /// A camera's bound over the walled voxel, from `eye` looking along
    /// `axis`.
    fn bound_from(eye: Vec3, axis: Vec3) -> u64 {
        let (bound, weights, _) = walled_voxel();
        let bundle = RayBundle {
            dirs: vec![Vec3::Z; 4],
            depth_min_m: 0.1,
            depth_max_m: 3.0,
            cone_half_angle_rad: 0.6,
            pixels: None,
        };
        let rot = Quat::from_rotation_arc(Vec3::Z, axis.normalize());
        bound.bound(&bundle, &weights, eye, rot)
    }

    /// The bound leaves out a cluster that no ray of the camera can reach:
    /// beyond its far depth, outside its cone (by the cone's half-angle
    /// plus the cluster's own angular radius, no more), or with no free
    /// face towards the camera; and counts it otherwise.
    #[test]
    fn the_bound_leaves_out_what_no_ray_can_reach_and_only_that() {
        let p = walled_voxel().2;
        // In front of its free face, looking at it, 2.5 m off: counted.
        let eye = p + Vec3::new(2.5, 0.0, 0.0);
        assert_eq!(bound_from(eye, p - eye), 1);
        // Beyond the far depth (3 m, less its radius 0.087 m): not.
        let far = p + Vec3::new(3.2, 0.0, 0.0);
        assert_eq!(bound_from(far, p - far), 0);
        // Off the axis by more than the cone and the cluster's angle
        // (0.6 + asin(0.087 / 2.5) = 0.635 rad): not; within it: counted.
        let off = |angle: f32| {
            let to = (p - eye).normalize();
            let axis = Quat::from_rotation_z(angle) * to;
            bound_from(eye, axis)
        };
        assert_eq!(off(0.66), 0, "0.66 rad off the axis");
        assert_eq!(off(1.21), 0, "1.21 rad off the axis");
        assert_eq!(off(0.62), 1, "0.62 rad off the axis");
        assert_eq!(off(0.0), 1);
        // From behind its walls (its only free face turned away): not,
        // though it lies in range and in the cone.
        let behind = p - Vec3::new(1.0, 0.0, 0.0);
        assert_eq!(bound_from(behind, p - behind), 0);
    }

    /// A tangent's columns are those a binary search finds, on even tables
    /// (a pinhole camera's, where the line's guess is right) and on uneven
    /// ones (where it is off and the table decides), for every tangent.
    #[test]
    fn tangent_spans_are_the_tables_on_even_and_uneven_spacing() {
        let search = |r: &[(f32, f32)], lo: f32, hi: f32| {
            let a = r.partition_point(|t| t.1 < lo);
            let b = r.partition_point(|t| t.0 <= hi);
            a..b.max(a)
        };
        let even: Vec<(f32, f32)> = (0..16)
            .map(|i| (i as f32 * 0.1 - 0.8, i as f32 * 0.1 - 0.79))
            .collect();
        // Dense at the start and sparse at the end (the line's guess
        // falls short), and the other way round (it overshoots).
        let uneven = |p: f32| -> Vec<(f32, f32)> {
            (0..16)
                .map(|i| {
                    let t = (i as f32 / 15.0).powf(p) * 1.6 - 0.8;
                    (t, t + 0.001)
                })
                .collect()
        };
        for table in [
            even,
            uneven(3.0),
            uneven(1.0 / 3.0),
            vec![(0.0, 0.1)],
            Vec::new(),
        ] {
            let tans = Tans::new(table.clone());
            for i in 0..400 {
                let lo = -1.0 + i as f32 * 0.005;
                for w in [0.0, 0.003, 0.05, 0.3, 2.0] {
                    assert_eq!(
                        tans.span(lo, lo + w),
                        search(&table, lo, lo + w),
                        "[{lo}, {}] over {table:?}",
                        lo + w
                    );
                }
            }
            for (lo, hi) in [
                (f32::NEG_INFINITY, 0.0),
                (0.0, f32::INFINITY),
                (f32::NAN, 0.0),
            ] {
                assert_eq!(tans.span(lo, hi), search(&table, lo, hi), "[{lo}, {hi}]");
            }
        }
    }

    /// With a pixel grid, the bound keeps what lies in the pyramid of the
    /// image's rays, not the cone around it: a 60° x 46.8° camera's cone
    /// reaches 35.8° off its axis (to the image's corners), its pyramid
    /// 29.6° to the side (its last column's rays).
    #[test]
    fn with_a_pixel_grid_the_bound_keeps_the_image_pyramid_not_its_cone() {
        let (bound, weights, p) = walled_voxel();
        let camera =
            Camera::from_fov(64, 48, 60.0, 46.8, 0.1, 3.0).unwrap_or_else(|e| panic!("{e}"));
        let bundle = RayBundle::new(&camera);
        let cone = RayBundle {
            pixels: None,
            ..bundle.clone()
        };
        assert!((bundle.cone_half_angle_rad.to_degrees() - 35.5).abs() < 0.5);
        let eye = p + Vec3::new(2.5, 0.0, 0.0);
        // Looking at the voxel turned `deg` about the vertical (to the
        // image's side), the image's rows level.
        let turned = |deg: f32| {
            let z = Quat::from_rotation_z(deg.to_radians()) * (p - eye).normalize();
            let y = Vec3::NEG_Z;
            Quat::from_mat3(&glam::Mat3::from_cols(y.cross(z), y, z))
        };
        let of = |b: &RayBundle, deg: f32| bound.bound(b, &weights, eye, turned(deg));
        // The voxel's angular radius is 2.0°.
        for deg in [0.0, 20.0, -27.0, 31.0, -31.0] {
            assert_eq!(of(&bundle, deg), 1, "{deg}° to the side, in the pyramid");
        }
        for deg in [32.0, -32.0, 36.0] {
            assert_eq!(of(&bundle, deg), 0, "{deg}° to the side, out of it");
            assert_eq!(of(&cone, deg), 1, "{deg}° to the side, in the cone");
        }
        assert_eq!(of(&cone, 38.5), 0, "out of the cone too");
        assert_eq!(of(&bundle, 180.0), 0, "behind the eye");
    }
}
