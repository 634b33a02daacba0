//! The `lhvp` binary as a user runs it.

use std::process::{Command, Output};

fn lhvp(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_lhvp"))
        .args(args)
        .output()
        .unwrap_or_else(|e| panic!("cannot run lhvp: {e}"))
}

fn text(o: &Output) -> String {
    format!(
        "{}{}",
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    )
}

#[test]
fn robot_check_prints_the_chain_and_poses() {
    let o = lhvp(&["robot", "check"]);
    let t = text(&o);
    assert!(o.status.success(), "{t}");
    for needle in [
        "chain base_link -> hand_camera_optical: 6 movable joints",
        "arm_sh0",
        "arm_wr1",
        "pose `zero`",
        "pose `stow`",
        "converged",
    ] {
        assert!(t.contains(needle), "`{needle}` missing:\n{t}");
    }
}

#[test]
fn scene_info_and_render_work_on_the_built_in_scene() {
    let o = lhvp(&["scene", "info", "triangle"]);
    let t = text(&o);
    assert!(o.status.success(), "{t}");
    for needle in [
        "tank",
        "instrument_panel",
        "voxel grid: 220 x 220 x 61",
        "straight",
        "loop",
        "zigzag",
        "surface voxels",
    ] {
        assert!(t.contains(needle), "`{needle}` missing:\n{t}");
    }
    assert!(!t.contains("COLLIDES"), "{t}");
    let dir = std::env::temp_dir().join(format!("lhvp-cli-{}", std::process::id()));
    let _ = std::fs::create_dir_all(&dir);
    for ext in ["png", "svg"] {
        let out = dir.join(format!("t.{ext}"));
        let o = lhvp(&[
            "scene",
            "render",
            "linear",
            "--path",
            "zigzag",
            "--out",
            &out.to_string_lossy(),
        ]);
        assert!(o.status.success(), "{}", text(&o));
        let len = std::fs::metadata(&out).map(|m| m.len()).unwrap_or(0);
        assert!(len > 1000, "{} is {len} bytes", out.display());
    }
}

#[test]
fn bad_arguments_fail_with_a_message_not_a_panic() {
    for (args, needle) in [
        (&["scene", "info", "atlantis"][..], "not a built-in scene"),
        (
            &["scene", "render", "triangle", "--out", "/tmp/x.bmp"][..],
            ".png or .svg",
        ),
        (
            &[
                "scene",
                "render",
                "triangle",
                "--path",
                "spiral",
                "--out",
                "/tmp/x.png",
            ][..],
            "no path `spiral`",
        ),
        (
            &["scene", "info", "triangle", "--spacing-m=-1"][..],
            "--spacing-m",
        ),
        (
            &["scene", "info", "triangle", "--spacing-m", "0"][..],
            "--spacing-m",
        ),
        (
            &["robot", "check", "--config", "/nonexistent/robot.toml"][..],
            "cannot read",
        ),
    ] {
        let o = lhvp(args);
        let t = text(&o);
        assert!(!o.status.success(), "{args:?} succeeded:\n{t}");
        assert!(t.contains(needle), "{args:?}: `{needle}` missing:\n{t}");
        assert!(!t.contains("panicked"), "{args:?} panicked:\n{t}");
    }
}

#[test]
fn plan_prints_steps_and_writes_views_csv() {
    let dir = std::env::temp_dir().join(format!("lhvp-cli-plan-{}", std::process::id()));
    let o = lhvp(&[
        "plan",
        "--scene",
        "linear",
        "--path",
        "straight",
        "--method",
        "lhvp",
        "--candidates",
        "60",
        "--out",
        &dir.to_string_lossy(),
    ]);
    let t = text(&o);
    assert!(o.status.success(), "{t}");
    for needle in [
        "planned coverage",
        "per target: tank",
        "filters over the patrol",
        "golden hash",
        "kept/M",
    ] {
        assert!(t.contains(needle), "`{needle}` missing:\n{t}");
    }
    assert!(std::fs::metadata(dir.join("views.png")).is_ok_and(|m| m.len() > 1000));
    let csv = std::fs::read_to_string(dir.join("views.csv")).unwrap_or_default();
    let lines: Vec<&str> = csv.lines().collect();
    assert!(lines[0].starts_with("step,t_s,base_x_m"), "{}", lines[0]);
    assert_eq!(lines.len(), 1 + 14, "header and one row per base pose");
    let cols = lines[0].split(',').count();
    assert!(lines.iter().all(|l| l.split(',').count() == cols));
    // Bad methods and parameters are named.
    for (args, needle) in [
        (&["plan", "--method", "random"][..], "lhvp-lookahead"),
        (&["plan", "--t-step", "0"][..], "t_step_s"),
        (&["plan", "--path", "spiral"][..], "no path `spiral`"),
    ] {
        let o = lhvp(args);
        assert!(!o.status.success());
        assert!(text(&o).contains(needle), "{args:?}: {}", text(&o));
    }
}

#[test]
fn sim_writes_the_run_folder_and_replay_checks_it() {
    let dir = std::env::temp_dir().join(format!("lhvp-cli-sim-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let d = dir.to_string_lossy().into_owned();
    let o = lhvp(&[
        "sim",
        "--scene",
        "linear",
        "--path",
        "straight",
        "--candidates",
        "150",
        "--out",
        &d,
    ]);
    let t = text(&o);
    assert!(o.status.success(), "{t}");
    for needle in [
        "views:",
        "on time",
        "tick compute: p50",
        "planner: p50",
        "0 beyond a limit",
    ] {
        assert!(t.contains(needle), "`{needle}` missing:\n{t}");
    }
    for f in [
        "summary.json",
        "camera_poses.csv",
        "setpoints.csv",
        "views.csv",
        "recording.mcap",
        "scene.obj",
        "top_down.png",
    ] {
        assert!(dir.join(f).is_file(), "{f} missing");
    }
    let rec = dir.join("recording.mcap");
    let o = lhvp(&["replay", &rec.to_string_lossy()]);
    let t = text(&o);
    assert!(o.status.success() && t.contains("bit-identical"), "{t}");

    // A recording cut short (a run that died) replays up to the cut.
    let bytes = std::fs::read(&rec).unwrap_or_else(|e| panic!("{e}"));
    let cut = dir.join("cut.mcap");
    std::fs::write(&cut, &bytes[..bytes.len() / 2]).unwrap_or_else(|e| panic!("{e}"));
    let o = lhvp(&["replay", &cut.to_string_lossy()]);
    let t = text(&o);
    assert!(o.status.success() && t.contains("ends early"), "{t}");

    // Not a recording at all.
    let o = lhvp(&["replay", &dir.join("views.csv").to_string_lossy()]);
    let t = text(&o);
    assert!(!o.status.success() && t.contains("views.csv"), "{t}");
    assert!(!t.contains("panicked"), "{t}");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn sim_rejects_bad_arguments_with_a_message() {
    for (args, needle) in [
        (vec!["sim", "--method", "best"], "allowed: lhvp"),
        (vec!["sim", "--path", "nowhere"], "has no path `nowhere`"),
        (vec!["sim", "--tick-hz", "5000"], "allowed 100 ..= 1000"),
        (vec!["replay", "/no/such/file.mcap"], "/no/such/file.mcap"),
    ] {
        let o = lhvp(&args);
        let t = text(&o);
        assert!(!o.status.success(), "{args:?}: {t}");
        assert!(t.contains(needle), "{args:?}: `{needle}` missing:\n{t}");
        assert!(!t.contains("panicked"), "{t}");
    }
}

#[test]
fn run_config_errors_name_the_file_and_the_key() {
    let dir = std::env::temp_dir().join(format!("lhvp-cli-runcfg-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap_or_else(|e| panic!("{e}"));
    for (body, needle) in [
        ("tick_rate = 5\n", "unknown field `tick_rate`"),
        ("wakeup = \"fast\"\n", "allowed: sleep, spin"),
        ("tick_hz = 5000.0\n", "allowed 100 ..= 1000"),
        ("[realtime]\nlock = true\n", "unknown field `lock`"),
    ] {
        let f = dir.join("run.toml");
        std::fs::write(&f, body).unwrap_or_else(|e| panic!("{e}"));
        let o = lhvp(&["run", "--config", &f.to_string_lossy()]);
        let t = text(&o);
        assert!(!o.status.success(), "{body}: {t}");
        assert!(t.contains(needle), "{body}: `{needle}` missing:\n{t}");
        if needle.contains("field") {
            assert!(t.contains("run.toml"), "names the file:\n{t}");
        }
    }
    let _ = std::fs::remove_dir_all(&dir);
}
