//! Voxel ray casting: the 3D-DDA of Amanatides & Woo, and the same walk
//! skipping empty bricks whole.
//!
//! Both walks visit the voxels a ray passes through in the same order and
//! stop at the same voxel at the same distance, bit for bit: the boundary
//! times are computed from the integer voxel coordinate each time (never
//! accumulated), so a walk that jumps over an empty brick lands exactly
//! where the step-by-step walk would. Ties between axes go to z, then y,
//! then x, in both.
//!
//! The skipping walk also passes over an occupied brick whose box (the
//! bounds of its non-free voxels) it does not meet, and leaves one once it
//! is past its box, from the same boundary times.
//!
//! The skipping walk is what [`crate::VoxelGrid::cast`] runs; the
//! step-by-step one ([`crate::VoxelGrid::cast_reference`]) is the
//! reference that tests hold it to.

use crate::grid::{GridSpec, Label, VoxelHit};
use crate::math::Vec3;

/// Edge of an occupancy brick, voxels (a power of two).
pub const BRICK: u32 = 8;
const BRICK_SHIFT: u32 = BRICK.trailing_zeros();

/// The grid's voxels in bricks of [`BRICK`]³ (bricks at the grid's far
/// faces are clipped to it), stored only where a brick holds a non-free
/// voxel: per brick a slot, and per occupied brick one bit per voxel in one
/// cache line (what a walk through the brick reads), the voxels' labels and,
/// where it holds target surface, their surface ids. Memory grows with the
/// occupied volume, not with the grid's.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Bricks {
    dims: [u32; 3],
    /// Per brick: its slot among the occupied ones, or `u32::MAX` when it
    /// is empty.
    slot: Vec<u32>,
    /// Per occupied brick: bit `x + 8y` of word `z` set when local voxel
    /// `(x, y, z)` is not free.
    masks: Vec<Mask>,
    /// Per occupied brick: the box of its non-free voxels, local
    /// coordinates `[lo x, lo y, lo z, hi x, hi y, hi z]` (lo above hi when
    /// it holds none): what a walk that does not meet it passes over.
    boxes: Vec<[u8; 6]>,
    /// Per occupied brick: the labels of its voxels, local index
    /// `x + 8y + 64z`.
    labels: Vec<[Label; 512]>,
    /// Per occupied brick: its table of surface ids, or `u32::MAX`.
    surface_slot: Vec<u32>,
    /// Surface id per local voxel (`u32::MAX`: not target surface).
    surface: Vec<[u32; 512]>,
}

/// One brick's occupancy bits.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
#[repr(align(64))]
pub struct Mask(pub [u64; 8]);

const EMPTY: u32 = u32::MAX;
const LOCAL: i32 = BRICK as i32 - 1;

/// The index of voxel `c` within its brick.
#[inline(always)]
fn local(c: [i32; 3]) -> usize {
    ((c[0] & LOCAL) | (c[1] & LOCAL) << 3 | (c[2] & LOCAL) << 6) as usize
}

impl Bricks {
    /// No voxel occupied, for a grid of `spec`.
    pub fn empty(spec: &GridSpec) -> Self {
        let dims = spec.dims.map(|n| n.div_ceil(BRICK));
        let count = dims.iter().map(|&n| n as usize).product::<usize>();
        Self {
            dims,
            slot: vec![EMPTY; count],
            masks: Vec::new(),
            boxes: Vec::new(),
            labels: Vec::new(),
            surface_slot: Vec::new(),
            surface: Vec::new(),
        }
    }

    /// The bricks of a grid's labels (flat, x fastest).
    pub fn new(spec: &GridSpec, labels: &[Label]) -> Self {
        let mut bricks = Self::empty(spec);
        for (i, l) in labels.iter().enumerate() {
            if !l.is_free() {
                bricks.set(spec.coords(i).map(|v| v as i32), *l);
            }
        }
        bricks
    }

    /// Bricks along x, y, z.
    pub fn dims(&self) -> [u32; 3] {
        self.dims
    }

    /// Flat index of the brick holding voxel `c` (in the grid).
    #[inline(always)]
    fn index(&self, c: [i32; 3]) -> usize {
        let b = c.map(|v| (v as u32 >> BRICK_SHIFT) as usize);
        b[0] + self.dims[0] as usize * (b[1] + self.dims[1] as usize * b[2])
    }

    /// The slot of the brick holding voxel `c`, `None` when it is empty.
    #[inline(always)]
    pub fn slot(&self, c: [i32; 3]) -> Option<usize> {
        let s = self.slot[self.index(c)];
        (s != EMPTY).then_some(s as usize)
    }

    /// The occupancy of the brick holding voxel `c`, `None` when it is
    /// empty.
    #[inline(always)]
    pub fn mask(&self, c: [i32; 3]) -> Option<&Mask> {
        self.slot(c).map(|s| &self.masks[s])
    }

    /// True when the brick holding voxel `c` has a non-free voxel.
    #[inline]
    pub fn occupied(&self, c: [i32; 3]) -> bool {
        self.slot(c).is_some()
    }

    /// The number of occupied bricks.
    pub fn occupied_count(&self) -> usize {
        self.masks.len()
    }

    /// The label of voxel `c` (in the grid).
    #[inline(always)]
    pub fn label(&self, c: [i32; 3]) -> Label {
        self.slot(c)
            .map_or(Label::FREE, |s| self.labels[s][local(c)])
    }

    /// The label of local voxel `c` of occupied brick `slot`.
    #[inline(always)]
    pub(crate) fn label_in(&self, slot: usize, c: [i32; 3]) -> Label {
        self.labels[slot][local(c)]
    }

    /// Label voxel `c` (in the grid); a brick is stored from its first
    /// non-free voxel on.
    pub fn set(&mut self, c: [i32; 3], label: Label) {
        let b = self.index(c);
        if self.slot[b] == EMPTY {
            if label.is_free() {
                return;
            }
            self.slot[b] = self.masks.len() as u32;
            self.masks.push(Mask::default());
            self.boxes.push(NO_BOX);
            self.labels.push([Label::FREE; 512]);
            self.surface_slot.push(EMPTY);
        }
        let s = self.slot[b] as usize;
        let (word, bit) = (
            (c[2] & LOCAL) as usize,
            (c[0] & LOCAL) | (c[1] & LOCAL) << 3,
        );
        if label.is_free() {
            self.masks[s].0[word] &= !(1 << bit);
            self.boxes[s] = self.masks[s].bounds();
        } else {
            self.masks[s].0[word] |= 1 << bit;
            let l = [c[0] & LOCAL, c[1] & LOCAL, c[2] & LOCAL].map(|v| v as u8);
            let b = &mut self.boxes[s];
            for k in 0..3 {
                b[k] = b[k].min(l[k]);
                b[k + 3] = b[k + 3].max(l[k]);
            }
        }
        self.labels[s][local(c)] = label;
    }

    /// The surface id of voxel `c`, if it is target surface.
    #[inline(always)]
    pub fn surface_id(&self, c: [i32; 3]) -> Option<u32> {
        let s = self.slot(c)?;
        let t = self.surface_slot[s];
        if t == EMPTY {
            return None;
        }
        let id = self.surface[t as usize][local(c)];
        (id != EMPTY).then_some(id)
    }

    /// Give voxel `c` (occupied) surface id `id`.
    pub(crate) fn set_surface_id(&mut self, c: [i32; 3], id: u32) {
        let Some(s) = self.slot(c) else {
            return;
        };
        if self.surface_slot[s] == EMPTY {
            self.surface_slot[s] = self.surface.len() as u32;
            self.surface.push([EMPTY; 512]);
        }
        self.surface[self.surface_slot[s] as usize][local(c)] = id;
    }

    /// Every non-free voxel's coordinates and label, brick by brick (bricks
    /// in flat order, voxels in local order).
    pub fn non_free(&self, spec: &GridSpec) -> impl Iterator<Item = ([u32; 3], Label)> + '_ {
        let [bx, by, _] = self.dims.map(|n| n as usize);
        let dims = spec.dims;
        self.slot
            .iter()
            .enumerate()
            .filter(|(_, s)| **s != EMPTY)
            .flat_map(move |(b, &s)| {
                let base =
                    [b % bx, (b / bx) % by, b / (bx * by)].map(|v| (v as u32) << BRICK_SHIFT);
                let labels = &self.labels[s as usize];
                (0..512u32).filter_map(move |l| {
                    let c = [
                        base[0] + (l & 7),
                        base[1] + ((l >> 3) & 7),
                        base[2] + (l >> 6),
                    ];
                    let label = labels[l as usize];
                    (!label.is_free() && c[0] < dims[0] && c[1] < dims[1] && c[2] < dims[2])
                        .then_some((c, label))
                })
            })
    }

    /// Bytes held, roughly (slots, masks, labels, surface tables).
    pub fn bytes(&self) -> usize {
        self.slot.len() * 4 + self.masks.len() * (64 + 6 + 1024 + 4) + self.surface.len() * 2048
    }
}

/// The box of no voxel.
const NO_BOX: [u8; 6] = [LOCAL as u8, LOCAL as u8, LOCAL as u8, 0, 0, 0];

impl Mask {
    /// The box of its set voxels, local coordinates (`NO_BOX`-like, lo
    /// above hi, when none is set).
    fn bounds(&self) -> [u8; 6] {
        let mut b = [u8::MAX, u8::MAX, u8::MAX, 0, 0, 0];
        let mut any = false;
        for (z, &w) in self.0.iter().enumerate() {
            for bit in 0..64u8 {
                if w >> bit & 1 != 0 {
                    any = true;
                    let l = [bit & 7, bit >> 3, z as u8];
                    for k in 0..3 {
                        b[k] = b[k].min(l[k]);
                        b[k + 3] = b[k + 3].max(l[k]);
                    }
                }
            }
        }
        if any { b } else { NO_BOX }
    }

    /// True when voxel `c` (its brick's) is not free.
    #[inline(always)]
    pub fn has(&self, c: [i32; 3]) -> bool {
        self.0[(c[2] & LOCAL) as usize] >> ((c[0] & LOCAL) | (c[1] & LOCAL) << 3) & 1 != 0
    }
}

/// The least direction component a walk moves along (1e20 m along the
/// ray for a metre across); a smaller one walks as zero. Its inverse
/// would overflow, and its boundary times sum infinities of both signs to
/// NaN; with this bound a walk's times are finite and never NaN.
const MIN_COMPONENT: f32 = 1e-20;

/// One axis of a ray's walk.
#[derive(Clone, Copy, Debug)]
struct Axis {
    /// The voxel coordinate along it.
    c: i32,
    /// +1, −1 or 0 (not moving along it).
    step: i32,
    /// 1 when `step` is +1, else 0: a voxel's leaving face is `c + up`.
    up: i32,
    /// Voxels along it.
    dim: i32,
    /// The face the ray leaves its voxel by, as a coordinate (whole, and
    /// exact in an `f32` below 2²⁴).
    face: f32,
    /// The ray is at face coordinate `f` at time `f·a + b` (`a` 0 and `b`
    /// infinite when it does not move along the axis).
    a: f32,
    b: f32,
    /// When it leaves its voxel along this axis: `face·a + b`.
    next: f32,
    /// The change of the flat index for one step.
    stride: isize,
}

impl Axis {
    /// An axis of a ray from `o` along `d` (`inv` its inverse), in a grid
    /// starting at `gmin` with `dim` voxels of `size` along it, starting in
    /// voxel coordinate `c`, whose flat index changes by `stride` per voxel
    /// along the axis.
    #[allow(clippy::too_many_arguments)]
    #[inline(always)]
    fn new(
        o: f32,
        d: f32,
        inv: f32,
        gmin: f32,
        size: f32,
        dim: i32,
        c: i32,
        stride: isize,
    ) -> Self {
        let step = (d >= MIN_COMPONENT) as i32 - (d <= -MIN_COMPONENT) as i32;
        let (a, b) = if step == 0 {
            (0.0, f32::INFINITY)
        } else {
            (size * inv, (gmin - o) * inv)
        };
        let up = (step > 0) as i32;
        let face = (c + up) as f32;
        Self {
            c,
            step,
            up,
            dim,
            face,
            a,
            b,
            next: face * a + b,
            stride: step as isize * stride,
        }
    }

    /// When the ray leaves voxel coordinate `c` along this axis.
    #[inline(always)]
    fn leave_t(&self, c: i32) -> f32 {
        (c + self.up) as f32 * self.a + self.b
    }

    /// One voxel on, with the flat index `idx`.
    #[inline(always)]
    fn step_on(&mut self, idx: &mut isize) {
        self.c += self.step;
        self.face += self.step as f32;
        self.next = self.face * self.a + self.b;
        *idx += self.stride;
    }

    /// True when one step on stays in the grid.
    #[inline(always)]
    fn can_step(&self) -> bool {
        ((self.c + self.step) as u32) < self.dim as u32
    }

    /// To voxel coordinate `c`, with the flat index `idx`.
    #[inline(always)]
    fn jump_to(&mut self, c: i32, idx: &mut isize) {
        *idx += (c - self.c) as isize * self.step as isize * self.stride;
        self.c = c;
        self.face = (c + self.up) as f32;
        self.next = self.face * self.a + self.b;
    }

    /// To where the walk along this axis (`k`) is when the event `(t,
    /// out)` on another axis comes, known to lie between voxel
    /// coordinates `lo` and `hi`: the first voxel, in the direction of
    /// travel, that it leaves after that event. Found from the position at
    /// `t`, then made exact by the event order (a step or two at most).
    #[inline(always)]
    fn catch_up(&mut self, lo: i32, hi: i32, k: u8, t: f32, out: u8, idx: &mut isize) {
        // Never behind where the walk last was along this axis: it only
        // goes on (and a ray that starts on a face starts past the events
        // at that face, which the event order alone would not know).
        let (lo, hi) = if self.step > 0 {
            (lo.max(self.c).min(hi), hi)
        } else {
            (lo, hi.min(self.c).max(lo))
        };
        let (from, to) = if self.step > 0 { (lo, hi) } else { (hi, lo) };
        let mut e = (((t - self.b) / self.a) as i32).clamp(lo, hi);
        while e != to && before(self.leave_t(e), k, t, out) {
            e += self.step;
        }
        while e != from && !before(self.leave_t(e - self.step), k, t, out) {
            e -= self.step;
        }
        self.jump_to(e, idx);
    }

    /// The last voxel of the current brick in the direction of travel.
    #[inline(always)]
    fn brick_last(&self) -> i32 {
        const M: i32 = BRICK as i32 - 1;
        match self.step {
            1 => (self.c | M).min(self.dim - 1),
            -1 => self.c & !M,
            _ => self.c,
        }
    }
}

/// One axis of a ray's walk from brick to brick: the last voxel of its
/// brick in the direction of travel, and when the ray leaves it.
#[derive(Clone, Copy, Debug)]
struct BrickAxis {
    last: i32,
    next: f32,
}

impl BrickAxis {
    /// The brick of voxel axis `a`.
    #[inline(always)]
    fn of(a: &Axis) -> Self {
        let last = a.brick_last();
        Self {
            last,
            next: a.leave_t(last),
        }
    }

    /// The first voxel of this brick along `a`'s direction of travel, and
    /// its last: the coordinate range it spans, lowest first.
    #[inline(always)]
    fn span(&self, a: &Axis) -> (i32, i32) {
        match a.step {
            1 => (self.last & !LOCAL, self.last),
            -1 => (self.last, (self.last | LOCAL).min(a.dim - 1)),
            _ => (a.c, a.c),
        }
    }

    /// Into the next brick along `a`'s direction, or false when the grid
    /// ends.
    #[inline(always)]
    fn step_on(&mut self, a: &Axis) -> bool {
        let last = match a.step {
            1 if self.last < a.dim - 1 => (self.last + BRICK as i32).min(a.dim - 1),
            -1 if self.last > 0 => self.last - BRICK as i32,
            _ => return false,
        };
        self.last = last;
        self.next = a.leave_t(last);
        true
    }
}

/// A ray's walk through a grid, voxel by voxel (or brick by brick).
struct Walk {
    x: Axis,
    y: Axis,
    z: Axis,
    /// The flat index of the voxel it is in.
    idx: isize,
    /// When it enters that voxel.
    t: f32,
    /// When it stops (its length or the grid's far side).
    t_exit: f32,
}

/// The axis an event is on, by rank in the tie rule (z first, then y,
/// then x).
const X: u8 = 0;
const Y: u8 = 1;
const Z: u8 = 2;

/// Event `(ta, a)` comes before `(tb, b)` in the walk: earlier, or at the
/// same time on an axis the tie rule takes first.
#[inline(always)]
fn before(ta: f32, a: u8, tb: f32, b: u8) -> bool {
    ta < tb || (ta == tb && a > b)
}

impl Walk {
    /// The walk of a ray from `origin` along unit `dir` for `max_m`
    /// metres, from where it enters the grid; `None` when it never does.
    #[inline(always)]
    fn start(spec: &GridSpec, origin: Vec3, dir: Vec3, max_m: f32) -> Option<Self> {
        let s = spec.voxel_size_m;
        let gmin = spec.min;
        let gmax = spec.max();
        let inv = dir.recip();
        // Axis by axis: a component that walks as zero has an inverse of
        // ±inf or beyond 1e20, and its slab is checked instead; the others'
        // slab times are finite (a NaN `max_m` takes the first axis's exit,
        // as `f32::min` would).
        let mut t_enter = 0.0f32;
        let mut t_exit = max_m;
        macro_rules! clip {
            ($k:ident) => {
                if dir.$k > -MIN_COMPONENT && dir.$k < MIN_COMPONENT {
                    if origin.$k < gmin.$k || origin.$k >= gmax.$k {
                        return None;
                    }
                } else {
                    let t1 = (gmin.$k - origin.$k) * inv.$k;
                    let t2 = (gmax.$k - origin.$k) * inv.$k;
                    let (lo, hi) = if t2 < t1 { (t2, t1) } else { (t1, t2) };
                    t_enter = later(t_enter, lo);
                    t_exit = earlier(hi, t_exit);
                }
            };
        }
        clip!(x);
        clip!(y);
        clip!(z);
        if t_enter > t_exit || t_enter.is_nan() || t_exit.is_nan() {
            return None;
        }
        let rel = (origin + dir * t_enter - gmin) / s;
        let [nx, ny, nz] = spec.dims.map(|n| n as i32);
        let (cx, cy, cz) = (
            (rel.x as i32).clamp(0, nx - 1),
            (rel.y as i32).clamp(0, ny - 1),
            (rel.z as i32).clamp(0, nz - 1),
        );
        let (sy, sz) = (nx as isize, nx as isize * ny as isize);
        Some(Self {
            x: Axis::new(origin.x, dir.x, inv.x, gmin.x, s, nx, cx, 1),
            y: Axis::new(origin.y, dir.y, inv.y, gmin.y, s, ny, cy, sy),
            z: Axis::new(origin.z, dir.z, inv.z, gmin.z, s, nz, cz, sz),
            idx: cx as isize + cy as isize * sy + cz as isize * sz,
            t: t_enter,
            t_exit,
        })
    }

    /// True when, along every axis it moves on, the walk's voxel is one
    /// the ray is in at its time by the boundary times (entered by then,
    /// not left before): from here on it moves at those times.
    #[inline(always)]
    fn within_its_times(&self) -> bool {
        let within = |a: &Axis| {
            a.step == 0 || (a.leave_t(a.c - a.step) <= self.t && self.t <= a.leave_t(a.c))
        };
        within(&self.x) && within(&self.y) && within(&self.z)
    }

    /// The voxel coordinates.
    #[inline(always)]
    fn coords(&self) -> [i32; 3] {
        [self.x.c, self.y.c, self.z.c]
    }

    /// A hit on the current voxel, labelled `label`.
    #[inline(always)]
    fn hit(&self, label: Label) -> VoxelHit {
        VoxelHit {
            index: self.idx as u32,
            coords: self.coords().map(|v| v as u32),
            label,
            distance_m: self.t,
        }
    }

    /// Into the next voxel, or false when the ray's length or the grid
    /// ends first; the axis it stepped along.
    #[inline(always)]
    fn advance(&mut self) -> Option<u8> {
        // Three branches written out, so the walk stays in registers.
        macro_rules! on {
            ($a:ident, $k:expr) => {{
                if self.$a.next > self.t_exit || !self.$a.can_step() {
                    return None;
                }
                self.t = self.$a.next;
                self.$a.step_on(&mut self.idx);
                Some($k)
            }};
        }
        if self.x.next < self.y.next && self.x.next < self.z.next {
            on!(x, X)
        } else if self.y.next < self.z.next {
            on!(y, Y)
        } else {
            on!(z, Z)
        }
    }
}

/// When the walk `w`, entering at `w.t` the brick of `b` (from another
/// brick), is past the brick's box `bx`: along each axis the walk is
/// within the box's slab between the times it enters and leaves it, the
/// walk's own boundary times (the same expressions, so the same values),
/// and it visits a voxel of the box only at a time within all three. So it
/// visits none when the latest entry is after the earliest exit (or after
/// the walk ends), `None`; else it visits none after the earliest exit,
/// `Some` of that. Exact ties count as a meeting.
#[inline(always)]
fn box_exit(w: &Walk, b: [&BrickAxis; 3], bx: &[u8; 6]) -> Option<f32> {
    if bx[0] > bx[3] {
        return None;
    }
    let (mut t_in, mut t_out) = (w.t, w.t_exit);
    // Axis by axis, written out: an array of the axes would keep the walk
    // in memory rather than in registers.
    macro_rules! slab {
        ($a:ident, $k:expr) => {{
            let a = &w.$a;
            let base = b[$k].span(a).0 & !LOCAL;
            let (lo, hi) = (base + bx[$k] as i32, base + bx[$k + 3] as i32);
            match a.step {
                0 => {
                    if a.c < lo || a.c > hi {
                        return None;
                    }
                }
                1 => {
                    t_in = later(t_in, a.leave_t(lo - 1));
                    t_out = earlier(t_out, a.leave_t(hi));
                }
                _ => {
                    t_in = later(t_in, a.leave_t(hi + 1));
                    t_out = earlier(t_out, a.leave_t(lo));
                }
            }
        }};
    }
    slab!(x, 0);
    slab!(y, 1);
    slab!(z, 2);
    (t_in <= t_out).then_some(t_out)
}

/// `t.max(u)` for a `t` that is not NaN (a walk's times are not:
/// [`MIN_COMPONENT`]), in one instruction: `t` when `u` is NaN, as
/// `f32::max` gives, which must also handle a NaN `t` and so takes
/// several.
#[inline(always)]
fn later(t: f32, u: f32) -> f32 {
    if u > t { u } else { t }
}

/// `t.min(u)` for a `t` that is not NaN, likewise.
#[inline(always)]
fn earlier(t: f32, u: f32) -> f32 {
    if u < t { u } else { t }
}

/// The step-by-step walk: the first non-free voxel, and the voxels visited.
pub(crate) fn cast_flat(
    spec: &GridSpec,
    bricks: &Bricks,
    origin: Vec3,
    dir: Vec3,
    max_m: f32,
) -> (Option<VoxelHit>, u32) {
    let Some(mut w) = Walk::start(spec, origin, dir, max_m) else {
        return (None, 0);
    };
    let mut visited = 0u32;
    loop {
        visited += 1;
        let label = bricks.label(w.coords());
        if label != Label::FREE {
            return (Some(w.hit(label)), visited);
        }
        if w.advance().is_none() {
            return (None, visited);
        }
    }
}

/// The walk that skips empty bricks: the same first non-free voxel as
/// [`cast_flat`], and the voxels visited plus the bricks passed over.
///
/// Over empty bricks it walks brick by brick: a brick's faces are voxel
/// faces, so the times it leaves them are the voxel walk's, in the same
/// order, and it passes the bricks the voxel walk passes. Into an
/// occupied brick it picks up the voxel walk where that would be.
///
/// With `COUNT` false the work is not counted (0): the planner's casts
/// need only the hit.
///
/// Always inlined, so that a caller's loop of casts keeps the walk and its
/// result in registers: the planner's was already inlined, but the ray-cast
/// benchmark's (any caller's loop over [`crate::VoxelGrid::cast`]) was a
/// call returning its result through memory, 7.5 % more instructions.
#[inline(always)]
pub(crate) fn cast_bricked<const COUNT: bool>(
    spec: &GridSpec,
    bricks: &Bricks,
    origin: Vec3,
    dir: Vec3,
    max_m: f32,
) -> (Option<VoxelHit>, u32) {
    let Some(mut w) = Walk::start(spec, origin, dir, max_m) else {
        return (None, 0);
    };
    let mut work = 0u32;
    // Brick by brick from here; the voxel walk is in step when `synced`,
    // and when not, the walk last entered a brick along axis `entered`.
    let (mut bx, mut by, mut bz) = (
        BrickAxis::of(&w.x),
        BrickAxis::of(&w.y),
        BrickAxis::of(&w.z),
    );
    let mut synced = true;
    let mut entered = X;
    let timed = w.within_its_times();
    let mut passed = false;
    // The brick's flat index, and its change for a brick on along each
    // axis.
    let mut brick = bricks.index([bx.last, by.last, bz.last]);
    let [sx, sy, _] = bricks.dims.map(|n| n as isize);
    let bstep = [
        w.x.step as isize,
        w.y.step as isize * sx,
        w.z.step as isize * sx * sy,
    ];
    loop {
        // An occupied brick whose box the walk does not meet is passed over
        // as an empty one, and one whose box it has passed is left as one;
        // only by a walk whose first voxel lies within its boundary times
        // (not so for some rays that start on a face or at a corner of the
        // grid, rounded), which the boxes' times are.
        let mut past = f32::INFINITY;
        let raw = bricks.slot[brick];
        let slot = if passed || raw == EMPTY {
            None
        } else if !timed {
            Some(raw as usize)
        } else {
            Some(raw as usize).filter(|&s| {
                box_exit(&w, [&bx, &by, &bz], &bricks.boxes[s]).is_some_and(|t| {
                    past = t;
                    true
                })
            })
        };
        passed = false;
        let Some(slot) = slot else {
            work += COUNT as u32;
            // Out by the first of its faces (the voxel walk's tie rule).
            macro_rules! out {
                ($b:ident, $a:ident, $k:expr) => {{
                    let t = $b.next;
                    if t > w.t_exit || !$b.step_on(&w.$a) {
                        return (None, work);
                    }
                    w.t = t;
                    entered = $k;
                    brick = brick.wrapping_add_signed(bstep[$k as usize]);
                }};
            }
            if bx.next < by.next && bx.next < bz.next {
                out!(bx, x, X)
            } else if by.next < bz.next {
                out!(by, y, Y)
            } else {
                out!(bz, z, Z)
            }
            synced = false;
            continue;
        };
        if !synced {
            // Where the voxel walk is as it enters this brick along
            // `entered` at `w.t`.
            let t = w.t;
            macro_rules! sync {
                ($b:ident, $a:ident, $k:expr) => {{
                    let (lo, hi) = $b.span(&w.$a);
                    if entered == $k {
                        let c = if w.$a.step > 0 { lo } else { hi };
                        w.$a.jump_to(c, &mut w.idx);
                    } else if w.$a.step != 0 {
                        w.$a.catch_up(lo, hi, $k, t, entered, &mut w.idx);
                    }
                }};
            }
            sync!(bx, x, X);
            sync!(by, y, Y);
            sync!(bz, z, Z);
        }
        // Voxel by voxel through the brick's bits until the walk leaves it.
        let mask = &bricks.masks[slot];
        loop {
            work += COUNT as u32;
            if mask.has(w.coords()) {
                return (Some(w.hit(bricks.label_in(slot, w.coords()))), work);
            }
            let Some(k) = w.advance() else {
                return (None, work);
            };
            // The axis's coordinate and step by value: a reference to one of
            // the three, chosen at run time, would keep the whole walk in
            // memory rather than in registers (18 % of the cast's
            // instructions).
            let (c, step) = match k {
                X => (w.x.c, w.x.step),
                Y => (w.y.c, w.y.step),
                _ => (w.z.c, w.z.step),
            };
            // Into a new brick: its first voxel along the step.
            let edge = if step > 0 { 0 } else { LOCAL };
            if c & LOCAL == edge {
                break;
            }
            // Past the brick's box: the rest of the brick is free.
            if w.t > past {
                passed = true;
                break;
            }
        }
        (bx, by, bz) = (
            BrickAxis::of(&w.x),
            BrickAxis::of(&w.y),
            BrickAxis::of(&w.z),
        );
        brick = bricks.index([bx.last, by.last, bz.last]);
        synced = true;
    }
}

/// A ray: an origin and a unit direction, in `map`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Ray {
    /// Where it starts, metres.
    pub origin: Vec3,
    /// Where it goes (unit).
    pub dir: Vec3,
}

/// Bytes per record of a ray file: six little-endian `f32`s.
pub const RAY_RECORD_BYTES: usize = 24;

/// A ray file that is not a ray set.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum RaySetError {
    /// Its length is not a whole number of records.
    #[error(
        "{len} bytes is not a whole number of {RAY_RECORD_BYTES}-byte records (ox oy oz dx dy dz, little-endian float32)"
    )]
    Length {
        /// Its length, bytes.
        len: usize,
    },
    /// A record's numbers are not finite, or its direction is not a unit
    /// vector.
    #[error("record {index} (byte {}): {why}", index * RAY_RECORD_BYTES)]
    Record {
        /// The record, from 0.
        index: usize,
        /// What is wrong.
        why: String,
    },
}

/// How far a direction's length may be from 1.
const UNIT_TOLERANCE: f32 = 1e-3;

/// The rays of a ray file's bytes: records of `ox oy oz dx dy dz`,
/// little-endian `f32`, metres and a unit direction in `map`.
pub fn decode_rays(bytes: &[u8]) -> Result<Vec<Ray>, RaySetError> {
    if !bytes.len().is_multiple_of(RAY_RECORD_BYTES) {
        return Err(RaySetError::Length { len: bytes.len() });
    }
    bytes
        .chunks_exact(RAY_RECORD_BYTES)
        .enumerate()
        .map(|(index, r)| {
            let f =
                |k: usize| f32::from_le_bytes([r[4 * k], r[4 * k + 1], r[4 * k + 2], r[4 * k + 3]]);
            let origin = Vec3::new(f(0), f(1), f(2));
            let dir = Vec3::new(f(3), f(4), f(5));
            let bad = |why: String| RaySetError::Record { index, why };
            if !origin.is_finite() || !dir.is_finite() {
                return Err(bad(format!("not finite: {origin} {dir}")));
            }
            let len = dir.length();
            if (len - 1.0).abs() > UNIT_TOLERANCE {
                return Err(bad(format!(
                    "the direction {dir} has length {len}, not 1 (within {UNIT_TOLERANCE})"
                )));
            }
            Ok(Ray { origin, dir })
        })
        .collect()
}

/// The bytes of a ray file holding `rays` ([`decode_rays`] reads them back).
pub fn encode_rays(rays: &[Ray]) -> Vec<u8> {
    let mut out = Vec::with_capacity(rays.len() * RAY_RECORD_BYTES);
    for r in rays {
        for v in r.origin.to_array().into_iter().chain(r.dir.to_array()) {
            out.extend_from_slice(&v.to_le_bytes());
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::VoxelGrid;
    use proptest::prelude::*;

    /// A grid of `dims` voxels of 0.05 m whose non-free voxels are a few
    /// random boxes (so that some bricks are empty, some full, some mixed),
    /// from `seed`.
    /// With `exact`, voxels of 0.125 m from the origin instead, where
    /// the arithmetic is exact and axes tie exactly.
    fn boxes_grid(dims: [u32; 3], seed: u64, exact: bool) -> VoxelGrid {
        use rand::{Rng, SeedableRng};
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
        let spec = if exact {
            GridSpec {
                voxel_size_m: 0.125,
                min: Vec3::ZERO,
                dims,
            }
        } else {
            GridSpec {
                voxel_size_m: 0.05,
                min: Vec3::new(-0.3, 0.7, -0.05),
                dims,
            }
        };
        let mut labels = vec![Label::FREE; spec.voxel_count()];
        for b in 0..rng.random_range(0..6) {
            let lo = dims.map(|n| rng.random_range(0..n));
            let hi = [0, 1, 2].map(|k| (lo[k] + rng.random_range(1..6)).min(dims[k]));
            let label = if b % 2 == 0 {
                Label::OBSTACLE
            } else {
                Label::target(0)
            };
            for z in lo[2]..hi[2] {
                for y in lo[1]..hi[1] {
                    for x in lo[0]..hi[0] {
                        labels[spec.index([x, y, z])] = label;
                    }
                }
            }
        }
        VoxelGrid::from_labels(spec, labels, 1)
    }

    /// A direction from three numbers, sometimes snapped onto an axis, a
    /// diagonal or small whole ratios (where the axes tie).
    fn direction(v: [f32; 3], snap: u8) -> Vec3 {
        let d = Vec3::from_array(v);
        let d = match snap {
            5 | 6 => (d * 3.0).round(),
            0 => Vec3::new(d.x.signum(), 0.0, 0.0),
            1 => Vec3::new(d.x.signum(), d.y.signum(), 0.0),
            2 => Vec3::new(d.x.signum(), d.y.signum(), d.z.signum()),
            3 => Vec3::new(0.0, d.y, d.z),
            _ => d,
        };
        d.try_normalize().unwrap_or(Vec3::Z)
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(400))]

        /// The walk that skips empty bricks hits the voxel the
        /// step-by-step walk hits, at the same distance to the bit, on
        /// grids whose sides are and are not whole bricks, from inside and
        /// outside the grid, along axes and diagonals.
        #[test]
        fn skipping_empty_bricks_finds_what_the_full_walk_finds(
            dims in (1u32..40, 1u32..40, 1u32..24),
            seed in 0u64..1000,
            origin in (-1.0f32..2.5, 0.0f32..3.5, -0.5f32..1.5),
            snap_origin in 0u8..3,
            exact in any::<bool>(),
            rays in proptest::collection::vec(
                ((-1.0f32..1.0, -1.0f32..1.0, -1.0f32..1.0), 0u8..9, 0.0f32..4.0), 40),
        ) {
            let grid = boxes_grid([dims.0, dims.1, dims.2], seed, exact);
            let mut o = Vec3::new(origin.0, origin.1, origin.2);
            if snap_origin > 0 {
                // On a voxel's centre or corner: rays along diagonals and
                // whole ratios then meet faces on two or three axes at
                // once, and the tie rule decides.
                let s = grid.spec();
                let half = if snap_origin == 1 { 0.5 } else { 0.0 };
                o = s.min + (((o - s.min) / s.voxel_size_m).floor() + half) * s.voxel_size_m;
            }
            for ((x, y, z), snap, len) in rays {
                let d = direction([x, y, z], snap);
                let fast = grid.cast(o, d, len);
                let (slow, _) = grid.cast_reference(o, d, len);
                prop_assert_eq!(fast.map(|h| (h.index, h.label, h.distance_m.to_bits())),
                    slow.map(|h| (h.index, h.label, h.distance_m.to_bits())),
                    "ray from {:?} along {:?} for {} m", o, d, len);
                // The walk that counts its work finds the same.
                prop_assert_eq!(grid.cast_counting(o, d, len).0, fast);
            }
        }
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(300))]

        /// Where ties are everywhere: voxels of 0.125 m from the origin
        /// (exact arithmetic), rays from voxel corners along small whole
        /// ratios, many small boxes. Entering an occupied brick, the walk
        /// must resolve a face of another axis met at the same instant as
        /// the walk through every voxel does.
        #[test]
        fn ties_at_brick_entries_resolve_as_the_full_walk_does(
            dims in (8u32..40, 8u32..40, 8u32..24),
            seed in 0u64..1000,
            corner in (0u32..40, 0u32..40, 0u32..24),
            rays in proptest::collection::vec((-3i32..=3, -3i32..=3, -3i32..=3), 40),
        ) {
            let grid = dense_boxes_grid([dims.0, dims.1, dims.2], seed);
            let s = grid.spec();
            let o = s.min + Vec3::new(
                (corner.0 % (dims.0 + 1)) as f32,
                (corner.1 % (dims.1 + 1)) as f32,
                (corner.2 % (dims.2 + 1)) as f32,
            ) * s.voxel_size_m;
            for (x, y, z) in rays {
                let Some(d) = Vec3::new(x as f32, y as f32, z as f32).try_normalize() else {
                    continue;
                };
                let fast = grid.cast(o, d, 10.0);
                let (slow, _) = grid.cast_reference(o, d, 10.0);
                prop_assert_eq!(fast.map(|h| (h.index, h.distance_m.to_bits())),
                    slow.map(|h| (h.index, h.distance_m.to_bits())),
                    "ray from {:?} along {:?}", o, d);
            }
        }
    }

    /// An exact grid (0.125 m voxels from the origin) with 20 to 40 small
    /// boxes of obstacle, from `seed`.
    fn dense_boxes_grid(dims: [u32; 3], seed: u64) -> VoxelGrid {
        use rand::{Rng, SeedableRng};
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
        let spec = GridSpec {
            voxel_size_m: 0.125,
            min: Vec3::ZERO,
            dims,
        };
        let mut labels = vec![Label::FREE; spec.voxel_count()];
        for _ in 0..rng.random_range(20..40) {
            let lo = dims.map(|n| rng.random_range(0..n));
            let hi = [0, 1, 2].map(|k| (lo[k] + rng.random_range(1..3)).min(dims[k]));
            for z in lo[2]..hi[2] {
                for y in lo[1]..hi[1] {
                    for x in lo[0]..hi[0] {
                        labels[spec.index([x, y, z])] = Label::OBSTACLE;
                    }
                }
            }
        }
        VoxelGrid::from_labels(spec, labels, 0)
    }

    /// A grid of `dims` voxels of `size` m from `min`, free but for
    /// `voxels`, with `targets` targets.
    fn grid_of(
        size: f32,
        min: Vec3,
        dims: [u32; 3],
        voxels: &[([u32; 3], Label)],
        targets: usize,
    ) -> VoxelGrid {
        let spec = GridSpec {
            voxel_size_m: size,
            min,
            dims,
        };
        let mut labels = vec![Label::FREE; spec.voxel_count()];
        for &(c, l) in voxels {
            labels[spec.index(c)] = l;
        }
        VoxelGrid::from_labels(spec, labels, targets)
    }

    /// The ray from `o` along `d` hits `voxel` in the full walk, and the
    /// cast hits what it hits, at the same distance to the bit.
    fn assert_cast_hits(grid: &VoxelGrid, o: Vec3, d: Vec3, voxel: [u32; 3]) {
        let (slow, _) = grid.cast_reference(o, d, 5.0);
        assert_eq!(slow.map(|h| h.coords), Some(voxel));
        let fast = grid.cast(o, d, 5.0);
        assert_eq!(
            fast.map(|h| (h.index, h.distance_m.to_bits())),
            slow.map(|h| (h.index, h.distance_m.to_bits()))
        );
    }

    /// A ray that starts on a voxel's corner at the grid's top face,
    /// leaving it at once: the walk's first voxel (clamped into the grid)
    /// is past the boundary times there, and it is non-free. Such a walk
    /// never passes a brick over by its box, so the hit at the start is
    /// found as the full walk finds it.
    #[test]
    fn a_walk_that_starts_past_its_times_is_not_cut_short_by_boxes() {
        let min = Vec3::new(-3.7, 11.3, -0.21);
        let ob = |c| (c, Label::OBSTACLE);
        let grid = grid_of(0.05, min, [24, 24, 24], &[ob([20, 2, 23])], 0);
        let d = Vec3::new(1.0, 0.0, 1.0).normalize();
        assert_cast_hits(
            &grid,
            Vec3::new(-2.7, 11.400001, 0.99000007),
            d,
            [20, 2, 23],
        );
        // One that clips the grid's corner from outside: it enters in
        // voxel (23, 8, 16) already past the time it leaves it along y,
        // and its second voxel, in the next brick, is non-free.
        let grid = grid_of(
            0.1,
            min,
            [24, 20, 17],
            &[ob([23, 7, 16]), ob([23, 5, 15])],
            0,
        );
        let o = Vec3::new(-1.5999999, 12.25, 1.64);
        let d = Vec3::new(0.81649655, -0.40824828, -0.40824828);
        assert_cast_hits(&grid, o, d, [23, 7, 16]);
    }

    /// An occupied brick whose box a ray does not meet costs it one brick
    /// step, as an empty one; one whose box it meets and leaves costs the
    /// voxels up to just past the box; and a box follows the voxels that
    /// are cleared: a ray along a 64-voxel row (8 bricks).
    #[test]
    fn bricks_are_passed_by_their_boxes() {
        let o = Vec3::new(0.05, 0.35, 0.35);
        let grid = |voxels: &[[u32; 3]]| {
            let v: Vec<_> = voxels.iter().map(|&c| (c, Label::OBSTACLE)).collect();
            grid_of(0.1, Vec3::ZERO, [64, 8, 8], &v, 0)
        };
        // Off the ray, in the corner of brick 2: passed in one step.
        assert_eq!(
            grid(&[[20, 7, 7]]).cast_counting(o, Vec3::X, 100.0),
            (None, 8)
        );
        // Either side of the ray (y 2 and 4) in brick 5: the box (x 40 to
        // 42) is met, so its voxels are walked from x 40, and the brick is
        // left at x 44, the first voxel entered after the box's end: 5
        // bricks, 5 voxels, 2 bricks.
        let g = grid(&[[40, 2, 3], [42, 4, 3]]);
        assert_eq!(g.cast_counting(o, Vec3::X, 100.0), (None, 12));
        assert_eq!(g.cast_reference(o, Vec3::X, 100.0), (None, 64));
        // Cleared: the box shrinks to what is left, and the ray still hits
        // what is on it.
        let g = grid(&[[20, 3, 3], [23, 3, 3], [20, 7, 7]]);
        let spec = *g.spec();
        let mut b = Bricks::new(&spec, &g.to_labels());
        b.set([20, 3, 3], Label::FREE);
        let Some(slot) = b.slot([20, 3, 3]) else {
            panic!("brick 2 is occupied")
        };
        assert_eq!(b.boxes[slot], [4, 3, 3, 7, 7, 7]);
        let (hit, _) = cast_bricked::<true>(&spec, &b, o, Vec3::X, 100.0);
        assert_eq!(hit.map(|h| h.coords), Some([23, 3, 3]));
        b.set([23, 3, 3], Label::FREE);
        assert_eq!(b.boxes[slot], [4, 7, 7, 4, 7, 7]);
        assert_eq!(
            cast_bricked::<true>(&spec, &b, o, Vec3::X, 100.0),
            (None, 8)
        );
        b.set([20, 7, 7], Label::FREE);
        // Stored still, with no voxel: passed as an empty brick.
        assert!(b.occupied([20, 7, 7]));
        assert_eq!(b.boxes[slot], NO_BOX);
        assert_eq!(
            cast_bricked::<true>(&spec, &b, o, Vec3::X, 100.0),
            (None, 8)
        );
    }

    /// At the instant the walk leaves a box's slab along one axis it may
    /// enter a box voxel along another (the tie rule: y before x): such a
    /// voxel is still walked. An exact grid, a ray along the xy diagonal
    /// from voxel (1, 1)'s corner, the box the one voxel (3, 4) that the
    /// walk enters at corner (4, 4) by its y step.
    #[test]
    fn a_box_is_left_only_after_the_instant_it_ends() {
        let grid = grid_of(
            0.125,
            Vec3::ZERO,
            [16, 16, 8],
            &[([3, 4, 0], Label::OBSTACLE)],
            0,
        );
        let d = Vec3::new(1.0, 1.0, 0.0).normalize();
        assert_cast_hits(&grid, Vec3::new(0.125, 0.125, 0.0625), d, [3, 4, 0]);
    }

    /// Each target surface voxel keeps its surface id in its brick's table
    /// (ids in the grid's flat order); other voxels have none.
    #[test]
    fn surface_ids_are_kept_per_voxel() {
        let t = Label::target(0);
        let voxels = [
            ([2, 3, 3], t),
            ([12, 3, 3], t),
            ([5, 3, 3], Label::OBSTACLE),
        ];
        let grid = grid_of(0.1, Vec3::ZERO, [16, 8, 8], &voxels, 1);
        assert_eq!(grid.surface_count(), 2);
        assert_eq!(grid.surface_id_at([2, 3, 3]), Some(0));
        assert_eq!(grid.surface_id_at([12, 3, 3]), Some(1));
        assert_eq!(grid.surface_id_at([5, 3, 3]), None);
        assert_eq!(grid.surface_id_at([6, 3, 3]), None);
    }

    /// Over empty space the skipping walk does a brick's work where the
    /// full walk does a voxel's: a ray along a 64-voxel empty row visits
    /// 64 voxels one by one, and skips 8 bricks.
    #[test]
    fn a_brick_whose_box_the_walk_misses_between_its_slabs_costs_an_empty_brick() {
        // Along the diagonal of xy from voxel (0, 0, 3): the voxel (13, 10,
        // 3) of brick (1, 1, 0) lies in the ray's x slab from t 1.77 to 1.91
        // m and in its y slab from 1.34 to 1.49 m, never in both.
        let o = Vec3::new(0.05, 0.05, 0.35);
        let d = Vec3::new(1.0, 1.0, 0.0).normalize();
        let grid = |voxels: &[[u32; 3]]| {
            let v: Vec<_> = voxels.iter().map(|&c| (c, Label::OBSTACLE)).collect();
            grid_of(0.1, Vec3::ZERO, [64, 64, 8], &v, 0)
        };
        let empty = grid(&[[60, 2, 7]]).cast_counting(o, d, 100.0);
        let missed = grid(&[[60, 2, 7], [13, 10, 3]]).cast_counting(o, d, 100.0);
        assert_eq!(empty.0, None);
        assert_eq!(missed, empty);
        // On the diagonal, (12, 12, 3) is met and walked to.
        assert_cast_hits(&grid(&[[12, 12, 3]]), o, d, [12, 12, 3]);
    }

    /// A 10 × 10 × 0.4 m grid of 5 cm voxels with a target wall across it
    /// at x 7.5 m (voxel column 150).
    fn wall_at_7_5_m() -> VoxelGrid {
        let wall: Vec<_> = (0..200)
            .flat_map(|y| (0..8).map(move |z| ([150, y, z], Label::target(0))))
            .collect();
        grid_of(0.05, Vec3::ZERO, [200, 200, 8], &wall, 1)
    }

    #[test]
    fn a_ray_from_outside_the_grid_starts_where_it_enters() {
        // From 2 m before the grid's x face, rising in y: it enters at y 5.22
        // m and meets the wall at x 7.5 m at y 5.97 m, 9.5 m along x.
        let grid = wall_at_7_5_m();
        let o = Vec3::new(-2.0, 5.02, 0.2);
        let d = Vec3::new(1.0, 0.1, 0.0).normalize();
        let Some(hit) = grid.cast(o, d, 20.0) else {
            panic!("the wall at x = 7.5 m is not met");
        };
        assert_eq!(hit.coords, [150, 119, 4]);
        assert!(
            (hit.distance_m * d.x - 9.5).abs() < 1e-4,
            "{}",
            hit.distance_m
        );
        assert_eq!(grid.cast_reference(o, d, 20.0).0, Some(hit));
        // Too short to reach the grid.
        assert_eq!(grid.cast(o, d, 1.9), None);
    }

    #[test]
    fn a_direction_component_too_small_to_cross_a_face_walks_as_zero() {
        // 5 m into a 10 m grid, along x with a subnormal y: the inverse of
        // 1e-39 overflows, and the y axis's times would be NaN.
        let grid = wall_at_7_5_m();
        let o = Vec3::new(5.01, 5.02, 0.2);
        let Some(along) = grid.cast(o, Vec3::X, 9.0) else {
            panic!("the wall at x = 7.5 m is not met");
        };
        assert_eq!(along.coords, [150, 100, 4]);
        for tiny in [1e-39f32, -1e-39, 1e-30, -1e-25] {
            let d = Vec3::new(1.0, tiny, 0.0);
            let hit = grid.cast(o, d, 9.0);
            assert_eq!(hit, Some(along), "dy = {tiny:e}");
            assert_eq!(
                grid.cast_reference(o, d, 9.0).0,
                Some(along),
                "dy = {tiny:e}"
            );
        }
    }

    #[test]
    fn empty_space_costs_a_step_per_brick() {
        let spec = GridSpec {
            voxel_size_m: 0.1,
            min: Vec3::ZERO,
            dims: [64, 8, 8],
        };
        let grid = VoxelGrid::from_labels(spec, vec![Label::FREE; spec.voxel_count()], 0);
        let o = Vec3::new(0.05, 0.35, 0.35);
        assert_eq!(grid.cast_reference(o, Vec3::X, 100.0), (None, 64));
        assert_eq!(grid.cast_counting(o, Vec3::X, 100.0), (None, 8));
        assert_eq!(grid.bricks().occupied_count(), 0);
        assert_eq!(grid.bricks().dims(), [8, 1, 1]);
    }

    /// A ray set survives its file, bit for bit; a file that is not one
    /// is refused with the record and what is wrong.
    #[test]
    fn ray_files_round_trip_and_bad_ones_are_refused() {
        let rays = vec![
            Ray {
                origin: Vec3::new(1.5, -2.25, 0.7),
                dir: Vec3::new(0.6, 0.0, -0.8),
            },
            Ray {
                origin: Vec3::new(-0.1, 3.0, 1e-7),
                dir: Vec3::Z,
            },
        ];
        let bytes = encode_rays(&rays);
        assert_eq!(bytes.len(), 48);
        assert_eq!(&bytes[0..4], &1.5f32.to_le_bytes());
        assert_eq!(&bytes[44..48], &1.0f32.to_le_bytes());
        assert_eq!(decode_rays(&bytes), Ok(rays.clone()));
        assert_eq!(
            decode_rays(&bytes[..47]),
            Err(RaySetError::Length { len: 47 })
        );
        let mut long = rays.clone();
        long[1].dir = Vec3::new(0.0, 0.0, 1.01);
        let e = decode_rays(&encode_rays(&long));
        assert!(
            matches!(&e, Err(RaySetError::Record { index: 1, why }) if why.contains("length")),
            "{e:?}"
        );
        let mut nan = rays;
        nan[0].origin.x = f32::NAN;
        let e = decode_rays(&encode_rays(&nan)).map_err(|e| e.to_string());
        assert_eq!(
            e.err()
                .as_deref()
                .map(|m| m.starts_with("record 0 (byte 0): not finite")),
            Some(true)
        );
    }
}
