//! Every kind of bad input is a clear error that names the file, the key or
//! element, and what is allowed — never a panic.

use std::path::Path;

use lhvp_tests::{Scratch, repo_root, scratch_dir, write_files};

/// The Spot robot files copied into a fresh folder, with `edits` applied as
/// (file, from, to) replacements; returns the robot.toml path.
fn spot_with(tag: &str, edits: &[(&str, &str, &str)]) -> Scratch {
    let dir = scratch_dir(tag);
    for f in ["robot.toml", "robot.urdf", "limits.toml", "camera.toml"] {
        let mut text = std::fs::read_to_string(repo_root().join("hw/spot").join(f))
            .unwrap_or_else(|e| panic!("{f}: {e}"));
        for (file, from, to) in edits {
            if *file == f {
                assert!(text.contains(from), "fixture edit: `{from}` not in {f}");
                text = text.replacen(from, to, 1);
            }
        }
        std::fs::write(dir.join(f), text).unwrap_or_else(|e| panic!("{e}"));
    }
    dir.file("robot.toml")
}

/// Load, expect an error, and check it names `file` and says every one of `needles`.
fn robot_err(path: &Path, file: &str, needles: &[&str]) {
    match lhvp_io::load_robot(Some(path)) {
        Ok(_) => panic!(
            "{}: loaded, expected an error naming {file} and {needles:?}",
            path.display()
        ),
        Err(e) => {
            let msg = e.to_string();
            assert!(
                e.file.ends_with(file),
                "error names {} instead of {file}: {msg}",
                e.file
            );
            for n in needles {
                assert!(msg.contains(n), "`{n}` missing from: {msg}");
            }
        }
    }
}

#[test]
fn the_shipped_robots_load() {
    let load = |p: Option<&std::path::Path>| {
        lhvp_io::load_robot(p).unwrap_or_else(|e| panic!("{p:?}: {e}"))
    };
    let names = |r: &lhvp_io::LoadedRobot| -> Vec<String> {
        r.robot
            .chain
            .joints()
            .iter()
            .map(|j| j.name.clone())
            .collect()
    };
    let spot_joints = [
        "arm_sh0", "arm_sh1", "arm_el0", "arm_el1", "arm_wr0", "arm_wr1",
    ];
    // The built-in Spot and the one on disk are the same robot, with the
    // values of its files: the URDF's position limits, limits.toml's
    // dynamics, camera.toml's rate.
    let builtin = load(None);
    let disk = load(Some(&repo_root().join("hw/spot/robot.toml")));
    for r in [&builtin, &disk] {
        assert_eq!(names(r), spot_joints);
        assert_eq!(r.robot.limits[0].lower, -2.61799);
        assert_eq!(r.robot.limits[3].upper, 2.79253);
        assert_eq!(r.robot.limits[1].dynamics.max_jerk, 10.0);
        assert_eq!(r.robot.limits[5].dynamics.max_velocity, 1.5);
        assert_eq!(r.collision_margin_m, 0.05);
    }
    assert_eq!(builtin.camera_rate_hz, disk.camera_rate_hz);
    let ur5e = load(Some(&repo_root().join("hw/ur5e/robot.toml")));
    assert_eq!(ur5e.robot.dof(), 6);
    assert!(
        names(&ur5e)
            .iter()
            .all(|n| !spot_joints.contains(&n.as_str()))
    );
    // The fixture itself loads, as the Spot it copies.
    assert_eq!(names(&load(Some(&spot_with("ok", &[])))), spot_joints);
}

#[test]
fn missing_robot_config() {
    let p = scratch_dir("missing").file("robot.toml");
    robot_err(&p, "robot.toml", &["cannot read"]);
}

#[test]
fn a_robot_folder_stands_for_its_robot_toml() {
    let dir = repo_root().join("hw/ur5e");
    let (by_dir, by_file) = match (
        lhvp_io::load_robot(Some(&dir)),
        lhvp_io::load_robot(Some(&dir.join(lhvp_io::ROBOT_FILE))),
    ) {
        (Ok(d), Ok(f)) => (d, f),
        (d, f) => panic!("hw/ur5e: {:?} / {:?}", d.err(), f.err()),
    };
    assert_eq!(by_dir.files, by_file.files);
    assert!(by_dir.files[0].ends_with("hw/ur5e/robot.toml"));
    assert_eq!(by_dir.robot.limits, by_file.robot.limits);
    assert_eq!(by_dir.robot.poses, by_file.robot.poses);
    // A folder without one is an error that names the file looked for.
    let empty = scratch_dir("robot-folder-without-config");
    let looked_for = empty.join(lhvp_io::ROBOT_FILE).display().to_string();
    robot_err(&empty, &looked_for, &["cannot read"]);
}

#[test]
fn malformed_and_unknown_keys_in_robot_config() {
    let p = spot_with(
        "malformed",
        &[(
            "robot.toml",
            "base_link = \"base_link\"",
            "base_link = base_link\"",
        )],
    );
    robot_err(&p, "robot.toml", &["base_link"]);
    let p = spot_with(
        "unknown-key",
        &[("robot.toml", "tip_link", "colour = 3\ntip_link")],
    );
    robot_err(&p, "robot.toml", &["unknown field `colour`", "urdf"]);
    let p = spot_with(
        "margin",
        &[("robot.toml", "margin_m = 0.05", "margin_m = -0.2")],
    );
    robot_err(&p, "robot.toml", &["collision.margin_m", "0 ..= 1"]);
    let p = spot_with(
        "footprint",
        &[(
            "robot.toml",
            "footprint_m = [1.10, 0.50]",
            "footprint_m = [1.10, 0.0]",
        )],
    );
    robot_err(&p, "robot.toml", &["base.footprint_m"]);
}

#[test]
fn missing_and_malformed_urdf() {
    let p = spot_with(
        "no-urdf",
        &[(
            "robot.toml",
            "urdf = \"robot.urdf\"",
            "urdf = \"nope.urdf\"",
        )],
    );
    robot_err(&p, "nope.urdf", &["cannot read"]);
    let p = spot_with(
        "bad-urdf",
        &[(
            "robot.urdf",
            "<robot name=\"spot_with_arm\">",
            "<robot name=\"spot_with_arm\"><link>",
        )],
    );
    robot_err(&p, "robot.urdf", &["invalid URDF"]);
}

#[test]
fn unknown_link_names() {
    let p = spot_with(
        "tip",
        &[(
            "robot.toml",
            "tip_link = \"hand_camera_optical\"",
            "tip_link = \"hand\"",
        )],
    );
    robot_err(
        &p,
        "robot.toml",
        &["tip_link `hand` is not a link", "hand_camera_optical"],
    );
    let p = spot_with(
        "base",
        &[(
            "robot.toml",
            "base_link = \"base_link\"",
            "base_link = \"torso\"",
        )],
    );
    robot_err(&p, "robot.toml", &["base_link `torso`"]);
    // Base below the tip is no chain.
    let p = spot_with(
        "reversed",
        &[(
            "robot.toml",
            "base_link = \"base_link\"",
            "base_link = \"front_left_hip\"",
        )],
    );
    robot_err(&p, "robot.toml", &["no chain of joints"]);
}

#[test]
fn mimic_and_unsupported_joints_are_rejected() {
    let p = spot_with(
        "mimic",
        &[(
            "robot.urdf",
            "<axis xyz=\"0 1 0\"/>\n    <limit lower=\"0\"",
            "<axis xyz=\"0 1 0\"/><mimic joint=\"arm_sh1\" multiplier=\"-1\"/>\n    <limit lower=\"0\"",
        )],
    );
    robot_err(&p, "robot.urdf", &["arm_el0", "mimic"]);
    let p = spot_with(
        "planar",
        &[(
            "robot.urdf",
            "<joint name=\"arm_el1\" type=\"revolute\">",
            "<joint name=\"arm_el1\" type=\"planar\">",
        )],
    );
    robot_err(&p, "robot.urdf", &["arm_el1", "planar", "allowed"]);
    let p = spot_with(
        "axis",
        &[(
            "robot.urdf",
            "<axis xyz=\"1 0 0\"/>\n    <limit lower=\"-2.79253\"",
            "<axis xyz=\"0 0 0\"/>\n    <limit lower=\"-2.79253\"",
        )],
    );
    robot_err(&p, "robot.urdf", &["arm_el1", "axis"]);
    let p = spot_with(
        "limits-order",
        &[(
            "robot.urdf",
            "lower=\"-2.79253\" upper=\"2.79253\"",
            "lower=\"2.79253\" upper=\"-2.79253\"",
        )],
    );
    robot_err(&p, "robot.urdf", &["arm_el1", "lower <= upper"]);
}

#[test]
fn bad_limits_file() {
    let p = spot_with(
        "limits-key",
        &[("limits.toml", "max_velocity_rps = 1.0", "max_speed = 1.0")],
    );
    robot_err(&p, "limits.toml", &["unknown field `max_speed`"]);
    let p = spot_with(
        "limits-range",
        &[(
            "limits.toml",
            "max_velocity_rps = 1.0",
            "max_velocity_rps = -1.0",
        )],
    );
    robot_err(&p, "limits.toml", &["arm_sh0", "max_velocity", "> 0"]);
    let p = spot_with(
        "limits-missing",
        &[("limits.toml", "[joint.arm_wr1]", "[joint.arm_wr1_typo]")],
    );
    robot_err(&p, "limits.toml", &["arm_wr1_typo", "not in the chain"]);
    let p = spot_with(
        "no-limits",
        &[(
            "robot.toml",
            "limits = \"limits.toml\"",
            "limits = \"gone.toml\"",
        )],
    );
    robot_err(&p, "gone.toml", &["cannot read"]);
}

#[test]
fn a_joint_without_limits_is_named() {
    let dir = scratch_dir("limits-absent");
    for f in ["robot.toml", "robot.urdf", "camera.toml"] {
        let text = std::fs::read_to_string(repo_root().join("hw/spot").join(f)).unwrap_or_default();
        std::fs::write(dir.join(f), text).unwrap_or_else(|e| panic!("{e}"));
    }
    let limits =
        std::fs::read_to_string(repo_root().join("hw/spot/limits.toml")).unwrap_or_default();
    let cut = limits.find("[joint.arm_wr1]").unwrap_or(limits.len());
    std::fs::write(dir.join("limits.toml"), &limits[..cut]).unwrap_or_else(|e| panic!("{e}"));
    robot_err(
        &dir.join("robot.toml"),
        "limits.toml",
        &["arm_wr1", "[joint.arm_wr1]"],
    );
}

#[test]
fn bad_camera_file() {
    let p = spot_with(
        "hfov",
        &[("camera.toml", "hfov_deg = 60.2", "hfov_deg = 200.0")],
    );
    robot_err(&p, "camera.toml", &["hfov_deg", "200"]);
    let p = spot_with(
        "depth",
        &[("camera.toml", "depth_max_m = 3.0", "depth_max_m = 0.05")],
    );
    robot_err(&p, "camera.toml", &["depth_max_m"]);
    let p = spot_with(
        "downsample",
        &[("camera.toml", "ray_downsample = 10", "ray_downsample = 0")],
    );
    robot_err(&p, "camera.toml", &["ray_downsample"]);
    let p = spot_with(
        "cam-key",
        &[("camera.toml", "width_px = 640", "width_px = 640\nfocus = 1")],
    );
    robot_err(&p, "camera.toml", &["unknown field `focus`"]);
}

#[test]
fn bad_poses_and_capsules() {
    let p = spot_with(
        "pose-range",
        &[(
            "robot.toml",
            "stow = [0.0, -3.1, 3.1,",
            "stow = [0.0, -3.1, 3.5,",
        )],
    );
    robot_err(
        &p,
        "robot.toml",
        &["pose `stow`", "arm_el0", "outside its limits"],
    );
    let p = spot_with(
        "pose-len",
        &[(
            "robot.toml",
            "stow = [0.0, -3.1, 3.1, 0.0, 0.0, 0.0]",
            "stow = [0.0, -3.1]",
        )],
    );
    robot_err(&p, "robot.toml", &["pose `stow`", "2 values", "6 joints"]);
    let p = spot_with(
        "capsule",
        &[("robot.toml", "link = \"arm_tool\"", "link = \"body\"")],
    );
    robot_err(
        &p,
        "robot.toml",
        &["collision capsule link `body`", "arm_tool"],
    );
    let p = spot_with(
        "capsule-r",
        &[("robot.toml", "radius_m = 0.04", "radius_m = 0.0")],
    );
    robot_err(&p, "robot.toml", &["arm_tool", "radius_m", "(0, 2] m"]);
    let p = spot_with(
        "box-size",
        &[(
            "robot.urdf",
            "<box size=\"0.18 0.09 0.07\"/>",
            "<box size=\"0.18 -0.09 0.07\"/>",
        )],
    );
    robot_err(&p, "robot.urdf", &["arm_link_wr1", "box size y"]);
    let p = spot_with(
        "mesh-collision",
        &[(
            "robot.urdf",
            "<geometry><cylinder radius=\"0.045\" length=\"0.34\"/></geometry>",
            "<geometry><mesh filename=\"upper_arm.stl\"/></geometry>",
        )],
    );
    // A mesh the URDF names and no file holds: the link, the file, why.
    robot_err(
        &p,
        "robot.urdf",
        &[
            "arm_link_sh1",
            "collision mesh `upper_arm.stl`",
            "cannot read",
        ],
    );
    let mesh = |tag: &str, name: &str, extra: &str| {
        spot_with(
            tag,
            &[
                (
                    "robot.urdf",
                    "<geometry><cylinder radius=\"0.045\" length=\"0.34\"/></geometry>",
                    &format!("<geometry><mesh filename=\"{name}\"/></geometry>"),
                ),
                ("robot.toml", "[base]", &format!("{extra}\n[base]")),
            ],
        )
    };
    let p = mesh("mesh-pkg", "package://nope/arm.stl", "");
    robot_err(
        &p,
        "robot.urdf",
        &[
            "arm_link_sh1",
            "package `nope`",
            "[packages]",
            "ROS_PACKAGE_PATH",
        ],
    );
    let p = mesh("mesh-ply", "arm.ply", "");
    std::fs::write(p.with_file_name("arm.ply"), "ply").unwrap_or_else(|e| panic!("{e}"));
    robot_err(
        &p,
        "robot.urdf",
        &["arm_link_sh1", "arm.ply", "STL, OBJ and DAE"],
    );
    let p = mesh("mesh-flat", "flat.obj", "");
    std::fs::write(
        p.with_file_name("flat.obj"),
        "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 1 1 0\nf 1 2 3\nf 2 4 3\n",
    )
    .unwrap_or_else(|e| panic!("{e}"));
    robot_err(
        &p,
        "robot.urdf",
        &["arm_link_sh1", "flat.obj", "no solid convex hull"],
    );
    let p = mesh("mesh-garbage", "bad.stl", "");
    std::fs::write(p.with_file_name("bad.stl"), [0u8; 90]).unwrap_or_else(|e| panic!("{e}"));
    robot_err(&p, "robot.urdf", &["arm_link_sh1", "bad.stl"]);
    // And one that resolves through [packages]: the link's shape is the
    // mesh's convex hull, scaled as the URDF says.
    let p = mesh(
        "mesh-ok",
        "package://mine/meshes/box.obj\" scale=\"0.5 0.5 0.5",
        "[packages]\nmine = \"pkg\"\n",
    );
    let dir = p.with_file_name("pkg").join("meshes");
    std::fs::create_dir_all(&dir).unwrap_or_else(|e| panic!("{e}"));
    let mut obj = String::new();
    for i in 0..8 {
        let c = |b: usize| if i >> b & 1 == 1 { 0.2 } else { -0.2 };
        obj.push_str(&format!("v {} {} {}\n", c(0), c(1), c(2)));
    }
    obj.push_str("f 1 2 4\nf 5 6 8\nf 1 5 7\nf 3 4 8\n");
    std::fs::write(dir.join("box.obj"), obj).unwrap_or_else(|e| panic!("{e}"));
    let r = lhvp_io::load_robot(Some(&p)).unwrap_or_else(|e| panic!("{e}"));
    let shapes = r.robot.collision.shapes();
    let sh1 = r
        .robot
        .chain
        .link_index("arm_link_sh1")
        .unwrap_or_else(|| panic!("no arm_link_sh1"));
    let hull = shapes
        .iter()
        .find(|s| s.link == sh1)
        .unwrap_or_else(|| panic!("no shape for arm_link_sh1"));
    match &hull.shape {
        lhvp_kin::CollisionShape::ConvexHull { points, .. } => {
            assert_eq!(points.len(), 8);
            assert!(
                points.iter().all(|p| p.amax() > 0.099 && p.amax() < 0.101),
                "{points:?}"
            );
        }
        other => panic!("{other:?}"),
    }
}

#[test]
fn a_bad_mount_is_named() {
    let p = spot_with(
        "mount-clash",
        &[(
            "robot.toml",
            "[base]",
            "[mount]\nframe = \"body\"\nxyz = [0.0, 0.0, 0.5]\n\n[base]",
        )],
    );
    robot_err(&p, "robot.toml", &["mount", "`body`", "already a link"]);
    let p = spot_with(
        "mount-range",
        &[(
            "robot.toml",
            "[base]",
            "[mount]\nframe = \"cart\"\nxyz = [0.0, 0.0, 50.0]\n\n[base]",
        )],
    );
    robot_err(&p, "robot.toml", &["mount.xyz/rpy", "±10"]);
}

/// A vendor's description as published: example-robot-data's UR5 (its
/// STL collision meshes named `package://example-robot-data/...`) loads
/// by its robot.toml alone, every moving link a convex hull.
#[test]
fn a_vendor_urdf_with_mesh_collisions_loads_by_config_alone() {
    let r = lhvp_io::load_robot(Some(&repo_root().join("hw/ur5/robot.toml")))
        .unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(r.robot.dof(), 6);
    assert_eq!(r.robot.chain.base_link(), "mobile_base");
    let shapes = r.robot.collision.shapes();
    assert_eq!(shapes.len(), 6);
    for s in shapes {
        let lhvp_kin::CollisionShape::ConvexHull { points, file } = &s.shape else {
            panic!("{:?}", s.shape)
        };
        assert!(file.starts_with("package://example-robot-data/"), "{file}");
        assert!(points.len() > 20, "{file}: {}", points.len());
    }
    // The mount: the URDF's base_link 0.5 m up on the mobile base.
    let q = lhvp_kin::JointVec::zeros(6);
    let poses = r.robot.chain.link_poses(&q);
    assert!((poses[1].translation.vector.z - 0.5).abs() < 1e-12);
}

// ---------------------------------------------------------------- scenes

const SCENE_OK: &str = r#"
name = "test"
[grid]
voxel_size_m = 0.1
min_m = [-3.0, -3.0]
max_m = [3.0, 3.0]
height_m = 2.0

[[asset]]
name = "tank"
kind = "vertical_tank"
role = "target"
position_m = [0.0, 0.0]

[[path]]
name = "line"
points_m = [[-2.5, -2.0], [2.5, -2.0]]
"#;

fn scene_err(text: &str, needles: &[&str]) {
    let dir = write_files("scene", &[("scene.toml", text)]);
    let p = dir.join("scene.toml");
    match lhvp_io::load_scene(&p.to_string_lossy()) {
        Ok(_) => panic!("loaded, expected an error with {needles:?}"),
        Err(e) => {
            let msg = e.to_string();
            assert!(msg.contains("scene.toml"), "file not named: {msg}");
            for n in needles {
                assert!(msg.contains(n), "`{n}` missing from: {msg}");
            }
        }
    }
}

#[test]
fn the_fixture_scene_loads() {
    let dir = write_files("scene-ok", &[("scene.toml", SCENE_OK)]);
    let s = lhvp_io::load_scene(&dir.join("scene.toml").to_string_lossy())
        .unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(s.scene.target_count(), 1);
}

#[test]
fn unknown_scene_names_the_built_in_ones() {
    match lhvp_io::load_scene("no_such_scene") {
        Ok(_) => panic!("loaded"),
        Err(e) => {
            let msg = e.to_string();
            assert!(
                msg.contains("no_such_scene") && msg.contains("triangle") && msg.contains("linear"),
                "{msg}"
            );
        }
    }
}

#[test]
fn malformed_scene_and_unknown_keys() {
    scene_err("name = \"x\"\n[[asset]\n", &["TOML", "line"]);
    scene_err(
        &SCENE_OK.replace("role = \"target\"", "role = \"target\"\ncolour = 2"),
        &["unknown field `colour`"],
    );
    scene_err(
        &SCENE_OK.replace("[grid]", "[grid]\nresolution = 3"),
        &["unknown field `resolution`"],
    );
}

#[test]
fn out_of_range_scene_values() {
    scene_err(
        &SCENE_OK.replace("vertical_tank", "teapot"),
        &[
            "asset[0].kind",
            "teapot",
            "vertical_tank",
            "heat_exchanger",
            "mesh",
        ],
    );
    scene_err(
        &SCENE_OK.replace("role = \"target\"", "role = \"decor\""),
        &["asset[0].role", "target, obstacle"],
    );
    scene_err(
        &SCENE_OK.replace(
            "position_m = [0.0, 0.0]",
            "position_m = [0.0, 0.0]\nscale = 0.0",
        ),
        &["asset[0].scale"],
    );
    scene_err(
        &SCENE_OK.replace("position_m = [0.0, 0.0]", "position_m = [0.0]"),
        &["asset[0].position_m", "[x, y]"],
    );
    scene_err(
        &SCENE_OK.replace("voxel_size_m = 0.1", "voxel_size_m = 5.0"),
        &["grid.voxel_size_m", "0.005 ..= 1.0"],
    );
    scene_err(
        &SCENE_OK.replace("height_m = 2.0", "height_m = -1.0"),
        &["grid.height_m"],
    );
    scene_err(
        &SCENE_OK.replace("[[-2.5, -2.0], [2.5, -2.0]]", "[[-2.5, -2.0]]"),
        &["path[0].points_m", "two points"],
    );
    scene_err(
        &SCENE_OK.replace("[2.5, -2.0]]", "[9.5, -2.0]]"),
        &["path[0].points_m[1]", "outside the voxel grid"],
    );
    scene_err(
        &SCENE_OK.replace("[2.5, -2.0]]", "[-2.5, -2.0]]"),
        &["path[0].points_m[1]", "repeats"],
    );
    let dup = format!(
        "{SCENE_OK}\n[[asset]]\nname = \"tank\"\nkind = \"box\"\nrole = \"obstacle\"\nposition_m = [1.0, 1.0]\n"
    );
    scene_err(&dup, &["asset[1].name", "unique"]);
}

#[test]
fn bad_mesh_assets() {
    let mesh_scene = |file: &str| {
        SCENE_OK.replace(
            "kind = \"vertical_tank\"",
            &format!("kind = \"mesh\"\nfile = \"{file}\""),
        )
    };
    // No file key.
    scene_err(
        &SCENE_OK.replace("vertical_tank", "mesh"),
        &["asset[0].file", ".obj or .stl"],
    );
    // Wrong extension.
    scene_err(&mesh_scene("pump.ply"), &["asset[0].file", ".obj and .stl"]);
    // Missing file: the error names the mesh.
    let dir = write_files(
        "mesh-missing",
        &[("scene.toml", &mesh_scene("meshes/pump.obj"))],
    );
    let e = lhvp_io::load_scene(&dir.join("scene.toml").to_string_lossy())
        .err()
        .map(|e| e.to_string())
        .unwrap_or_default();
    assert!(e.contains("pump.obj") && e.contains("cannot read"), "{e}");
    // Malformed OBJ and STL.
    for (file, junk, needle) in [
        ("pump.obj", "v 1 2\nf 1 2 9\n", "OBJ"),
        ("pump.stl", "solid x\nfacet normal oops\n", "STL"),
    ] {
        let dir = write_files(
            "mesh-bad",
            &[("scene.toml", &mesh_scene(file)), (file, junk)],
        );
        let e = lhvp_io::load_scene(&dir.join("scene.toml").to_string_lossy())
            .err()
            .map(|e| e.to_string())
            .unwrap_or_default();
        assert!(e.contains(file) && e.contains(needle), "{e}");
    }
}

const CUBE_OBJ: &str = "o cube\nv -0.5 -0.5 0\nv 0.5 -0.5 0\nv 0.5 0.5 0\nv -0.5 0.5 0\nv -0.5 -0.5 1\nv 0.5 -0.5 1\nv 0.5 0.5 1\nv -0.5 0.5 1\n\
f 1 4 3 2\nf 5 6 7 8\nf 1 2 6 5\nf 2 3 7 6\nf 3 4 8 7\nf 4 1 5 8\n";

fn cube_stl() -> String {
    let cube = lhvp_world::assets::cuboid(glam::Vec3::new(0.0, 0.0, 0.5), glam::Vec3::splat(0.5));
    let mut s = String::from("solid cube\n");
    for t in 0..cube.triangles.len() {
        s.push_str("facet normal 0 0 0\nouter loop\n");
        for p in cube.triangle(t) {
            s.push_str(&format!("vertex {} {} {}\n", p.x, p.y, p.z));
        }
        s.push_str("endloop\nendfacet\n");
    }
    s.push_str("endsolid cube\n");
    s
}

#[test]
fn obj_and_stl_meshes_load_and_voxelize_solid() {
    let text = format!(
        "{SCENE_OK}\n[[asset]]\nname = \"obj\"\nkind = \"mesh\"\nfile = \"m/cube.obj\"\nrole = \"target\"\nposition_m = [1.5, 1.5]\nscale = [1.0, 1.0, 1.2]\n\
[[asset]]\nname = \"stl\"\nkind = \"mesh\"\nfile = \"m/cube.stl\"\nrole = \"obstacle\"\nposition_m = [-1.5, 1.5]\nyaw_deg = 30.0\n"
    );
    let stl = cube_stl();
    let dir = write_files(
        "mesh-ok",
        &[
            ("scene.toml", &text),
            ("m/cube.obj", CUBE_OBJ),
            ("m/cube.stl", &stl),
        ],
    );
    let s = lhvp_io::load_scene(&dir.join("scene.toml").to_string_lossy())
        .unwrap_or_else(|e| panic!("{e}"));
    let scene = &s.scene;
    assert_eq!(scene.assets.len(), 3);
    for a in &scene.assets[1..] {
        assert_eq!(a.triangle_count(), 12, "{}", a.name);
        assert_eq!(
            a.open_parts(),
            0,
            "{}: STL vertices must be welded into a closed part",
            a.name
        );
    }
    let b = scene.assets[1].aabb();
    assert!((b.max.z - 1.2).abs() < 1e-5 && (b.min.x - 1.0).abs() < 1e-5);
    let grid = lhvp_world::VoxelGrid::from_scene(scene);
    let centre = |x: f32, y: f32| {
        scene.grid.index(
            scene
                .grid
                .voxel_of(glam::Vec3::new(x, y, 0.55))
                .unwrap_or([0, 0, 0]),
        )
    };
    assert_eq!(grid.label(centre(1.5, 1.5)), lhvp_world::Label::target(1));
    assert_eq!(grid.label(centre(-1.5, 1.5)), lhvp_world::Label::OBSTACLE);
}

/// A mesh in millimetres (one triangle with a vertex 1e3 m out, and 1e5
/// and 1e30), with the scene's grid given or covering the assets, is
/// refused naming the asset and suggesting the unit, never an allocation
/// that aborts the process (before: "memory allocation of 6442450944 bytes
/// failed", exit 134). A grid too large to hold is refused by name.
#[test]
fn a_mesh_in_millimetres_or_a_grid_too_large_is_refused_by_name() {
    let no_grid = SCENE_OK.replace(
        "[grid]\nvoxel_size_m = 0.1\nmin_m = [-3.0, -3.0]\nmax_m = [3.0, 3.0]\nheight_m = 2.0\n",
        "",
    );
    assert!(!no_grid.contains("[grid]"));
    for far in ["1e3", "1e5", "1e30"] {
        let obj = format!("o t\nv 0 0 0\nv {far} 0 0\nv 0 0.5 0\nf 1 2 3\n");
        for text in [&SCENE_OK, &no_grid.as_str()] {
            let scene = text.replace(
                "kind = \"vertical_tank\"",
                "kind = \"mesh\"\nfile = \"mm.obj\"",
            );
            let dir = write_files("mesh-mm", &[("scene.toml", &scene), ("mm.obj", &obj)]);
            let e = lhvp_io::load_scene(&dir.join("scene.toml").to_string_lossy())
                .err()
                .map(|e| e.to_string())
                .unwrap_or_default();
            assert!(
                e.contains("scene.toml")
                    && e.contains("asset[0]")
                    && e.contains("mm.obj")
                    && e.contains("millimetres")
                    && e.contains("scale = 0.001"),
                "{far}: {e}"
            );
        }
    }
    // Assets and paths far apart: the grid that covers them is too large.
    let wide = no_grid.replace("[2.5, -2.0]]", "[400000.0, -2.0]]");
    scene_err(
        &wide,
        &["voxel grid would be", "4000000000 allowed", "[grid]"],
    );
    let fine = SCENE_OK
        .replace("voxel_size_m = 0.1", "voxel_size_m = 0.005")
        .replace("[3.0, 3.0]", "[300.0, 300.0]");
    scene_err(&fine, &["`grid`", "voxel grid would be", "larger voxels"]);
}

/// A mesh file that is a device (`/dev/zero` behind an .obj name), or
/// larger than the limit, is refused by name before it is read (before:
/// read until memory ran out).
#[test]
fn a_mesh_file_that_never_ends_or_is_too_large_is_refused() {
    let scene = SCENE_OK.replace(
        "kind = \"vertical_tank\"",
        "kind = \"mesh\"\nfile = \"zero.obj\"",
    );
    let dir = write_files("mesh-zero", &[("scene.toml", &scene)]);
    std::os::unix::fs::symlink("/dev/zero", dir.join("zero.obj")).unwrap_or_else(|e| panic!("{e}"));
    let e = lhvp_io::load_scene(&dir.join("scene.toml").to_string_lossy())
        .err()
        .map(|e| e.to_string())
        .unwrap_or_default();
    assert!(
        e.contains("zero.obj") && e.contains("not a regular file"),
        "{e}"
    );
    // Larger than the limit: a sparse file, so nothing is written.
    let big = std::fs::File::create(dir.join("big.obj")).unwrap_or_else(|e| panic!("{e}"));
    big.set_len(lhvp_io::source::MAX_MESH_BYTES + 1)
        .unwrap_or_else(|e| panic!("{e}"));
    std::fs::write(dir.join("scene.toml"), scene.replace("zero.obj", "big.obj"))
        .unwrap_or_else(|e| panic!("{e}"));
    let e = lhvp_io::load_scene(&dir.join("scene.toml").to_string_lossy())
        .err()
        .map(|e| e.to_string())
        .unwrap_or_default();
    assert!(
        e.contains("big.obj") && e.contains("larger than the 512 MiB"),
        "{e}"
    );
}
