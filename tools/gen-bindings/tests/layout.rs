//! The contract in C and in Python is the Rust contract: the checked-in
//! header is the one cbindgen generates, and a C program compiled against
//! it, and Python's ctypes classes, lay out every payload as Rust does —
//! each size, alignment and field offset, every field, in order — under
//! the same type names.

#[path = "../../../tests/support/skip.rs"]
mod skip;

use std::fmt::Write as _;
use std::mem::{align_of, offset_of, size_of};
use std::path::PathBuf;
use std::process::Command;

use lhvp_msgs::{
    JointSetpointMsg, JointStateMsg, OdometryMsg, PingMsg, StatusMsg, TriggerMsg, type_names,
};

/// A payload's layout: its type name, size, alignment and fields with
/// their offsets and sizes, in declaration order.
#[derive(Debug, PartialEq)]
struct Layout {
    name: String,
    type_name: String,
    size: usize,
    align: usize,
    fields: Vec<(String, usize, usize)>,
}

/// The size of the field `f` picks.
fn field_size<T, F>(_: fn(&T) -> &F) -> usize {
    size_of::<F>()
}

/// The Rust layouts. A struct literal of every field listed (and no
/// `..`) makes a field left out of the list a compile error.
macro_rules! layouts {
    ($($ty:ident $tn:expr => { $($f:ident),* $(,)? })*) => {{
        $(
            const _: fn() -> $ty = || $ty { $($f: Default::default()),* };
        )*
        vec![$(Layout {
            name: stringify!($ty).into(),
            type_name: $tn.into(),
            size: size_of::<$ty>(),
            align: align_of::<$ty>(),
            fields: vec![$((
                stringify!($f).to_string(),
                offset_of!($ty, $f),
                field_size(|m: &$ty| &m.$f),
            )),*],
        }),*]
    }};
}

fn rust() -> Vec<Layout> {
    layouts! {
        OdometryMsg type_names::ODOMETRY => {
            seq, stamp_ns, x_m, y_m, yaw_rad, v_mps, yaw_rate_rps, publish_ns,
        }
        JointStateMsg type_names::JOINT_STATE => {
            seq, stamp_ns, n_joints, reserved, q, qd, publish_ns,
        }
        JointSetpointMsg type_names::JOINT_SETPOINT => {
            seq, stamp_ns, n_joints, reserved, q, qd, qdd, odom_publish_ns,
            joints_publish_ns, fresh, reserved2,
        }
        StatusMsg type_names::STATUS => {
            seq, stamp_ns, tick, mode, hold, fault, finished, step, views_on_time,
            views_late, views_missed, adopted, late_plans, rejected, reserved,
        }
        TriggerMsg type_names::TRIGGER => { seq, stamp_ns, kind, step }
        PingMsg type_names::PING => { seq, publish_ns }
    }
}

/// Layouts from lines `T <name> <type name> <size> <align>` and
/// `F <name> <field> <offset> <size>`.
fn parse(text: &str) -> Vec<Layout> {
    let mut out: Vec<Layout> = Vec::new();
    for line in text.lines() {
        let w: Vec<&str> = line.split_whitespace().collect();
        let n = |i: usize| -> usize {
            w.get(i)
                .and_then(|v| v.parse().ok())
                .unwrap_or_else(|| panic!("line `{line}`"))
        };
        match w.first() {
            Some(&"T") => out.push(Layout {
                name: w[1].into(),
                type_name: w[2].into(),
                size: n(3),
                align: n(4),
                fields: Vec::new(),
            }),
            Some(&"F") => {
                let last = out.last_mut().unwrap_or_else(|| panic!("field first"));
                assert_eq!(last.name, w[1], "line `{line}`");
                last.fields.push((w[2].into(), n(3), n(4)));
            }
            _ => panic!("line `{line}`"),
        }
    }
    out
}

fn root() -> PathBuf {
    lhvp_gen_bindings::workspace_root()
}

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("lhvp-bindings-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap_or_else(|e| panic!("{}: {e}", d.display()));
    d
}

fn run(cmd: &mut Command, what: &str) -> String {
    let o = cmd.output().unwrap_or_else(|e| panic!("{what}: {e}"));
    assert!(
        o.status.success(),
        "{what}: {}\n{}{}",
        o.status,
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    );
    String::from_utf8_lossy(&o.stdout).into_owned()
}

fn have(cmd: &str) -> Result<(), String> {
    Command::new(cmd)
        .arg("--version")
        .output()
        .map(|_| ())
        .map_err(|e| format!("`{cmd}` is needed: {e}"))
}

#[test]
fn the_checked_in_header_is_the_one_cbindgen_generates() {
    let generated = lhvp_gen_bindings::header().unwrap_or_else(|e| panic!("{e}"));
    let path = root().join(lhvp_gen_bindings::HEADER);
    let checked_in =
        std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    assert!(
        generated == checked_in,
        "{} is stale: run `cargo run -p lhvp-gen-bindings`",
        path.display()
    );
}

/// A C (or C++) program that prints the layouts as the header declares
/// them.
fn c_program(layouts: &[Layout]) -> String {
    let mut p = String::from(
        "#include <stddef.h>\n#include <stdio.h>\n#include \"lhvp_msgs.h\"\n\nint main(void) {\n",
    );
    for l in layouts {
        let _ = writeln!(
            p,
            "  printf(\"T %s %s %zu %zu\\n\", \"{0}\", {1}, sizeof({0}), (size_t)_Alignof({0}));",
            l.name,
            lhvp_gen_bindings::type_name_macro(&l.name)
        );
        for (f, _, _) in &l.fields {
            let _ = writeln!(
                p,
                "  printf(\"F %s %s %zu %zu\\n\", \"{0}\", \"{f}\", offsetof({0}, {f}), sizeof((({0} *)0)->{f}));",
                l.name
            );
        }
    }
    p.push_str("  return 0;\n}\n");
    p
}

fn compile_and_run(compiler: &str, std: &str, ext: &str) -> Vec<Layout> {
    let want = rust();
    let dir = tmp(compiler);
    let src = dir.join(format!("layout.{ext}"));
    let mut program = c_program(&want);
    if ext == "cpp" {
        program = program.replace("_Alignof(", "alignof(");
    }
    std::fs::write(&src, program).unwrap_or_else(|e| panic!("{e}"));
    let exe = dir.join("layout");
    run(
        Command::new(compiler)
            .args([std, "-Wall", "-Wextra", "-Werror", "-pedantic", "-I"])
            .arg(root().join("bindings/c"))
            .arg(&src)
            .arg("-o")
            .arg(&exe),
        compiler,
    );
    let got = parse(&run(&mut Command::new(&exe), "the layout program"));
    let _ = std::fs::remove_dir_all(&dir);
    got
}

#[test]
fn the_c_header_lays_out_every_payload_as_rust_does() {
    if skip::skipped("the C header's layout", have("cc")) {
        return;
    }
    assert_eq!(compile_and_run("cc", "-std=c11", "c"), rust());
}

#[test]
fn the_c_header_compiles_as_cxx_with_the_same_layout() {
    if skip::skipped("the C header in C++", have("c++")) {
        return;
    }
    assert_eq!(compile_and_run("c++", "-std=c++17", "cpp"), rust());
}

#[test]
fn the_python_ctypes_lay_out_every_payload_as_rust_does() {
    if skip::skipped("the Python ctypes' layout", have("python3")) {
        return;
    }
    let script = r#"
import ctypes, sys
sys.path.insert(0, sys.argv[1])
import lhvp_msgs as m
assert m.MAX_JOINTS == int(sys.argv[2]), m.MAX_JOINTS
for t in m.PAYLOADS:
    print("T", t.__name__, t.type_name(), ctypes.sizeof(t), ctypes.alignment(t))
    for name, _ in t._fields_:
        print("F", t.__name__, name, getattr(t, name).offset, getattr(t, name).size)
"#;
    let out = run(
        Command::new("python3")
            .arg("-c")
            .arg(script)
            .arg(root().join("bindings/python"))
            .arg(lhvp_msgs::MAX_JOINTS.to_string()),
        "python3",
    );
    assert_eq!(parse(&out), rust());
}

#[test]
fn a_layout_that_differs_is_told_apart() {
    // The comparison the tests above make sees a moved field, a size and a
    // type name.
    let good = rust();
    let mut text = String::new();
    for l in &good {
        let _ = writeln!(text, "T {} {} {} {}", l.name, l.type_name, l.size, l.align);
        for (f, o, n) in &l.fields {
            let _ = writeln!(text, "F {} {f} {o} {n}", l.name);
        }
    }
    assert_eq!(parse(&text), good);
    for (from, to) in [
        (
            "F OdometryMsg publish_ns 56 8",
            "F OdometryMsg publish_ns 48 8",
        ),
        ("F OdometryMsg stamp_ns 8 8", "F OdometryMsg stamp_ns 8 4"),
        (
            "T PingMsg lhvp::PingMsg::v1 16",
            "T PingMsg lhvp::PingMsg::v1 24",
        ),
        ("lhvp::StatusMsg::v1", "lhvp::StatusMsg::v2"),
    ] {
        assert!(text.contains(from), "{from}");
        assert_ne!(parse(&text.replace(from, to)), good, "{to}");
    }
}
