//! The `lhvp` binary as a user runs it.

// A test reads as one story, from its setup to its last check.
#![allow(clippy::too_many_lines)]

use std::process::{Command, Output};

#[path = "../../../tests/support/scratch.rs"]
mod scratch;
use scratch::Scratch;
#[path = "../../../tests/support/mcap_chunks.rs"]
mod mcap_chunks;

/// `lhvp`, in an iceoryx2 namespace of this test binary's own (its own
/// root, services, nodes and node counter), apart from every other run.
fn lhvp_cmd() -> Command {
    let mut c = Command::new(env!("CARGO_BIN_EXE_lhvp"));
    c.env(
        lhvp_runtime::bus::NAMESPACE_ENV,
        format!("cli-{}", std::process::id()),
    );
    c
}

fn lhvp(args: &[&str]) -> Output {
    lhvp_cmd()
        .args(args)
        .output()
        .unwrap_or_else(|e| panic!("cannot run lhvp: {e}"))
}

/// The numbers of the safety line "N setpoints checked on the arm, M
/// beyond a limit": (N, M). Panics when the line is not there.
fn safety_counts(t: &str) -> (u64, u64) {
    let line = t
        .lines()
        .find(|l| l.starts_with("safety:") && l.contains("setpoints checked on the arm"))
        .unwrap_or_else(|| panic!("no safety line:\n{t}"));
    let num_before = |words: &str| -> u64 {
        let head = &line[..line
            .find(words)
            .unwrap_or_else(|| panic!("`{words}` missing: {line}"))];
        let n = head.trim_end().rsplit([' ', ';', ',']).next().unwrap_or("");
        n.parse()
            .unwrap_or_else(|e| panic!("`{n}` before `{words}`: {e}: {line}"))
    };
    (
        num_before("setpoints checked on the arm"),
        num_before("beyond a limit"),
    )
}

fn text(o: &Output) -> String {
    format!(
        "{}{}",
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    )
}

/// The one JSON document of a `--json` run's stdout, the run's exit status
/// 0 (panics otherwise, with what it printed).
fn json_of(o: &Output) -> serde_json::Value {
    assert_eq!(o.status.code(), Some(0), "{}", text(o));
    serde_json::from_slice(&o.stdout).unwrap_or_else(|e| panic!("{e}: {}", text(o)))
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
        "voxel grid: 220 x 200 x 61",
        "straight",
        "loop",
        "zigzag",
        "surface voxels",
    ] {
        assert!(t.contains(needle), "`{needle}` missing:\n{t}");
    }
    assert!(!t.contains("COLLIDES"), "{t}");
    let dir = Scratch::created(&format!("lhvp-cli-{}", std::process::id()));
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
        let bytes = std::fs::read(&out).unwrap_or_else(|e| panic!("{}: {e}", out.display()));
        if ext == "png" {
            // A PNG 1000 px of map (axes included) and 260 of legend wide,
            // as tall as the 14.4 x 7.2 m grid makes it.
            assert_eq!(&bytes[..8], b"\x89PNG\r\n\x1a\n");
            let be =
                |i: usize| u32::from_be_bytes([bytes[i], bytes[i + 1], bytes[i + 2], bytes[i + 3]]);
            assert_eq!(be(16), 1260);
            assert!((450..=600).contains(&be(20)), "height {}", be(20));
        } else {
            // One circle per pose of the 23-pose zig-zag; the assets' faces.
            let svg = String::from_utf8_lossy(&bytes);
            assert_eq!(svg.matches("<circle").count(), 23, "poses drawn");
            assert!(svg.matches("<polygon").count() > 500, "asset faces drawn");
            // Axes in metres, a scale bar, a legend naming the path and
            // every target.
            for t in ["x (m)", "y (m)", "\n2 m\n", "path zigzag", "manifold"] {
                assert!(svg.contains(t), "`{t}` not drawn");
            }
        }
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
            &["robot", "check", "--robot", "/nonexistent/robot.toml"][..],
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
fn a_users_error_is_its_message_and_causes_never_a_backtrace() {
    // A file that is not there: the error, its cause, exit 2 (bad
    // input); no backtrace even when RUST_BACKTRACE asks for one.
    for bt in ["0", "1", "full"] {
        let o = lhvp_cmd()
            .env("RUST_BACKTRACE", bt)
            .args(["sim", "--planner", "/nonexistent/planner.toml"])
            .output()
            .unwrap_or_else(|e| panic!("cannot run lhvp: {e}"));
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "RUST_BACKTRACE={bt}: {err}");
        assert!(
            err.starts_with("Error: ") && err.contains("/nonexistent/planner.toml"),
            "RUST_BACKTRACE={bt}: {err}"
        );
        assert!(
            !err.contains("backtrace") && !err.contains(" at ") && err.lines().count() <= 4,
            "RUST_BACKTRACE={bt}: {err}"
        );
    }
}

/// The views `plan` prints are the plan's: for `lhvp-lookahead` the best
/// member's, not greedy's as the search goes (on triangle/straight with 200
/// candidates its best member sees more than greedy's).
#[test]
fn plan_prints_the_views_of_the_plan_it_sums_up() {
    for method in ["lhvp", "lhvp-lookahead"] {
        let v = json_of(&lhvp(&[
            "plan",
            "--path",
            "straight",
            "--method",
            method,
            "--candidates",
            "200",
            "--json",
        ]));
        let views = v["views"].as_array().cloned().unwrap_or_default();
        assert_eq!(views.len(), 10, "{method}: one view per base pose");
        let last = views
            .last()
            .map_or(-1.0, |l| l["coverage_pct"].as_f64().unwrap_or(-1.0));
        let plan = v["coverage_pct_planner_model"].as_f64().unwrap_or(0.0);
        assert!(
            (last - plan).abs() < 1e-9,
            "{method}: the last view's coverage {last} is not the plan's {plan}"
        );
        let steps: Vec<u64> = views.iter().filter_map(|x| x["step"].as_u64()).collect();
        assert_eq!(steps, (0..10).collect::<Vec<u64>>(), "{method}");
        let step_ms = v["step_ms"].as_array().map_or(0, Vec::len);
        assert_eq!(step_ms, 9, "{method}: a time per step after the start");
    }
}

#[test]
fn plan_prints_steps_and_writes_views_csv() {
    let dir = Scratch::at(&format!("lhvp-cli-plan-{}", std::process::id()));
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
    // A row per base pose, in step order: step, x, y, ig, cover%, ms,
    // kept/M and the filters.
    let rows: Vec<usize> = t
        .lines()
        .map(|l| l.split_whitespace().collect::<Vec<_>>())
        .filter(|w| w.len() >= 12 && w[6].contains('/'))
        .filter_map(|w| w[0].parse().ok())
        .collect();
    assert_eq!(rows, (0..10).collect::<Vec<usize>>(), "{t}");
    let png = std::fs::read(dir.join("views.png")).unwrap_or_else(|e| panic!("views.png: {e}"));
    assert_eq!(&png[..8], b"\x89PNG\r\n\x1a\n");
    let csv = std::fs::read_to_string(dir.join("views.csv")).unwrap_or_default();
    let lines: Vec<&str> = csv.lines().collect();
    assert!(lines[0].starts_with("step,t_s,base_x_m"), "{}", lines[0]);
    assert_eq!(lines.len(), 1 + 10, "header and one row per base pose");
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
        "--pixel-stride",
        "8",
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
        "coverage (exact meshes, executed camera)",
        "cast every 8 px",
    ] {
        assert!(t.contains(needle), "`{needle}` missing:\n{t}");
    }
    // The safety line's counts, read as numbers: the mock arm checked
    // setpoints and found none beyond a limit.
    let (checked, beyond) = safety_counts(&t);
    assert!(checked > 1000, "{checked} setpoints checked:\n{t}");
    assert_eq!(beyond, 0, "{t}");
    // The exact coverage is in summary.json, per asset, with how it was
    // measured; the planner's own figure beside it, named as such.
    let s: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(dir.join("summary.json")).unwrap_or_default(),
    )
    .unwrap_or_else(|e| panic!("{e}"));
    // And the same in summary.json, with the run's end.
    let f = &s["safety"];
    assert_eq!(f["limit_violations"].as_u64(), Some(0), "{f}");
    assert_eq!(f["setpoints_checked"].as_u64(), Some(checked), "{f}");
    assert_eq!(f["final_mode"], "running", "{f}");
    assert_eq!(f["fault"], "none", "{f}");
    assert_eq!(f["odom_rejected"].as_u64(), Some(0), "{f}");
    assert_eq!(f["joints_rejected"].as_u64(), Some(0), "{f}");
    let c = &s["coverage_exact"];
    assert_eq!(c["spec"]["pixel_stride"], 8);
    assert_eq!(c["spec"]["density_per_m2"], 1000.0);
    assert!((c["spec"]["registration_m"].as_f64().unwrap_or(0.0) - 0.05).abs() < 1e-6);
    let per = c["all_images"]["per_asset"].as_array().map(|a| a.len());
    assert_eq!(per, Some(6), "{c}");
    let (all, vp) = (
        c["all_images"]["mean"].as_f64().unwrap_or(-1.0),
        c["viewpoint_images"]["mean"].as_f64().unwrap_or(2.0),
    );
    assert!(all > 0.0 && vp > 0.0 && vp <= all, "{all} {vp}");
    assert!(
        s["coverage_planner_voxel_model"]["planned"]
            .as_f64()
            .is_some()
    );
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
    // It fails: the run is not all there; --partial replays what is.
    let o = lhvp(&["replay", &cut.to_string_lossy()]);
    let t = text(&o);
    assert!(!o.status.success() && t.contains("ends early"), "{t}");
    let o = lhvp(&["replay", "--partial", &cut.to_string_lossy()]);
    let t = text(&o);
    assert!(o.status.success() && t.contains("ends early"), "{t}");

    // A writer killed between two chunks leaves whole records and no
    // footer: the run is not all there either.
    let between = dir.join("between.mcap");
    std::fs::write(&between, mcap_chunks::killed_between_chunks(&bytes))
        .unwrap_or_else(|e| panic!("{e}"));
    let o = lhvp(&["replay", &between.to_string_lossy()]);
    let t = text(&o);
    assert!(!o.status.success() && t.contains("ends early"), "{t}");
    let o = lhvp(&["replay", "--partial", &between.to_string_lossy()]);
    let t = text(&o);
    assert!(
        o.status.success() && t.contains("ends early") && t.contains("bit-identical"),
        "{t}"
    );

    // A writer that died inside a chunk (killed, or its disk full) leaves
    // the chunk's header as the MCAP writer first wrote it: length, sizes
    // and CRC all ones, and its records up to where the writing stopped.
    // That replays up to its last whole record.
    let crashed = dir.join("crashed.mcap");
    std::fs::write(&crashed, mcap_chunks::killed_inside_last_chunk(&bytes))
        .unwrap_or_else(|e| panic!("{e}"));
    let o = lhvp(&["replay", &crashed.to_string_lossy()]);
    let t = text(&o);
    assert!(!o.status.success() && t.contains("ends early"), "{t}");
    let o = lhvp(&["replay", "--partial", &crashed.to_string_lossy()]);
    let t = text(&o);
    assert!(
        o.status.success() && t.contains("ends early") && t.contains("bit-identical"),
        "{t}"
    );

    // A recorded input, plan or output changed, or a topic left out: the
    // replay fails and says where.
    // The tick whose input was edited, as the edit saw it.
    let edited = std::rc::Rc::new(std::cell::Cell::new(usize::MAX));
    let tick_at = |k: usize| {
        let edited = edited.clone();
        move |topic: &str, i: usize, data: &mut Vec<u8>| -> bool {
            // The first tick from k on that read odometry (its option tag
            // after the 8-byte time is 1): its x, after seq and stamp.
            if topic == "/lhvp/tick" && i >= k && edited.get() == usize::MAX && data[8] == 1 {
                let x = f64::from_le_bytes(data[25..33].try_into().unwrap_or([0; 8]));
                data[25..33].copy_from_slice(&(x + 0.5).to_le_bytes());
                edited.set(i);
            }
            true
        }
    };
    for (name, edit, needle) in [
        (
            "input",
            Box::new(tick_at(3000)) as Edit,
            "not bit-identical: first difference at tick ",
        ),
        (
            "plan",
            Box::new(|topic: &str, i: usize, data: &mut Vec<u8>| {
                if topic == "/lhvp/plan" && i == 1 {
                    // A high byte of the last sample's final acceleration
                    // (the view's sample index, 8 bytes, follows it).
                    let n = data.len() - 8;
                    data[n - 3] ^= 0x10;
                }
                true
            }),
            "not bit-identical",
        ),
        (
            "output",
            Box::new(|topic: &str, i: usize, data: &mut Vec<u8>| {
                if topic == "/lhvp/tick" && i == 1234 {
                    // The camera trigger, the output's last byte.
                    let n = data.len();
                    data[n - 1] = if data[n - 1] == 0 { 1 } else { 0 };
                }
                true
            }),
            "first difference at tick 1234, byte",
        ),
        (
            "no plans",
            Box::new(|topic: &str, _: usize, _: &mut Vec<u8>| topic != "/lhvp/plan"),
            "not in the recording",
        ),
        (
            "no ticks",
            Box::new(|topic: &str, _: usize, _: &mut Vec<u8>| topic != "/lhvp/tick"),
            "no /lhvp/tick message",
        ),
        (
            "no init",
            Box::new(|topic: &str, _: usize, _: &mut Vec<u8>| topic != "/lhvp/init"),
            "no /lhvp/init message",
        ),
    ] {
        let f = dir.join(format!("tampered-{}.mcap", name.replace(' ', "-")));
        rewrite_mcap(&bytes, &f, edit);
        let o = lhvp(&["replay", &f.to_string_lossy()]);
        let t = text(&o);
        assert!(!o.status.success(), "{name}: {t}");
        assert!(t.contains(needle), "{name}: `{needle}` missing:\n{t}");
        assert!(!t.contains("panicked"), "{name}: {t}");
        if name == "input" {
            // The tick whose odometry moved half a metre differs at once:
            // its number exactly, not one that starts with the same digits.
            let k = edited.get();
            assert!((3000..3100).contains(&k), "edited tick {k}");
            assert!(
                t.contains(&format!("first difference at tick {k}, byte")),
                "tick {k}: {t}"
            );
        }
    }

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
        (vec!["sim", "--method", "best"], "[possible values: lhvp,"),
        (vec!["sim", "--path", "nowhere"], "has no path `nowhere`"),
        (vec!["sim", "--tick-hz", "5000"], "allowed 100 ..= 1000"),
        (
            vec!["sim", "--schedule", "eventually"],
            "invalid value 'eventually' for '--schedule <SCHEDULE>'\n  [possible values: pipelined, at-boundary]",
        ),
        (
            vec!["sim", "--replan-deviation-rad", "4"],
            "--replan-deviation-rad 4 (run file: replan_deviation_rad): allowed 0 ..= π rad",
        ),
        (
            vec!["hil", "--replan-deviation-rad", "-1"],
            "allowed 0 ..= π rad",
        ),
        (
            vec!["eval", "--schedule", "later"],
            "invalid value 'later' for '--schedule <SCHEDULE>'\n  [possible values: pipelined, at-boundary]",
        ),
        (
            vec!["soak", "--real-s", "5"],
            "--real-s 5: allowed 30 ..= 86400",
        ),
        (vec!["soak"], "--ticks <TICKS>|--real-s <S>"),
        (
            vec!["soak", "--ticks", "10", "--real-s", "60"],
            "cannot be used with",
        ),
        (vec!["hil", "--laps", "0"], "--laps 0: allowed 1 ..= 10000"),
        (
            vec!["run", "--max-s", "0"],
            "--max-s 0: allowed a finite number of seconds > 0",
        ),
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
        (
            "wakeup = \"fast\"\n",
            "wakeup = \"fast\": allowed: sleep, spin",
        ),
        (
            "method = \"best\"\n",
            "method = \"best\": allowed: lhvp, lhvp-nofilter",
        ),
        ("tick_hz = 5000.0\n", "allowed 100 ..= 1000"),
        ("[realtime]\nlock = true\n", "unknown field `lock`"),
        (
            "[supervision]\nmax_lateral_m = -1.0\n",
            "[supervision] max_lateral_m = -1: allowed a number > 0 and at most 10",
        ),
        // A watchdog that never fires is not one: each has an upper bound.
        (
            "[supervision]\ndriver_dead_ms = 1e9\n",
            "[supervision] driver_dead_ms = 1000000000: allowed a number > 0 and at most 60000",
        ),
        (
            "[supervision]\nodom_timeout_ms = 1e9\n",
            "[supervision] odom_timeout_ms = 1000000000: allowed a number > 0 and at most 10000",
        ),
        (
            "[supervision]\njoints_timeout_ms = 1e9\n",
            "[supervision] joints_timeout_ms = 1000000000: allowed a number > 0 and at most 10000",
        ),
        (
            "[supervision]\nmax_lateral_m = 1e9\n",
            "[supervision] max_lateral_m = 1000000000: allowed a number > 0 and at most 10",
        ),
        (
            "[supervision]\nmax_base_speed_mps = 1e9\n",
            "[supervision] max_base_speed_mps = 1000000000: allowed a number > 0 and at most 10",
        ),
        (
            "[supervision]\nmax_tick_gap_ms = 1e9\n",
            "[supervision] max_tick_gap_ms = 1000000000: allowed a number > 0 and at most 10000",
        ),
        ("[supervision]\nlateral = 1.0\n", "unknown field `lateral`"),
        (
            "[supervision]\nmax_tick_gap_ms = 0.0\n",
            "[supervision] max_tick_gap_ms = 0: allowed a number > 0 and at most 10000",
        ),
        (
            "[supervision]\nmax_tick_gap_ms = 3.0\n",
            "[supervision] max_tick_gap_ms = 3: allowed at least two tick periods (4 ms at 500 Hz)",
        ),
        ("laps = 0\n", "--laps 0: allowed 1 ..= 10000"),
        (
            "schedule = \"soon\"\n",
            "schedule = \"soon\": allowed: pipelined, at-boundary",
        ),
        (
            "replan_deviation_rad = 7.0\n",
            "(run file: replan_deviation_rad): allowed 0 ..= π rad",
        ),
    ] {
        let f = dir.join("run.toml");
        std::fs::write(&f, body).unwrap_or_else(|e| panic!("{e}"));
        let o = lhvp(&["run", "--run-file", &f.to_string_lossy()]);
        let t = text(&o);
        assert!(!o.status.success(), "{body}: {t}");
        assert!(t.contains(needle), "{body}: `{needle}` missing:\n{t}");
        if needle.contains("field") || needle.contains("supervision") {
            assert!(t.contains("run.toml"), "names the file:\n{t}");
        }
    }
    let _ = std::fs::remove_dir_all(&dir);
}

/// Changes a recorded payload (topic, index within its topic) or drops it
/// (returns false).
type Edit = Box<dyn FnMut(&str, usize, &mut Vec<u8>) -> bool>;

/// Copy a recording message by message through `edit`.
fn rewrite_mcap(bytes: &[u8], to: &std::path::Path, mut edit: Edit) {
    let file = std::io::BufWriter::new(std::fs::File::create(to).unwrap_or_else(|e| panic!("{e}")));
    let mut w = mcap::WriteOptions::new()
        .compression(None)
        .create(file)
        .unwrap_or_else(|e| panic!("{e}"));
    let mut channels = std::collections::BTreeMap::new();
    let mut counts = std::collections::BTreeMap::new();
    for m in mcap::MessageStream::new(bytes).unwrap_or_else(|e| panic!("{e}")) {
        let m = m.unwrap_or_else(|e| panic!("{e}"));
        let topic = m.channel.topic.clone();
        let i = counts.entry(topic.clone()).or_insert(0usize);
        let mut data = m.data.to_vec();
        let keep = edit(&topic, *i, &mut data);
        *i += 1;
        if !keep {
            continue;
        }
        let id = *channels.entry(topic.clone()).or_insert_with(|| {
            w.add_channel(0, &topic, &m.channel.message_encoding, &Default::default())
                .unwrap_or_else(|e| panic!("{e}"))
        });
        let h = mcap::records::MessageHeader {
            channel_id: id,
            sequence: m.sequence,
            log_time: m.log_time,
            publish_time: m.publish_time,
        };
        w.write_to_known_channel(&h, &data)
            .unwrap_or_else(|e| panic!("{e}"));
    }
    w.finish().unwrap_or_else(|e| panic!("{e}"));
}

/// Two `lhvp sim` processes with the same inputs, at once, write the same
/// `summary.json` (but for its wall-clock figures) and the same files.
#[test]
fn two_sim_processes_write_the_same_run_but_for_wall_clock_figures() {
    let base = std::env::temp_dir().join(format!("lhvp-cli-det-{}", std::process::id()));
    let (a, b) = (base.join("a"), base.join("b"));
    let spawn = |d: &std::path::Path| {
        lhvp_cmd()
            .args([
                "sim",
                "--candidates",
                "200",
                "--pixel-stride",
                "16",
                "--out",
            ])
            .arg(d)
            .output()
    };
    let (oa, ob) = std::thread::scope(|s| {
        let ha = s.spawn(|| spawn(&a));
        let hb = s.spawn(|| spawn(&b));
        (ha.join(), hb.join())
    });
    for o in [oa, ob] {
        let o = o
            .unwrap_or_else(|_| panic!("thread"))
            .unwrap_or_else(|e| panic!("{e}"));
        assert!(o.status.success(), "{}", text(&o));
    }
    let summary = |d: &std::path::Path| -> serde_json::Value {
        let t = std::fs::read_to_string(d.join("summary.json")).unwrap_or_else(|e| panic!("{e}"));
        let mut v: serde_json::Value = serde_json::from_str(&t).unwrap_or_else(|e| panic!("{e}"));
        strip_wall_clock(&mut v);
        v
    };
    let (sa, sb) = (summary(&a), summary(&b));
    assert!(sa["views"]["due"].as_u64().unwrap_or(0) > 10, "{sa}");
    assert!(sa["plans"]["adopted"].as_u64().unwrap_or(0) > 10, "{sa}");
    assert_eq!(sa, sb);
    for f in ["setpoints.csv", "views.csv", "camera_poses.csv"] {
        let (x, y) = (std::fs::read(a.join(f)), std::fs::read(b.join(f)));
        assert!(x.is_ok() && x.ok() == y.ok(), "{f} differs");
    }
    // The recordings: every replay message the same, in the same order,
    // and as many of each Foxglove channel's (those hold the wall clock:
    // stamps from each run's wall start, the plans' measured times).
    let messages = |d: &std::path::Path| {
        let bytes = std::fs::read(d.join("recording.mcap")).unwrap_or_else(|e| panic!("{e}"));
        let mut out = Vec::new();
        for m in mcap::MessageStream::new(&bytes).unwrap_or_else(|e| panic!("{e}")) {
            let m = m.unwrap_or_else(|e| panic!("{e}"));
            let replay = m.channel.message_encoding.starts_with("lhvp-wire");
            let data = if replay {
                m.data.into_owned()
            } else {
                Vec::new()
            };
            out.push((m.channel.topic.clone(), data));
        }
        out
    };
    let (ma, mb) = (messages(&a), messages(&b));
    assert!(
        ma.len() > 1000 && ma.iter().any(|m| m.0 == "/tf"),
        "{}",
        ma.len()
    );
    assert!(ma == mb, "the recordings' messages differ");
    let _ = std::fs::remove_dir_all(&base);
}

/// Drop what the wall clock decides from a summary: timing percentiles,
/// wall seconds and plans over their wall-clock budget.
fn strip_wall_clock(v: &mut serde_json::Value) {
    if let Some(o) = v.as_object_mut() {
        o.retain(|k, _| !matches!(k.as_str(), "timing" | "wall_s" | "over_budget"));
        for (_, x) in o.iter_mut() {
            strip_wall_clock(x);
        }
    }
}

#[test]
fn the_ipc_commands_and_the_planner_file_refuse_bad_arguments_with_a_message() {
    let dir = std::env::temp_dir().join(format!("lhvp-cli-ipcargs-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap_or_else(|e| panic!("{e}"));
    let planner = |name: &str, body: &str| {
        let f = dir.join(name);
        std::fs::write(&f, body).unwrap_or_else(|e| panic!("{e}"));
        f.to_string_lossy().into_owned()
    };
    let unknown = planner("unknown.toml", "max_candidates = 10\nwindw = 3\n");
    // The shipped planner.toml with one line changed.
    let shipped_but = |name: &str, from: &str, to: &str| {
        let text = std::fs::read_to_string(concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/../../config/planner.toml"
        ))
        .unwrap_or_else(|e| panic!("{e}"));
        assert!(text.contains(from), "planner.toml has no `{from}`");
        planner(name, &text.replace(from, to))
    };
    let bad = shipped_but("bad.toml", "t_step_s = 2.0", "t_step_s = -2.0");
    let weighting = shipped_but(
        "weighting.toml",
        "ig_weighting = \"voxels\"",
        "ig_weighting = \"pixels\"",
    );
    let sampler = shipped_but("sampler.toml", "sampler = \"joint\"", "sampler = \"polar\"");
    let transit = shipped_but("transit.toml", "transit_frames = 4", "transit_frames = 500");
    let later = shipped_but("later.toml", "later_discount = 0.3", "later_discount = 1.5");
    let half_pass = shipped_but(
        "half_pass.toml",
        "# pass_max_speed_mps = 0.2",
        "pass_max_speed_mps = 0.2",
    );
    let fast_pass = shipped_but(
        "fast_pass.toml",
        "# pass_max_speed_mps = 0.2\n# pass_max_rate_radps = 0.5",
        "pass_max_speed_mps = 0.2\npass_max_rate_radps = 50.0",
    );
    let many = shipped_but(
        "many.toml",
        "# beam_candidates = 490",
        "beam_candidates = 981",
    );
    let cases: Vec<(Vec<&str>, &str)> = vec![
        (
            vec!["sim", "--planner", &many],
            "`beam_candidates` = 981 is out of range; allowed 1 ..= max_candidates",
        ),
        (
            vec!["eval", "--beam-candidates", "0"],
            "`beam_candidates` = 0 is out of range; allowed 1 ..= max_candidates",
        ),
        (
            vec!["sim", "--planner", &half_pass],
            "pass_max_rate_radps`: pass_max_speed_mps is set and pass_max_rate_radps is not",
        ),
        (
            vec!["sim", "--planner", &fast_pass],
            "`pass_max_rate_radps` = 50 is out of range; allowed (0, 20] rad/s",
        ),
        (
            vec!["eval", "--pass-max-rate-radps", "0.5"],
            "pass-through views need both --pass-max-speed-mps and --pass-max-rate-radps",
        ),
        (
            vec![
                "eval",
                "--pass-max-speed-mps",
                "0",
                "--pass-max-rate-radps",
                "0.5",
            ],
            "`pass_max_speed_mps` = 0 is out of range; allowed (0, 10] m/s",
        ),
        (
            vec!["sim", "--planner", &transit],
            "`transit_frames` = 500 is out of range; allowed 0 ..= 100",
        ),
        (
            vec!["sim", "--planner", &later],
            "`later_discount` = 1.5 is out of range; allowed [0, 1)",
        ),
        (
            vec!["eval", "--transit-top-k", "0"],
            "`transit_top_k` = 0 is out of range; allowed 1 ..= 10000",
        ),
        (
            vec!["eval", "--window", "0"],
            "`window` = 0 is out of range; allowed 1 ..= 100",
        ),
        (
            vec!["eval", "--beam-width", "65"],
            "`beam_width` = 65 is out of range; allowed 1 ..= 64",
        ),
        (
            vec!["eval", "--first-seed", "18446744073709551615"],
            "--first-seed 18446744073709551615: allowed 0 ..=",
        ),
        (
            vec!["sim", "--planner", &sampler],
            "sampler`: `polar` is not a sampler; allowed: cartesian, joint",
        ),
        (
            vec!["eval", "--sampler", "polar"],
            "invalid value 'polar' for '--sampler <SAMPLER>'\n  [possible values: cartesian, joint]",
        ),
        (
            vec!["sim", "--planner", &weighting],
            "ig_weighting`: `pixels` is not a weighting; allowed: voxels, per-target",
        ),
        (
            vec!["eval", "--ig-weighting", "pixels"],
            "invalid value 'pixels' for '--ig-weighting <IG_WEIGHTING>'\n  [possible values: voxels, per-target]",
        ),
        (
            vec!["eval", "--only", "everything"],
            "invalid value 'everything' for '--only <ONLY>'\n  [possible values: coverage, ablation, params, stopping, images, patrols, realworld]",
        ),
        (
            vec!["eval", "--methods", "best"],
            "invalid value 'best' for '--methods",
        ),
        (
            vec!["bench", "latency", "--rate", "5000"],
            "allowed 100 ..= 1000",
        ),
        (
            vec!["bench", "latency", "--seconds", "0"],
            "allowed (0, 3600]",
        ),
        (
            vec!["bench", "latency", "--wakeup", "fast"],
            "[possible values: sleep, spin]",
        ),
        (vec!["mock-arm", "--rate-hz", "0"], "allowed (0, 10000]"),
        (vec!["mock-arm", "--steps", "0"], "allowed 1 or more"),
        (vec!["mock-arm", "--prefix", "a b"], "allowed"),
        (vec!["mock-base", "--rate-hz=-5"], "allowed (0, 10000]"),
        (vec!["mock-base", "--tick-hz", "20"], "allowed 100 ..= 1000"),
        (vec!["mock-base", "--scene", "atlantis"], "atlantis"),
        (
            vec!["hil", "--method", "best"],
            "[possible values: lhvp, lhvp-nofilter, nearest, lhvp-lookahead]",
        ),
        (
            vec!["hil", "--wakeup", "fast"],
            "[possible values: sleep, spin]",
        ),
        (vec!["hil", "--path", "nowhere"], "no path `nowhere`"),
        (
            vec!["run", "--planner", "/no/such/planner.toml"],
            "/no/such/planner.toml",
        ),
        (vec!["run", "--planner", &unknown], "unknown field `windw`"),
        (vec!["sim", "--planner", &unknown], "unknown.toml"),
        (vec!["sim", "--planner", &bad], "t_step_s"),
        (vec!["plan", "--planner", &bad], "bad.toml"),
    ];
    for (args, needle) in cases {
        let t0 = std::time::Instant::now();
        let o = lhvp(&args);
        let t = text(&o);
        assert!(!o.status.success(), "{args:?} succeeded:\n{t}");
        assert!(t.contains(needle), "{args:?}: `{needle}` missing:\n{t}");
        assert!(!t.contains("panicked"), "{args:?} panicked:\n{t}");
        // An eval's settings are refused before it starts any run.
        assert!(
            args[0] != "eval" || !t.contains(" distinct ("),
            "{args:?} started its runs:\n{t}"
        );
        // Refused up front, not after starting a patrol.
        assert!(
            t0.elapsed().as_secs() < 20,
            "{args:?} took {:?}",
            t0.elapsed()
        );
    }
    let _ = std::fs::remove_dir_all(&dir);
}

/// `lhvp sim --stop-at-poses S`: the patrol's summary says so, the base
/// takes S longer at every pose, and a bad S is refused by name.
#[test]
fn sim_stop_at_poses_stops_the_base_and_is_in_the_summary() {
    let base = std::env::temp_dir().join(format!("lhvp-cli-stop-{}", std::process::id()));
    let run = |extra: &[&str], name: &str| -> serde_json::Value {
        let d = base.join(name);
        let mut args = vec![
            "sim",
            "--path",
            "straight",
            "--candidates",
            "60",
            "--no-coverage",
            "--out",
        ];
        let ds = d.to_string_lossy().into_owned();
        args.push(&ds);
        args.extend_from_slice(extra);
        let o = lhvp(&args);
        assert!(o.status.success(), "{}", text(&o));
        serde_json::from_str(&std::fs::read_to_string(d.join("summary.json")).unwrap_or_default())
            .unwrap_or_else(|e| panic!("{e}"))
    };
    let walk = run(&[], "walk");
    let stop = run(&["--stop-at-poses", "1.5"], "stop");
    assert_eq!(walk["params"]["stop_at_poses_s"], 0.0);
    assert_eq!(stop["params"]["stop_at_poses_s"], 1.5);
    let reach = |s: &serde_json::Value| s["params"]["reach_time_s"].as_f64().unwrap_or(0.0);
    assert!((reach(&stop) - reach(&walk) - 1.5).abs() < 1e-9);
    let t = |s: &serde_json::Value| s["sim_s"].as_f64().unwrap_or(0.0);
    let poses = walk["base_poses"].as_u64().unwrap_or(0) as f64;
    assert!(
        t(&stop) > t(&walk) + 1.5 * (poses - 1.0),
        "{} vs {}",
        t(&stop),
        t(&walk)
    );
    let o = lhvp(&["sim", "--stop-at-poses=-1", "--no-coverage"]);
    assert!(
        !o.status.success() && text(&o).contains("allowed 0 ..= 60"),
        "{}",
        text(&o)
    );
    let _ = std::fs::remove_dir_all(&base);
}

/// A flag given on the command line wins over `--config run.toml`; a key
/// of the file wins over a flag's default.
#[test]
fn flags_given_win_over_the_run_file_and_the_file_over_defaults() {
    let dir = std::env::temp_dir().join(format!("lhvp-cli-precedence-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap_or_else(|e| panic!("{e}"));
    let f = dir.join("run.toml");
    std::fs::write(
        &f,
        "method = \"lhvp\"\ntick_hz = 500.0\nwakeup = \"sleep\"\n[realtime]\nlock_memory = false\n",
    )
    .unwrap_or_else(|e| panic!("{e}"));
    let cfg = f.to_string_lossy().into_owned();
    // Bad flags over good keys: the flags are what is used, so refused.
    for (flag, needle) in [
        (&["--tick-hz", "5000"][..], "--tick-hz 5000: allowed"),
        (
            &["--method", "best"][..],
            "invalid value 'best' for '--method",
        ),
        (
            &["--wakeup", "fast"][..],
            "invalid value 'fast' for '--wakeup",
        ),
    ] {
        let mut args = vec!["run", "--run-file", &cfg];
        args.extend_from_slice(flag);
        let o = lhvp(&args);
        let t = text(&o);
        assert!(!o.status.success() && t.contains(needle), "{flag:?}: {t}");
    }
    // A switch given wins over `false` in the file: memory locking is
    // asked for (and the start-up line says what the OS made of it).
    let prefix = format!("lhvp-t-prec-{}", std::process::id());
    let mut c = lhvp_cmd()
        .args([
            "run",
            "--run-file",
            &cfg,
            "--lock-memory",
            "--prefix",
            &prefix,
            "--steps",
            "1",
        ])
        .arg("--out")
        .arg(dir.join("out"))
        .stdout(std::process::Stdio::piped())
        .spawn()
        .unwrap_or_else(|e| panic!("{e}"));
    let mut out = String::new();
    if let Some(so) = c.stdout.take() {
        use std::io::BufRead;
        for line in std::io::BufReader::new(so).lines().map_while(Result::ok) {
            let done = line.starts_with("memory locking");
            out.push_str(&line);
            out.push('\n');
            if done {
                break;
            }
        }
    }
    let _ = c.kill();
    let _ = c.wait();
    let lock = out
        .lines()
        .find(|l| l.starts_with("memory locking"))
        .unwrap_or_else(|| panic!("`run` printed no memory locking line:\n{out}"));
    assert!(!lock.contains("not requested"), "{out}");
    let _ = std::fs::remove_dir_all(&dir);
}

/// Real-time requests that cannot make sense are refused before anything
/// starts (a CPU the process may not run on used to panic and hang `run`).
#[test]
fn impossible_realtime_requests_are_refused_up_front() {
    let dir = std::env::temp_dir().join(format!("lhvp-cli-rt-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap_or_else(|e| panic!("{e}"));
    let f = dir.join("run.toml");
    std::fs::write(&f, "[realtime]\ncpu = 99999\n").unwrap_or_else(|e| panic!("{e}"));
    let cfg = f.to_string_lossy().into_owned();
    for args in [
        vec!["run", "--cpu", "99999"],
        vec!["run", "--run-file", &cfg],
        vec!["run", "--fifo-priority", "0"],
        vec!["run", "--fifo-priority", "150"],
    ] {
        // Spawned with a deadline: the old failure was a hang.
        let mut c = lhvp_cmd()
            .args(&args)
            .stdout(std::process::Stdio::piped())
            .stderr(std::process::Stdio::piped())
            .spawn()
            .unwrap_or_else(|e| panic!("{e}"));
        let t0 = std::time::Instant::now();
        while matches!(c.try_wait(), Ok(None)) && t0.elapsed().as_secs() < 20 {
            std::thread::sleep(std::time::Duration::from_millis(20));
        }
        let hung = matches!(c.try_wait(), Ok(None));
        if hung {
            // Hung, it ignores SIGINT and SIGTERM: SIGKILL.
            let _ = c.kill();
        }
        let o = c.wait_with_output().unwrap_or_else(|e| panic!("{e}"));
        let t = text(&o);
        assert!(!hung, "{args:?} still running after 20 s:\n{t}");
        assert!(!o.status.success(), "{args:?}: {t}");
        assert!(
            t.contains("allowed") && !t.contains("panicked"),
            "{args:?}: {t}"
        );
    }
    let _ = std::fs::remove_dir_all(&dir);
}

/// `lhvp run` with no peers says what it waits for, gives up after the
/// init timeout with its own exit status, and still writes its run folder.
#[test]
fn run_with_no_peers_says_so_and_gives_up_with_exit_5() {
    let dir = std::env::temp_dir().join(format!("lhvp-cli-nopeer-{}", std::process::id()));
    let prefix = format!("lhvp-t-nopeer-{}", std::process::id());
    let o = lhvp(&[
        "run",
        "--prefix",
        &prefix,
        "--steps",
        "2",
        "--candidates",
        "100",
        "--init-timeout-s",
        "1",
        "--out",
        &dir.to_string_lossy(),
    ]);
    let t = text(&o);
    assert_eq!(o.status.code(), Some(5), "{t}");
    assert!(t.contains("waiting for the arm driver"), "{t}");
    assert!(t.contains("no joint state from the arm driver"), "{t}");
    let lat: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(dir.join("latency.json")).unwrap_or_else(|e| panic!("{e}")),
    )
    .unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(lat["exit_code"], 5);
    assert!(dir.join("summary.json").exists());
    let _ = std::fs::remove_dir_all(&dir);
}

/// A run folder that cannot be made is an error that says why, on the
/// one line (a path under a file: "Not a directory").
#[test]
fn a_run_folder_that_cannot_be_made_says_why() {
    let file = std::env::temp_dir().join(format!("lhvp-cli-notdir-{}", std::process::id()));
    std::fs::write(&file, "").unwrap_or_else(|e| panic!("{e}"));
    let out = file.join("run");
    let out = out.to_string_lossy();
    for args in [
        &[
            "hil",
            "--steps",
            "1",
            "--prefix",
            "lhvp-t-notdir",
            "--out",
            &out,
        ][..],
        &["eval", "--quick", "--out", &out][..],
    ] {
        let o = lhvp(args);
        let t = text(&o);
        assert!(
            !o.status.success()
                && t.lines()
                    .any(|l| l.contains(&format!("creating {out}: Not a directory"))),
            "{args:?}: {t}"
        );
    }
    let _ = std::fs::remove_file(&file);
}

/// A negative number is a value like any other: it gets the flag's own
/// range message, not clap's "unexpected argument '-1'".
#[test]
fn a_negative_number_gets_the_flags_range_message() {
    for (args, needle) in [
        (
            &["run", "--max-s", "-1"][..],
            "--max-s -1: allowed a finite number of seconds > 0",
        ),
        (
            &["run", "--init-timeout-s", "-1"][..],
            "--init-timeout-s -1: allowed",
        ),
        (
            &["hil", "--tick-hz", "-5"][..],
            "--tick-hz -5: allowed 100 ..= 1000",
        ),
        (
            &["run", "--stop-at-poses", "-2"][..],
            "-2 s: allowed 0 ..= 60 s",
        ),
        (
            &["run", "--laps", "-1"][..],
            "invalid value '-1' for '--laps",
        ),
    ] {
        let o = lhvp(args);
        let t = text(&o);
        assert!(!o.status.success() && t.contains(needle), "{args:?}: {t}");
        assert!(!t.contains("unexpected argument"), "{args:?}: {t}");
    }
}

/// Every count a user gives has a bound the error names, checked before
/// anything is built for it: `--laps` beyond 10000 (4e9 laps once reached
/// 4.3 GB in 6 s) and `--candidates` beyond the planner's 1000000 are
/// refused, by every command that takes them.
#[test]
fn counts_beyond_their_bound_are_refused_by_name() {
    for cmd in ["run", "mock-base", "mock-arm", "hil"] {
        for (flag, value, allowed) in [
            ("--laps", "4000000000", "allowed 1 ..= 10000"),
            ("--laps", "10001", "allowed 1 ..= 10000"),
            ("--candidates", "4000000000", "allowed 1 ..= 1000000"),
        ] {
            let o = lhvp(&[cmd, flag, value, "--prefix", "lhvp-t-bounds"]);
            let t = text(&o);
            assert!(
                !o.status.success() && t.contains(&format!("{flag} {value}: {allowed}")),
                "{cmd} {flag} {value}: {t}"
            );
        }
    }
}

/// The longest patrol allowed (10000 laps) is set up in time linear in
/// its length, and a signal during its setup stops the run with the
/// signal's exit status (before: 10000 laps took 47 s to set up, and a
/// signal was not seen until then).
#[test]
fn a_signal_during_the_setup_of_the_longest_patrol_stops_the_run() {
    let dir = std::env::temp_dir().join(format!("lhvp-cli-setup-sig-{}", std::process::id()));
    let prefix = format!("lhvp-t-setup-sig-{}", std::process::id());
    let mut child = lhvp_cmd()
        .args([
            "run",
            "--laps",
            "10000",
            "--init-timeout-s",
            "600",
            "--prefix",
            &prefix,
            "--out",
        ])
        .arg(&dir)
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap_or_else(|e| panic!("{e}"));
    std::thread::sleep(std::time::Duration::from_millis(300));
    let pid = rustix::process::Pid::from_child(&child);
    let _ = rustix::process::kill_process(pid, rustix::process::Signal::TERM);
    // A hang guard only (the run would otherwise wait 600 s for peers).
    let t0 = std::time::Instant::now();
    let status = loop {
        if let Some(s) = child.try_wait().unwrap_or_else(|e| panic!("{e}")) {
            break s;
        }
        if t0.elapsed() > std::time::Duration::from_secs(120) {
            let _ = child.kill();
            panic!("the run did not stop within 120 s of SIGTERM");
        }
        std::thread::sleep(std::time::Duration::from_millis(20));
    };
    let o = child.wait_with_output().unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(status.code(), Some(128 + 15), "{status}: {}", text(&o));
    let _ = std::fs::remove_dir_all(&dir);
}

/// The soak, short: patrols with random faults, each recovered or latched
/// as specified, nothing beyond a limit, and the report says so.
#[test]
fn a_short_soak_recovers_or_latches_every_fault() {
    let out = std::env::temp_dir().join(format!("lhvp-soak-{}.json", std::process::id()));
    // Five patrols measure the allocator's run-to-run variation more than a
    // trend: +260 to +1348 KiB after the first full patrol in 13 runs of
    // this soak (three builds, docs/testing.md), against the full soak's
    // 1024 KiB. 3072 KiB still catches the growth the limit is for (39 →
    // 85 MiB over a 10⁶-tick soak without the allocator's bounds).
    let o = lhvp(&[
        "soak",
        "--ticks",
        "60000",
        "--candidates",
        "100",
        "--seed",
        "7",
        "--flat-within-kib",
        "3072",
        "--out",
        &out.to_string_lossy(),
    ]);
    let t = text(&o);
    assert!(o.status.success(), "{t}");
    let r: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&out).unwrap_or_else(|e| panic!("{e}")))
            .unwrap_or_else(|e| panic!("{e}"));
    assert!(r["ticks"].as_u64().unwrap_or(0) >= 60000, "{r}");
    assert!(r["faults"].as_u64().unwrap_or(0) >= r["patrols"].as_u64().unwrap_or(99));
    assert_eq!(r["unexpected"], 0, "{r}");
    assert_eq!(r["violations"], 0, "{r}");
    assert_eq!(
        r["recovered"].as_u64().unwrap_or(0) + r["latched"].as_u64().unwrap_or(0),
        r["patrols"].as_u64().unwrap_or(0)
    );
    // Memory: the baseline is a patrol that ran to its end, and the soak
    // would have failed past the bound it was given.
    let growth = r["rss_growth_kib"].as_u64().unwrap_or(u64::MAX);
    assert!(growth <= 3072, "{r}");
    // A line per patrol, printed above the progress bar (or alone, the bar
    // hidden when stderr is not a terminal).
    let lines = t
        .lines()
        .filter(|l| l.trim_start().starts_with("patrol ") && l.contains(" ticks, "))
        .count() as u64;
    assert_eq!(Some(lines), r["patrols"].as_u64(), "{t}");
    assert!(r["rss_baseline_kib"].as_u64().unwrap_or(0) > 0, "{r}");
    let _ = std::fs::remove_file(&out);
}

/// `lhvp eval --scene FILE --path NAME` runs the study on a user's own
/// scene and path (and the one-path experiments on that path), and a path
/// the scene does not have is refused before any run, by name.
#[test]
fn eval_runs_on_a_scene_and_path_of_ones_own() {
    let scene = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../docs/eval/scenes/yard.toml"
    );
    let out = std::env::temp_dir().join(format!("lhvp-cli-eval-own-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&out);
    let o = lhvp(&[
        "eval",
        "--quick",
        "--only",
        "coverage,ablation",
        "--seeds",
        "1",
        "--methods",
        "lhvp",
        "--scene",
        scene,
        "--path",
        "aisle",
        "--out",
        &out.to_string_lossy(),
    ]);
    let t = text(&o);
    assert!(o.status.success(), "{t}");
    let r: serde_json::Value = serde_json::from_slice(
        &std::fs::read(out.join("results.json")).unwrap_or_else(|e| panic!("{e}")),
    )
    .unwrap_or_else(|e| panic!("{e}"));
    let runs = r["runs"].as_array().cloned().unwrap_or_default();
    // The coverage study's lhvp run and the ablation's (the same one), and
    // the ablation's lhvp-nofilter, all on the aisle of the yard (under the
    // paper's gain, the default, the study has no second weighting's row).
    assert_eq!(runs.len(), 3, "{r}");
    for run in &runs {
        assert_eq!(run["spec"]["layout"], scene);
        assert_eq!(run["spec"]["path"], "aisle");
        assert!(run["all_images"]["mean"].as_f64().unwrap_or(0.0) > 0.0);
    }
    let report = std::fs::read_to_string(out.join("report.md")).unwrap_or_else(|e| panic!("{e}"));
    assert!(report.contains("aisle"), "{report}");
    let o = lhvp(&[
        "eval",
        "--quick",
        "--scene",
        scene,
        "--path",
        "zigzag",
        "--out",
        &out.to_string_lossy(),
    ]);
    let t = text(&o);
    assert!(!o.status.success(), "{t}");
    assert!(t.contains("path zigzag") && t.contains("yard.toml"), "{t}");
    let _ = std::fs::remove_dir_all(&out);
}

/// `lhvp bench raycast` on a ray file of its own: JSON with the figures,
/// the rays it cast written back byte for byte, every voxel centre of the
/// occupancy inside the grid; and a ray file that is not one, a second
/// ray set, or a bad range refused by name.
#[test]
fn bench_raycast_casts_a_ray_file_and_writes_the_same_work_back() {
    let dir = std::env::temp_dir().join(format!("lhvp-bench-raycast-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap_or_else(|e| panic!("{e}"));
    // From above the triangle's centre straight down (hits the floor at
    // 1 m), and level out of the grid far off (meets nothing).
    let rays = [
        lhvp_world::Ray {
            origin: glam::Vec3::new(0.0, 0.0, 1.0),
            dir: glam::Vec3::NEG_Z,
        },
        lhvp_world::Ray {
            origin: glam::Vec3::new(0.0, 0.0, 50.0),
            dir: glam::Vec3::X,
        },
    ];
    let bytes = lhvp_world::encode_rays(&rays);
    let file = dir.join("rays.bin");
    std::fs::write(&file, &bytes).unwrap_or_else(|e| panic!("{e}"));
    let back = dir.join("back.bin");
    let occ = dir.join("occ.txt");
    // `bench raycast` of the ray file, with `more` arguments.
    let cast = |more: &[&str]| {
        let mut args = vec![
            "bench",
            "raycast",
            "--scene",
            "triangle",
            "--rays",
            file.to_str().unwrap_or_default(),
        ];
        args.extend_from_slice(more);
        lhvp(&args)
    };
    let o = cast(&[
        "--passes",
        "2",
        "--write-rays",
        back.to_str().unwrap_or_default(),
        "--write-occupancy",
        occ.to_str().unwrap_or_default(),
    ]);
    let t = text(&o);
    let v = json_of(&o);
    assert_eq!(v["rays"], 2, "{t}");
    assert_eq!(v["hits"], 1, "{t}");
    assert_eq!(v["agree"], true, "{t}");
    assert_eq!(v["scene"], "triangle", "{t}");
    assert_eq!(v["max_range_m"], 3.0, "{t}");
    assert!(v["rays_per_s"].as_f64().is_some_and(|r| r > 0.0), "{t}");
    // Down from 1 m: the 20 free voxels of 5 cm above the floor, then the
    // floor's.
    assert_eq!(v["voxel_steps"], 21, "{t}");
    assert_eq!(std::fs::read(&back).ok(), Some(bytes.clone()));
    // A file that cannot be written (its folder is a file) is a failed run,
    // exit 1, not bad input.
    let unwritable = file.join("back.bin");
    let o = cast(&[
        "--passes",
        "1",
        "--write-rays",
        unwritable.to_str().unwrap_or_default(),
    ]);
    assert_eq!(o.status.code(), Some(1), "{}", text(&o));
    assert!(text(&o).contains("cannot write"), "{}", text(&o));
    let occupancy = std::fs::read_to_string(&occ).unwrap_or_default();
    let lines: Vec<&str> = occupancy.lines().collect();
    assert!(lines.len() > 10_000, "{} occupied voxels", lines.len());
    for l in lines.iter().step_by(997) {
        let xyz: Vec<f32> = l.split(' ').filter_map(|w| w.parse().ok()).collect();
        assert!(xyz.len() == 3 && xyz.iter().all(|c| c.is_finite()), "{l}");
        assert!(xyz[2] > -0.05 && xyz[2] < 3.1, "{l}");
    }

    // A file cut mid-record, a direction that is not unit, two sets, a
    // bad range: each refused with what is wrong.
    let cut = dir.join("cut.bin");
    std::fs::write(&cut, &bytes[..30]).unwrap_or_else(|e| panic!("{e}"));
    let mut long = rays;
    long[1].dir = glam::Vec3::new(2.0, 0.0, 0.0);
    let bad = dir.join("bad.bin");
    std::fs::write(&bad, lhvp_world::encode_rays(&long)).unwrap_or_else(|e| panic!("{e}"));
    let (cut, bad, file) = (
        cut.to_str().unwrap_or_default(),
        bad.to_str().unwrap_or_default(),
        file.to_str().unwrap_or_default(),
    );
    for (args, needles) in [
        (
            vec!["--rays", cut],
            vec!["cut.bin", "30 bytes", "24-byte records"],
        ),
        (
            vec!["--rays", bad],
            vec!["bad.bin", "record 1 (byte 24)", "length 2"],
        ),
        (
            vec!["--rays", file, "--from-run", "."],
            vec!["cannot be used with"],
        ),
        (vec![], vec!["--rays", "--from-run"]),
        (
            vec!["--rays", file, "--max-range", "0"],
            vec!["--max-range", "> 0"],
        ),
        (
            vec!["--rays", file, "--passes", "0"],
            vec!["--passes", "1 to 1000"],
        ),
        (
            vec!["--from-run", "/nonexistent-run"],
            vec!["/nonexistent-run/camera_poses.csv"],
        ),
    ] {
        let mut all = vec!["bench", "raycast", "--scene", "triangle"];
        all.extend(args.iter().copied());
        let o = lhvp(&all);
        let t = text(&o);
        assert!(!o.status.success(), "{all:?} succeeded: {t}");
        assert!(!t.contains("panicked"), "{t}");
        for n in needles {
            assert!(t.contains(n), "{all:?}: `{n}` missing: {t}");
        }
    }
    let _ = std::fs::remove_dir_all(&dir);
}

/// `lhvp bench plan` on one short path with few candidates: JSON with the
/// reference and the planner's step times and that they chose the same
/// views; a path the scene lacks, or no threads, refused by name.
#[test]
fn bench_plan_times_the_reference_and_the_planner_and_compares_their_views() {
    let o = lhvp(&[
        "bench",
        "plan",
        "--scene",
        "linear",
        "--path",
        "straight",
        "--candidates",
        "30",
        "--threads",
        "2",
        "--json",
    ]);
    let t = text(&o);
    let v = json_of(&o);
    let row = &v[0];
    assert_eq!(row["scene"], "linear", "{t}");
    assert_eq!(row["path"], "straight", "{t}");
    assert_eq!(row["candidates"], 30, "{t}");
    assert_eq!(row["threads"], 2, "{t}");
    assert_eq!(row["identical"], true, "{t}");
    assert!(row["steps"].as_u64().is_some_and(|n| n > 3), "{t}");
    for k in [
        "reference",
        "fast",
        "fast_all_cores",
        "lookahead",
        "lookahead_all_cores",
    ] {
        let (m, p) = (&row[k]["median_ms"], &row[k]["p99_ms"]);
        assert!(
            m.as_f64()
                .zip(p.as_f64())
                .is_some_and(|(m, p)| 0.0 < m && m <= p),
            "{k}: {t}"
        );
    }
    for (args, needle) in [
        (vec!["--scene", "linear", "--path", "nowhere"], "paths: "),
        (vec!["--threads", "0"], "--threads must be 1 to 1024"),
    ] {
        let mut all = vec!["bench", "plan"];
        all.extend(args.iter().copied());
        let o = lhvp(&all);
        let t = text(&o);
        assert!(!o.status.success() && !t.contains("panicked"), "{t}");
        assert!(t.contains(needle), "`{needle}` missing: {t}");
    }
}

/// `lhvp scene generate` writes a site that `scene info` reads, with its
/// patrol clear of the equipment; bad sizes and counts are refused by name.
#[test]
fn scene_generate_writes_a_site_that_loads_with_a_clear_patrol() {
    let dir = std::env::temp_dir().join(format!("lhvp-generate-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap_or_else(|e| panic!("{e}"));
    let out = dir.join("site.toml");
    let out_s = out.to_str().unwrap_or_default();
    let o = lhvp(&[
        "scene", "generate", "--size-m", "30", "24", "--assets", "5", "--seed", "2", "--out", out_s,
    ]);
    let t = text(&o);
    assert!(o.status.success(), "{t}");
    assert!(t.contains("5 assets in 2 bands of 4 cells"), "{t}");
    assert!(
        t.contains("on the voxel grid") && !t.contains("not checked"),
        "{t}"
    );
    let o = lhvp(&["scene", "info", out_s]);
    let t = text(&o);
    assert!(o.status.success(), "{t}");
    assert!(t.contains("serpentine") && !t.contains("COLLIDES"), "{t}");
    let targets = t
        .lines()
        .filter(|l| l.trim_start().starts_with("a000") && l.contains(" target "))
        .count();
    assert_eq!(targets, 5, "{t}");
    for (args, needle) in [
        (vec!["--size-m", "30", "24", "--assets", "500"], "--assets"),
        (vec!["--size-m", "5", "24", "--assets", "2"], "20 ..= 2000"),
        (vec!["--size-m", "30", "--assets", "2"], "--size-m"),
    ] {
        let mut all = vec!["scene", "generate", "--out", out_s];
        all.extend(args.iter().copied());
        let o = lhvp(&all);
        let t = text(&o);
        assert!(
            !o.status.success() && !t.contains("panicked"),
            "{all:?}: {t}"
        );
        assert!(t.contains(needle), "`{needle}` missing: {t}");
    }
    let _ = std::fs::remove_dir_all(&dir);
}

/// The exit statuses `--help` documents, each from a command that should
/// give it; and `--json`: stdout is one JSON document, nothing else.
#[test]
fn each_exit_status_means_what_the_help_says_and_json_is_all_of_stdout() {
    let dir = std::env::temp_dir().join(format!("lhvp-cli-status-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let code = |args: &[&str]| lhvp(args).status.code();
    // 2: usage, and input that is not what is allowed.
    assert_eq!(code(&["sim", "--method", "nope"]), Some(2));
    assert_eq!(code(&["sim", "--tick-hz", "5"]), Some(2));
    assert_eq!(code(&["scene", "info", "/no/such/scene.toml"]), Some(2));
    // 0, and one JSON document on stdout.
    let run = dir.join("run");
    let o = lhvp(&[
        "sim",
        "--candidates",
        "100",
        "--no-coverage",
        "--json",
        "--out",
        &run.to_string_lossy(),
    ]);
    let v = json_of(&o);
    assert_eq!(v["summary"]["runtime"], "sim", "{v}");
    assert!(v["files"].as_array().is_some_and(|f| f.len() >= 7), "{v}");
    for args in [
        &["robot", "check", "--json"][..],
        &["scene", "info", "triangle", "--json"][..],
        &["plan", "--candidates", "50", "--json"][..],
    ] {
        let v = json_of(&lhvp(args));
        assert!(v.as_object().is_some_and(|m| m.len() >= 5), "{args:?}: {v}");
    }
    // 3: a check failed (a replay that is not bit-identical).
    let rec = std::fs::read(run.join("recording.mcap")).unwrap_or_else(|e| panic!("{e}"));
    let f = dir.join("tampered.mcap");
    // The last byte of the 1000th tick's recorded output flipped.
    rewrite_mcap(
        &rec,
        &f,
        Box::new(|topic: &str, i: usize, data: &mut Vec<u8>| {
            if topic == "/lhvp/tick"
                && i == 1000
                && let Some(b) = data.last_mut()
            {
                *b ^= 1;
            }
            true
        }),
    );
    let o = lhvp(&["replay", &f.to_string_lossy()]);
    assert_eq!(o.status.code(), Some(3), "{}", text(&o));
    assert!(text(&o).contains("not bit-identical"), "{}", text(&o));
    // A recording that is not one is bad input.
    std::fs::write(&f, b"not an mcap file").unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(code(&["replay", &f.to_string_lossy()]), Some(2));
    let _ = std::fs::remove_dir_all(&dir);
}

/// The diagnostics' levels: warnings by default (a path through an asset
/// makes `scene info` warn), none under `-q`; each `-v` one level more
/// (`-v` info, `-vv` debug, `-vvv` trace), and no more than asked.
#[test]
fn diagnostics_are_warnings_by_default_none_with_q_and_a_level_more_per_v() {
    let dir = std::env::temp_dir().join(format!("lhvp-cli-levels-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap_or_else(|e| panic!("{e}"));
    let yard = std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../docs/eval/scenes/yard.toml"
    ))
    .unwrap_or_else(|e| panic!("{e}"));
    // Straight through the tank at (-4.0, 3.5).
    let scene = dir.join("through.toml");
    std::fs::write(
        &scene,
        yard + "\n[[path]]\nname = \"through\"\npoints_m = [[-5.5, 3.5], [-2.5, 3.5]]\n",
    )
    .unwrap_or_else(|e| panic!("{e}"));
    let scene = scene.to_string_lossy();
    let stderr = |flags: &[&str]| {
        let o = lhvp_cmd()
            .env_remove("RUST_LOG")
            .args(flags)
            .args(["scene", "info", &scene])
            .output()
            .unwrap_or_else(|e| panic!("{e}"));
        assert_eq!(o.status.code(), Some(0), "{flags:?}: {}", text(&o));
        String::from_utf8_lossy(&o.stderr).into_owned()
    };
    let has = |t: &str, level: &str| t.lines().any(|l| l.trim_start().starts_with(level));
    let warns = |t: &str| has(t, "WARN") && t.contains("path `through`: the body collides");
    let t = stderr(&[]);
    assert!(warns(&t) && !has(&t, "INFO"), "default: {t}");
    // Plain text into a pipe: no terminal colours.
    assert!(!t.contains('\x1b'), "{t:?}");
    let t = stderr(&["-q"]);
    assert!(!warns(&t) && !has(&t, "INFO"), "-q: {t}");
    let t = stderr(&["-v"]);
    assert!(warns(&t) && has(&t, "INFO") && !has(&t, "DEBUG"), "-v: {t}");
    let t = stderr(&["-vv"]);
    assert!(has(&t, "DEBUG") && !has(&t, "TRACE"), "-vv: {t}");
    let t = stderr(&["-vvv"]);
    assert!(has(&t, "TRACE"), "-vvv: {t}");
    let _ = std::fs::remove_dir_all(&dir);
}

/// A vendor's arm description with mesh collisions (hw/ur5: example-robot-
/// data's UR5) by its config alone: `robot check` prints its convex
/// hulls, and `plan` and `sim` run with it.
#[test]
fn a_vendor_urdf_with_mesh_collisions_plans_and_runs() {
    let robot = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../hw/ur5/robot.toml");
    let robot = robot.to_string_lossy();
    let o = lhvp(&["robot", "check", "--robot", &robot]);
    assert_eq!(o.status.code(), Some(0), "{}", text(&o));
    let hulls = text(&o)
        .lines()
        .filter(|l| l.contains("convex hull of") && l.contains("package://example-robot-data/"))
        .count();
    assert_eq!(hulls, 6, "{}", text(&o));
    let v = json_of(&lhvp(&[
        "plan",
        "--robot",
        &robot,
        "--candidates",
        "200",
        "--json",
    ]));
    let views = v["views"].as_array().map_or(0, Vec::len);
    assert!(views > 10, "{v}");
    assert!(
        v["coverage_pct_planner_model"].as_f64().unwrap_or(0.0) > 10.0,
        "{v}"
    );
    let dir = std::env::temp_dir().join(format!("lhvp-cli-ur5-{}", std::process::id()));
    let o = lhvp(&[
        "sim",
        "--robot",
        &robot,
        "--candidates",
        "200",
        "--no-coverage",
        "--json",
        "--out",
        &dir.to_string_lossy(),
    ]);
    let v = json_of(&o);
    assert_eq!(v["summary"]["safety"]["limit_violations"], 0, "{v}");
    assert!(
        v["summary"]["views"]["due"].as_u64().unwrap_or(0) > 10,
        "{v}"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

/// docs/cli.md is every command's `--help`, as the binary prints it
/// (`LHVP_BLESS=1 cargo test -p lhvp --test cli docs_cli` rewrites it).
#[test]
fn docs_cli_md_is_every_commands_help() {
    let commands = [
        "",
        "robot",
        "robot check",
        "plan",
        "sim",
        "run",
        "mock-base",
        "mock-arm",
        "hil",
        "eval",
        "soak",
        "bench",
        "bench latency",
        "bench raycast",
        "bench plan",
        "replay",
        "scene",
        "scene info",
        "scene generate",
        "scene render",
    ];
    let mut doc = String::from(
        "# The command line\n\nEvery command's `--help`, as `lhvp` prints it (a test holds this file to the binary).\n",
    );
    for c in commands {
        let mut args: Vec<&str> = c.split_whitespace().collect();
        args.push("--help");
        let o = lhvp(&args);
        assert_eq!(o.status.code(), Some(0), "{c}: {}", text(&o));
        doc.push_str(&format!(
            "\n## `lhvp {c}{}--help`\n\n```text\n{}```\n",
            if c.is_empty() { "" } else { " " },
            String::from_utf8_lossy(&o.stdout)
        ));
    }
    let file = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../docs/cli.md");
    if std::env::var_os("LHVP_BLESS").is_some() {
        std::fs::write(&file, &doc).unwrap_or_else(|e| panic!("{e}"));
    }
    let on_disk = std::fs::read_to_string(&file).unwrap_or_default();
    assert!(
        on_disk == doc,
        "docs/cli.md differs from the binary's --help: run LHVP_BLESS=1 cargo test -p lhvp --test cli docs_cli"
    );
}
