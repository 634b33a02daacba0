//! The planners: greedy LHVP (Algorithm 2), its ablation without the reach
//! filter, the see-nearest baseline, a beam-search lookahead, and the
//! receding window the executor calls.

use std::collections::VecDeque;
use std::sync::{Arc, Mutex};

use lhvp_kin::ArmCollision;
use lhvp_kin::{Iso3, JointVec, MAX_DOF, Robot, jerk_reach_rad, tvp_reach_rad};
use lhvp_world::{BasePath, Pose2, VoxelGrid};
use rand::Rng;
use rand_chacha::ChaCha8Rng;
use rand_chacha::rand_core::SeedableRng;
use rayon::prelude::*;

use crate::candidates::{Candidate, FilterCounts, OutOfTime, base_iso};
use crate::collider::SceneCollider;
use crate::error::PlanError;
use crate::ig::{
    IgBound, IgScratch, IgWeights, RayBundle, SeenSet, marginal_ig, marginal_ig_of_all_culled,
    marginal_score_culled,
};
use crate::params::PlannerParams;
use crate::transit::{MoveFrom, MoveSight};

/// Which planner.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord)]
pub enum Method {
    /// Greedy long-horizon view planning with every filter (the paper's method).
    Lhvp,
    /// LHVP without the joint-distance filter (the paper's ablation).
    LhvpNoFilter,
    /// Aim at the nearest target (the paper's baseline).
    Nearest,
    /// Greedy-anchored beam search over the layered graph of reachable views.
    LhvpLookahead,
}

impl Method {
    /// Every method with its command-line name.
    pub const ALL: [(&'static str, Self); 4] = [
        ("lhvp", Self::Lhvp),
        ("lhvp-nofilter", Self::LhvpNoFilter),
        ("nearest", Self::Nearest),
        ("lhvp-lookahead", Self::LhvpLookahead),
    ];

    /// By command-line name.
    pub fn from_name(name: &str) -> Option<Self> {
        Self::ALL.iter().find(|(n, _)| *n == name).map(|(_, m)| *m)
    }

    /// The command-line name.
    pub fn name(self) -> &'static str {
        Self::ALL
            .iter()
            .find(|(_, m)| *m == self)
            .map(|(n, _)| *n)
            .unwrap_or("?")
    }
}

/// One planned view.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PlannedView {
    /// Index of the base pose the view is taken from.
    pub step: usize,
    /// That base pose.
    pub base: Pose2,
    /// Joint configuration.
    pub q: JointVec,
    /// Camera optical frame in `map`.
    pub camera: Iso3,
    /// Marginal information gain: target surface voxels first seen here.
    pub ig: u32,
    /// Target surface voxels first seen by the predicted frames of the
    /// move to this view (0 unless `transit_frames`), before it.
    pub transit_ig: u32,
    /// Target surface voxels seen by this and every earlier view.
    pub seen_total: u32,
    /// What the filters removed at this step.
    pub counts: FilterCounts,
    /// No feasible candidate: the previous configuration is held.
    pub held: bool,
    /// The budget ran out before all candidates were sampled.
    pub out_of_time: bool,
}

impl PlannedView {
    /// A view with its gains (`ig`, `transit_ig`) already counted into
    /// `seen`; no filter counts, not held, in time.
    fn counted(
        step: usize,
        base: &Pose2,
        q: &JointVec,
        camera: Iso3,
        (ig, transit_ig): (u32, u32),
        seen: &SeenSet,
    ) -> Self {
        Self {
            step,
            base: *base,
            q: *q,
            camera,
            ig,
            transit_ig,
            seen_total: seen.len() as u32,
            counts: FilterCounts::default(),
            held: false,
            out_of_time: false,
        }
    }
}

/// A plan over a path.
#[derive(Clone, Debug, PartialEq)]
pub struct ViewPlan {
    /// The method that made it.
    pub method: Method,
    /// One view per base pose.
    pub views: Vec<PlannedView>,
    /// Everything the plan sees.
    pub seen: SeenSet,
    /// Target surface voxels in the scene.
    pub surface_total: usize,
}

impl ViewPlan {
    /// Planned coverage of the target surface voxels, 0 ..= 1.
    pub fn coverage(&self) -> f64 {
        if self.surface_total == 0 {
            0.0
        } else {
            self.seen.len() as f64 / self.surface_total as f64
        }
    }

    /// FNV-1a over the bits of every view's configuration, camera pose and
    /// gain: equal hashes mean bit-identical plans.
    pub fn golden_hash(&self) -> u64 {
        let mut h: u64 = 0xcbf2_9ce4_8422_2325;
        let mut eat = |v: u64| {
            for b in v.to_le_bytes() {
                h ^= b as u64;
                h = h.wrapping_mul(0x0100_0000_01b3);
            }
        };
        for v in &self.views {
            eat(v.step as u64);
            for q in v.q.as_slice() {
                eat(q.to_bits());
            }
            for c in v
                .camera
                .translation
                .vector
                .iter()
                .chain(v.camera.rotation.coords.iter())
            {
                eat(c.to_bits());
            }
            eat(v.ig as u64);
            eat(v.held as u64);
        }
        h
    }
}

/// The measured state the receding window plans from.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MeasuredState {
    /// Base pose from odometry (may be off the path, late or early).
    pub base: Pose2,
    /// Arm joint positions (may differ from the last plan).
    pub q: JointVec,
    /// Arc length of the base along the path, as tracked by the caller
    /// (see [`lhvp_world::BasePath::project_between`]); `None` projects the
    /// base onto the whole path, which is ambiguous where a path crosses
    /// itself.
    pub progress_m: Option<f64>,
    /// The base pose to plan the first view for; `None` takes the one after
    /// `progress_m`. A caller that plans ahead of the base (the executor's
    /// pipelined plans) names it.
    pub next_step: Option<usize>,
    /// The time the arm has to reach the first view, s; `None` takes the
    /// parameters' `reach_time_s`. Later views of the window get that.
    pub reach_time_s: Option<f64>,
}

/// The next views from a measured state.
#[derive(Clone, Debug, PartialEq)]
pub struct WindowPlan {
    /// Views for the next base poses; the first is the one to commit.
    pub views: Vec<PlannedView>,
    /// Arc length of the measured base projected on the path, m.
    pub progress_m: f64,
    /// Distance of the measured base from the path, m.
    pub off_path_m: f64,
    /// The budget stopped planning before the window was full.
    pub out_of_time: bool,
}

/// A planner bound to a robot and a scene.
pub struct Planner<'a> {
    pub(crate) robot: &'a Robot,
    pub(crate) grid: &'a VoxelGrid,
    pub(crate) collider: &'a SceneCollider,
    pub(crate) bundle: &'a RayBundle,
    pub(crate) arm: ArmCollision,
    pub(crate) params: PlannerParams,
    pub(crate) tvp: [f64; MAX_DOF],
    pub(crate) bound: Arc<IgBound>,
    pub(crate) weights: IgWeights,
    /// Choose by the naive reference scoring ([`Planner::reference`]).
    pub(crate) reference: bool,
    /// The voxels in sight of the poses last weighed as later poses, by
    /// pose (shared by the planners derived from this one).
    sight: Arc<Mutex<SightCache>>,
}

/// Voxels in sight ([`Planner::in_sight`]) by pose (its coordinates' bits),
/// oldest first.
type SightCache = VecDeque<([u64; 3], Arc<Vec<u32>>)>;

/// Each joint's reach bound over `t_s` seconds under `params` (TVP, or
/// jerk-limited), rad. With pass-through views it is the same: a bound
/// for a motion that does not stop at the view was measured to admit
/// candidates the blur-limited pass could not reach in time (late views),
/// so the arm is given only what a stop at the view would reach.
fn reach_over(robot: &Robot, params: &PlannerParams, t_s: f64) -> [f64; MAX_DOF] {
    let mut tvp = [0.0; MAX_DOF];
    for (i, l) in robot.limits.iter().enumerate().take(MAX_DOF) {
        let w = params.omega_max_rps.unwrap_or(l.dynamics.max_velocity);
        let a = params.alpha_max_rps2.unwrap_or(l.dynamics.max_acceleration);
        tvp[i] = if params.jerk_limited_reach {
            jerk_reach_rad(w, a, l.dynamics.max_jerk, t_s)
        } else {
            tvp_reach_rad(w, a, t_s)
        };
    }
    tvp
}

/// Edge of the IG bound's clusters and of their groups, voxels
/// ([`IgBound::new`]).
const CLUSTER_VOXELS: u32 = 1;
const GROUP_VOXELS: u32 = 8;

/// The threads of the calling rayon pool, or 1 off a pool (a caller picks
/// its pool: the global one may be busy with work that waits for a plan).
fn pool_threads() -> usize {
    match rayon::current_thread_index() {
        Some(_) => rayon::current_num_threads(),
        None => 1,
    }
}

/// What the gain methods' weights are scaled by when later poses
/// discount them ([`PlannerParams::later_poses`]), so that a discounted
/// weight stays an integer of some precision.
pub const LATER_SCALE: u64 = 1024;

/// Mixed into the seed of the beam members other than greedy's.
const BEAM_STREAM: u64 = 0xA5A5_5A5A_F00D_BEEF;

/// The seed of beam member `b` (not greedy's) at step `i`: every member
/// draws from a stream of its own, so the members can be expanded in any
/// order, on any thread, and draw the same candidates.
fn member_seed(beam_seed: u64, i: usize, b: usize) -> u64 {
    beam_seed
        ^ (i as u64).wrapping_mul(0x9E37_79B9_7F4A_7C15)
        ^ (b as u64).wrapping_mul(0xC2B2_AE3D_27D4_EB4F)
}

/// What one member of the beam gives at a step: greedy's own choice (for
/// member 0), its best children, and its bound (for their views).
struct Expansion {
    anchor: Option<Child>,
    children: Vec<Child>,
    bound: Option<IgBound>,
}

/// One member's buffers, reused across its steps.
struct MemberWork {
    cands: Vec<Candidate>,
    scratch: IgScratch,
    buf: Vec<(glam::Vec3, glam::Quat)>,
    /// Per candidate: the new voxels of its view, when scored.
    ids: Vec<Vec<u32>>,
}

impl MemberWork {
    fn new(planner: &Planner<'_>) -> Self {
        Self {
            cands: Vec::with_capacity(planner.params.max_candidates),
            scratch: IgScratch::new(planner.grid),
            buf: Vec::new(),
            ids: Vec::new(),
        }
    }
}

/// A child of a beam member: its parent, its candidate (none: held), and
/// its total so far.
struct Child {
    total: u64,
    beam: usize,
    cand: Option<Candidate>,
    counts: FilterCounts,
    stopped: bool,
    /// What its move and view see (against its parent's seen-set), when a
    /// transit total found it.
    sight: Option<MoveSight>,
}

/// What [`Planner::choose`] gives: the candidate (none when there is
/// none), whether the clock cut its scan, the bound it scored with (when it
/// used one), and what the chosen view's move and view see, when a transit
/// total found it.
#[derive(Default)]
pub(crate) struct Choice {
    pick: Option<usize>,
    cut: bool,
    bound: Option<IgBound>,
    sight: Option<MoveSight>,
}

struct Beam {
    q: JointVec,
    seen: SeenSet,
    /// The summed score of its views (from the beam's start).
    score: u64,
    views: Vec<PlannedView>,
}

impl<'a> Planner<'a> {
    /// Bind a planner. Fails on bad parameters or a scene without targets.
    pub fn new(
        robot: &'a Robot,
        grid: &'a VoxelGrid,
        collider: &'a SceneCollider,
        bundle: &'a RayBundle,
        params: PlannerParams,
    ) -> Result<Self, PlanError> {
        params.validate()?;
        if grid.surface_count() == 0 {
            return Err(PlanError::NoTargets);
        }
        let tvp = reach_over(
            robot,
            &params,
            params.reach_time_s.unwrap_or(params.t_step_s),
        );
        Ok(Self {
            robot,
            grid,
            collider,
            bundle,
            arm: robot.collision.inflated(params.collision_margin_m),
            params,
            tvp,
            bound: Arc::new(IgBound::new(grid, CLUSTER_VOXELS, GROUP_VOXELS)),
            weights: IgWeights::new(grid, params.ig_weighting),
            reference: false,
            sight: Arc::default(),
        })
    }

    /// The naive reference of this planner, for benchmarks and tests: it
    /// scores every candidate, and every move's frames, with
    /// [`crate::ig::marginal_ig_reference`] (each ray cast on its own into
    /// an ordered set), in sampling order, with no bound, no pruning, no
    /// parallel scoring and no time budget on the scoring. The fast
    /// planner must choose exactly the views it chooses.
    pub fn reference(mut self) -> Self {
        self.reference = true;
        self
    }

    /// The parameters.
    pub fn params(&self) -> &PlannerParams {
        &self.params
    }

    /// The robot it plans for.
    pub fn robot(&self) -> &Robot {
        self.robot
    }

    /// Per-joint TVP reach bound for one step, rad.
    pub fn tvp_bound(&self) -> &[f64] {
        &self.tvp[..self.robot.dof()]
    }

    /// A fresh seen-set for this scene.
    pub fn empty_seen(&self) -> SeenSet {
        SeenSet::new(self.grid.surface_count())
    }

    /// Base poses of a path at `v_base · T_step`, checked against the grid.
    pub fn poses(&self, path: &BasePath) -> Result<Vec<Pose2>, PlanError> {
        let spacing_m = self.params.spacing_m();
        let poses = path.discretize(spacing_m);
        if poses.len() < 2 {
            return Err(PlanError::PathTooShort {
                poses: poses.len(),
                spacing_m,
            });
        }
        for (index, p) in poses.iter().enumerate() {
            if !self
                .grid
                .spec()
                .contains_xy(glam::Vec3::new(p.x_m as f32, p.y_m as f32, 0.0))
            {
                return Err(PlanError::PathOutsideGrid {
                    index,
                    x_m: p.x_m,
                    y_m: p.y_m,
                });
            }
        }
        Ok(poses)
    }

    fn check_start(&self, q: &JointVec, base: &Pose2) -> Result<(), PlanError> {
        if !self.robot.within_limits(q) {
            return Err(PlanError::BadStart {
                reason: format!(
                    "{:?} is not {} finite values within the joint limits",
                    q.as_slice(),
                    self.robot.dof()
                ),
            });
        }
        let mut frames = [Iso3::identity(); MAX_DOF];
        self.robot.chain.joint_frames(q, &mut frames);
        if self.collider.arm_collides(
            self.grid,
            &self.arm,
            &self.robot.chain,
            &frames,
            &base_iso(base),
        ) {
            return Err(PlanError::BadStart {
                reason: format!(
                    "the arm collides with the scene at the first base pose ({:.2}, {:.2})",
                    base.x_m, base.y_m
                ),
            });
        }
        Ok(())
    }

    /// Marginal gain of a candidate against `seen` (ids left in `scratch`).
    fn ig_of(&self, c: &Candidate, seen: &SeenSet, scratch: &mut IgScratch) -> u32 {
        marginal_ig(
            self.grid,
            self.bundle,
            c.position(),
            c.rotation(),
            seen,
            scratch,
        )
    }

    /// Marginal score of a candidate against `seen`: its new voxels, each
    /// by its weight (`ig_weighting`). With `cull` (a bound updated with
    /// `seen`), only the rays that can meet unseen surface are cast: the
    /// same score.
    fn score_of(
        &self,
        c: &Candidate,
        seen: &SeenSet,
        cull: Option<&IgBound>,
        scratch: &mut IgScratch,
    ) -> u64 {
        match cull {
            Some(b) => {
                let cam = [(c.position(), c.rotation())];
                marginal_ig_of_all_culled(self.grid, self.bundle, b, &cam, seen, scratch);
            }
            None => {
                self.ig_of(c, seen, scratch);
            }
        }
        self.weights.score(scratch.new_ids())
    }

    /// [`Planner::score_of`] when it is at least `floor`, else `None` (then
    /// possibly found without casting every ray: with `cull`, a camera's
    /// scan stops once its rays left cannot reach `floor`).
    fn score_at_least(
        &self,
        c: &Candidate,
        seen: &SeenSet,
        cull: Option<&IgBound>,
        floor: u64,
        scratch: &mut IgScratch,
    ) -> Option<u64> {
        match cull {
            Some(b) => marginal_score_culled(
                self.grid,
                self.bundle,
                b,
                &self.weights,
                c.position(),
                c.rotation(),
                seen,
                floor,
                scratch,
            ),
            None => Some(self.score_of(c, seen, None, scratch)).filter(|&s| s >= floor),
        }
    }

    /// The view of configuration `q` from `base`, its gain counted into
    /// `seen`; with `cull` (a bound updated with `seen` or with less of it,
    /// over clusters that include the view's), casting only the rays that
    /// can meet unseen surface: the same gain.
    fn view_at(
        &self,
        step: usize,
        base: &Pose2,
        q: &JointVec,
        seen: &mut SeenSet,
        cull: Option<&IgBound>,
        scratch: &mut IgScratch,
    ) -> PlannedView {
        let camera = base_iso(base) * self.robot.chain.fk(q);
        let c = Candidate { q: *q, camera };
        let ig = match cull {
            Some(b) => {
                let cam = [(c.position(), c.rotation())];
                marginal_ig_of_all_culled(self.grid, self.bundle, b, &cam, seen, scratch)
            }
            None => self.ig_of(&c, seen, scratch),
        };
        for &id in scratch.new_ids() {
            seen.insert(id);
        }
        PlannedView::counted(step, base, q, camera, (ig, 0), seen)
    }

    /// The view of configuration `q` from `base` after its move, both
    /// counted into `seen` from what a transit total found them to see
    /// (`sight`, against this `seen`): what counting the move's frames
    /// and then [`Planner::view_at`] would give, without casting again.
    fn view_seen(
        &self,
        step: usize,
        base: &Pose2,
        q: &JointVec,
        seen: &mut SeenSet,
        sight: &MoveSight,
    ) -> PlannedView {
        for &id in &sight.ids {
            seen.insert(id);
        }
        let frames = sight.frames.min(sight.ids.len());
        let camera = base_iso(base) * self.robot.chain.fk(q);
        let gains = ((sight.ids.len() - frames) as u32, frames as u32);
        PlannedView::counted(step, base, q, camera, gains, seen)
    }

    /// Pick among candidates: the largest marginal score (ties by the RNG),
    /// or for `Nearest` the gaze closest to the nearest target's centre.
    /// With `transit_frames` and the move's start `from`, the
    /// `transit_top_k` best by their view's score are scored again with the
    /// frames of their moves, and the best of that wins.
    /// `out_of_time`, asked between chunks of the scan once a candidate is
    /// scored, stops it there with the best so far (the scan goes best
    /// bound first); the second value says it did. The third is the bound
    /// it scored with (updated with `seen`, over the clusters that the
    /// candidates and their moves' frames can see), when it used one.
    #[allow(clippy::too_many_arguments)]
    pub(crate) fn choose(
        &self,
        method: Method,
        from: Option<&MoveFrom>,
        base_next: &Pose2,
        cands: &[Candidate],
        seen: &SeenSet,
        rng: &mut ChaCha8Rng,
        scratch: &mut IgScratch,
        out_of_time: OutOfTime<'_>,
    ) -> Choice {
        if cands.is_empty() {
            return Choice::default();
        }
        if method == Method::Nearest {
            return Choice {
                pick: Some(self.choose_nearest(base_next, cands)),
                ..Choice::default()
            };
        }
        if self.reference {
            return Choice {
                pick: Some(self.choose_reference(from, base_next, cands, seen, rng, scratch)),
                ..Choice::default()
            };
        }
        // Best bound first: once the bound of the next candidate is below the
        // best gain found, no later one can beat or tie it. Ties are then
        // put back in sampling order, so the RNG picks exactly what a full
        // scan in sampling order would.
        let walk = from.map_or(0.0, |f| {
            (f.base.x_m - base_next.x_m).hypot(f.base.y_m - base_next.y_m)
        });
        let bound = self.step_bound(seen, cands, walk);
        let order = self.best_bound_first(&bound, cands);
        let mut best_ig = 0u64;
        let mut ties: Vec<usize> = Vec::new();
        // With transit: the `keep` best by view score, best first, equal
        // scores by sampling order (what a full scan would keep: no
        // candidate left unscored can score the last one's score or more).
        let keep = self.keep_for_transit(from);
        let mut top: Vec<(u64, usize)> = Vec::with_capacity(keep + 1);
        // The new voxels of each of `top`'s views, for its transit total.
        let mut top_ids: Vec<Vec<u32>> = Vec::with_capacity(keep + 1);
        let floor = |top: &[(u64, usize)], best_ig: u64| {
            if keep == 1 {
                best_ig
            } else {
                top.get(keep - 1).map_or(0, |t| t.0)
            }
        };
        let full = |top: &[(u64, usize)], ties: &[usize]| {
            if keep == 1 {
                !ties.is_empty()
            } else {
                top.len() >= keep
            }
        };
        // Called on a rayon pool's thread, scored a chunk at a time on the
        // pool (each score is exact and independent of the others), then
        // taken in order as one scan would: the choice does not depend on
        // the thread count. Elsewhere, on the calling thread only: a caller
        // picks its pool (the global one may be busy with work that waits
        // for this plan).
        let threads = pool_threads();
        let chunk = if threads > 1 { 8 * threads } else { 1 };
        let mut scores = Vec::with_capacity(chunk);
        let mut stopped = false;
        'scan: for part in order.chunks(chunk) {
            if full(&top, &ties) && part[0].0 < floor(&top, best_ig) {
                break;
            }
            if !ties.is_empty() && out_of_time() {
                stopped = true;
                break;
            }
            // A candidate found below the floor cannot be kept (the floor
            // only rises along the scan), so its scan may stop there.
            let least = if full(&top, &ties) {
                floor(&top, best_ig)
            } else {
                0
            };
            self.score_part(
                part,
                cands,
                seen,
                &bound,
                least,
                threads,
                keep > 1,
                scratch,
                &mut scores,
            );
            for (&(ub, k), (ig, ids)) in part.iter().zip(scores.iter_mut()) {
                if full(&top, &ties) && ub < floor(&top, best_ig) {
                    break 'scan;
                }
                let Some(ig) = *ig else {
                    continue;
                };
                if keep > 1 {
                    let at = top.partition_point(|t| t.0 > ig || (t.0 == ig && t.1 < k));
                    if at < keep {
                        top.insert(at, (ig, k));
                        top.truncate(keep);
                        top_ids.insert(at, std::mem::take(ids));
                        top_ids.truncate(keep);
                    }
                }
                if ties.is_empty() || ig > best_ig {
                    best_ig = ig;
                    ties.clear();
                    ties.push(k);
                } else if ig == best_ig {
                    ties.push(k);
                }
            }
        }
        if let Some(from) = from.filter(|_| keep > 1) {
            let (totals, mut sights) = self.transit_totals(
                from,
                base_next,
                cands,
                &top,
                Some(&top_ids),
                seen,
                Some(&bound),
                scratch,
            );
            let (pick, total) = pick_by_totals(&top, &totals, rng);
            let mut choice = Choice {
                pick: Some(pick),
                cut: stopped,
                bound: Some(bound),
                sight: None,
            };
            if total == 0
                && let Some(k) = self.toward_unseen(cands, seen)
            {
                choice.pick = Some(k);
            }
            // The sight of whichever kept view was picked (a move toward
            // the unseen among them was seen with the same `seen` and bound).
            let kept = choice.pick.and_then(|k| top.iter().position(|t| t.1 == k));
            choice.sight = kept.and_then(|i| sights[i].take());
            return choice;
        }
        let mut choice = Choice {
            pick: None,
            cut: stopped,
            bound: Some(bound),
            sight: None,
        };
        if best_ig == 0
            && let Some(k) = self.toward_unseen(cands, seen)
        {
            choice.pick = Some(k);
            return choice;
        }
        ties.sort_unstable();
        choice.pick = Some(if ties.len() > 1 {
            ties[rng.random_range(0..ties.len())]
        } else {
            ties[0]
        });
        choice
    }

    /// See-nearest's choice: the candidate whose gaze points most directly
    /// at the centre of the target nearest to the base pose (the first on
    /// a tie).
    fn choose_nearest(&self, base_next: &Pose2, cands: &[Candidate]) -> usize {
        let n = self.collider.target_boxes.len();
        let target = (0..n)
            .min_by(|&a, &b| {
                self.collider
                    .target_distance_xy(a, base_next.x_m, base_next.y_m)
                    .total_cmp(
                        &self
                            .collider
                            .target_distance_xy(b, base_next.x_m, base_next.y_m),
                    )
            })
            .unwrap_or(0);
        let centre = self.collider.target_centre(target);
        let mut best = (f32::NEG_INFINITY, 0);
        for (k, c) in cands.iter().enumerate() {
            let gaze = c.rotation() * glam::Vec3::Z;
            let want = (centre - c.position()).normalize_or_zero();
            let score = gaze.dot(want);
            if score > best.0 {
                best = (score, k);
            }
        }
        best.1
    }

    /// The scores of `part` (bounds and candidate indices) at least
    /// `least` (else `None`), into `scores` in its order: on the calling
    /// pool's `threads` when more than one, each exact and independent of
    /// the others. With `with_ids`, each score comes with the new voxels
    /// it found (none for `None`), for the transit totals to count again
    /// without a second cast.
    #[allow(clippy::too_many_arguments)]
    fn score_part(
        &self,
        part: &[(u64, usize)],
        cands: &[Candidate],
        seen: &SeenSet,
        bound: &IgBound,
        least: u64,
        threads: usize,
        with_ids: bool,
        scratch: &mut IgScratch,
        scores: &mut Vec<(Option<u64>, Vec<u32>)>,
    ) {
        scores.clear();
        let one = |s: &mut IgScratch, k: usize| {
            let score = self.score_at_least(&cands[k], seen, Some(bound), least, s);
            let ids = match score {
                Some(_) if with_ids => s.new_ids().to_vec(),
                _ => Vec::new(),
            };
            (score, ids)
        };
        if threads > 1 {
            part.par_iter()
                .map_init(|| IgScratch::new(self.grid), |s, &(_, k)| one(s, k))
                .collect_into_vec(scores);
        } else {
            scores.extend(part.iter().map(|&(_, k)| one(scratch, k)));
        }
    }

    /// The view scores of `cands` against `seen`, best bound first: the
    /// best `n` (by score, then sampling order) and every candidate that
    /// ties the best are scored exactly; a candidate whose bound is below
    /// the `n`-th best score found may be left `None` (its score is below
    /// it). With `cull` `None` (the reference), every candidate is scored.
    /// With `ids` (and `cull`), each scored candidate's new voxels are left
    /// at its index there (none for the others).
    fn best_scores(
        &self,
        cands: &[Candidate],
        seen: &SeenSet,
        cull: Option<&IgBound>,
        n: usize,
        scratch: &mut IgScratch,
        mut ids: Option<&mut Vec<Vec<u32>>>,
    ) -> Vec<Option<u64>> {
        let Some(bound) = cull else {
            return cands
                .iter()
                .map(|c| Some(self.score_of(c, seen, None, scratch)))
                .collect();
        };
        if let Some(ids) = ids.as_deref_mut() {
            ids.clear();
            ids.resize_with(cands.len(), Vec::new);
        }
        let order = self.best_bound_first(bound, cands);
        let mut out = vec![None; cands.len()];
        let n = n.max(1);
        // The best `n` scores so far, descending.
        let mut top: Vec<u64> = Vec::with_capacity(n + 1);
        // Below the `n`-th best so far, a candidate cannot be one of the
        // best.
        let floor = |top: &[u64]| (top.len() >= n).then(|| top[top.len() - 1]);
        // On a rayon pool's thread, a chunk at a time on the pool, taken in
        // order as one scan would, as `choose` does: a candidate of a chunk
        // scored against a lower floor than one scan's is below the best
        // `n` either way, so the best `n` and the ties of the best do not
        // depend on the thread count.
        let threads = pool_threads();
        let chunk = if threads > 1 { 8 * threads } else { 1 };
        let mut scores = Vec::with_capacity(chunk);
        'scan: for part in order.chunks(chunk) {
            let least = floor(&top);
            if least.is_some_and(|f| part[0].0 < f) {
                break;
            }
            let least = least.unwrap_or(0);
            self.score_part(
                part,
                cands,
                seen,
                bound,
                least,
                threads,
                ids.is_some(),
                scratch,
                &mut scores,
            );
            for (&(ub, k), (ig, found)) in part.iter().zip(scores.iter_mut()) {
                if floor(&top).is_some_and(|f| ub < f) {
                    break 'scan;
                }
                let Some(ig) = *ig else {
                    continue;
                };
                out[k] = Some(ig);
                if let Some(ids) = ids.as_deref_mut() {
                    ids[k] = std::mem::take(found);
                }
                let at = top.partition_point(|&t| t >= ig);
                if at < n {
                    top.insert(at, ig);
                    top.truncate(n);
                }
            }
        }
        out
    }

    /// The IG bound for one step's scoring: updated with `seen` and
    /// restricted to what `cands` and their moves' frames can see.
    fn step_bound(&self, seen: &SeenSet, cands: &[Candidate], walk_m: f64) -> IgBound {
        let mut bound = self.restrict_to(cands, walk_m);
        bound.update(seen, &self.weights);
        bound
    }

    /// The candidates' indices with their bounds, best bound first, equal
    /// bounds in sampling order.
    fn best_bound_first(&self, bound: &IgBound, cands: &[Candidate]) -> Vec<(u64, usize)> {
        let mut order: Vec<(u64, usize)> = cands
            .iter()
            .enumerate()
            .map(|(k, c)| {
                let ub = bound.bound(self.bundle, &self.weights, c.position(), c.rotation());
                (ub, k)
            })
            .collect();
        order.sort_by(|a, b| b.0.cmp(&a.0).then(a.1.cmp(&b.1)));
        order
    }

    /// The bound restricted to the clusters that `cands` and the frames of
    /// their moves can see: within the depth range of the sphere that
    /// holds the candidates' cameras, widened for the moves' frames (their
    /// base up to `walk_m` from the candidates', the base's walk of the
    /// move, and each camera within the arm's reach of its base); every
    /// voxel unseen until it is updated.
    fn restrict_to(&self, cands: &[Candidate], walk_m: f64) -> IgBound {
        if cands.is_empty() {
            return self.bound.unrestricted();
        }
        let n = cands.len() as f32;
        let centre = cands.iter().map(|c| c.position()).sum::<glam::Vec3>() / n;
        let radius = cands
            .iter()
            .map(|c| c.position().distance(centre))
            .fold(0.0f32, f32::max);
        let arm = self.robot.chain.root_position().norm() + self.robot.chain.reach_bound_m();
        let step = (walk_m + 2.0 * arm) as f32;
        self.bound
            .restricted(centre, radius + step, self.bundle.depth_max_m)
    }

    /// How many of the best by view score are scored again with the frames
    /// of their moves: `transit_top_k` when there are transit frames and a
    /// move, else 1 (the best alone).
    fn keep_for_transit(&self, from: Option<&MoveFrom>) -> usize {
        match from {
            Some(_) if self.params.transit_frames > 0 => self.params.transit_top_k.max(1),
            _ => 1,
        }
    }

    /// [`Planner::choose`] for the gain methods as the naive reference: every
    /// candidate scored in sampling order by the reference gain, the same
    /// rules for ties, the transit re-scoring and `seek_unseen`.
    fn choose_reference(
        &self,
        from: Option<&MoveFrom>,
        base_next: &Pose2,
        cands: &[Candidate],
        seen: &SeenSet,
        rng: &mut ChaCha8Rng,
        scratch: &mut IgScratch,
    ) -> usize {
        let scores: Vec<u64> = cands
            .iter()
            .map(|c| {
                let ids = crate::ig::marginal_ig_reference(
                    self.grid,
                    self.bundle,
                    c.position(),
                    c.rotation(),
                    seen,
                );
                ids.iter().map(|&id| self.weights.of(id)).sum()
            })
            .collect();
        let best = scores.iter().copied().max().unwrap_or(0);
        let keep = self.keep_for_transit(from);
        if let Some(from) = from.filter(|_| keep > 1) {
            let mut top: Vec<(u64, usize)> = scores.iter().copied().zip(0..).collect();
            top.sort_by(|a, b| b.0.cmp(&a.0).then(a.1.cmp(&b.1)));
            top.truncate(keep);
            let (totals, _) =
                self.transit_totals(from, base_next, cands, &top, None, seen, None, scratch);
            let (pick, total) = pick_by_totals(&top, &totals, rng);
            if total == 0
                && let Some(k) = self.toward_unseen(cands, seen)
            {
                return k;
            }
            return pick;
        }
        if best == 0
            && let Some(k) = self.toward_unseen(cands, seen)
        {
            return k;
        }
        let ties: Vec<usize> = (0..cands.len()).filter(|&k| scores[k] == best).collect();
        if ties.len() > 1 {
            ties[rng.random_range(0..ties.len())]
        } else {
            ties[0]
        }
    }

    /// With `seek_unseen`, when nothing new is in sight: the candidate whose
    /// optical axis points most directly at the unseen target surface voxel
    /// nearest to the candidates (to their mean camera position), the
    /// first on a tie; `None` when it is off or everything is seen.
    pub(crate) fn toward_unseen(&self, cands: &[Candidate], seen: &SeenSet) -> Option<usize> {
        if !self.params.seek_unseen || cands.is_empty() {
            return None;
        }
        let n = cands.len() as f32;
        let centre = cands.iter().map(|c| c.position()).sum::<glam::Vec3>() / n;
        let (_, goal) = self.bound.nearest_unseen(self.grid, centre, seen)?;
        let mut best = (f32::NEG_INFINITY, 0);
        for (k, c) in cands.iter().enumerate() {
            let gaze = c.rotation() * glam::Vec3::Z;
            let score = gaze.dot((goal - c.position()).normalize_or_zero());
            if score > best.0 {
                best = (score, k);
            }
        }
        Some(best.1)
    }

    /// The scores of the views of `top` (candidate indices, with their view
    /// scores) with the frames of their moves, in its order. Scored on the
    /// calling rayon pool's threads when there is one (each score is
    /// independent of the others); with `cull` (a bound updated with
    /// `seen`), casting only the rays that can meet unseen surface.
    /// `view_ids`, in `top`'s order, are the views' own new voxels as
    /// found with `cull` ([`Planner::score_with_transit`]): the views are
    /// then not cast again, and each total comes with what it saw.
    #[allow(clippy::too_many_arguments)]
    pub(crate) fn transit_totals(
        &self,
        from: &MoveFrom,
        base_next: &Pose2,
        cands: &[Candidate],
        top: &[(u64, usize)],
        view_ids: Option<&[Vec<u32>]>,
        seen: &SeenSet,
        cull: Option<&IgBound>,
        scratch: &mut IgScratch,
    ) -> (Vec<u64>, Vec<Option<MoveSight>>) {
        let score = |s: &mut IgScratch, buf: &mut Vec<_>, i: usize| {
            let ids = view_ids.and_then(|v| v.get(i)).map(Vec::as_slice);
            let c = &cands[top[i].1];
            self.score_with_transit(from, base_next, c, ids, seen, cull, s, buf)
        };
        if rayon::current_thread_index().is_some() && !self.reference {
            (0..top.len())
                .into_par_iter()
                .map_init(
                    || (IgScratch::new(self.grid), Vec::new()),
                    |(s, buf), i| score(s, buf, i),
                )
                .unzip()
        } else {
            let mut buf = Vec::with_capacity(self.params.transit_frames + 1);
            (0..top.len()).map(|i| score(scratch, &mut buf, i)).unzip()
        }
    }

    /// One greedy step (Algorithm 2, lines 3–13): from `q_curr` at
    /// `base_from` to a view at `base_next`, counted into `seen` (with the
    /// frames of the move, under `transit_frames`). Holds `q_curr` when
    /// nothing is feasible.
    #[allow(clippy::too_many_arguments)]
    fn step(
        &self,
        method: Method,
        step: usize,
        base_from: &Pose2,
        base_next: &Pose2,
        q_curr: &JointVec,
        reach: &[f64; MAX_DOF],
        seen: &mut SeenSet,
        rng: &mut ChaCha8Rng,
        scratch: &mut IgScratch,
        out_of_time: OutOfTime<'_>,
    ) -> PlannedView {
        let mut cands = Vec::with_capacity(self.params.max_candidates);
        let (counts, stopped) = self.candidates_within(
            base_next,
            q_curr,
            reach,
            self.params.max_candidates,
            rng,
            out_of_time,
            &mut cands,
        );
        let from = MoveFrom {
            base: *base_from,
            q: *q_curr,
        };
        let choice = self.choose(
            method,
            Some(&from),
            base_next,
            &cands,
            seen,
            rng,
            scratch,
            out_of_time,
        );
        let (q, held) = match choice.pick {
            Some(k) => (cands[k].q, false),
            None => (*q_curr, true),
        };
        let mut v = match &choice.sight {
            Some(sight) => self.view_seen(step, base_next, &q, seen, sight),
            None => {
                let cull = choice.bound.as_ref();
                let transit_ig = self.observe_transit(&from, base_next, &q, seen, cull, scratch);
                let mut v = self.view_at(step, base_next, &q, seen, cull, scratch);
                v.transit_ig = transit_ig;
                v
            }
        };
        let cut = choice.cut;
        v.counts = counts;
        v.held = held;
        v.out_of_time = stopped || cut;
        v
    }

    /// Plan a whole patrol: the start view at `poses[0]` with `q_start`,
    /// then one view per base pose. `seen` carries what earlier patrols saw.
    /// `on_view` is called with every view as it is planned.
    pub fn plan_path(
        &self,
        method: Method,
        poses: &[Pose2],
        q_start: &JointVec,
        seen: SeenSet,
        out_of_time: OutOfTime<'_>,
        on_view: &mut dyn FnMut(&PlannedView),
    ) -> Result<ViewPlan, PlanError> {
        let Some(first) = poses.first() else {
            return Err(PlanError::PathTooShort {
                poses: 0,
                spacing_m: self.params.spacing_m(),
            });
        };
        self.check_start(q_start, first)?;
        if method == Method::LhvpLookahead {
            return Ok(self.plan_beam(poses, q_start, seen, out_of_time, on_view));
        }
        let mut rng = ChaCha8Rng::seed_from_u64(self.params.seed);
        let mut scratch = IgScratch::new(self.grid);
        let mut seen = seen;
        let mut views = vec![self.view_at(0, first, q_start, &mut seen, None, &mut scratch)];
        on_view(&views[0]);
        let nofilter = self.for_greedy(method);
        let (p, choice) = match &nofilter {
            Some(p) => (p, Method::Lhvp),
            None => (self, method),
        };
        for (i, base) in poses.iter().enumerate().skip(1) {
            let q_curr = views[views.len() - 1].q;
            let later = p.at_step(choice, poses, i);
            let v = later.as_ref().unwrap_or(p).step(
                choice,
                i,
                &poses[i - 1],
                base,
                &q_curr,
                &p.tvp,
                &mut seen,
                &mut rng,
                &mut scratch,
                out_of_time,
            );
            on_view(&v);
            views.push(v);
        }
        Ok(ViewPlan {
            method,
            views,
            seen,
            surface_total: self.grid.surface_count(),
        })
    }

    /// Beam search over the layered graph of reachable views. It keeps the
    /// `beam_width` best partial view paths by total gain. Every kept path
    /// expands M candidates, as greedy does. The first path of the beam is
    /// greedy's own: it draws from the same RNG stream and takes the same
    /// choice, so it reproduces the greedy plan exactly. The other paths
    /// compete for the remaining places, and the best path at the end wins.
    /// The lookahead can therefore never plan less than greedy, and it
    /// plans more wherever a view with less immediate gain leads somewhere
    /// better.
    fn plan_beam(
        &self,
        poses: &[Pose2],
        q_start: &JointVec,
        seen: SeenSet,
        out_of_time: OutOfTime<'_>,
        on_view: &mut dyn FnMut(&PlannedView),
    ) -> ViewPlan {
        let greedy_rng = ChaCha8Rng::seed_from_u64(self.params.seed);
        let mut scratch = IgScratch::new(self.grid);
        let mut seen0 = seen;
        let start = self.view_at(0, &poses[0], q_start, &mut seen0, None, &mut scratch);
        on_view(&start);
        let begin = Beam {
            q: *q_start,
            seen: seen0,
            score: 0,
            views: vec![start],
        };
        let steps: Vec<(usize, Pose2)> = poses.iter().copied().enumerate().skip(1).collect();
        let b = self.beam_search(
            begin,
            &poses[0],
            poses,
            &steps,
            &self.tvp,
            (greedy_rng, self.params.seed ^ BEAM_STREAM),
            out_of_time,
            on_view,
        );
        ViewPlan {
            method: Method::LhvpLookahead,
            views: b.views,
            seen: b.seen,
            surface_total: self.grid.surface_count(),
        }
    }

    /// The beam search itself, from `begin` over `steps` (step index, base
    /// pose). Member 0 of the beam is greedy with `greedy_rng`, drawn
    /// exactly as greedy draws; every other member draws from a stream of
    /// its own, seeded by `beam_seed`, the step and its place. Returns the
    /// best member (greedy's on a tie). `begin_base` is where the first
    /// moves start from. With `transit_frames`, the views are scored with
    /// the frames of their moves, as greedy scores them.
    ///
    /// Called on a rayon pool's thread, the members of a step are expanded
    /// on the pool (each independent of the others, taken back in order):
    /// the plan does not depend on the thread count.
    #[allow(clippy::too_many_arguments)]
    fn beam_search(
        &self,
        begin: Beam,
        begin_base: &Pose2,
        path: &[Pose2],
        steps: &[(usize, Pose2)],
        first_reach: &[f64; MAX_DOF],
        (mut greedy_rng, beam_seed): (ChaCha8Rng, u64),
        out_of_time: OutOfTime<'_>,
        on_view: &mut dyn FnMut(&PlannedView),
    ) -> Beam {
        let width = self.params.beam_width;
        let first = steps.first().map_or(usize::MAX, |s| s.0);
        let mut scratch = IgScratch::new(self.grid);
        let mut beams = vec![begin];
        let mut work = MemberWork::new(self);
        let parallel = !self.reference
            && rayon::current_thread_index().is_some()
            && rayon::current_num_threads() > 1;
        let mut from_base = *begin_base;
        for &(i, ref base) in steps {
            // The step's views are scored with the poses after it weighed.
            let later = self.at_step(Method::LhvpLookahead, path, i);
            let sp = later.as_ref().unwrap_or(self);
            let reach = if i == first { first_reach } else { &self.tvp };
            let at = (&from_base, base, reach);
            let rng_of = |b: usize, greedy: &ChaCha8Rng| {
                if b == 0 {
                    greedy.clone()
                } else {
                    ChaCha8Rng::seed_from_u64(member_seed(beam_seed, i, b))
                }
            };
            let expansions: Vec<(Expansion, ChaCha8Rng)> = if parallel && beams.len() > 1 {
                // The clock is asked from every member's thread in turn.
                let clock = std::sync::Mutex::new(&mut *out_of_time);
                let greedy = &greedy_rng;
                beams
                    .par_iter()
                    .enumerate()
                    .map_init(
                        || MemberWork::new(self),
                        |work, (b, beam)| {
                            let mut rng = rng_of(b, greedy);
                            let mut stop = || clock.lock().map_or(true, |mut f| f());
                            let e = sp.expand(b, beam, at, &mut rng, &mut stop, work);
                            (e, rng)
                        },
                    )
                    .collect()
            } else {
                beams
                    .iter()
                    .enumerate()
                    .map(|(b, beam)| {
                        let mut rng = rng_of(b, &greedy_rng);
                        let e = sp.expand(b, beam, at, &mut rng, out_of_time, &mut work);
                        (e, rng)
                    })
                    .collect()
            };
            let mut anchor: Option<Child> = None;
            let mut children: Vec<Child> = Vec::new();
            let mut bounds: Vec<Option<IgBound>> = Vec::with_capacity(beams.len());
            for (b, (e, rng)) in expansions.into_iter().enumerate() {
                if b == 0 {
                    greedy_rng = rng;
                    anchor = e.anchor;
                }
                children.extend(e.children);
                bounds.push(e.bound);
            }
            children.sort_by(|a, b| b.total.cmp(&a.total).then(a.beam.cmp(&b.beam)));
            let members = anchor
                .into_iter()
                .chain(children.into_iter().take(width.saturating_sub(1)));
            let next = sp.next_beams(
                &beams,
                members,
                &bounds,
                (i, &from_base, base),
                &mut scratch,
            );
            beams = next;
            from_base = *base;
            if let Some(v) = beams.first().and_then(|b| b.views.last()) {
                on_view(v);
            }
        }
        // Best total; on a tie the earlier beam (greedy's) wins.
        let mut best = 0;
        for (k, b) in beams.iter().enumerate() {
            if b.score > beams[best].score {
                best = k;
            }
        }
        beams.swap_remove(best)
    }

    /// Beam member `b` (`beam`) at a step (base pose `base`, its moves
    /// from `from_base`, each joint within `reach`): it draws M candidates
    /// (`beam_candidates` when set, for a member but the first) from `rng`
    /// and gives its `beam_width` best children by score, and, for member
    /// 0, greedy's own choice, drawn and scored exactly as greedy makes it.
    fn expand(
        &self,
        b: usize,
        beam: &Beam,
        (from_base, base, reach): (&Pose2, &Pose2, &[f64; MAX_DOF]),
        rng: &mut ChaCha8Rng,
        out_of_time: OutOfTime<'_>,
        work: &mut MemberWork,
    ) -> Expansion {
        let width = self.params.beam_width;
        // Greedy's member draws M, so that its choice is greedy's.
        let m = if b == 0 {
            self.params.max_candidates
        } else {
            self.params.beam_member_candidates()
        };
        let transit = self.params.transit_frames > 0;
        let keep = self.params.transit_top_k.max(1);
        let MemberWork {
            cands,
            scratch,
            buf,
            ids,
        } = work;
        cands.clear();
        let (counts, stopped) =
            self.candidates_within(base, &beam.q, reach, m, rng, out_of_time, cands);
        let before = beam.score;
        let walk = (from_base.x_m - base.x_m).hypot(from_base.y_m - base.y_m);
        let bound = self.step_bound(&beam.seen, cands, walk);
        let cull = (!self.reference).then_some(&bound);
        // Greedy's member ranks greedy's `keep` best again with their moves
        // (and gives `width` children); the others rank only the `width`
        // best they give.
        let best = if b == 0 { keep.max(width) } else { width };
        // The best `best` by view score, and every candidate that ties the
        // best, exactly; the others may be left unscored (`None`: below all
        // of those).
        let igs = self.best_scores(
            cands,
            &beam.seen,
            cull,
            best,
            scratch,
            transit.then_some(&mut *ids),
        );
        let from = MoveFrom {
            base: *from_base,
            q: beam.q,
        };
        let mut scored: Vec<(u64, usize)> = igs
            .iter()
            .zip(0..)
            .filter_map(|(ig, k)| ig.map(|ig| (ig, k)))
            .collect();
        // Best first; equal gains keep sampling order.
        scored.sort_by(|a, b| b.0.cmp(&a.0).then(a.1.cmp(&b.1)));
        let mut anchor = None;
        // What each of the best's moves and views see (by candidate), for
        // the beam's next members.
        let mut sights: Vec<(usize, Option<MoveSight>)> = Vec::new();
        let sight_of = |sights: &[(usize, Option<MoveSight>)], k: usize| {
            sights.iter().find(|e| e.0 == k).and_then(|e| e.1.clone())
        };
        if transit && !scored.is_empty() {
            // The members: the best by view score, ranked again with their
            // moves (each scored once).
            scored.truncate(best);
            let view_ids: Vec<Vec<u32>> = scored
                .iter()
                .map(|&(_, k)| ids.get_mut(k).map(std::mem::take).unwrap_or_default())
                .collect();
            let (totals, found) = self.transit_totals(
                &from,
                base,
                cands,
                &scored,
                Some(&view_ids),
                &beam.seen,
                cull,
                scratch,
            );
            sights = scored.iter().map(|e| e.1).zip(found).collect();
            // Greedy's choice as `choose` makes it with transit.
            if b == 0 {
                let n = keep.min(scored.len());
                let (mut pick, best) = pick_by_totals(&scored[..n], &totals[..n], rng);
                if best == 0
                    && let Some(k) = self.toward_unseen(cands, &beam.seen)
                {
                    pick = k;
                }
                let c = &cands[pick];
                let total = match scored.iter().position(|e| e.1 == pick) {
                    Some(i) => totals[i],
                    None => {
                        self.score_with_transit(
                            &from, base, c, None, &beam.seen, cull, scratch, buf,
                        )
                        .0
                    }
                };
                anchor = Some(Child {
                    total: before + total,
                    beam: 0,
                    cand: Some(*c),
                    counts,
                    stopped,
                    sight: sight_of(&sights, pick),
                });
            }
            for (e, &t) in scored.iter_mut().zip(&totals) {
                e.0 = t;
            }
            scored.sort_by(|a, b| b.0.cmp(&a.0).then(a.1.cmp(&b.1)));
        } else if b == 0 {
            let pick = self.greedy_pick(&igs, cands, &beam.seen, rng);
            anchor = Some(Child {
                total: before + pick.and_then(|k| igs[k]).unwrap_or(0),
                beam: 0,
                cand: pick.map(|k| cands[k]),
                counts,
                stopped,
                sight: None,
            });
        }
        let mut children = Vec::with_capacity(width);
        if scored.is_empty() && b > 0 {
            children.push(Child {
                total: before,
                beam: b,
                cand: None,
                counts,
                stopped,
                sight: None,
            });
        }
        for &(ig, k) in scored.iter().take(width) {
            let c = cands[k];
            // The anchor's own choice is already kept.
            if b == 0
                && anchor
                    .as_ref()
                    .is_some_and(|a: &Child| a.cand.is_some_and(|ac| ac.q == c.q))
            {
                continue;
            }
            children.push(Child {
                total: before + ig,
                beam: b,
                cand: Some(c),
                counts,
                stopped,
                sight: sight_of(&sights, k),
            });
        }
        Expansion {
            anchor,
            children,
            bound: (!self.reference).then_some(bound),
        }
    }

    /// Greedy's choice without transit, exactly as `choose` makes it: the
    /// first maximum, ties broken by the same RNG draw; with no gain
    /// anywhere, the candidate toward the unseen.
    fn greedy_pick(
        &self,
        igs: &[Option<u64>],
        cands: &[Candidate],
        seen: &SeenSet,
        rng: &mut ChaCha8Rng,
    ) -> Option<usize> {
        let max = igs.iter().copied().flatten().max();
        let ties: Vec<usize> = (0..igs.len())
            .filter(|&k| igs[k].is_some() && igs[k] == max)
            .collect();
        let toward = (max == Some(0))
            .then(|| self.toward_unseen(cands, seen))
            .flatten();
        match ties.len() {
            _ if toward.is_some() => toward,
            0 => None,
            1 => Some(ties[0]),
            n => Some(ties[rng.random_range(0..n)]),
        }
    }

    /// The beam's next members: each kept child is its parent with the
    /// child's view (or held) at step `i`, its move from `from_base` to
    /// `base` observed first, scored as greedy scores.
    fn next_beams(
        &self,
        beams: &[Beam],
        members: impl Iterator<Item = Child>,
        bounds: &[Option<IgBound>],
        (i, from_base, base): (usize, &Pose2, &Pose2),
        scratch: &mut IgScratch,
    ) -> Vec<Beam> {
        let mut next = Vec::with_capacity(self.params.beam_width);
        for child in members {
            let parent = &beams[child.beam];
            let mut seen = parent.seen.clone();
            let q = child.cand.map(|c| c.q).unwrap_or(parent.q);
            let from = MoveFrom {
                base: *from_base,
                q: parent.q,
            };
            let cull = bounds[child.beam].as_ref();
            let (mut v, gained) = match child.sight.as_ref().filter(|_| child.cand.is_some()) {
                Some(sight) => (
                    self.view_seen(i, base, &q, &mut seen, sight),
                    self.weights.score(&sight.ids),
                ),
                None => {
                    let transit_ig =
                        self.observe_transit(&from, base, &q, &mut seen, cull, scratch);
                    let transit_score = self.weights.score(scratch.new_ids());
                    let mut v = self.view_at(i, base, &q, &mut seen, cull, scratch);
                    v.transit_ig = transit_ig;
                    (v, transit_score + self.weights.score(scratch.new_ids()))
                }
            };
            let score = parent.score + gained;
            v.counts = child.counts;
            v.held = child.cand.is_none();
            v.out_of_time = child.stopped;
            let mut views = parent.views.clone();
            views.push(v);
            next.push(Beam {
                q,
                seen,
                score,
                views,
            });
        }
        next
    }

    /// For `lhvp-nofilter`, this planner without the joint reach filter
    /// (IK, limits and collision stay), to run greedy LHVP with; `None`
    /// for the other methods, which run on this planner.
    fn for_greedy(&self, method: Method) -> Option<Planner<'a>> {
        (method == Method::LhvpNoFilter).then(|| Planner {
            params: PlannerParams {
                reach_filter: false,
                // The paper's ablation: its sampler, without the filter.
                sampler: crate::params::Sampler::Cartesian,
                transit_frames: 0,
                seek_unseen: false,
                later_poses: 0,
                ..self.params
            },
            arm: self.arm.clone(),
            bound: Arc::clone(&self.bound),
            weights: self.weights.clone(),
            sight: Arc::clone(&self.sight),
            ..*self
        })
    }

    /// This planner scoring by `weights`.
    fn with_weights(&self, weights: IgWeights) -> Planner<'a> {
        Planner {
            arm: self.arm.clone(),
            bound: Arc::clone(&self.bound),
            weights,
            sight: Arc::clone(&self.sight),
            ..*self
        }
    }

    /// Where the arm's shoulder (its first joint) is with the base at
    /// `base`, map frame.
    fn shoulder_at(&self, base: &Pose2) -> glam::Vec3 {
        let e = base_iso(base) * nalgebra::Point3::from(self.robot.chain.root_position());
        glam::Vec3::new(e.x as f32, e.y as f32, e.z as f32)
    }

    /// The target surface voxels in line of sight of the arm's shoulder
    /// with the base at `base`, within the camera's depth range plus the
    /// arm's reach (where a view from that pose may see them): surface
    /// ids, ascending. A voxel is in sight when the ray from the shoulder
    /// to its centre meets it first. On the calling rayon pool when there
    /// is one (each voxel on its own, collected in order).
    pub fn in_sight(&self, base: &Pose2) -> Vec<u32> {
        let eye = self.shoulder_at(base);
        let reach = self.robot.chain.reach_bound_m() as f32;
        let range = self.bundle.depth_max_m + reach;
        let near = self.bound.restricted(eye, reach, self.bundle.depth_max_m);
        let spec = self.grid.spec();
        let surface = self.grid.surface_voxels();
        let half = 0.5 * spec.voxel_size_m;
        let sees = |&(id, faces): &(u32, u8)| {
            let index = surface[id as usize];
            let c = spec.center(index as usize);
            // The ray enters the voxel from a free 6-neighbour (a walk
            // steps one axis at a time), through a face the shoulder lies
            // beyond; a voxel with no such face is hidden without a cast.
            // (Padded by a hundredth of a voxel: a cast decides the rest.)
            let out = eye - c;
            let pad = 0.01 * spec.voxel_size_m;
            let beyond = (faces & 1 != 0 && out.x > half - pad)
                || (faces & 2 != 0 && -out.x > half - pad)
                || (faces & 4 != 0 && out.y > half - pad)
                || (faces & 8 != 0 && -out.y > half - pad)
                || (faces & 16 != 0 && out.z > half - pad)
                || (faces & 32 != 0 && -out.z > half - pad);
            let d = -out;
            let dist = d.length();
            beyond
                && dist <= range
                && dist > 0.0
                && self
                    .grid
                    .cast(eye, d / dist, dist + spec.voxel_size_m)
                    .is_some_and(|hit| hit.index == index)
        };
        let ids: Vec<(u32, u8)> = near.ids_and_faces().collect();
        let mut in_sight: Vec<u32> = if pool_threads() > 1 {
            ids.par_iter().filter(|e| sees(e)).map(|e| e.0).collect()
        } else {
            ids.iter().filter(|e| sees(e)).map(|e| e.0).collect()
        };
        in_sight.sort_unstable();
        in_sight
    }

    /// The voxels in sight from `base` ([`Planner::in_sight`]), from the
    /// planner's cache of the poses it last asked for (successive steps and
    /// requests weigh mostly the same poses).
    fn in_sight_cached(&self, base: &Pose2) -> Arc<Vec<u32>> {
        let key = [base.x_m, base.y_m, base.yaw_rad].map(f64::to_bits);
        let cached = |c: &SightCache| c.iter().find(|e| e.0 == key).map(|e| Arc::clone(&e.1));
        if let Some(ids) = self.sight.lock().ok().and_then(|c| cached(&c)) {
            return ids;
        }
        let ids = Arc::new(self.in_sight(base));
        if let Ok(mut c) = self.sight.lock() {
            if c.len() >= 2 * (self.params.later_poses + self.params.window) {
                c.pop_front();
            }
            c.push_back((key, Arc::clone(&ids)));
        }
        ids
    }

    /// What the gain methods (`lhvp`, `lhvp-lookahead`) score the views of
    /// step `i` of `path` by: each voxel's weight (times [`LATER_SCALE`]),
    /// less `later_discount` for each of the `later_poses` poses after `i`
    /// in sight of it ([`Planner::in_sight`]). `None` when nothing is taken
    /// off (no later poses weighed, or no discount): the weights as they
    /// are.
    pub fn later_weights(&self, path: &[Pose2], i: usize) -> Option<IgWeights> {
        let p = &self.params;
        if p.later_poses == 0 || p.later_discount == 0.0 {
            return None;
        }
        let later = (i + 1)..(i + 1 + p.later_poses).min(path.len());
        let mut all: Vec<u32> = Vec::new();
        for j in later {
            all.extend_from_slice(&self.in_sight_cached(&path[j]));
        }
        all.sort_unstable();
        let counts: Vec<(u32, u32)> = all
            .chunk_by(|a, b| a == b)
            .map(|run| (run[0], run.len() as u32))
            .collect();
        Some(
            self.weights
                .discounted(LATER_SCALE, p.later_discount, &counts),
        )
    }

    /// This planner as `method` scores the views of step `i` of `path`:
    /// with the later poses weighed ([`Planner::later_weights`]), or `None`
    /// when that changes nothing (then this planner scores them; always so
    /// for `nearest`, which scores no gain).
    fn at_step(&self, method: Method, path: &[Pose2], i: usize) -> Option<Planner<'a>> {
        if method == Method::Nearest {
            return None;
        }
        self.later_weights(path, i).map(|w| self.with_weights(w))
    }

    /// What a view from base pose `base` with the arm at `q` sees that
    /// `seen` has not: marks it seen and returns how many voxels that is.
    /// The executor feeds its executed views back through this.
    pub fn observe(&self, base: &Pose2, q: &JointVec, seen: &mut SeenSet) -> u32 {
        let mut scratch = IgScratch::new(self.grid);
        self.view_at(0, base, q, seen, None, &mut scratch).ig
    }

    /// The receding window: the views for the next base poses from a
    /// measured state. The base is projected onto the path to find the next
    /// base pose (it may be off the path, late or early); the first view's
    /// candidates are sampled around where the measured arm actually is.
    /// `seen` is what the executed views have seen so far. The RNG is
    /// seeded by the planner seed and the first step, so a replan from the
    /// same state gives the same views.
    ///
    /// Every method plans as it does over a whole patrol: `lhvp-nofilter`
    /// without the reach filter, `nearest` towards the nearest target, and
    /// `lhvp-lookahead` by beam search over the `W` poses of the window,
    /// committing the first view of the best path. Greedy methods plan one
    /// view: their first choice does not depend on the views after it, and
    /// only the first is committed.
    #[allow(clippy::too_many_arguments)]
    pub fn plan_window(
        &self,
        method: Method,
        path: &BasePath,
        poses: &[Pose2],
        state: &MeasuredState,
        seen: &SeenSet,
        out_of_time: OutOfTime<'_>,
    ) -> WindowPlan {
        let (progress_m, off_path_m) = match state.progress_m {
            Some(s) => {
                let (_, d) = path.project_between(state.base.x_m, state.base.y_m, s, s);
                (s, d)
            }
            None => path.project(state.base.x_m, state.base.y_m),
        };
        let spacing = self.params.spacing_m();
        let next = state
            .next_step
            .unwrap_or((progress_m / spacing + 1e-9).floor() as usize + 1)
            .min(poses.len());
        let first_reach = match state.reach_time_s {
            Some(t) => reach_over(self.robot, &self.params, t),
            None => self.tvp,
        };
        let window_seed = self.params.seed ^ (next as u64).wrapping_mul(0x9E37_79B9_7F4A_7C15);
        let mut rng = ChaCha8Rng::seed_from_u64(window_seed);
        let width = if method == Method::LhvpLookahead {
            self.params.window
        } else {
            1
        };
        let end = (next + width).min(poses.len());
        if method == Method::LhvpLookahead {
            let steps: Vec<(usize, Pose2)> = (next..end).map(|i| (i, poses[i])).collect();
            let begin = Beam {
                q: state.q,
                seen: seen.clone(),
                score: 0,
                views: Vec::with_capacity(width),
            };
            let rngs = (rng, window_seed ^ BEAM_STREAM);
            let begin_base = match next.checked_sub(1) {
                Some(b) if state.next_step.is_some() => poses[b],
                _ => state.base,
            };
            let b = self.beam_search(
                begin,
                &begin_base,
                poses,
                &steps,
                &first_reach,
                rngs,
                out_of_time,
                &mut |_| {},
            );
            let stopped = b.views.iter().any(|v| v.out_of_time);
            return WindowPlan {
                views: b.views,
                progress_m,
                off_path_m,
                out_of_time: stopped,
            };
        }
        let nofilter = self.for_greedy(method);
        let (p, choice) = match &nofilter {
            Some(p) => (p, Method::Lhvp),
            None => (self, method),
        };
        let mut scratch = IgScratch::new(self.grid);
        let mut seen = seen.clone();
        let mut q = state.q;
        let mut views = Vec::with_capacity(width);
        let mut stopped = false;
        for (i, base) in poses.iter().enumerate().take(end).skip(next) {
            // The move starts from the base pose before (the committed view's,
            // pipelined), or from the measured base at the first pose.
            let base_from = match i.checked_sub(1) {
                Some(b) if i > next || state.next_step.is_some() => poses[b],
                _ => state.base,
            };
            let later = p.at_step(choice, poses, i);
            let v = later.as_ref().unwrap_or(p).step(
                choice,
                i,
                &base_from,
                base,
                &q,
                if i == next { &first_reach } else { &p.tvp },
                &mut seen,
                &mut rng,
                &mut scratch,
                out_of_time,
            );
            stopped |= v.out_of_time;
            q = v.q;
            views.push(v);
            if stopped {
                break;
            }
        }
        WindowPlan {
            views,
            progress_m,
            off_path_m,
            out_of_time: stopped,
        }
    }
}

/// The best of `top` (candidate indices) by `totals` (in its order: the
/// scores of their views with their moves' frames), and that total; ties
/// by one draw of `rng`, in sampling order.
fn pick_by_totals(top: &[(u64, usize)], totals: &[u64], rng: &mut ChaCha8Rng) -> (usize, u64) {
    let best = totals.iter().copied().max().unwrap_or(0);
    let mut ties: Vec<usize> = top
        .iter()
        .zip(totals)
        .filter(|&(_, &t)| t == best)
        .map(|(&(_, k), _)| k)
        .collect();
    ties.sort_unstable();
    let pick = if ties.len() > 1 {
        ties[rng.random_range(0..ties.len())]
    } else {
        ties[0]
    };
    (pick, best)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Every member of every step of a window draws from a stream of its
    /// own: no two (step, member) places share a seed, none is greedy's,
    /// and the seed follows the planner's.
    #[test]
    fn every_beam_member_has_a_seed_of_its_own() {
        for planner_seed in [0u64, 7, u64::MAX] {
            let beam_seed = planner_seed ^ BEAM_STREAM;
            let mut seeds = std::collections::BTreeSet::new();
            for i in 0..40 {
                for b in 1..8 {
                    let s = member_seed(beam_seed, i, b);
                    assert_ne!(s, planner_seed, "step {i}, member {b}: greedy's seed");
                    assert!(seeds.insert(s), "step {i}, member {b}: a seed shared");
                }
            }
            // It follows every bit of the planner's seed, at every place.
            for (i, b, bit) in
                (0..4).flat_map(|i| (1..3).flat_map(move |b| (0..64).map(move |k| (i, b, k))))
            {
                assert_ne!(
                    member_seed(beam_seed, i, b),
                    member_seed(beam_seed ^ (1 << bit), i, b),
                    "step {i}, member {b}: bit {bit} of the planner's seed is lost"
                );
            }
        }
    }
}
