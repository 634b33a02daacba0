//! The planner end to end: information gain against its reference, the
//! filters, greedy choice, determinism, the receding window, bad input, and
//! LHVP against its baselines on both layouts.

use std::collections::BTreeSet;

use glam::{Mat3, Quat, Vec3};
use lhvp_kin::{JointVec, Robot};
use lhvp_plan::ig::{marginal_ig, marginal_ig_reference};
use lhvp_plan::{
    IgScratch, MeasuredState, Method, PlanError, Planner, PlannerParams, RayBundle, SceneCollider,
    SeenSet, ViewPlan,
};
use lhvp_world::{ExactScene, Pose2, Scene, VoxelGrid};
use rand::Rng;
use rand_chacha::ChaCha8Rng;
use rand_chacha::rand_core::SeedableRng;

struct World {
    robot: Robot,
    scene: Scene,
    grid: VoxelGrid,
    collider: SceneCollider,
    bundle: RayBundle,
    margin_m: f64,
}

fn world(name: &str) -> World {
    let robot = lhvp_io::load_robot(None).unwrap_or_else(|e| panic!("{e}"));
    let scene = lhvp_io::load_scene(name)
        .unwrap_or_else(|e| panic!("{e}"))
        .scene;
    let camera = robot
        .camera
        .downsampled(robot.ray_downsample)
        .unwrap_or_else(|e| panic!("{e}"));
    World {
        grid: VoxelGrid::from_scene(&scene),
        collider: SceneCollider::new(&scene),
        bundle: RayBundle::new(&camera),
        margin_m: robot.collision_margin_m,
        robot: robot.robot,
        scene,
    }
}

/// The planner's defaults with M candidates, drawn by the paper's
/// Cartesian sampler, scored by the view alone (the paper's gain) and
/// ties broken at random when nothing is new, no later poses weighed,
/// which these tests were written on (the filter counts and holds they
/// check are its); the joint sampler, the transit frames and the later
/// poses, the defaults, have tests of their own, and the golden hashes pin
/// them.
fn params(w: &World, m: usize) -> PlannerParams {
    PlannerParams {
        max_candidates: m,
        collision_margin_m: w.margin_m,
        sampler: lhvp_plan::Sampler::Cartesian,
        transit_frames: 0,
        seek_unseen: false,
        later_poses: 0,
        ig_weighting: lhvp_plan::IgWeighting::PerTarget,
        ..PlannerParams::default()
    }
}

fn planner(w: &World, p: PlannerParams) -> Planner<'_> {
    Planner::new(&w.robot, &w.grid, &w.collider, &w.bundle, p).unwrap_or_else(|e| panic!("{e}"))
}

fn ready(w: &World) -> JointVec {
    w.robot
        .pose("ready")
        .unwrap_or_else(|| panic!("no ready pose"))
}

fn plan(w: &World, p: PlannerParams, path: &str, method: Method) -> ViewPlan {
    let pl = planner(w, p);
    let poses = pl
        .poses(
            w.scene
                .path(path)
                .unwrap_or_else(|| panic!("no path {path}")),
        )
        .unwrap_or_else(|e| panic!("{e}"));
    pl.plan_path(
        method,
        &poses,
        &ready(w),
        pl.empty_seen(),
        &mut || false,
        &mut |_| {},
    )
    .unwrap_or_else(|e| panic!("{e}"))
}

fn path_poses(pl: &Planner<'_>, w: &World, path: &str) -> Vec<Pose2> {
    let path = w
        .scene
        .path(path)
        .unwrap_or_else(|| panic!("no path {path}"));
    pl.poses(path).unwrap_or_else(|e| panic!("{e}"))
}

fn patrol(pl: &Planner<'_>, w: &World, poses: &[Pose2], seen: SeenSet) -> ViewPlan {
    pl.plan_path(
        Method::Lhvp,
        poses,
        &ready(w),
        seen,
        &mut || false,
        &mut |_| {},
    )
    .unwrap_or_else(|e| panic!("{e}"))
}

fn look_at(eye: Vec3, target: Vec3) -> Quat {
    let z = (target - eye).normalize();
    let x = z.cross(Vec3::Z).normalize();
    Quat::from_mat3(&Mat3::from_cols(x, z.cross(x), z))
}

#[test]
fn ig_matches_the_reference_and_never_counts_a_voxel_twice() {
    let w = world("triangle");
    let mut scratch = IgScratch::new(&w.grid);
    let mut seen = SeenSet::new(w.grid.surface_count());
    let mut rng = ChaCha8Rng::seed_from_u64(3);
    let mut total = 0;
    let mut views = Vec::new();
    for _ in 0..40 {
        let eye = Vec3::new(
            rng.random_range(-4.0..4.0),
            rng.random_range(-4.0..4.0),
            rng.random_range(0.5..1.6),
        );
        let at = w.collider.target_centre(rng.random_range(0..6));
        views.push((eye, look_at(eye, at)));
    }
    views.push(views[0]);
    for (k, (eye, rot)) in views.iter().enumerate() {
        let fast = marginal_ig(&w.grid, &w.bundle, *eye, *rot, &seen, &mut scratch);
        let reference = checked_reference(&w, *eye, *rot, &seen);
        assert_eq!(fast as usize, reference.len(), "view {k}");
        let ids: BTreeSet<u32> = scratch.new_ids().iter().copied().collect();
        assert_eq!(
            ids.len(),
            scratch.new_ids().len(),
            "view {k} lists a voxel twice"
        );
        assert_eq!(ids, reference, "view {k}");
        for id in ids {
            assert!(seen.insert(id), "surface voxel {id} counted by two views");
        }
        total += fast as usize;
        if k == views.len() - 1 {
            assert_eq!(fast, 0, "a repeated view gains nothing");
        }
    }
    assert_eq!(seen.len(), total);
    assert!(total > 2000, "{total}");
    // Several cameras together (a move's frames): the union of what each
    // sees on its own, every voxel once.
    let half = SeenSet::new(w.grid.surface_count());
    for group in views.chunks(5) {
        let n = lhvp_plan::ig::marginal_ig_of_all(&w.grid, &w.bundle, group, &half, &mut scratch);
        let union: BTreeSet<u32> = group
            .iter()
            .flat_map(|(eye, rot)| checked_reference(&w, *eye, *rot, &half))
            .collect();
        let ids: BTreeSet<u32> = scratch.new_ids().iter().copied().collect();
        assert_eq!(ids.len(), scratch.new_ids().len(), "a voxel listed twice");
        assert_eq!(n as usize, union.len());
        assert_eq!(ids, union);
    }
}

/// The `k`-th of a run of random views, an eye and where it looks: every
/// third one from anywhere at a point near it (often inside a target's
/// box, or looking away from every target), the others at a target.
fn random_view(w: &World, rng: &mut ChaCha8Rng, k: usize) -> (Vec3, Vec3) {
    let eye = Vec3::new(
        rng.random_range(-5.0..5.0),
        rng.random_range(-5.0..5.0),
        rng.random_range(0.2..2.0),
    );
    let at = if k.is_multiple_of(3) {
        eye + Vec3::new(
            rng.random_range(-1.0..1.0),
            rng.random_range(-1.0..1.0),
            rng.random_range(-1.0..1.0),
        )
    } else {
        w.collider.target_centre(rng.random_range(0..6))
    };
    (eye, at)
}

/// The gain that casts only the rays that can meet unseen surface, each
/// only as far as it can, finds exactly the reference's voxels: random
/// views (some from inside the targets' boxes, some looking away), one
/// camera and several, as the seen-set grows; and it casts fewer rays. One
/// camera's score held to a floor is its score, or `None` below the floor
/// (with a pixel grid or without, under each weighting: by voxel, per
/// target, and discounted voxel by voxel as the later poses discount them,
/// from other weights or from the bound's own: only under the weights the
/// bound was updated with may the scan stop by the bound's sums).
#[test]
fn culled_ig_finds_exactly_the_references_voxels() {
    for layout in ["triangle", "linear"] {
        let w = world(layout);
        let weights = lhvp_plan::IgWeights::new(&w.grid, lhvp_plan::IgWeighting::Voxels);
        let per_target = lhvp_plan::IgWeights::new(&w.grid, lhvp_plan::IgWeighting::PerTarget);
        let mut rng = ChaCha8Rng::seed_from_u64(21);
        let counts: Vec<(u32, u32)> = (0..w.grid.surface_count() as u32)
            .map(|id| (id, rng.random_range(0..8)))
            .collect();
        let discounted = per_target.discounted(1024, 0.5, &counts);
        // Discounted from the weights the bound is updated with: the same
        // site's weights, shared, but other units.
        let scaled = weights.discounted(1024, 0.5, &counts[..counts.len() / 2]);
        // The same rays without their pixel grid: cast all, not culled.
        let no_pixels = lhvp_plan::RayBundle {
            pixels: None,
            ..w.bundle.clone()
        };
        let mut bound = lhvp_plan::IgBound::new(&w.grid, 1, 8);
        let mut scratch = IgScratch::new(&w.grid);
        let mut seen = SeenSet::new(w.grid.surface_count());
        bound.update(&seen, &weights);
        let (mut found, mut cast, mut all) = (0usize, 0usize, 0usize);
        let mut depths = Vec::new();
        for k in 0..300 {
            let (eye, at) = random_view(&w, &mut rng, k);
            let cams = [
                (eye, look_at(eye, at)),
                (eye + Vec3::Z * 0.3, look_at(eye, at)),
            ];
            let n = if k % 4 == 0 { 2 } else { 1 };
            let culled = lhvp_plan::ig::marginal_ig_of_all_culled(
                &w.grid,
                &w.bundle,
                &bound,
                &cams[..n],
                &seen,
                &mut scratch,
            );
            let ids: BTreeSet<u32> = scratch.new_ids().iter().copied().collect();
            assert_eq!(
                ids.len(),
                culled as usize,
                "{layout} view {k}: listed twice"
            );
            let reference: BTreeSet<u32> = cams[..n]
                .iter()
                .flat_map(|(e, r)| checked_reference(&w, *e, *r, &seen))
                .collect();
            assert_eq!(ids, reference, "{layout} view {k}");
            if n == 1 {
                // The score held to a floor: the score when it reaches the
                // floor, under either weighting, and `None` when not.
                for (wt, bundle) in [
                    (&weights, &w.bundle),
                    (&per_target, &w.bundle),
                    (&discounted, &w.bundle),
                    (&scaled, &w.bundle),
                    (&weights, &no_pixels),
                ] {
                    let score = wt.score(&reference.iter().copied().collect::<Vec<_>>());
                    for floor in [0, score / 2, score, score + 1, 2 * score + 7] {
                        let got = lhvp_plan::ig::marginal_score_culled(
                            &w.grid,
                            bundle,
                            &bound,
                            wt,
                            cams[0].0,
                            cams[0].1,
                            &seen,
                            floor,
                            &mut scratch,
                        );
                        let want = (score >= floor).then_some(score);
                        assert_eq!(got, want, "{layout} view {k}, floor {floor}");
                    }
                }
            }
            found += ids.len();
            for (e, r) in &cams[..n] {
                assert!(bound.ray_depths(&w.bundle, *e, *r, &mut depths));
                cast += depths
                    .iter()
                    .filter(|&&d| d >= w.bundle.depth_min_m)
                    .count();
                all += depths.len();
            }
            if k % 5 == 0 {
                for id in ids {
                    seen.insert(id);
                }
                bound.update(&seen, &weights);
            }
        }
        assert!(found > 2000, "{layout}: {found} voxels found");
        assert!(
            cast < all * 3 / 4,
            "{layout}: {cast} of {all} rays cast: the culling culls little"
        );
        eprintln!("{layout}: {cast} of {all} rays cast");
    }
}

/// The rows' bound of the scoring's early exit holds: over random views
/// (some from inside the targets' boxes, some looking away), as the
/// seen-set grows and under either weighting, what the rays of row `v`
/// and the rows after it see that is new weighs at most `rest[v]` (each
/// ray cast on its own, to the bundle's far depth); the rows' sums only
/// fall, to 0 past the last row; the rays' depths are those of
/// [`lhvp_plan::IgBound::ray_depths`]; and the bound is tighter than the
/// whole view's sum from the middle row on.
#[test]
fn what_the_rows_left_can_add_is_within_the_rows_bound() {
    for (layout, weighting) in [
        ("triangle", lhvp_plan::IgWeighting::Voxels),
        ("linear", lhvp_plan::IgWeighting::PerTarget),
    ] {
        let w = world(layout);
        let weights = lhvp_plan::IgWeights::new(&w.grid, weighting);
        let mut bound = lhvp_plan::IgBound::new(&w.grid, 1, 8);
        let mut seen = SeenSet::new(w.grid.surface_count());
        bound.update(&seen, &weights);
        let mut rng = ChaCha8Rng::seed_from_u64(33);
        let (mut rest, mut depth, mut plain) = (Vec::new(), Vec::new(), Vec::new());
        let (mut at_first, mut at_middle) = (0u128, 0u128);
        for k in 0..120 {
            let (eye, at) = random_view(&w, &mut rng, k);
            let rot = look_at(eye, at);
            assert!(bound.ray_depths_and_rest(&w.bundle, eye, rot, &mut depth, Some(&mut rest)));
            assert!(bound.ray_depths(&w.bundle, eye, rot, &mut plain));
            assert!(depth == plain, "{layout} view {k}: the rays' depths differ");
            let rows = rest.len() - 1;
            assert!(rows > 1, "{layout}: {rows} rows");
            let cols = w.bundle.dirs.len() / rows;
            assert_eq!(rows * cols, w.bundle.dirs.len());
            assert_eq!(rest[rows], 0, "{layout} view {k}: past the last row");
            assert!(
                rest.windows(2).all(|p| p[0] >= p[1]),
                "{layout} view {k}: the rows' sums rise: {rest:?}"
            );
            // From the last row up: the new voxels of the rows from `v` on.
            let mut new_ids = BTreeSet::new();
            for v in (0..rows).rev() {
                for d in &w.bundle.dirs[v * cols..(v + 1) * cols] {
                    let id = w
                        .grid
                        .cast(eye, rot * *d, w.bundle.depth_max_m)
                        .filter(|h| h.distance_m >= w.bundle.depth_min_m)
                        .and_then(|h| w.grid.surface_id_at(h.coords))
                        .filter(|&id| !seen.contains(id));
                    new_ids.extend(id);
                }
                let worth: u64 = new_ids.iter().map(|&id| weights.of(id)).sum();
                assert!(
                    worth <= rest[v],
                    "{layout} view {k}: rows {v}.. see {worth}, bound {}",
                    rest[v]
                );
            }
            at_first += u128::from(rest[0]);
            at_middle += u128::from(rest[rows / 2]);
            if k % 5 == 0 {
                for id in new_ids {
                    seen.insert(id);
                }
                bound.update(&seen, &weights);
            }
        }
        eprintln!("{layout}: the rows from the middle on bound {at_middle} of {at_first}");
        assert!(at_first > 0, "{layout}: nothing to see");
        assert!(
            at_middle * 10 < at_first * 9,
            "{layout}: from the middle row {at_middle} of {at_first}: the rows' bound gains nothing"
        );
    }
}

/// Asserts that two bounds give a camera the same bound and the same rays'
/// depths, then counts what it sees into `seen`; the bound.
fn same_bound_then_see(
    w: &World,
    weights: &lhvp_plan::IgWeights,
    bounds: [&lhvp_plan::IgBound; 2],
    (eye, rot): (Vec3, Quat),
    seen: &mut SeenSet,
) -> u64 {
    let b = bounds[0].bound(&w.bundle, weights, eye, rot);
    assert_eq!(b, bounds[1].bound(&w.bundle, weights, eye, rot), "at {eye}");
    let (mut da, mut db) = (Vec::new(), Vec::new());
    assert!(bounds[0].ray_depths(&w.bundle, eye, rot, &mut da));
    assert!(bounds[1].ray_depths(&w.bundle, eye, rot, &mut db));
    assert!(da == db, "at {eye}: the rays' depths differ");
    let mut scratch = IgScratch::new(&w.grid);
    marginal_ig(&w.grid, &w.bundle, eye, rot, seen, &mut scratch);
    for &id in scratch.new_ids() {
        seen.insert(id);
    }
    b
}

/// Grouping the bound's clusters only passes over, a group at a time,
/// clusters that no ray can reach: over random views, as the seen-set
/// grows, the bound and the rays' depths are those of the clusters alone
/// (each group one cluster), bit for bit; and the groups hold many
/// clusters each.
#[test]
fn grouping_the_clusters_changes_neither_the_bound_nor_the_cull() {
    let w = world("triangle");
    let weights = lhvp_plan::IgWeights::new(&w.grid, lhvp_plan::IgWeighting::PerTarget);
    let mut grouped = lhvp_plan::IgBound::new(&w.grid, 1, 8);
    let mut alone = lhvp_plan::IgBound::new(&w.grid, 1, 1);
    let (clusters, groups) = grouped.sizes();
    assert_eq!(alone.sizes(), (clusters, clusters));
    assert!(
        groups * 8 < clusters,
        "{clusters} clusters in {groups} groups"
    );
    let mut seen = SeenSet::new(w.grid.surface_count());
    let mut rng = ChaCha8Rng::seed_from_u64(34);
    let mut nonzero = 0;
    for k in 0..400 {
        if k % 40 == 0 {
            grouped.update(&seen, &weights);
            alone.update(&seen, &weights);
        }
        let eye = Vec3::new(
            rng.random_range(-5.0..5.0),
            rng.random_range(-5.0..5.0),
            rng.random_range(0.2..2.0),
        );
        let at = w.collider.target_centre(rng.random_range(0..6))
            + Vec3::new(
                rng.random_range(-1.0..1.0),
                rng.random_range(-1.0..1.0),
                rng.random_range(-0.5..0.5),
            );
        let rot = look_at(eye, at);
        let b = same_bound_then_see(&w, &weights, [&grouped, &alone], (eye, rot), &mut seen);
        nonzero += (b > 0) as usize;
    }
    assert!(nonzero > 200, "{nonzero} of 400 views with a bound");
}

/// A bound restricted to the clusters that cameras within a sphere can see
/// is the whole bound for every such camera, before any update (every
/// voxel unseen) and after: cameras anywhere in the sphere and on it,
/// looking anywhere, as the seen-set grows; and a camera far outside it
/// gets nothing from it that the whole bound gives.
#[test]
fn a_restricted_bound_is_the_whole_bound_for_cameras_in_its_sphere() {
    let w = world("triangle");
    let weights = lhvp_plan::IgWeights::new(&w.grid, lhvp_plan::IgWeighting::Voxels);
    let whole = lhvp_plan::IgBound::new(&w.grid, 1, 8);
    let mut seen = SeenSet::new(w.grid.surface_count());
    let mut rng = ChaCha8Rng::seed_from_u64(55);
    let unit = |rng: &mut ChaCha8Rng| {
        Vec3::new(
            rng.random_range(-1.0..1.0),
            rng.random_range(-1.0..1.0),
            rng.random_range(-1.0..1.0),
        )
        .normalize_or(Vec3::X)
    };
    let (mut counted, mut cut) = (0, 0);
    for round in 0..12 {
        let centre = Vec3::new(
            rng.random_range(-4.0..4.0),
            rng.random_range(-4.0..4.0),
            rng.random_range(0.3..1.8),
        );
        let radius = rng.random_range(0.1..2.0);
        let mut part = whole.restricted(centre, radius, w.bundle.depth_max_m);
        let mut full = whole.clone();
        if round > 0 {
            part.update(&seen, &weights);
            full.update(&seen, &weights);
        }
        for k in 0..60 {
            let r = if k % 2 == 0 {
                radius
            } else {
                rng.random_range(0.0..radius)
            };
            let eye = centre + unit(&mut rng) * r;
            let rot = look_at(eye, eye + unit(&mut rng));
            let b = same_bound_then_see(&w, &weights, [&part, &full], (eye, rot), &mut seen);
            counted += (b > 0) as usize;
        }
        // Far outside: beyond the depth range of every camera in it.
        let eye = centre + unit(&mut rng) * (radius + 2.0 * w.bundle.depth_max_m + 0.5);
        let to = w.collider.target_centre(round % 6);
        let rot = look_at(eye, to);
        if full.bound(&w.bundle, &weights, eye, rot) > 0 {
            assert_eq!(
                part.bound(&w.bundle, &weights, eye, rot),
                0,
                "round {round}"
            );
            cut += 1;
        }
    }
    assert!(counted > 200, "{counted} views with a bound");
    assert!(cut > 0, "no far view to show the restriction");
}

/// The information gain of a view from first principles: each ray walked
/// voxel by voxel in f64 by the test's own traversal (the next voxel is the
/// one whose boundary the ray crosses first), sees the first voxel that is
/// not free; it counts when that voxel lies at or beyond the near depth,
/// before the far depth, and is target surface not seen yet. It shares no
/// code with the planner's cast; only the labels and the surface ids are
/// the grid's.
fn ig_first_principles(
    grid: &VoxelGrid,
    bundle: &RayBundle,
    eye: Vec3,
    rot: Quat,
    seen: &SeenSet,
) -> BTreeSet<u32> {
    let spec = grid.spec();
    let s = spec.voxel_size_m as f64;
    let lo = [spec.min.x as f64, spec.min.y as f64, spec.min.z as f64];
    let dims = spec.dims;
    let o = [eye.x as f64, eye.y as f64, eye.z as f64];
    let mut out = BTreeSet::new();
    for d in &bundle.dirs {
        let w = rot * *d;
        let w = [w.x as f64, w.y as f64, w.z as f64];
        // Enter the grid box.
        let (mut t0, mut t1) = (0.0f64, bundle.depth_max_m as f64);
        for k in 0..3 {
            let hi = lo[k] + dims[k] as f64 * s;
            if w[k] == 0.0 {
                if o[k] < lo[k] || o[k] >= hi {
                    t1 = -1.0;
                }
                continue;
            }
            let (a, b) = ((lo[k] - o[k]) / w[k], (hi - o[k]) / w[k]);
            t0 = t0.max(a.min(b));
            t1 = t1.min(a.max(b));
        }
        if t0 > t1 {
            continue;
        }
        let mut c = [0i64; 3];
        for k in 0..3 {
            let x = (o[k] + w[k] * t0 - lo[k]) / s;
            c[k] = (x.floor() as i64).clamp(0, dims[k] as i64 - 1);
        }
        let mut t = t0;
        loop {
            let idx = spec.index([c[0] as u32, c[1] as u32, c[2] as u32]);
            if !grid.label(idx).is_free() {
                if t >= bundle.depth_min_m as f64
                    && let Some(id) = grid.surface_id(idx)
                    && !seen.contains(id)
                {
                    out.insert(id);
                }
                break;
            }
            // The boundary crossed first.
            let (mut best, mut axis) = (f64::INFINITY, 0);
            for k in 0..3 {
                if w[k] == 0.0 {
                    continue;
                }
                let face = lo[k] + (c[k] + (w[k] > 0.0) as i64) as f64 * s;
                let tk = (face - o[k]) / w[k];
                if tk < best {
                    (best, axis) = (tk, k);
                }
            }
            t = best;
            c[axis] += if w[axis] > 0.0 { 1 } else { -1 };
            if t > t1 || c[axis] < 0 || c[axis] >= dims[axis] as i64 {
                break;
            }
        }
    }
    out
}

/// The planner's naive reference IG (`marginal_ig_reference`, which casts
/// with the grid's own traversal), checked against the test's
/// first-principles walk before it is used to judge anything: the two may
/// differ only where an f32 ray grazes a voxel corner.
fn checked_reference(w: &World, eye: Vec3, rot: Quat, seen: &SeenSet) -> BTreeSet<u32> {
    let reference = marginal_ig_reference(&w.grid, &w.bundle, eye, rot, seen);
    let mine = ig_first_principles(&w.grid, &w.bundle, eye, rot, seen);
    let d = reference.symmetric_difference(&mine).count();
    assert!(
        d <= 2 + mine.len() / 100,
        "the reference IG and the first-principles walk differ in {d} of {} voxels",
        mine.len()
    );
    reference
}

#[test]
fn ig_agrees_with_a_first_principles_ray_walk() {
    let w = world("triangle");
    let mut scratch = IgScratch::new(&w.grid);
    let mut seen = SeenSet::new(w.grid.surface_count());
    let mut rng = ChaCha8Rng::seed_from_u64(5);
    let (mut same, mut differ, mut total) = (0usize, 0usize, 0usize);
    let spec = *w.grid.spec();
    let (mut close, mut near_cut) = (0, 0);
    for k in 0..120 {
        // Half the views from afar at a target's centre; half close up at
        // one of its surface voxels, some nearer than the near depth.
        let (eye, at) = if k % 2 == 0 {
            let eye = Vec3::new(
                rng.random_range(-4.0..4.0),
                rng.random_range(-4.0..4.0),
                rng.random_range(0.5..1.6),
            );
            (eye, w.collider.target_centre(rng.random_range(0..6)))
        } else {
            let t = rng.random_range(0..6u16);
            let r = w.grid.target_surface(t);
            let id = rng.random_range(r.start..r.end);
            let at = spec.center(w.grid.surface_voxels()[id as usize] as usize);
            let out = (at - w.collider.target_centre(t as usize)) * Vec3::new(1.0, 1.0, 0.0);
            let d = rng.random_range(0.04..0.4f32);
            near_cut += (d < w.bundle.depth_min_m) as u32;
            (at + out.normalize_or_zero() * d, at)
        };
        if spec
            .voxel_of(eye)
            .is_none_or(|c| !w.grid.label(spec.index(c)).is_free())
        {
            continue;
        }
        close += (k % 2) as u32;
        let rot = look_at(eye, at);
        let fast = marginal_ig(&w.grid, &w.bundle, eye, rot, &seen, &mut scratch);
        let ids: BTreeSet<u32> = scratch.new_ids().iter().copied().collect();
        assert_eq!(fast as usize, ids.len(), "view {k}");
        let mine = ig_first_principles(&w.grid, &w.bundle, eye, rot, &seen);
        same += ids.intersection(&mine).count();
        let d = ids.symmetric_difference(&mine).count();
        differ += d;
        total += mine.len();
        // f32 against f64 at voxel corners: a ray may graze one voxel or
        // its neighbour; never more than a few per view.
        assert!(
            d <= 2 + mine.len() / 100,
            "view {k}: {d} of {} differ",
            mine.len()
        );
        // Half the views mark what they saw, so later ones count marginal gain.
        if k % 2 == 0 {
            for id in ids {
                seen.insert(id);
            }
        }
    }
    eprintln!(
        "first-principles IG: {same} agree, {differ} differ, of {total}; {close} close views, {near_cut} planned nearer than the near depth"
    );
    assert!(
        close >= 20 && near_cut >= 5,
        "{close} close, {near_cut} near"
    );
    assert!(total > 3000, "{total}");
    assert!(differ * 200 <= total, "{differ} of {total} differ");
}

#[test]
fn the_ig_bound_is_never_below_the_gain() {
    let w = world("triangle");
    for weighting in lhvp_plan::IgWeighting::ALL {
        the_ig_bound_is_never_below_the_score(&w, weighting);
    }
}

fn the_ig_bound_is_never_below_the_score(w: &World, weighting: lhvp_plan::IgWeighting) {
    let weights = lhvp_plan::IgWeights::new(&w.grid, weighting);
    let mut bound = lhvp_plan::IgBound::new(&w.grid, 1, 8);
    let mut scratch = IgScratch::new(&w.grid);
    let mut seen = SeenSet::new(w.grid.surface_count());
    bound.update(&seen, &weights);
    let mut rng = ChaCha8Rng::seed_from_u64(8);
    let mut pruned = 0;
    for k in 0..600 {
        let eye = Vec3::new(
            rng.random_range(-4.5..4.5),
            rng.random_range(-4.5..4.5),
            rng.random_range(0.3..1.8),
        );
        if w.grid
            .spec()
            .voxel_of(eye)
            .is_none_or(|c| !w.grid.label(w.grid.spec().index(c)).is_free())
        {
            continue;
        }
        let dir = Vec3::new(
            rng.random_range(-1.0..1.0),
            rng.random_range(-1.0..1.0),
            rng.random_range(-0.8..0.5),
        );
        let rot = look_at(eye, eye + dir);
        marginal_ig(&w.grid, &w.bundle, eye, rot, &seen, &mut scratch);
        let score = weights.score(scratch.new_ids());
        let ub = bound.bound(&w.bundle, &weights, eye, rot);
        assert!(
            ub >= score,
            "{weighting:?} view {k}: bound {ub} < score {score}"
        );
        // Useful: far below the trivial bound (50 of the best voxels).
        pruned += (ub < 50 * weights.max()) as usize;
        if k % 10 == 0 {
            for &id in scratch.new_ids() {
                seen.insert(id);
            }
            bound.update(&seen, &weights);
        }
    }
    assert!(
        pruned > 50,
        "the bound should be tight enough to prune: {pruned}"
    );
}

#[test]
fn ig_counts_only_first_hits_within_the_depth_range() {
    // A wide target wall, a small target hidden right behind it, and a third
    // target 4 m away, beyond the 3 m depth range.
    let text = r#"
name = "occlusion"
[grid]
voxel_size_m = 0.05
min_m = [-3.0, -5.0]
max_m = [3.0, 6.0]
height_m = 2.5
[[asset]]
name = "wall"
kind = "box"
role = "target"
position_m = [0.0, 1.5]
scale = [3.0, 0.2, 2.2]
[[asset]]
name = "hidden"
kind = "box"
role = "target"
position_m = [0.0, 2.0]
scale = [0.6, 0.3, 0.8]
[[asset]]
name = "far"
kind = "cylinder"
role = "target"
position_m = [2.5, -4.0]
scale = [0.8, 0.8, 1.5]
"#;
    let w = world("triangle");
    let spec = lhvp_world::SceneSpec::from_toml_str(text).unwrap_or_else(|e| panic!("{e}"));
    let scene = Scene::build(&spec, &[]).unwrap_or_else(|e| panic!("{e}"));
    let grid = VoxelGrid::from_scene(&scene);
    let mut scratch = IgScratch::new(&grid);
    let seen = SeenSet::new(grid.surface_count());
    let eye = Vec3::new(0.0, 0.0, 1.0);
    // Looking at the wall: it is seen, the box behind it is not.
    let n = marginal_ig(
        &grid,
        &w.bundle,
        eye,
        look_at(eye, Vec3::new(0.0, 1.5, 0.6)),
        &seen,
        &mut scratch,
    );
    let in_target = |s: &IgScratch, t: u16| {
        s.new_ids()
            .iter()
            .filter(|id| grid.target_surface(t).contains(id))
            .count()
    };
    assert!(
        n > 500 && in_target(&scratch, 0) as u32 == n,
        "{n} {}",
        in_target(&scratch, 0)
    );
    assert_eq!(in_target(&scratch, 1), 0, "saw through the wall");
    // Looking at the far cylinder (4.7 m): beyond the depth range.
    let n = marginal_ig(
        &grid,
        &w.bundle,
        eye,
        look_at(eye, Vec3::new(2.5, -4.0, 0.75)),
        &seen,
        &mut scratch,
    );
    assert_eq!(n, 0);
    // From 1.5 m it is seen.
    let near = Vec3::new(2.5, -2.5, 1.0);
    let n = marginal_ig(
        &grid,
        &w.bundle,
        near,
        look_at(near, Vec3::new(2.5, -4.0, 0.75)),
        &seen,
        &mut scratch,
    );
    assert!(n > 100 && in_target(&scratch, 2) as u32 == n, "{n}");
}

#[test]
fn the_reach_filter_removes_every_candidate_beyond_the_tvp_bound() {
    let w = world("triangle");
    let base = Pose2 {
        x_m: -1.65,
        y_m: -1.5,
        yaw_rad: std::f64::consts::FRAC_PI_2,
    };
    let q0 = ready(&w);
    // A slow arm: TVP reach of 0.3 rad per step.
    let slow = PlannerParams {
        omega_max_rps: Some(0.2),
        alpha_max_rps2: Some(0.4),
        ..params(&w, 600)
    };
    for (reach_filter, expect_violations) in [(true, false), (false, true)] {
        let pl = planner(
            &w,
            PlannerParams {
                reach_filter,
                ..slow
            },
        );
        let bound = pl.tvp_bound().to_vec();
        assert!((bound[0] - lhvp_kin::tvp_reach_rad(0.2, 0.4, 2.0)).abs() < 1e-12);
        let mut rng = ChaCha8Rng::seed_from_u64(1);
        let mut out = Vec::new();
        let (counts, stopped) = pl.candidates(&base, &q0, 600, &mut rng, &mut || false, &mut out);
        assert!(!stopped);
        assert_eq!(counts.sampled, 600);
        assert_eq!(
            counts.occupied
                + counts.elevation
                + counts.ik_failed
                + counts.reach
                + counts.limits
                + counts.collision
                + counts.kept,
            counts.sampled
        );
        assert_eq!(counts.kept as usize, out.len());
        let violating = out
            .iter()
            .filter(|c| (0..6).any(|i| (c.q[i] - q0[i]).abs() > bound[i]))
            .count();
        if expect_violations {
            assert_eq!(counts.reach, 0);
            assert!(
                violating > 0,
                "without the filter some candidates should need more than the TVP reach"
            );
        } else {
            assert!(counts.reach > 0, "{counts:?}");
            assert_eq!(
                violating, 0,
                "a candidate beyond the TVP bound was returned"
            );
        }
        for c in &out {
            assert!(w.robot.within_limits(&c.q));
        }
    }
}

#[test]
fn colliding_candidates_are_never_returned() {
    let w = world("triangle");
    let exact = ExactScene::new(&w.scene);
    // Right in front of the tank's manway, facing it.
    let base = Pose2 {
        x_m: 0.0,
        y_m: 1.55,
        yaw_rad: std::f64::consts::FRAC_PI_2,
    };
    let pl = planner(&w, params(&w, 980));
    let mut rng = ChaCha8Rng::seed_from_u64(2);
    let mut out = Vec::new();
    let (counts, _) = pl.candidates(&base, &ready(&w), 980, &mut rng, &mut || false, &mut out);
    assert!(
        counts.collision + counts.occupied > 50,
        "the tank should be in the way: {counts:?}"
    );
    assert!(!out.is_empty(), "{counts:?}");
    for c in &out {
        // The camera (inside the tool capsule of radius 0.04 m) keeps the margin.
        let p = c.position();
        let d = (0..w.scene.assets.len())
            .map(|a| exact.distance_to_asset(a, p))
            .fold(f32::INFINITY, f32::min);
        assert!(
            d as f64 >= 0.04 + w.margin_m - 1e-3,
            "camera {d} m from the scene"
        );
        assert!(p.z as f64 >= 0.04 + w.margin_m - 1e-3);
    }
}

#[test]
fn greedy_takes_the_largest_gain_at_every_step() {
    let w = world("linear");
    for weighting in lhvp_plan::IgWeighting::ALL {
        greedy_takes_the_largest_score_at_every_step(&w, weighting);
    }
}

/// Replays a greedy patrol with the reference IG: every view has the
/// largest score under `weighting` among its step's candidates.
fn greedy_takes_the_largest_score_at_every_step(w: &World, weighting: lhvp_plan::IgWeighting) {
    let p = PlannerParams {
        ig_weighting: weighting,
        ..params(w, 150)
    };
    let weights = lhvp_plan::IgWeights::new(&w.grid, weighting);
    let pl = planner(w, p);
    let poses = path_poses(&pl, w, "straight");
    let result = patrol(&pl, w, &poses, pl.empty_seen());
    // Replay with the reference IG and the same RNG stream.
    let mut rng = ChaCha8Rng::seed_from_u64(p.seed);
    let mut seen = SeenSet::new(w.grid.surface_count());
    let first = &result.views[0];
    let pos = |v: &lhvp_plan::PlannedView| lhvp_kin::math::to_parry_pose(&v.camera);
    for id in checked_reference(w, pos(first).translation, pos(first).rotation, &seen) {
        seen.insert(id);
    }
    for (i, v) in result.views.iter().enumerate().skip(1) {
        let mut cands = Vec::new();
        pl.candidates(
            &poses[i],
            &result.views[i - 1].q,
            p.max_candidates,
            &mut rng,
            &mut || false,
            &mut cands,
        );
        // Every 10th candidate's reference gain is checked against the
        // first-principles walk (all of them would only cost time), and so
        // are the best one's and the one taken.
        let new = |k: usize, c: &lhvp_plan::Candidate| -> Vec<u32> {
            if k.is_multiple_of(10) {
                checked_reference(w, c.position(), c.rotation(), &seen)
            } else {
                marginal_ig_reference(&w.grid, &w.bundle, c.position(), c.rotation(), &seen)
            }
            .into_iter()
            .collect()
        };
        let igs: Vec<u64> = cands
            .iter()
            .enumerate()
            .map(|(k, c)| weights.score(&new(k, c)))
            .collect();
        let max = igs.iter().copied().max().unwrap_or(0);
        if let Some(best) = (0..igs.len()).find(|&k| igs[k] == max) {
            let c = &cands[best];
            checked_reference(w, c.position(), c.rotation(), &seen);
        }
        let took = weights.score(
            &checked_reference(w, pos(v).translation, pos(v).rotation, &seen)
                .into_iter()
                .collect::<Vec<_>>(),
        );
        assert_eq!(
            took, max,
            "{weighting:?} step {i}: greedy took {took} of a possible {max}"
        );
        let ties: Vec<usize> = (0..igs.len()).filter(|&k| igs[k] == max).collect();
        if ties.len() > 1 {
            let pick = ties[rng.random_range(0..ties.len())];
            assert_eq!(v.q, cands[pick].q);
        }
        for id in marginal_ig_reference(
            &w.grid,
            &w.bundle,
            pos(v).translation,
            pos(v).rotation,
            &seen,
        ) {
            seen.insert(id);
        }
        assert_eq!(seen.len() as u32, v.seen_total);
    }
}

/// Per target: its surface voxels in `seen`, and its surface voxels.
fn target_counts(w: &World, seen: &SeenSet) -> Vec<(u64, u64)> {
    (0..w.grid.target_count())
        .map(|t| {
            let r = w.grid.target_surface(t as u16);
            let n = u64::from(r.end - r.start);
            (r.filter(|&id| seen.contains(id)).count() as u64, n)
        })
        .collect()
}

/// The mean over targets of the fraction of each target's surface voxels
/// in `seen`.
fn mean_target_fraction(w: &World, seen: &SeenSet) -> f64 {
    let counts = target_counts(w, seen);
    let sum: f64 = counts
        .iter()
        .map(|&(got, n)| got as f64 / n.max(1) as f64)
        .sum();
    sum / counts.len() as f64
}

/// What the planner maximises, recomputed here from the seen set: the
/// number of target surface voxels (`voxels`), or each target's count
/// weighted ⌊2³²/n⌋ for its n surface voxels (`per-target`).
fn planner_objective(w: &World, weighting: lhvp_plan::IgWeighting, seen: &SeenSet) -> u64 {
    target_counts(w, seen)
        .into_iter()
        .map(|(got, n)| match weighting {
            lhvp_plan::IgWeighting::Voxels => got,
            lhvp_plan::IgWeighting::PerTarget => got * ((1u64 << 32) / n.max(1)),
        })
        .sum()
}

#[test]
fn each_ig_weighting_plans_for_what_it_counts() {
    // Per-target weighting is greedy on the mean over targets, voxels on
    // the voxel count. Greedy is not optimal, so neither wins its own
    // measure on every path; but per-target must win the mean over targets
    // summed over both layouts' paths, voxels the voxel count on at least
    // half of them, and the two must always plan differently.
    use lhvp_plan::IgWeighting::{PerTarget, Voxels};
    let (mut mean_gain, mut voxels_won) = (0.0, 0);
    for layout in ["triangle", "linear"] {
        let w = world(layout);
        for path in ["straight", "zigzag", "loop"] {
            let go = |ig_weighting| {
                let p = PlannerParams {
                    ig_weighting,
                    ..params(&w, 200)
                };
                plan(&w, p, path, Method::Lhvp)
            };
            let (pt, vx) = (go(PerTarget), go(Voxels));
            let (mpt, mvx) = (
                mean_target_fraction(&w, &pt.seen),
                mean_target_fraction(&w, &vx.seen),
            );
            eprintln!(
                "{layout}/{path}: mean over targets {mpt:.3} (per-target) vs {mvx:.3} (voxels); voxels {} vs {}",
                pt.seen.len(),
                vx.seen.len()
            );
            assert_ne!(pt.views, vx.views, "{layout}/{path}: the same plan");
            mean_gain += mpt - mvx;
            voxels_won += (vx.seen.len() > pt.seen.len()) as usize;
        }
    }
    assert!(
        mean_gain > 0.0,
        "per-target lost on the mean over targets: {mean_gain}"
    );
    assert!(
        voxels_won >= 3,
        "voxels saw more voxels on only {voxels_won} of 6 paths"
    );
}

#[test]
fn plans_are_bit_identical_for_the_same_seed() {
    let w = world("triangle");
    let a = plan(&w, params(&w, 120), "zigzag", Method::Lhvp);
    let b = plan(&w, params(&w, 120), "zigzag", Method::Lhvp);
    assert_eq!(a, b);
    assert_eq!(a.golden_hash(), b.golden_hash());
    let c = plan(
        &w,
        PlannerParams {
            seed: 1,
            ..params(&w, 120)
        },
        "zigzag",
        Method::Lhvp,
    );
    assert_ne!(a.golden_hash(), c.golden_hash(), "the seed must matter");
    // The golden hash of this scenario under each weighting, the default
    // first: a change here means plans changed.
    use lhvp_plan::IgWeighting::{PerTarget, Voxels};
    assert_eq!(PlannerParams::default().ig_weighting, Voxels);
    for (weighting, golden) in [
        (Voxels, GOLDEN_TRIANGLE_ZIGZAG_M120_VOXELS),
        (PerTarget, GOLDEN_TRIANGLE_ZIGZAG_M120_PER_TARGET),
    ] {
        let p = PlannerParams {
            ig_weighting: weighting,
            ..params(&w, 120)
        };
        let h = plan(&w, p, "zigzag", Method::Lhvp).golden_hash();
        assert_eq!(h, golden, "{}: golden hash {h:016x}", weighting.name());
    }
    // And under the default sampler.
    assert_eq!(PlannerParams::default().sampler, lhvp_plan::Sampler::Joint);
    let p = PlannerParams {
        sampler: lhvp_plan::Sampler::Joint,
        ..params(&w, 120)
    };
    let h = plan(&w, p, "zigzag", Method::Lhvp).golden_hash();
    assert_eq!(
        h, GOLDEN_TRIANGLE_ZIGZAG_M120_JOINT,
        "joint: golden hash {h:016x}"
    );
    // And under every default (the joint sampler, the transit frames, the
    // later poses).
    let p = PlannerParams {
        max_candidates: 120,
        collision_margin_m: w.margin_m,
        ..PlannerParams::default()
    };
    assert!(p.transit_frames > 0 && p.later_poses > 0);
    let h = plan(&w, p, "zigzag", Method::Lhvp).golden_hash();
    assert_eq!(
        h, GOLDEN_TRIANGLE_ZIGZAG_M120_DEFAULTS,
        "defaults: golden hash {h:016x}"
    );
}

// Set when the triangle layout was revised (every target in range of every
// path); the per-target one when that weighting became the default; both
// when a base pose's position came to be found in one walk along the path
// (the arc length into its segment as `s - s0`, not by subtracting each
// segment's length in turn: the same poses to within a few ulps).
const GOLDEN_TRIANGLE_ZIGZAG_M120_VOXELS: u64 = 0x2f45_9de9_6e83_3613;
const GOLDEN_TRIANGLE_ZIGZAG_M120_PER_TARGET: u64 = 0xd7c6_dedf_1b2d_3b97;
// Per-target, joint sampler: set when it became the default, and again
// when v_eef came to bound its camera travel.
const GOLDEN_TRIANGLE_ZIGZAG_M120_JOINT: u64 = 0x6426_258e_b8d0_d9df;
// Every default, the transit frames among them: set when they became it,
// again when v_eef came to bound the joint sampler's camera travel, and
// when the paper's gain (`voxels`) became the default weighting, and
// when later poses came to be weighed.
const GOLDEN_TRIANGLE_ZIGZAG_M120_DEFAULTS: u64 = 0x0e5d_d1c4_5151_50df;

#[test]
fn the_window_recovers_from_a_perturbed_state() {
    let w = world("triangle");
    let p = params(&w, 300);
    let pl = planner(&w, p);
    let path = w.scene.path("zigzag").unwrap_or_else(|| panic!());
    let poses = pl.poses(path).unwrap_or_else(|e| panic!("{e}"));
    let seen = pl.empty_seen();
    // Nominal: at pose 3 with the arm at ready.
    let nominal = MeasuredState {
        base: poses[3],
        q: ready(&w),
        progress_m: None,
        next_step: None,
        reach_time_s: None,
    };
    // Perturbed: 0.3 m off the path, 0.4 m late, and the arm 0.25 rad off.
    let mut q = ready(&w);
    q[0] += 0.25;
    q[4] -= 0.25;
    let late = path.pose_at(3.0 * p.spacing_m() - 0.4);
    let off = Pose2 {
        x_m: late.x_m - 0.3 * late.yaw_rad.sin(),
        y_m: late.y_m + 0.3 * late.yaw_rad.cos(),
        yaw_rad: late.yaw_rad + 0.2,
    };
    let perturbed = MeasuredState {
        base: off,
        q,
        progress_m: None,
        next_step: None,
        reach_time_s: None,
    };
    // Greedy plans the one view it commits; the beam search the window.
    for (state, first, method, len) in [
        (nominal, 4, Method::Lhvp, 1),
        (perturbed, 3, Method::Lhvp, 1),
        (nominal, 4, Method::LhvpLookahead, p.window),
        (perturbed, 3, Method::LhvpLookahead, p.window),
    ] {
        let win = pl.plan_window(method, path, &poses, &state, &seen, &mut || false);
        assert_eq!(win.views.len(), len, "{method:?}");
        assert_eq!(win.views[0].step, first, "progress {} m", win.progress_m);
        let mut q_prev = state.q;
        for v in &win.views {
            assert!(!v.held, "step {}", v.step);
            for (i, b) in pl.tvp_bound().iter().enumerate() {
                assert!(
                    (v.q[i] - q_prev[i]).abs() <= *b + 1e-9,
                    "step {} joint {i}",
                    v.step
                );
            }
            assert!(v.ig > 0);
            q_prev = v.q;
        }
        let again = pl.plan_window(method, path, &poses, &state, &seen, &mut || false);
        assert_eq!(
            win, again,
            "replanning from the same state gives the same views"
        );
    }
    // An early base: past pose 3 by 0.3 m still commits pose 4 next.
    let early = MeasuredState {
        base: path.pose_at(3.0 * p.spacing_m() + 0.3),
        q: ready(&w),
        progress_m: None,
        next_step: None,
        reach_time_s: None,
    };
    let win = pl.plan_window(Method::Lhvp, path, &poses, &early, &seen, &mut || false);
    assert_eq!(win.views[0].step, 4);
}

/// The window's beam search: its W views are worth at least greedy's
/// (a beam of one is greedy, with the same draws), more somewhere along the
/// patrol; `lhvp-nofilter`'s window filters nothing for reach.
#[test]
fn the_window_methods_plan_as_their_names_say() {
    let w = world("triangle");
    let path = w.scene.path("zigzag").unwrap_or_else(|| panic!());
    // Counting voxels, the gain summed below is the objective both plan
    // for (under per-target weights it is not).
    let base = PlannerParams {
        ig_weighting: lhvp_plan::IgWeighting::Voxels,
        ..params(&w, 150)
    };
    let gain = |win: &lhvp_plan::WindowPlan| -> u32 { win.views.iter().map(|v| v.ig).sum() };
    let (mut better, mut states) = (0, 0);
    let mut removed = 0;
    let one = planner(
        &w,
        PlannerParams {
            beam_width: 1,
            ..base
        },
    );
    let four = planner(
        &w,
        PlannerParams {
            beam_width: 4,
            ..base
        },
    );
    let poses = one.poses(path).unwrap_or_else(|e| panic!("{e}"));
    let seen = one.empty_seen();
    for k in (0..poses.len() - 3).step_by(2) {
        let state = MeasuredState {
            base: poses[k],
            q: ready(&w),
            progress_m: None,
            next_step: None,
            reach_time_s: None,
        };
        let g = one.plan_window(
            Method::LhvpLookahead,
            path,
            &poses,
            &state,
            &seen,
            &mut || false,
        );
        let b = four.plan_window(
            Method::LhvpLookahead,
            path,
            &poses,
            &state,
            &seen,
            &mut || false,
        );
        assert!(
            gain(&b) >= gain(&g),
            "from pose {k}: beam {} < greedy {}",
            gain(&b),
            gain(&g)
        );
        better += (gain(&b) > gain(&g)) as u32;
        states += 1;
        // A beam of one commits greedy's view.
        let greedy = one.plan_window(Method::Lhvp, path, &poses, &state, &seen, &mut || false);
        assert_eq!(greedy.views[0].step, g.views[0].step);
        let nf = one.plan_window(
            Method::LhvpNoFilter,
            path,
            &poses,
            &state,
            &seen,
            &mut || false,
        );
        // Without the reach filter nothing is removed for reach; with it,
        // something is.
        assert_eq!(nf.views[0].counts.reach, 0, "nofilter filtered for reach");
        removed += greedy.views[0].counts.reach;
    }
    assert!(
        better >= 1,
        "the beam never beat greedy in {states} windows"
    );
    assert!(
        removed > 0,
        "the reach filter removed nothing in {states} windows"
    );
}

#[test]
fn the_budget_stops_planning_and_says_so() {
    let w = world("triangle");
    let pl = planner(&w, params(&w, 500));
    let path = w.scene.path("zigzag").unwrap_or_else(|| panic!());
    let poses = pl.poses(path).unwrap_or_else(|e| panic!("{e}"));
    let mut calls = 0;
    let mut out_of_time = || {
        calls += 1;
        calls > 100
    };
    let state = MeasuredState {
        base: poses[0],
        q: ready(&w),
        progress_m: None,
        next_step: None,
        reach_time_s: None,
    };
    let win = pl.plan_window(
        Method::Lhvp,
        path,
        &poses,
        &state,
        &pl.empty_seen(),
        &mut out_of_time,
    );
    assert!(win.out_of_time);
    assert_eq!(win.views.len(), 1, "stops after the step that ran out");
    assert_eq!(win.views[0].counts.sampled, 100);
}

/// A budget that runs out while the candidates are scored stops the scan
/// there, with the best scored so far: all M sampled, fewer scored, the
/// view no better than the full scan's, and the window says it ran out.
#[test]
fn the_budget_stops_the_scoring_too_with_the_best_so_far() {
    let w = world("triangle");
    // Counting voxels, so that a view's `ig` is what the scan maximises.
    let p = PlannerParams {
        sampler: lhvp_plan::Sampler::Joint,
        ig_weighting: lhvp_plan::IgWeighting::Voxels,
        ..params(&w, 300)
    };
    let pl = planner(&w, p);
    let path = w.scene.path("zigzag").unwrap_or_else(|| panic!());
    let poses = pl.poses(path).unwrap_or_else(|e| panic!("{e}"));
    let state = MeasuredState {
        base: poses[0],
        q: ready(&w),
        progress_m: None,
        next_step: None,
        reach_time_s: None,
    };
    let window = |limit: usize| {
        let mut calls = 0;
        let mut out_of_time = || {
            calls += 1;
            calls > limit
        };
        pl.plan_window(
            Method::Lhvp,
            path,
            &poses,
            &state,
            &pl.empty_seen(),
            &mut out_of_time,
        )
    };
    let full = window(usize::MAX);
    assert!(!full.out_of_time);
    // Every sample drawn (one call each), then the first check of the scan.
    let cut = window(300);
    assert!(cut.out_of_time);
    assert_eq!(cut.views[0].counts.sampled, 300);
    assert!(cut.views[0].counts.kept > 100);
    assert!(cut.views[0].ig <= full.views[0].ig);
    assert!(!cut.views[0].held, "the best scored so far is taken");
}

#[test]
fn no_feasible_view_holds_the_previous_configuration() {
    let w = world("triangle");
    // A TVP reach of nearly zero: nothing but the current pose is reachable.
    let p = PlannerParams {
        omega_max_rps: Some(1e-6),
        alpha_max_rps2: Some(1e-6),
        ..params(&w, 50)
    };
    let result = plan(&w, p, "straight", Method::Lhvp);
    for v in &result.views[1..] {
        assert!(v.held, "step {}", v.step);
        assert_eq!(v.q, result.views[0].q);
        assert!(v.counts.reach > 0);
    }
}

#[test]
fn bad_planner_input_is_an_error() {
    let w = world("triangle");
    for bad in [
        PlannerParams {
            t_step_s: 0.0,
            ..PlannerParams::default()
        },
        PlannerParams {
            v_eef_mps: -0.4,
            ..PlannerParams::default()
        },
        PlannerParams {
            max_candidates: 0,
            ..PlannerParams::default()
        },
        PlannerParams {
            v_base_mps: f64::NAN,
            ..PlannerParams::default()
        },
        PlannerParams {
            omega_max_rps: Some(0.0),
            ..PlannerParams::default()
        },
        PlannerParams {
            min_elevation_deg: 50.0,
            max_elevation_deg: 10.0,
            ..PlannerParams::default()
        },
    ] {
        assert!(
            matches!(
                Planner::new(&w.robot, &w.grid, &w.collider, &w.bundle, bad),
                Err(PlanError::InvalidParam { .. })
            ),
            "{bad:?}"
        );
    }
    // The later poses: a count up to 100, a discount in [0, 1).
    for (bad, name) in [
        (
            PlannerParams {
                later_poses: 101,
                ..PlannerParams::default()
            },
            "later_poses",
        ),
        (
            PlannerParams {
                later_discount: 1.0,
                ..PlannerParams::default()
            },
            "later_discount",
        ),
        (
            PlannerParams {
                later_discount: -0.1,
                ..PlannerParams::default()
            },
            "later_discount",
        ),
        (
            PlannerParams {
                later_discount: f64::NAN,
                ..PlannerParams::default()
            },
            "later_discount",
        ),
    ] {
        match Planner::new(&w.robot, &w.grid, &w.collider, &w.bundle, bad) {
            Err(PlanError::InvalidParam { name: n, .. }) => assert_eq!(n, name),
            other => panic!("{bad:?}: {:?}", other.err()),
        }
    }
    for ok in [
        PlannerParams {
            later_poses: 100,
            later_discount: 0.0,
            ..PlannerParams::default()
        },
        PlannerParams {
            later_poses: 0,
            later_discount: 0.99,
            ..PlannerParams::default()
        },
    ] {
        assert!(Planner::new(&w.robot, &w.grid, &w.collider, &w.bundle, ok).is_ok());
    }
    // A path that leaves the grid.
    let pl = planner(&w, params(&w, 10));
    let outside = lhvp_world::BasePath {
        name: "out".into(),
        points_m: vec![[0.0, -4.0], [0.0, -9.0]],
    };
    assert!(matches!(
        pl.poses(&outside),
        Err(PlanError::PathOutsideGrid { .. })
    ));
    // A start configuration outside the limits, or in collision.
    let poses = path_poses(&pl, &w, "straight");
    let mut q = ready(&w);
    q[2] = -1.0;
    let r = pl.plan_path(
        Method::Lhvp,
        &poses,
        &q,
        pl.empty_seen(),
        &mut || false,
        &mut |_| {},
    );
    assert!(matches!(r, Err(PlanError::BadStart { .. })));
    let into_tank = [
        Pose2 {
            x_m: 0.0,
            y_m: 1.95,
            yaw_rad: std::f64::consts::FRAC_PI_2,
        },
        Pose2 {
            x_m: 0.0,
            y_m: 1.0,
            yaw_rad: 0.0,
        },
    ];
    let r = pl.plan_path(
        Method::Lhvp,
        &into_tank,
        &ready(&w),
        pl.empty_seen(),
        &mut || false,
        &mut |_| {},
    );
    assert!(matches!(r, Err(PlanError::BadStart { .. })), "{r:?}");
    // A scene with no targets.
    let text = "name = \"empty\"\n[[asset]]\nname = \"wall\"\nkind = \"box\"\nrole = \"obstacle\"\nposition_m = [0.0, 2.0]\nscale = [3.0, 0.2, 2.0]\n[[path]]\nname = \"p\"\npoints_m = [[-2.0, 0.0], [2.0, 0.0]]\n";
    let spec = lhvp_world::SceneSpec::from_toml_str(text).unwrap_or_else(|e| panic!("{e}"));
    let scene = Scene::build(&spec, &[]).unwrap_or_else(|e| panic!("{e}"));
    let grid = VoxelGrid::from_scene(&scene);
    let collider = SceneCollider::new(&scene);
    assert!(matches!(
        Planner::new(&w.robot, &grid, &collider, &w.bundle, params(&w, 10)),
        Err(PlanError::NoTargets)
    ));
}

#[test]
fn a_second_patrol_looks_at_what_the_first_missed() {
    let w = world("linear");
    let p = params(&w, 120);
    let pl = planner(&w, p);
    let poses = path_poses(&pl, &w, "straight");
    let first = patrol(&pl, &w, &poses, pl.empty_seen());
    let second = patrol(&pl, &w, &poses, first.seen.clone());
    let gained: u32 = second.views.iter().map(|v| v.ig).sum();
    assert!(gained > 0);
    assert_eq!(second.seen.len(), first.seen.len() + gained as usize);
    assert!(first.seen.iter().all(|id| second.seen.contains(id)));
    assert_ne!(
        first.golden_hash(),
        second.golden_hash(),
        "the second patrol chooses other views"
    );
}

#[test]
fn lhvp_beats_nearest_and_lookahead_is_at_least_greedy_on_every_path() {
    // Greedy's own path is member 0 of the beam, so `look >= lhvp` holds by
    // construction, on the objective the planner maximises under each
    // weighting; what can fail is the search itself: a beam that never
    // keeps a non-greedy member plans exactly greedy's value everywhere.
    for weighting in lhvp_plan::IgWeighting::ALL {
        let name = weighting.name();
        let mut strictly_better = 0;
        for layout in ["triangle", "linear"] {
            let w = world(layout);
            for path in ["straight", "loop", "zigzag"] {
                let p = PlannerParams {
                    ig_weighting: weighting,
                    ..params(&w, 200)
                };
                let value = |m, p| planner_objective(&w, weighting, &plan(&w, p, path, m).seen);
                let lhvp = value(Method::Lhvp, p);
                let nearest = value(Method::Nearest, p);
                let look = value(Method::LhvpLookahead, PlannerParams { beam_width: 2, ..p });
                eprintln!("{name} {layout}/{path}: lhvp {lhvp} nearest {nearest} lookahead {look}");
                assert!(
                    lhvp > nearest,
                    "{name} {layout}/{path}: lhvp {lhvp} <= nearest {nearest}"
                );
                assert!(
                    look >= lhvp,
                    "{name} {layout}/{path}: lookahead {look} < lhvp {lhvp}"
                );
                if look > lhvp {
                    strictly_better += 1;
                }
            }
        }
        assert!(
            strictly_better >= 3,
            "{name}: the beam found a better patrol than greedy on only {strictly_better} of 6 paths"
        );
    }
}

/// The joint sampler: every candidate it returns, from any arm state within
/// the limits at any base pose, is within each joint's reach of where the
/// arm is and within its limits, keeps the camera and every joint clear of
/// the exact meshes and the floor, looks within the elevation band, and
/// its camera pose is the FK of its joints. Checked from outside the
/// sampler: the bound recomputed, distances to the exact meshes.
#[test]
fn every_joint_sampled_candidate_is_reachable_within_limits_clear_and_in_the_band() {
    use proptest::prelude::*;
    let w = world("triangle");
    let exact = ExactScene::new(&w.scene);
    let p = PlannerParams {
        sampler: lhvp_plan::Sampler::Joint,
        jerk_limited_reach: true,
        reach_time_s: Some(1.6),
        ..params(&w, 200)
    };
    let pl = planner(&w, p);
    let reach: Vec<f64> = w
        .robot
        .limits
        .iter()
        .map(|l| {
            let d = &l.dynamics;
            lhvp_kin::jerk_reach_rad(d.max_velocity, d.max_acceleration, d.max_jerk, 1.6)
        })
        .collect();
    let (sin_lo, sin_hi) = (
        p.min_elevation_deg.to_radians().sin(),
        p.max_elevation_deg.to_radians().sin(),
    );
    let dof = w.robot.dof();
    let kept = std::cell::Cell::new(0usize);
    let mut runner = proptest::test_runner::TestRunner::new(ProptestConfig {
        cases: 24,
        rng_algorithm: proptest::test_runner::RngAlgorithm::ChaCha,
        ..ProptestConfig::default()
    });
    let state = (
        -4.0f64..4.0,
        -4.0f64..4.0,
        -3.2f64..3.2,
        proptest::collection::vec(0.0f64..1.0, dof),
        any::<u64>(),
    );
    let result = runner.run(&state, |(x, y, yaw, u, seed)| {
        let base = Pose2 {
            x_m: x,
            y_m: y,
            yaw_rad: yaw,
        };
        let mut q0 = ready(&w);
        for (i, l) in w.robot.limits.iter().enumerate() {
            q0[i] = l.lower + u[i] * (l.upper - l.lower);
        }
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let mut out = Vec::new();
        let (c, _) = pl.candidates(&base, &q0, 200, &mut rng, &mut || false, &mut out);
        prop_assert_eq!(c.sampled, 200);
        prop_assert_eq!(c.ik_failed + c.limits, 0, "{:?}", c);
        prop_assert_eq!(
            c.occupied + c.elevation + c.reach + c.collision + c.kept,
            c.sampled
        );
        prop_assert_eq!(c.kept as usize, out.len());
        let b = lhvp_plan::candidates::base_iso(&base);
        let mut frames = [lhvp_kin::Iso3::identity(); lhvp_kin::MAX_DOF];
        // The camera's travel relative to the base: v_eef · T_step at most.
        let here = w.robot.chain.fk(&q0).translation.vector;
        for cand in &out {
            let there = (b.inverse() * cand.camera).translation.vector;
            prop_assert!((there - here).norm() <= p.reach_radius_m() + 1e-9);
            prop_assert!(w.robot.within_limits(&cand.q));
            for i in 0..dof {
                prop_assert!((cand.q[i] - q0[i]).abs() <= reach[i] + 1e-12, "joint {}", i);
            }
            let fk = b * w.robot.chain.fk(&cand.q);
            prop_assert!((fk.translation.vector - cand.camera.translation.vector).norm() < 1e-9);
            let sin_el = (cand.camera.rotation * lhvp_kin::Vec3::z()).z;
            prop_assert!(sin_el >= sin_lo - 1e-12 && sin_el <= sin_hi + 1e-12);
            let clear = |p: Vec3, need: f64| {
                let d = (0..w.scene.assets.len())
                    .map(|a| exact.distance_to_asset(a, p))
                    .fold(f32::INFINITY, f32::min);
                d as f64 >= need - 1e-3 && p.z as f64 >= need - 1e-3
            };
            prop_assert!(clear(cand.position(), 0.04 + w.margin_m), "the camera");
            w.robot.chain.joint_frames(&cand.q, &mut frames);
            for f in frames.iter().take(dof).skip(1) {
                let t = (b * f).translation.vector;
                let p = Vec3::new(t.x as f32, t.y as f32, t.z as f32);
                prop_assert!(clear(p, w.margin_m), "a joint at {}", p);
            }
        }
        kept.set(kept.get() + out.len());
        Ok(())
    });
    if let Err(e) = result {
        panic!("{e}");
    }
    assert!(kept.get() > 24 * 20, "{} kept over 24 states", kept.get());
}

/// The two samplers draw differently: the Cartesian one solves IK and loses
/// most samples to it and to the reach; the joint one needs neither, keeps
/// more of the same M, and its views differ.
#[test]
fn the_joint_sampler_keeps_more_of_the_same_samples_than_the_cartesian_one() {
    let w = world("triangle");
    let base = Pose2 {
        x_m: -1.65,
        y_m: -1.5,
        yaw_rad: std::f64::consts::FRAC_PI_2,
    };
    let draw = |sampler| {
        let pl = planner(
            &w,
            PlannerParams {
                sampler,
                jerk_limited_reach: true,
                reach_time_s: Some(1.6),
                ..params(&w, 600)
            },
        );
        let mut rng = ChaCha8Rng::seed_from_u64(4);
        let mut out = Vec::new();
        let (c, _) = pl.candidates(&base, &ready(&w), 600, &mut rng, &mut || false, &mut out);
        (c, out)
    };
    let (cart, cart_out) = draw(lhvp_plan::Sampler::Cartesian);
    let (joint, joint_out) = draw(lhvp_plan::Sampler::Joint);
    assert!(cart.ik_failed + cart.reach > 0, "{cart:?}");
    assert_eq!(joint.ik_failed + joint.limits, 0, "{joint:?}");
    assert!(
        joint.kept > 2 * cart.kept,
        "joint {joint:?}, cartesian {cart:?}"
    );
    assert!(
        joint_out
            .iter()
            .all(|j| cart_out.iter().all(|c| c.q != j.q))
    );
}

/// v_eef bounds the joint sampler as it bounds the Cartesian ball: the
/// camera's travel in a step relative to the base. A faster end effector
/// keeps more of the same samples, a slower one fewer, and the kept
/// cameras stay within the bound (the property test above checks it).
#[test]
fn v_eef_bounds_the_joint_samplers_camera_travel() {
    let w = world("triangle");
    let base = Pose2 {
        x_m: -1.65,
        y_m: -1.5,
        yaw_rad: std::f64::consts::FRAC_PI_2,
    };
    let kept = |v_eef_mps| {
        let pl = planner(
            &w,
            PlannerParams {
                sampler: lhvp_plan::Sampler::Joint,
                jerk_limited_reach: true,
                v_eef_mps,
                ..params(&w, 400)
            },
        );
        let mut rng = ChaCha8Rng::seed_from_u64(4);
        let mut out = Vec::new();
        let (c, _) = pl.candidates(&base, &ready(&w), 400, &mut rng, &mut || false, &mut out);
        c
    };
    let (slow, mid, fast) = (kept(0.2), kept(0.4), kept(5.0));
    assert!(
        slow.reach > mid.reach && mid.reach > fast.reach,
        "{slow:?} {mid:?} {fast:?}"
    );
    assert!(slow.kept < mid.kept && mid.kept < fast.kept);
    assert_eq!(fast.reach, 0, "no arm moves its camera 10 m in 2 s");
}

/// `m`'s plan of `poses` from `ready`, nothing seen before.
fn plan_from_ready(pl: &Planner<'_>, w: &World, m: Method, poses: &[Pose2]) -> ViewPlan {
    pl.plan_path(
        m,
        poses,
        &ready(w),
        pl.empty_seen(),
        &mut || false,
        &mut |_| {},
    )
    .unwrap_or_else(|e| panic!("{e}"))
}

/// The golden hash of `lhvp-lookahead`'s plan of `poses` from `ready`.
fn lookahead_hash(pl: &Planner<'_>, w: &World, poses: &[Pose2]) -> u64 {
    plan_from_ready(pl, w, Method::LhvpLookahead, poses).golden_hash()
}

/// The gains of a step's candidates, and `lhvp-lookahead`'s beam members,
/// are scored on every core; the views chosen are the same on one thread
/// as on several, for either sampler.
#[test]
fn plans_are_bit_identical_for_any_thread_count() {
    let w = world("triangle");
    for (sampler, transit_frames, later_poses) in lhvp_plan::Sampler::ALL
        .into_iter()
        .flat_map(|s| [(s, 0, 0), (s, 4, 0), (s, 4, 3)])
    {
        let p = PlannerParams {
            sampler,
            transit_frames,
            later_poses,
            ..params(&w, 160)
        };
        let pl = planner(&w, p);
        let poses = path_poses(&pl, &w, "zigzag");
        let hashes: Vec<(u64, u64)> = [1, 2, 3]
            .into_iter()
            .map(|n| {
                rayon::ThreadPoolBuilder::new()
                    .num_threads(n)
                    .build()
                    .unwrap_or_else(|e| panic!("{e}"))
                    .install(|| {
                        (
                            patrol(&pl, &w, &poses[..8], pl.empty_seen()).golden_hash(),
                            lookahead_hash(&pl, &w, &poses[..5]),
                        )
                    })
            })
            .collect();
        assert!(
            hashes.iter().all(|h| *h == hashes[0]),
            "{} with {transit_frames} transit frames, {later_poses} later poses: {hashes:x?}",
            sampler.name()
        );
    }
}

/// The transit frames: a view is scored with the frames of its move, which
/// changes the choice; every view's move is counted into the seen-set as
/// `observe_move` counts it (the executor's way in), so the plan's
/// seen-set is rebuilt from its views through the public API alone; and
/// with none the views are the paper's.
#[test]
fn transit_frames_change_the_choice_and_count_each_moves_frames() {
    let w = world("triangle");
    let base = PlannerParams {
        sampler: lhvp_plan::Sampler::Joint,
        jerk_limited_reach: true,
        ..params(&w, 150)
    };
    let run = |transit_frames| {
        let pl = planner(
            &w,
            PlannerParams {
                transit_frames,
                ..base
            },
        );
        let poses = path_poses(&pl, &w, "zigzag");
        let plan = patrol(&pl, &w, &poses[..8], pl.empty_seen());
        // Rebuilt: each move, then its view.
        let mut seen = pl.empty_seen();
        let mut moves = 0;
        for (i, v) in plan.views.iter().enumerate() {
            if i > 0 {
                let b = &plan.views[i - 1];
                let n = pl.observe_move(&b.base, &b.q, &v.base, &v.q, &mut seen);
                assert_eq!(n, v.transit_ig, "view {i}: its move");
                moves += n;
            } else {
                assert_eq!(v.transit_ig, 0);
            }
            assert_eq!(pl.observe(&v.base, &v.q, &mut seen), v.ig, "view {i}");
        }
        assert_eq!(
            seen, plan.seen,
            "{transit_frames} frames: the seen-set rebuilt"
        );
        (plan, moves)
    };
    let (alone, alone_moves) = run(0);
    let (with, with_moves) = run(4);
    assert_eq!(alone_moves, 0, "no frames, nothing seen in transit");
    assert!(with_moves > 0, "the moves see something");
    assert_ne!(
        alone.golden_hash(),
        with.golden_hash(),
        "the frames of the moves change the views chosen"
    );
    // More frames predicted along the same views see more.
    let pl = planner(
        &w,
        PlannerParams {
            transit_frames: 12,
            ..base
        },
    );
    let mut few = pl.empty_seen();
    let mut many = pl.empty_seen();
    let pl4 = planner(
        &w,
        PlannerParams {
            transit_frames: 4,
            ..base
        },
    );
    for pair in with.views.windows(2) {
        let (a, b) = (&pair[0], &pair[1]);
        pl4.observe_move(&a.base, &a.q, &b.base, &b.q, &mut few);
        pl.observe_move(&a.base, &a.q, &b.base, &b.q, &mut many);
    }
    assert!(many.len() > few.len(), "{} <= {}", many.len(), few.len());
}

/// A beam one wide is greedy's member alone: with transit frames too the
/// lookahead plans exactly greedy's views (it scores and draws as greedy
/// does), and a wider beam plans at least greedy's objective.
#[test]
fn the_lookahead_scores_transit_as_greedy_does() {
    let w = world("triangle");
    let p = PlannerParams {
        sampler: lhvp_plan::Sampler::Joint,
        jerk_limited_reach: true,
        transit_frames: 4,
        ..params(&w, 100)
    };
    let pl = planner(&w, p);
    let poses = path_poses(&pl, &w, "zigzag");
    let go = |pl: &Planner<'_>, m| plan_from_ready(pl, &w, m, &poses[..7]);
    let greedy = go(&pl, Method::Lhvp);
    let one = go(
        &planner(&w, PlannerParams { beam_width: 1, ..p }),
        Method::LhvpLookahead,
    );
    assert_eq!(greedy.golden_hash(), one.golden_hash());
    assert_eq!(greedy.seen, one.seen);
    let wide = go(
        &planner(&w, PlannerParams { beam_width: 3, ..p }),
        Method::LhvpLookahead,
    );
    let value = |s: &SeenSet| planner_objective(&w, p.ig_weighting, s);
    assert!(value(&wide.seen) >= value(&greedy.seen));
}

/// `beam_candidates` is what `lhvp-lookahead`'s members but greedy's draw:
/// every view of its plan was drawn from M or from that many, M itself
/// changes nothing, fewer plan otherwise (the same on any thread count),
/// and greedy's member keeps M: a beam of one is greedy whatever it is.
#[test]
fn the_beams_other_members_draw_beam_candidates() {
    let w = world("triangle");
    let p = PlannerParams {
        transit_frames: 4,
        ..params(&w, 160)
    };
    let poses = path_poses(&planner(&w, p), &w, "zigzag");
    let go = |m, p: PlannerParams| plan_from_ready(&planner(&w, p), &w, m, &poses[..7]);
    let look = Method::LhvpLookahead;
    let all = go(look, p).golden_hash();
    let same = PlannerParams {
        beam_candidates: Some(160),
        ..p
    };
    assert_eq!(go(look, same).golden_hash(), all);
    let fewer = PlannerParams {
        beam_candidates: Some(40),
        ..p
    };
    let few = go(look, fewer);
    assert_ne!(few.golden_hash(), all);
    // The first view is where the patrol starts: nothing drawn.
    assert_eq!(few.views[0].counts.sampled, 0);
    let drawn: Vec<u32> = few.views[1..].iter().map(|v| v.counts.sampled).collect();
    assert!(drawn.iter().all(|&n| n == 160 || n == 40), "{drawn:?}");
    assert!(drawn.contains(&40), "{drawn:?}");
    let threads = |n| {
        rayon::ThreadPoolBuilder::new()
            .num_threads(n)
            .build()
            .unwrap_or_else(|e| panic!("{e}"))
            .install(|| go(look, fewer).golden_hash())
    };
    assert_eq!(threads(1), few.golden_hash());
    assert_eq!(threads(2), few.golden_hash());
    let one = PlannerParams {
        beam_width: 1,
        ..fewer
    };
    assert_eq!(
        go(look, one).golden_hash(),
        go(Method::Lhvp, p).golden_hash()
    );
}

/// The transit model's arm time is the time the executor's Ruckig motion
/// takes (both are the slowest joint's time-optimal jerk-limited move):
/// checked against the motion generator on random moves.
#[test]
fn the_transit_models_move_time_is_the_motions() {
    let w = world("triangle");
    let p = PlannerParams {
        jerk_limited_reach: true,
        ..params(&w, 10)
    };
    let pl = planner(&w, p);
    // Stopping at the poses, the arm has the stop as well.
    let stop = PlannerParams { stop_s: 1.0, ..p };
    let pl_stop = planner(&w, stop);
    let mut in_stop = 0;
    let mut motion = lhvp_motion::MotionGenerator::new(&w.robot.limits);
    let mut traj = lhvp_motion::SampledTrajectory::with_capacity(0.002, 10.0);
    let mut rng = ChaCha8Rng::seed_from_u64(3);
    let dof = w.robot.dof();
    let mut checked = 0;
    for _ in 0..200 {
        let mut a = JointVec::zeros(dof);
        let mut b = JointVec::zeros(dof);
        for i in 0..dof {
            let l = &w.robot.limits[i];
            let mid = 0.5 * (l.lower + l.upper);
            let half = (0.5 * (l.upper - l.lower)).min(1.0);
            a[i] = mid + rng.random_range(-half..half);
            b[i] = a[i] + rng.random_range(-0.8..0.8f64);
            b[i] = b[i].clamp(l.lower + 1e-3, l.upper - 1e-3);
        }
        let model = pl.move_time_s(&a, &b);
        motion
            .plan_into(&lhvp_motion::Setpoint::at_rest(a), &b, &mut traj)
            .unwrap_or_else(|e| panic!("{e}"));
        let ruckig = traj.duration_s();
        let with_stop = pl_stop.move_time_s(&a, &b);
        let cap = stop.t_step_s + stop.stop_s;
        // Longer than the step less the stop: a wrong cap would cut it.
        in_stop += usize::from(ruckig > stop.t_step_s - stop.stop_s);
        if ruckig < cap {
            assert!(
                (with_stop - ruckig).abs() < 1e-3 * ruckig.max(0.1),
                "stopping: model {with_stop} s, Ruckig {ruckig} s"
            );
        } else {
            assert!((with_stop - cap).abs() < 1e-9, "{with_stop}");
        }
        if ruckig >= p.t_step_s {
            // The model stops at the step.
            assert!((model - p.t_step_s).abs() < 1e-9);
            continue;
        }
        assert!(
            (model - ruckig).abs() < 1e-3 * ruckig.max(0.1),
            "model {model} s, Ruckig {ruckig} s"
        );
        checked += 1;
    }
    assert!(checked > 150, "{checked}");
    // Some moves need more than the step and less than the step and the stop.
    assert!(
        in_stop > 0,
        "no move between {} s and {} s",
        p.t_step_s,
        p.t_step_s + 1.0
    );
}

/// The seek tests' setting: targets by their distance from base pose 2,
/// farthest first, and the state the window to step 2 is planned from.
fn seek_setting(w: &World, poses: &[Pose2]) -> (Vec<usize>, MeasuredState) {
    let at = poses[2];
    let dist = |t: usize| {
        w.collider
            .target_centre(t)
            .truncate()
            .distance(glam::Vec2::new(at.x_m as f32, at.y_m as f32))
    };
    let mut by_far: Vec<usize> = (0..w.grid.target_count()).collect();
    by_far.sort_by(|&a, &b| dist(b).total_cmp(&dist(a)));
    let state = MeasuredState {
        base: poses[1],
        q: ready(w),
        progress_m: None,
        next_step: Some(2),
        reach_time_s: None,
    };
    (by_far, state)
}

/// Every target's surface seen but `unseen`'s.
fn seen_but(w: &World, pl: &Planner<'_>, unseen: &[usize]) -> SeenSet {
    let mut seen = pl.empty_seen();
    for t in (0..w.grid.target_count()).filter(|t| !unseen.contains(t)) {
        for id in w.grid.target_surface(t as u16) {
            seen.insert(id);
        }
    }
    seen
}

/// A surface voxel's centre.
fn voxel_centre(w: &World, id: u32) -> Vec3 {
    w.grid
        .spec()
        .center(w.grid.surface_voxels()[id as usize] as usize)
}

/// A view's camera position and optical axis.
fn eye_and_gaze(v: &lhvp_plan::PlannedView) -> (Vec3, Vec3) {
    let t = v.camera.translation;
    let z = v.camera.rotation * lhvp_kin::Vec3::z();
    (
        Vec3::new(t.x as f32, t.y as f32, t.z as f32),
        Vec3::new(z.x as f32, z.y as f32, z.z as f32),
    )
}

/// No wasted views: when no candidate sees anything new (everything in
/// range is seen), `seek_unseen` turns the camera toward the nearest unseen
/// target surface, which the test finds on its own from the grid; without
/// it the tie is broken at random. Greedy and the lookahead agree.
#[test]
fn a_step_with_nothing_new_in_sight_turns_toward_unseen_surface() {
    let w = world("triangle");
    let base = PlannerParams {
        sampler: lhvp_plan::Sampler::Joint,
        jerk_limited_reach: true,
        ..params(&w, 300)
    };
    let path = w.scene.path("zigzag").unwrap_or_else(|| panic!());
    let pl = planner(&w, base);
    let poses = pl.poses(path).unwrap_or_else(|e| panic!("{e}"));
    let (by_far, state) = seek_setting(&w, &poses);
    // Everything is seen but the target farthest from the base pose.
    let far = by_far[0];
    let seen = seen_but(&w, &pl, &[far]);
    let unseen: Vec<Vec3> = w
        .grid
        .target_surface(far as u16)
        .map(|id| voxel_centre(&w, id))
        .collect();
    // The angles between a view's optical axis and the nearest and the
    // farthest unseen voxel.
    let off_axis = |v: &lhvp_plan::PlannedView| {
        let (eye, gaze) = eye_and_gaze(v);
        let by_distance = |a: &Vec3, b: &Vec3| a.distance(eye).total_cmp(&b.distance(eye));
        let angle = |goal: Vec3| gaze.dot((goal - eye).normalize()).clamp(-1.0, 1.0).acos();
        let near = unseen.iter().copied().min_by(by_distance);
        let far = unseen.iter().copied().max_by(by_distance);
        match (near, far) {
            (Some(n), Some(f)) => (angle(n).to_degrees(), angle(f).to_degrees()),
            _ => panic!("no unseen voxel"),
        }
    };
    let mut angles = Vec::new();
    for (seek, method) in [
        (true, Method::Lhvp),
        (false, Method::Lhvp),
        (true, Method::LhvpLookahead),
    ] {
        let pl = planner(
            &w,
            PlannerParams {
                seek_unseen: seek,
                beam_width: 1,
                ..base
            },
        );
        let win = pl.plan_window(method, path, &poses, &state, &seen, &mut || false);
        let v = &win.views[0];
        assert_eq!(v.step, 2);
        assert_eq!(v.ig + v.transit_ig, 0, "nothing new is in sight");
        angles.push(off_axis(v));
    }
    eprintln!("off-axis angles (nearest, farthest) {angles:?}");
    assert!(angles[0].0 < 20.0, "seeking: {:?} degrees", angles[0]);
    // Toward the nearest unseen surface, not the farthest.
    assert!(angles[0].0 < angles[0].1, "{angles:?}");
    assert!(angles[0].0 < angles[1].0, "{angles:?}");
    assert_eq!(angles[0], angles[2], "the lookahead's greedy member agrees");
}

/// With two targets out of sight, `seek_unseen` turns toward the unseen
/// surface nearest the camera, not toward the first unseen voxel in the
/// grid's order (the lower-numbered target's first).
#[test]
fn seeking_turns_toward_the_nearest_unseen_surface_not_the_first_listed() {
    let w = world("triangle");
    let base = PlannerParams {
        sampler: lhvp_plan::Sampler::Joint,
        jerk_limited_reach: true,
        beam_width: 1,
        seek_unseen: true,
        ..params(&w, 300)
    };
    let path = w.scene.path("zigzag").unwrap_or_else(|| panic!());
    let pl = planner(&w, base);
    let poses = pl.poses(path).unwrap_or_else(|e| panic!("{e}"));
    let (by_far, state) = seek_setting(&w, &poses);
    let mut checked = Vec::new();
    for i in 0..by_far.len().min(4) {
        for j in i + 1..by_far.len().min(4) {
            let pair = [by_far[i].min(by_far[j]), by_far[i].max(by_far[j])];
            let seen = seen_but(&w, &pl, &pair);
            let win = pl.plan_window(Method::Lhvp, path, &poses, &state, &seen, &mut || false);
            let v = &win.views[0];
            if v.ig + v.transit_ig != 0 {
                // One of them is in sight: not this test's case.
                continue;
            }
            let (eye, gaze) = eye_and_gaze(v);
            let angle = |goal: Vec3| {
                gaze.dot((goal - eye).normalize())
                    .clamp(-1.0, 1.0)
                    .acos()
                    .to_degrees()
            };
            let nearest = pair
                .iter()
                .flat_map(|&t| w.grid.target_surface(t as u16))
                .map(|id| voxel_centre(&w, id))
                .min_by(|a, b| a.distance(eye).total_cmp(&b.distance(eye)))
                .unwrap_or_else(|| panic!("no unseen voxel"));
            let first = voxel_centre(&w, w.grid.target_surface(pair[0] as u16).start);
            let apart = (nearest - eye)
                .normalize()
                .dot((first - eye).normalize())
                .clamp(-1.0, 1.0)
                .acos()
                .to_degrees();
            if apart < 15.0 {
                // The two goals are not told apart from here.
                continue;
            }
            assert!(
                angle(nearest) < angle(first),
                "targets {pair:?} unseen: {:.1} degrees off the nearest unseen voxel, {:.1} off the first listed",
                angle(nearest),
                angle(first)
            );
            checked.push(pair);
        }
    }
    eprintln!("checked {checked:?}");
    assert!(
        !checked.is_empty(),
        "no pair of targets out of sight at step 2"
    );
}

/// `lhvp-nofilter` is the paper's ablation whatever the planner is set to:
/// the Cartesian sampler, the view's gain alone (no transit frames) and
/// the random tie break, so its plans are the same under every default.
#[test]
fn lhvp_nofilter_ignores_the_sampler_transit_and_tie_break_settings() {
    let w = world("triangle");
    let papers = PlannerParams {
        sampler: lhvp_plan::Sampler::Cartesian,
        transit_frames: 0,
        seek_unseen: false,
        ..params(&w, 120)
    };
    let defaults = PlannerParams {
        sampler: lhvp_plan::Sampler::Joint,
        transit_frames: 4,
        seek_unseen: true,
        ..params(&w, 120)
    };
    let a = plan(&w, papers, "zigzag", Method::LhvpNoFilter);
    let b = plan(&w, defaults, "zigzag", Method::LhvpNoFilter);
    assert_eq!(a.golden_hash(), b.golden_hash());
    assert!(b.views.iter().all(|v| v.transit_ig == 0));
    // It has no reach filter (whose rejections lhvp counts from the same
    // Cartesian samples).
    assert!(b.views.iter().all(|v| v.counts.reach == 0));
    assert!(b.views.iter().any(|v| v.counts.kept > 0));
    let l = plan(&w, papers, "zigzag", Method::Lhvp);
    assert!(l.views.iter().any(|v| v.counts.reach > 0));
    // While lhvp itself plans differently under them.
    assert_ne!(
        plan(&w, papers, "zigzag", Method::Lhvp).golden_hash(),
        plan(&w, defaults, "zigzag", Method::Lhvp).golden_hash()
    );
}

/// The planner chooses exactly the views of its naive reference (every
/// candidate's gain by the reference implementation, in sampling order, no
/// bound, no pruning), on both layouts, under both weightings, with and
/// without transit frames, `seek_unseen` and the later poses weighed, on
/// one thread and on three; and so does `lhvp-lookahead`.
#[test]
fn the_planner_chooses_exactly_the_views_of_the_naive_reference() {
    for (layout, path) in [("triangle", "zigzag"), ("linear", "loop")] {
        let w = world(layout);
        for (weighting, transit_frames, seek_unseen, later_poses) in [
            (lhvp_plan::IgWeighting::Voxels, 4, true, 5),
            (lhvp_plan::IgWeighting::PerTarget, 0, false, 0),
        ] {
            let p = PlannerParams {
                sampler: lhvp_plan::Sampler::Joint,
                ig_weighting: weighting,
                transit_frames,
                seek_unseen,
                later_poses,
                ..params(&w, 240)
            };
            let pl = planner(&w, p);
            let reference = planner(&w, p).reference();
            let poses = path_poses(&pl, &w, path);
            let poses = &poses[..7];
            let fast = patrol(&pl, &w, poses, pl.empty_seen());
            let slow = patrol(&reference, &w, poses, reference.empty_seen());
            let pooled = rayon::ThreadPoolBuilder::new()
                .num_threads(3)
                .build()
                .unwrap_or_else(|e| panic!("{e}"))
                .install(|| patrol(&pl, &w, poses, pl.empty_seen()));
            let what = format!(
                "{layout}/{path}, {}, {transit_frames} transit frames",
                weighting.name()
            );
            assert!(
                fast.views[1..].iter().any(|v| v.ig > 0),
                "{what}: nothing seen, nothing compared"
            );
            for (a, b) in fast.views.iter().zip(&slow.views) {
                assert_eq!(
                    (a.q.as_slice(), a.ig, a.transit_ig),
                    (b.q.as_slice(), b.ig, b.transit_ig),
                    "{what}: step {}",
                    a.step
                );
            }
            assert_eq!(fast.golden_hash(), slow.golden_hash(), "{what}");
            assert_eq!(
                fast.golden_hash(),
                pooled.golden_hash(),
                "{what}: 3 threads"
            );
            // The lookahead's beam, pruned by the bound, against its
            // reference that scores every candidate of every member.
            if transit_frames > 0 {
                assert_eq!(
                    lookahead_hash(&pl, &w, &poses[..5]),
                    lookahead_hash(&reference, &w, &poses[..5]),
                    "{what}: lookahead"
                );
            }
        }
    }
}

/// What a step's views are scored by with later poses weighed, recomputed
/// here from its definition over every target surface voxel: a voxel in
/// line of sight of the arm's shoulder at `n` of the `later_poses` poses
/// after the step, within the depth range plus the arm's reach, is worth
/// `round(1024 · 0.7ⁿ)` (at least 1); with none weighed, or no discount,
/// nothing changes.
#[test]
fn a_voxel_later_poses_see_is_worth_less_by_each_of_them() {
    let w = world("triangle");
    let p = PlannerParams {
        later_poses: 3,
        later_discount: 0.3,
        ig_weighting: lhvp_plan::IgWeighting::Voxels,
        ..params(&w, 50)
    };
    let pl = planner(&w, p);
    let poses = path_poses(&pl, &w, "zigzag");
    let spec = w.grid.spec();
    let reach = w.robot.chain.reach_bound_m() as f32;
    let range = w.bundle.depth_max_m + reach;
    let shoulder = |b: &Pose2| {
        let (s, c) = (b.yaw_rad.sin(), b.yaw_rad.cos());
        let r = w.robot.chain.root_position();
        Vec3::new(
            (b.x_m + c * r.x - s * r.y) as f32,
            (b.y_m + s * r.x + c * r.y) as f32,
            r.z as f32,
        )
    };
    let in_sight = |eye: Vec3, id: usize| {
        let index = w.grid.surface_voxels()[id];
        let d = spec.center(index as usize) - eye;
        let dist = d.length();
        dist <= range
            && w.grid
                .cast(eye, d / dist, dist + spec.voxel_size_m)
                .is_some_and(|h| h.index == index)
    };
    for i in 0..poses.len() {
        let weights = pl
            .later_weights(&poses, i)
            .unwrap_or_else(|| panic!("later poses are weighed"));
        let eyes: Vec<Vec3> = poses[i + 1..(i + 4).min(poses.len())]
            .iter()
            .map(shoulder)
            .collect();
        let mut by_n = [0usize; 4];
        for id in 0..w.grid.surface_count() {
            let n = eyes.iter().filter(|&&e| in_sight(e, id)).count();
            by_n[n] += 1;
            let want = ((1024.0 * 0.7f64.powi(n as i32)).round() as u64).max(1);
            assert_eq!(
                weights.of(id as u32),
                want,
                "step {i}, voxel {id}: {n} poses"
            );
        }
        eprintln!("step {i}: voxels by later poses in sight {by_n:?}");
        if i == 2 {
            assert!(
                by_n[0] > 0 && by_n[1] > 0 && by_n[3] > 0,
                "step {i}: {by_n:?}"
            );
        } else if i + 1 == poses.len() {
            assert_eq!(by_n[0], w.grid.surface_count(), "no pose after the last");
        }
    }
    for q in [
        PlannerParams {
            later_poses: 0,
            ..p
        },
        PlannerParams {
            later_discount: 0.0,
            ..p
        },
    ] {
        assert!(planner(&w, q).later_weights(&poses, 2).is_none());
    }
}

/// Weighing later poses changes the plans of `lhvp` and `lhvp-lookahead`,
/// from the executor's window as over a whole patrol, and leaves
/// `lhvp-nofilter`'s (the paper's ablation) and `nearest`'s as they were.
#[test]
fn later_poses_change_the_gain_methods_plans_and_no_others() {
    let w = world("triangle");
    let base = PlannerParams {
        sampler: lhvp_plan::Sampler::Joint,
        jerk_limited_reach: true,
        transit_frames: 4,
        seek_unseen: true,
        ..params(&w, 200)
    };
    let path = w.scene.path("zigzag").unwrap_or_else(|| panic!());
    let hashes = |later_poses| {
        let pl = planner(
            &w,
            PlannerParams {
                later_poses,
                ..base
            },
        );
        let poses = path_poses(&pl, &w, "zigzag");
        Method::ALL.map(|(_, m)| {
            let whole = pl
                .plan_path(
                    m,
                    &poses[..8],
                    &ready(&w),
                    pl.empty_seen(),
                    &mut || false,
                    &mut |_| {},
                )
                .unwrap_or_else(|e| panic!("{e}"))
                .golden_hash();
            // The windows of a few requests along the path.
            let q: Vec<Vec<f64>> = (2..10)
                .flat_map(|next| {
                    let state = MeasuredState {
                        base: poses[next - 1],
                        q: ready(&w),
                        progress_m: None,
                        next_step: Some(next),
                        reach_time_s: None,
                    };
                    pl.plan_window(m, path, &poses, &state, &pl.empty_seen(), &mut || false)
                        .views
                        .iter()
                        .map(|v| v.q.as_slice().to_vec())
                        .collect::<Vec<_>>()
                })
                .collect();
            (m, whole, q)
        })
    };
    let (off, on) = (hashes(0), hashes(5));
    for ((m, a, qa), (_, b, qb)) in off.iter().zip(&on) {
        match m {
            Method::Lhvp | Method::LhvpLookahead => {
                assert_ne!(a, b, "{}: the same patrol", m.name());
                assert_ne!(qa, qb, "{}: the same window", m.name());
            }
            _ => {
                assert_eq!(a, b, "{}: a changed patrol", m.name());
                assert_eq!(qa, qb, "{}: a changed window", m.name());
            }
        }
    }
}

/// See-nearest takes a view at every step that has a candidate (it turns
/// the camera toward the nearest target, it never holds the arm), and so
/// it moves the arm off its start.
#[test]
fn nearest_takes_a_view_at_every_step_with_a_candidate() {
    let w = world("triangle");
    let pl = planner(&w, params(&w, 100));
    let poses = path_poses(&pl, &w, "zigzag");
    let plan = pl
        .plan_path(
            Method::Nearest,
            &poses[..6],
            &ready(&w),
            pl.empty_seen(),
            &mut || false,
            &mut |_| {},
        )
        .unwrap_or_else(|e| panic!("{e}"));
    let with_candidates: Vec<_> = plan.views[1..]
        .iter()
        .filter(|v| v.counts.kept > 0)
        .collect();
    assert!(!with_candidates.is_empty(), "no step had a candidate");
    for v in with_candidates {
        assert!(!v.held, "step {}: held with {} kept", v.step, v.counts.kept);
    }
    assert!(
        plan.views.iter().any(|v| v.q != ready(&w)),
        "the arm never left its start"
    );
}

/// Discounted weights, held as the site's weights times a scale and a
/// window of their own, are the dense computation's voxel by voxel (every
/// weight of the base scaled, then each count's discount applied in turn),
/// and so is their largest weight: under both weightings, for counts
/// empty, clustered, spread over the whole site, unsorted, repeated and
/// out of range, and discounted twice over.
#[test]
fn discounted_weights_are_the_dense_ones_voxel_by_voxel() {
    let dense = |of: &dyn Fn(u32) -> u64, n: u32, scale: u64, d: f64, counts: &[(u32, u32)]| {
        let mut w: Vec<u64> = (0..n).map(|id| of(id) * scale).collect();
        for &(id, k) in counts {
            if let Some(x) = w.get_mut(id as usize) {
                let f = (1.0 - d).powi(k as i32);
                *x = ((*x as f64 * f).round() as u64).max(1);
            }
        }
        let max = w.iter().copied().max().unwrap_or(1);
        (w, max)
    };
    let check = |got: &lhvp_plan::IgWeights, want: &(Vec<u64>, u64), what: &str| {
        for (id, &w) in want.0.iter().enumerate() {
            assert_eq!(got.of(id as u32), w, "{what}: id {id}");
        }
        let n = want.0.len() as u32;
        assert_eq!(
            (got.of(n), got.of(n + 7), got.of(u32::MAX)),
            (0, 0, 0),
            "{what}"
        );
        assert_eq!(got.max(), want.1, "{what}: the largest weight");
    };
    let mut rng = ChaCha8Rng::seed_from_u64(5);
    for layout in ["triangle", "linear"] {
        let w = world(layout);
        let n = w.grid.surface_count() as u32;
        for weighting in [
            lhvp_plan::IgWeighting::Voxels,
            lhvp_plan::IgWeighting::PerTarget,
        ] {
            let base = lhvp_plan::IgWeights::new(&w.grid, weighting);
            let of = |id: u32| base.of(id);
            let lo = rng.random_range(0..n);
            let cases: Vec<Vec<(u32, u32)>> = vec![
                Vec::new(),
                (lo..(lo + 300).min(n))
                    .map(|id| (id, rng.random_range(0..6)))
                    .collect(),
                (0..200)
                    .map(|_| (rng.random_range(0..n), rng.random_range(0..6)))
                    .collect(),
                // Unsorted, repeated, and beyond the surface ids (the
                // first past them among them).
                vec![
                    (n - 1, 2),
                    (3, 1),
                    (n + 4, 3),
                    (3, 2),
                    (n, 1),
                    (n / 2, 40),
                    (0, 1),
                ],
                // Every voxel of the site, so that the largest weight is
                // the window's.
                (0..n).map(|id| (id, 1 + id % 3)).collect(),
            ];
            for (i, counts) in cases.iter().enumerate() {
                let what = format!("{layout} {weighting:?} case {i}");
                let once = base.discounted(1024, 0.3, counts);
                let want = dense(&of, n, 1024, 0.3, counts);
                check(&once, &want, &what);
                // Discounted again: the first's weights, scaled and
                // discounted by other counts.
                let more: Vec<(u32, u32)> = (0..50)
                    .map(|_| (rng.random_range(0..n), rng.random_range(1..4)))
                    .collect();
                let twice = once.discounted(3, 0.5, &more);
                let of_once = |id: u32| want.0.get(id as usize).copied().unwrap_or(0);
                check(
                    &twice,
                    &dense(&of_once, n, 3, 0.5, &more),
                    &format!("{what}, twice"),
                );
            }
        }
    }
}

/// The unseen surface voxel nearest to a point, searched group by group,
/// is the one a scan of every surface voxel in id order finds (the first
/// strictly nearer one), with its centre: from points among the targets,
/// above them and far outside the grid, as the seen set fills; none once
/// every voxel is seen.
#[test]
fn the_nearest_unseen_voxel_is_the_full_scans() {
    let mut rng = ChaCha8Rng::seed_from_u64(8);
    for layout in ["triangle", "linear"] {
        let w = world(layout);
        let spec = w.grid.spec();
        let bound = lhvp_plan::IgBound::new(&w.grid, 1, 8);
        let n = w.grid.surface_count();
        let scan = |p: Vec3, seen: &SeenSet| {
            let mut best: Option<(f32, u32, Vec3)> = None;
            for (id, &v) in w.grid.surface_voxels().iter().enumerate() {
                if seen.contains(id as u32) {
                    continue;
                }
                let c = spec.center(v as usize);
                let d = c.distance_squared(p);
                if best.is_none_or(|(b, _, _)| d < b) {
                    best = Some((d, id as u32, c));
                }
            }
            best.map(|(_, id, c)| (id, c))
        };
        let centre = |id: usize| spec.center(w.grid.surface_voxels()[id] as usize);
        // How many unseen voxels are at the least distance from `p`, bit
        // for bit (a tie, which the lowest id wins).
        let nearest_count = |p: Vec3, seen: &SeenSet| {
            let d = |id: usize| centre(id).distance_squared(p);
            let unseen = (0..n).filter(|&id| !seen.contains(id as u32));
            let least = unseen.clone().map(d).fold(f32::INFINITY, f32::min);
            unseen.filter(|&id| d(id) == least).count()
        };
        let mut ties = 0;
        let mut seen = SeenSet::new(n);
        for round in 0..6 {
            for k in 0..60 {
                // A third of the points midway between two unseen
                // neighbours, where distances tie.
                let p = if k % 3 == 0 {
                    let a = rng.random_range(0..n);
                    let near: Vec<usize> = (0..n)
                        .filter(|&b| {
                            b != a
                                && !seen.contains(b as u32)
                                && (centre(a).distance(centre(b)) - spec.voxel_size_m).abs() < 1e-4
                        })
                        .collect();
                    match near.len() {
                        0 => centre(a),
                        count => (centre(a) + centre(near[rng.random_range(0..count)])) * 0.5,
                    }
                } else {
                    match rng.random_range(0..3) {
                        0 => Vec3::new(
                            rng.random_range(-6.0..6.0),
                            rng.random_range(-6.0..6.0),
                            rng.random_range(0.0..2.5),
                        ),
                        1 => Vec3::new(
                            rng.random_range(-3.0..3.0),
                            rng.random_range(-3.0..3.0),
                            8.0,
                        ),
                        _ => Vec3::new(rng.random_range(-80.0..80.0), 60.0, -20.0),
                    }
                };
                let got = bound.nearest_unseen(&w.grid, p, &seen);
                assert_eq!(got, scan(p, &seen), "{layout}, round {round}, from {p}");
                ties += usize::from(nearest_count(p, &seen) > 1);
                assert!(got.is_some(), "{layout}: round {round} has unseen voxels");
            }
            // Most of what is left seen, region by region and at random.
            let cut = rng.random_range(0..n as u32);
            for id in 0..n as u32 {
                if (id < cut && round % 2 == 0) || rng.random_range(0..3) == 0 {
                    seen.insert(id);
                }
            }
            if round == 4 {
                // One voxel left unseen.
                let keep = rng.random_range(0..n as u32);
                seen = SeenSet::new(n);
                for id in 0..n as u32 {
                    if id != keep {
                        seen.insert(id);
                    }
                }
            }
        }
        for id in 0..n as u32 {
            seen.insert(id);
        }
        assert_eq!(
            bound.nearest_unseen(&w.grid, Vec3::ZERO, &seen),
            None,
            "{layout}"
        );
        eprintln!("{layout}: {ties} points with a tie for the nearest");
        assert!(
            ties >= 10,
            "{layout}: {ties} ties: the tie rule is not tried"
        );
    }
}
