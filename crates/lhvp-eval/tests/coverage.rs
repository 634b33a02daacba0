//! The exact-coverage evaluator on scenes whose answer is known: a camera
//! facing a plane captures its footprint grown by the registration
//! distance; a target behind an obstacle captures nothing; the registration
//! distance decides as defined; viewpoint images never capture more than
//! all images; threads do not change the result; what a frame captures is
//! what a brute-force search over every sample finds.

use glam::{Mat3, Quat, Vec3};
use lhvp_eval::{CameraFrame, CoverageSpec, Evaluator, Images, read_camera_poses};
use lhvp_world::{Camera, Scene, SceneSpec};

fn scene(assets: &str) -> Scene {
    let text = format!(
        "name = \"t\"\n{assets}\n[[path]]\nname = \"p\"\npoints_m = [[-2.0, 0.0], [2.0, 0.0]]\n"
    );
    let spec = SceneSpec::from_toml_str(&text).unwrap_or_else(|e| panic!("{e}"));
    Scene::build(&spec, &[]).unwrap_or_else(|e| panic!("{e}"))
}

fn boxed(name: &str, role: &str, y: f64, scale: [f64; 3]) -> String {
    format!(
        "[[asset]]\nname = \"{name}\"\nkind = \"box\"\nrole = \"{role}\"\nposition_m = [0.0, {y}]\nscale = [{}, {}, {}]\n",
        scale[0], scale[1], scale[2]
    )
}

fn camera() -> Camera {
    lhvp_io::load_robot(None)
        .unwrap_or_else(|e| panic!("{e}"))
        .camera
}

/// At (0, y, 1.5) looking along +y, image x along +x, image y down.
fn facing_y(y: f32) -> CameraFrame {
    CameraFrame {
        t_s: 0.0,
        position: Vec3::new(0.0, y, 1.5),
        rotation: Quat::from_mat3(&Mat3::from_cols(Vec3::X, -Vec3::Z, Vec3::Y)),
        viewpoint: true,
    }
}

fn spec(r: f32, stride: u32) -> CoverageSpec {
    CoverageSpec {
        registration_m: r,
        density_per_m2: 2000.0,
        pixel_stride: stride,
        sample_seed: 1,
    }
}

#[test]
fn a_camera_facing_a_plane_captures_its_footprint_grown_by_the_registration_distance() {
    // A 4 x 0.2 x 3 m slab; its front face at y = 1.9, 1 m from the camera.
    let s = scene(&boxed("slab", "target", 2.0, [4.0, 0.2, 3.0]));
    let cam = camera();
    let r = 0.05f64;
    let ev = Evaluator::new(&s, &cam, spec(r as f32, 2)).unwrap_or_else(|e| panic!("{e}"));
    let rep = ev.report(&[facing_y(0.9)], Images::All);
    // The footprint at 1 m, dilated by r; over the slab's visible area (all
    // faces but the one it stands on).
    let (w, h) = (
        cam.width_px as f64 / cam.fx as f64,
        cam.height_px as f64 / cam.fy as f64,
    );
    let area = 2.0 * 4.0 * 3.0 + 2.0 * 0.2 * 3.0 + 4.0 * 0.2;
    let expected = (w * h + 2.0 * r * (w + h) + std::f64::consts::PI * r * r) / area;
    let got = rep.per_asset[0].fraction;
    println!("facing a plane: {got:.4} captured, {expected:.4} expected");
    assert!(
        (got - expected).abs() < 0.05 * expected,
        "{got} vs {expected}"
    );
    assert_eq!(rep.frames, 1);
    assert_eq!((rep.mean, rep.max, rep.min), (got, got, got));
    // Twice as far: the footprint four times larger.
    let far = ev.report(&[facing_y(-0.1)], Images::All).per_asset[0].fraction;
    let expected_far =
        (4.0 * w * h + 2.0 * r * 2.0 * (w + h) + std::f64::consts::PI * r * r) / area;
    assert!(
        (far - expected_far).abs() < 0.05 * expected_far,
        "{far} vs {expected_far}"
    );
    // Beyond the far depth (3 m): nothing.
    let beyond = ev.report(&[facing_y(1.9 - 3.2)], Images::All);
    assert_eq!(beyond.per_asset[0].captured, 0);
}

#[test]
fn a_target_behind_an_obstacle_captures_nothing() {
    let open = scene(&boxed("slab", "target", 2.0, [4.0, 0.2, 3.0]));
    let hidden = scene(&format!(
        "{}{}",
        boxed("slab", "target", 2.0, [4.0, 0.2, 3.0]),
        boxed("wall", "obstacle", 1.4, [6.0, 0.1, 4.0])
    ));
    let cam = camera();
    let seen = Evaluator::new(&open, &cam, spec(0.05, 4)).unwrap_or_else(|e| panic!("{e}"));
    let blocked = Evaluator::new(&hidden, &cam, spec(0.05, 4)).unwrap_or_else(|e| panic!("{e}"));
    assert!(seen.report(&[facing_y(0.9)], Images::All).per_asset[0].captured > 500);
    let rep = blocked.report(&[facing_y(0.9)], Images::All);
    assert_eq!(rep.per_asset.len(), 1, "obstacles are not targets");
    assert_eq!(rep.per_asset[0].captured, 0);
    assert_eq!(rep.mean, 0.0);
}

#[test]
fn the_registration_distance_decides_as_defined() {
    // A sheet whose front face is 5 cm in front of the target's face: the
    // camera sees only the sheet, 5 cm from the target's samples.
    let s = scene(&format!(
        "{}{}",
        boxed("slab", "target", 2.0, [4.0, 0.2, 3.0]),
        boxed("sheet", "obstacle", 1.855, [6.0, 0.01, 4.0])
    ));
    let cam = camera();
    let at = |r: f32| {
        Evaluator::new(&s, &cam, spec(r, 4))
            .unwrap_or_else(|e| panic!("{e}"))
            .report(&[facing_y(0.9)], Images::All)
            .per_asset[0]
            .captured
    };
    let (inside, outside) = (at(0.055), at(0.045));
    println!("behind a sheet 5 cm in front: {inside} captured at r = 5.5 cm, {outside} at 4.5 cm");
    assert!(inside > 300, "{inside}");
    assert_eq!(outside, 0);
}

#[test]
fn bad_settings_and_bad_rows_are_refused_by_name() {
    let s = scene(&boxed("slab", "target", 2.0, [4.0, 0.2, 3.0]));
    let cam = camera();
    for (bad, name) in [
        (
            CoverageSpec {
                registration_m: 0.0,
                ..CoverageSpec::default()
            },
            "registration_m",
        ),
        (
            CoverageSpec {
                density_per_m2: f32::NAN,
                ..CoverageSpec::default()
            },
            "density_per_m2",
        ),
        (
            CoverageSpec {
                pixel_stride: 0,
                ..CoverageSpec::default()
            },
            "pixel_stride",
        ),
    ] {
        let e = Evaluator::new(&s, &cam, bad)
            .err()
            .map(|e| e.to_string())
            .unwrap_or_default();
        assert!(e.contains(name) && e.contains("allowed"), "{e}");
    }
    let obstacles = scene(&boxed("wall", "obstacle", 2.0, [4.0, 0.2, 3.0]));
    assert!(Evaluator::new(&obstacles, &cam, CoverageSpec::default()).is_err());
    let h = lhvp_eval::coverage::CAMERA_POSES_HEADER;
    for (text, needle) in [
        ("t,x\n".to_string(), "line 1"),
        (format!("{h}\n0,1,2,3,1,0,0,0\n"), "line 2: 8 fields"),
        (
            format!("{h}\n0,1,2,3,1,0,0,0,1\n0,1,2,x,1,0,0,0,1\n"),
            "line 3",
        ),
        (format!("{h}\n0,1,2,3,2,0,0,0,1\n"), "norm"),
        (format!("{h}\n0,1,NaN,3,1,0,0,0,1\n"), "not finite"),
    ] {
        let e = read_camera_poses(&text)
            .err()
            .map(|e| e.to_string())
            .unwrap_or_default();
        assert!(e.contains(needle), "`{needle}` missing from `{e}`");
    }
}

/// On a real (short) simulated patrol: viewpoint images capture no more
/// than all images, of every asset; and one thread or many give the same.
#[test]
fn on_a_patrol_viewpoint_images_capture_no_more_than_all_and_threads_do_not_matter() {
    use lhvp_runtime::patrol::{Patrol, PatrolSpec};
    use lhvp_runtime::sim::SimConfig;
    let mut patrol = Patrol::load(&PatrolSpec {
        scene: "triangle".into(),
        path: "zigzag".into(),
        ..PatrolSpec::default()
    })
    .unwrap_or_else(|e| panic!("{e}"));
    patrol.params.max_candidates = 100;
    patrol.path = patrol.path.truncated(4.0 * patrol.params.spacing_m());
    let dir = std::env::temp_dir().join(format!("lhvp-eval-cov-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    lhvp_runtime::run_folder::sim_to_folder(&patrol, &SimConfig::default(), &dir)
        .unwrap_or_else(|e| panic!("{e}"));
    let text =
        std::fs::read_to_string(dir.join("camera_poses.csv")).unwrap_or_else(|e| panic!("{e}"));
    let frames = read_camera_poses(&text).unwrap_or_else(|e| panic!("{e}"));
    let views = frames.iter().filter(|f| f.viewpoint).count();
    assert!(
        views >= 3 && frames.len() > 10 * views,
        "{views} of {}",
        frames.len()
    );
    let ev = Evaluator::new(&patrol.scene.scene, &patrol.robot.camera, spec(0.05, 8))
        .unwrap_or_else(|e| panic!("{e}"));
    let all = ev.report(&frames, Images::All);
    let vp = ev.report(&frames, Images::Viewpoints);
    assert_eq!(vp.frames, views);
    for (a, v) in all.per_asset.iter().zip(&vp.per_asset) {
        assert!(
            v.captured <= a.captured,
            "{}: {} > {}",
            a.name,
            v.captured,
            a.captured
        );
    }
    assert!(
        all.mean > vp.mean && vp.mean > 0.0,
        "{} vs {}",
        all.mean,
        vp.mean
    );
    let with = |n: usize| {
        rayon::ThreadPoolBuilder::new()
            .num_threads(n)
            .build()
            .unwrap_or_else(|e| panic!("{e}"))
            .install(|| ev.captured(&frames, Images::All))
    };
    assert!(
        with(1) == with(3),
        "the thread count changed what was captured"
    );
    // One pass gives what the three separate ones give, for any thread
    // count.
    let one_pass = |n: usize| {
        rayon::ThreadPoolBuilder::new()
            .num_threads(n)
            .build()
            .unwrap_or_else(|e| panic!("{e}"))
            .install(|| ev.measure(&frames, 1.0))
    };
    let m = one_pass(3);
    assert_eq!(m, one_pass(1));
    assert!(m.all == with(1), "measure: all images differ");
    assert!(m.viewpoints == ev.captured(&frames, Images::Viewpoints));
    assert_eq!(m.over_time, ev.over_time(&frames, Images::All, 1.0));
    assert!(m.over_time.len() >= 5, "{} points", m.over_time.len());
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn coverage_over_time_rises_to_the_whole_and_the_gaze_meets_the_plane() {
    let s = scene(&boxed("slab", "target", 2.0, [4.0, 0.2, 3.0]));
    let cam = camera();
    let ev = Evaluator::new(&s, &cam, spec(0.05, 8)).unwrap_or_else(|e| panic!("{e}"));
    // The camera slides along the slab, 1 m from it, for 4 s at 10 Hz.
    let frames: Vec<CameraFrame> = (0..40)
        .map(|k| CameraFrame {
            t_s: 0.1 * k as f64,
            position: Vec3::new(-1.5 + 0.075 * k as f32, 0.9, 1.5),
            ..facing_y(0.9)
        })
        .collect();
    let curve = ev.over_time(&frames, Images::All, 1.0);
    assert_eq!(curve.len(), 5, "{curve:?}");
    assert!(
        curve
            .windows(2)
            .all(|w| w[1].1 >= w[0].1 && w[1].0 > w[0].0),
        "{curve:?}"
    );
    let whole = ev.report(&frames, Images::All).mean;
    assert_eq!(curve.last().map(|c| c.1), Some(whole));
    assert!(curve[0].1 < whole / 2.0);
    let hit = ev
        .gaze_hit(&facing_y(0.9))
        .unwrap_or_else(|| panic!("no hit"));
    assert!(
        (hit.y - 1.9).abs() < 1e-4 && hit.x.abs() < 1e-4 && (hit.z - 1.5).abs() < 1e-4,
        "{hit}"
    );
    assert!(
        ev.gaze_hit(&facing_y(1.9 - 3.2)).is_none(),
        "beyond the far depth"
    );
}

#[test]
fn a_camera_looking_down_has_the_footprint_of_its_frustum_on_the_floor() {
    // Nothing but the floor under the camera (the slab stands 3 m away).
    let s = scene(&boxed("slab", "target", 3.0, [1.0, 0.2, 1.0]));
    let cam = camera();
    let ev = Evaluator::new(&s, &cam, spec(0.05, 8)).unwrap_or_else(|e| panic!("{e}"));
    let h = 1.2f32;
    // Optical z down, image x along +x, image y along −y.
    let down = CameraFrame {
        t_s: 0.0,
        position: Vec3::new(0.5, -0.5, h),
        rotation: Quat::from_mat3(&Mat3::from_cols(Vec3::X, -Vec3::Y, -Vec3::Z)),
        viewpoint: true,
    };
    let n = 10;
    let hull = ev.footprint(&down, n);
    // A rectangle (the rays along its edges may leave points a rounding
    // error off its sides).
    assert!(hull.len() >= 4, "{hull:?}");
    // The outermost rays are those through the centres of the outer cells
    // of the n×n grid: the hull spans (n − 1)/n of the image each way.
    let k = (n - 1) as f64 / n as f64;
    let w = k * cam.width_px as f64 / cam.fx as f64 * h as f64;
    let d = k * cam.height_px as f64 / cam.fy as f64 * h as f64;
    let xs = hull.iter().map(|p| p[0]);
    let ys = hull.iter().map(|p| p[1]);
    let (x0, x1) = xs.fold((f64::MAX, f64::MIN), |(a, b), x| (a.min(x), b.max(x)));
    let (y0, y1) = ys.fold((f64::MAX, f64::MIN), |(a, b), y| (a.min(y), b.max(y)));
    assert!((x1 - x0 - w).abs() < 1e-3 * w, "{} vs {w}", x1 - x0);
    assert!((y1 - y0 - d).abs() < 1e-3 * d, "{} vs {d}", y1 - y0);
    assert!(((x0 + x1) / 2.0 - 0.5).abs() < 0.05 && ((y0 + y1) / 2.0 + 0.5).abs() < 0.05);
    // Counter-clockwise.
    let area2: f64 = (0..hull.len())
        .map(|i| {
            let (a, b) = (hull[i], hull[(i + 1) % hull.len()]);
            a[0] * b[1] - a[1] * b[0]
        })
        .sum();
    assert!((area2 / 2.0 - w * d).abs() < 1e-2 * w * d, "{area2}");
    // Higher than the far depth: no footprint.
    let high = CameraFrame {
        position: Vec3::new(0.5, -0.5, cam.depth_max_m + 0.5),
        ..down
    };
    assert!(ev.footprint(&high, n).is_empty());
}

#[test]
fn the_convex_hull_drops_inner_and_collinear_points() {
    let pts = vec![
        [0.0, 0.0],
        [1.0, 0.0],
        [2.0, 0.0],
        [2.0, 2.0],
        [1.0, 1.0],
        [0.0, 2.0],
        [0.5, 1.5],
        [2.0, 2.0],
    ];
    assert_eq!(
        lhvp_eval::coverage::convex_hull(pts),
        vec![[0.0, 0.0], [2.0, 0.0], [2.0, 2.0], [0.0, 2.0]]
    );
    assert!(lhvp_eval::coverage::convex_hull(vec![[0.0, 0.0], [1.0, 1.0], [2.0, 2.0]]).is_empty());
}

#[test]
fn what_a_frame_captures_is_every_sample_within_r_of_a_hit_found_by_brute_force() {
    // The evaluator looks samples up by cell; here every hit is checked
    // against every sample. Boxes off the grid, cameras at odd poses, radii
    // that are not round numbers: the cell boundaries fall everywhere.
    let s = scene(&format!(
        "{}{}{}",
        boxed("a", "target", 1.37, [1.3, 0.4, 1.1]),
        boxed("b", "target", 2.61, [0.7, 0.9, 1.9]),
        boxed("wall", "obstacle", 3.4, [5.0, 0.1, 3.0]),
    ));
    let cam = camera();
    let frames: Vec<CameraFrame> = (0..6)
        .map(|k| {
            let k = k as f32;
            let yaw = Quat::from_rotation_z(0.31 * k - 0.8);
            let pitch = Quat::from_rotation_x(-0.17 * k);
            CameraFrame {
                t_s: f64::from(k),
                position: Vec3::new(0.23 * k - 0.61, -0.37 + 0.05 * k, 0.7 + 0.19 * k),
                rotation: yaw
                    * pitch
                    * Quat::from_mat3(&Mat3::from_cols(Vec3::X, -Vec3::Z, Vec3::Y)),
                viewpoint: true,
            }
        })
        .collect();
    let exact = lhvp_world::ExactScene::new(&s);
    for (r, stride) in [(0.05f32, 16u32), (0.0731, 12), (0.137, 20)] {
        let sp = CoverageSpec {
            density_per_m2: 400.0,
            ..spec(r, stride)
        };
        let ev = Evaluator::new(&s, &cam, sp).unwrap_or_else(|e| panic!("{e}"));
        let samples = lhvp_world::SurfaceSamples::new(&s, sp.density_per_m2, sp.sample_seed);
        let mut want = vec![false; samples.points.len()];
        for f in &frames {
            // Pixel centres of every stride-th row and column, the first at
            // the middle of its stride block.
            let half = 0.5 * stride as f32;
            let mut v = half;
            while v < cam.height_px as f32 {
                let mut u = half;
                while u < cam.width_px as f32 {
                    let d =
                        Vec3::new((u - cam.cx) / cam.fx, (v - cam.cy) / cam.fy, 1.0).normalize();
                    if let Some(h) = exact.cast(f.position, f.rotation * d, cam.depth_max_m)
                        && h.distance_m >= cam.depth_min_m
                    {
                        for (w, p) in want.iter_mut().zip(&samples.points) {
                            *w |= (*p - h.point).length_squared() <= r * r;
                        }
                    }
                    u += stride as f32;
                }
                v += stride as f32;
            }
        }
        let got = ev.captured(&frames, Images::All);
        let n = want.iter().filter(|w| **w).count();
        println!(
            "r = {r} m, every {stride} px: {n} of {} captured",
            want.len()
        );
        assert!(n > 50, "the frames see the targets: {n}");
        assert_eq!(got, want, "r = {r} m, every {stride} px");
    }
}

/// What the evaluator says of itself: its settings as given, its samples as
/// many as the density over the target's area, its rays one per stride
/// of the image in each direction.
#[test]
fn the_evaluator_reports_its_settings_samples_and_rays() {
    let s = scene(&boxed("slab", "target", 2.0, [4.0, 0.2, 3.0]));
    let cam = camera();
    for stride in [2, 5] {
        let sp = spec(0.05, stride);
        let ev = Evaluator::new(&s, &cam, sp).unwrap_or_else(|e| panic!("{e}"));
        assert_eq!(ev.spec(), &sp);
        let per_axis = |n: u32| n.div_ceil(stride) as usize;
        assert_eq!(
            ev.rays_per_frame(),
            per_axis(cam.width_px) * per_axis(cam.height_px),
            "stride {stride}"
        );
        // Every face of the box.
        let area = 2.0 * (4.0 * 3.0 + 0.2 * 3.0 + 4.0 * 0.2);
        let n = ev.sample_count() as f64;
        assert!(
            (n - 2000.0 * area).abs() < 0.02 * 2000.0 * area,
            "{n} samples on {area} m²"
        );
    }
}

/// A surface nearer than the camera's near depth is not observed; the same
/// surface within the depth range is.
#[test]
fn nothing_nearer_than_the_near_depth_is_captured() {
    let s = scene(&boxed("slab", "target", 2.0, [4.0, 0.2, 3.0]));
    let cam = camera();
    assert!(cam.depth_min_m > 0.02, "{}", cam.depth_min_m);
    let ev = Evaluator::new(&s, &cam, spec(0.01, 8)).unwrap_or_else(|e| panic!("{e}"));
    // The front face is at y = 1.9.
    let near = ev.report(&[facing_y(1.9 - 0.5 * cam.depth_min_m)], Images::All);
    assert_eq!(near.per_asset[0].captured, 0, "inside the near depth");
    let within = ev.report(&[facing_y(1.9 - 2.0 * cam.depth_min_m)], Images::All);
    assert!(within.per_asset[0].captured > 0);
}

/// Two targets, one seen: each asset's own sample count, the mean over
/// both, and the rays cast, all as defined.
#[test]
fn the_report_counts_each_target_alone_and_means_over_targets() {
    let s = scene(&format!(
        "{}{}",
        boxed("front", "target", 2.0, [4.0, 0.2, 3.0]),
        boxed("back", "target", -3.0, [1.0, 0.2, 1.0])
    ));
    let cam = camera();
    let ev = Evaluator::new(&s, &cam, spec(0.05, 8)).unwrap_or_else(|e| panic!("{e}"));
    let frames = [facing_y(0.9), facing_y(0.8)];
    let rep = ev.report(&frames, Images::All);
    assert_eq!(rep.per_asset.len(), 2);
    let (a, b) = (&rep.per_asset[0], &rep.per_asset[1]);
    assert_eq!(
        (a.samples + b.samples) as usize,
        ev.sample_count(),
        "{a:?} {b:?}"
    );
    // 2000 per m² over each box's faces.
    let area = |x: f64, y: f64, z: f64| 2.0 * (x * y + y * z + x * z);
    assert!((f64::from(b.samples) - 2000.0 * area(1.0, 0.2, 1.0)).abs() < 100.0);
    assert!(a.captured > 0 && b.captured == 0, "{a:?} {b:?}");
    assert_eq!(a.fraction, f64::from(a.captured) / f64::from(a.samples));
    assert_eq!(rep.mean, (a.fraction + b.fraction) / 2.0);
    assert_eq!((rep.max, rep.min), (a.fraction, 0.0));
    assert_eq!(rep.rays, 2 * ev.rays_per_frame() as u64);
}

/// The footprint leaves out hits nearer than the near depth, as the
/// capture does.
#[test]
fn the_footprint_leaves_out_what_is_nearer_than_the_near_depth() {
    // Looking down at the floor (the slab stands 3 m away).
    let s = scene(&boxed("slab", "target", 3.0, [1.0, 0.2, 1.0]));
    let cam = camera();
    let ev = Evaluator::new(&s, &cam, spec(0.05, 8)).unwrap_or_else(|e| panic!("{e}"));
    let down = |h: f32| CameraFrame {
        t_s: 0.0,
        position: Vec3::new(0.5, -0.5, h),
        rotation: Quat::from_mat3(&Mat3::from_cols(Vec3::X, -Vec3::Y, -Vec3::Z)),
        viewpoint: true,
    };
    assert!(ev.footprint(&down(0.5 * cam.depth_min_m), 8).is_empty());
    assert!(ev.footprint(&down(2.0 * cam.depth_min_m), 8).len() >= 4);
}

/// Three points that span a triangle are their own hull.
#[test]
fn a_triangle_is_its_own_hull() {
    let hull = lhvp_eval::coverage::convex_hull(vec![[0.0, 0.0], [2.0, 0.0], [0.0, 1.0]]);
    assert_eq!(hull.len(), 3, "{hull:?}");
    for p in [[0.0, 0.0], [2.0, 0.0], [0.0, 1.0]] {
        assert!(hull.contains(&p), "{hull:?}");
    }
}
