//! # lhvp-gen-bindings — the contract in C
//!
//! One job: generate `bindings/c/lhvp_msgs.h`, the C declarations of
//! `lhvp-msgs`' payloads, their type names and `MAX_JOINTS`, from the
//! crate's own source with cbindgen, so a driver in C or C++ declares the
//! payloads as the executor lays them out. `bindings/python/lhvp_msgs.py`
//! holds the same for Python's ctypes, written by hand; this crate's test
//! holds both to the Rust layout, field by field.

use std::path::{Path, PathBuf};

/// The header's path, from the workspace's root.
pub const HEADER: &str = "bindings/c/lhvp_msgs.h";

/// The workspace's root.
pub fn workspace_root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

/// Each payload's name and its iceoryx2 type name (`lhvp_msgs::type_names`).
pub const PAYLOADS: [(&str, &str); 6] = [
    ("OdometryMsg", lhvp_msgs::type_names::ODOMETRY),
    ("JointStateMsg", lhvp_msgs::type_names::JOINT_STATE),
    ("JointSetpointMsg", lhvp_msgs::type_names::JOINT_SETPOINT),
    ("StatusMsg", lhvp_msgs::type_names::STATUS),
    ("TriggerMsg", lhvp_msgs::type_names::TRIGGER),
    ("PingMsg", lhvp_msgs::type_names::PING),
];

/// `JointStateMsg` → `LHVP_TYPE_NAME_JOINT_STATE`: the macro that holds a
/// payload's type name in C.
pub fn type_name_macro(payload: &str) -> String {
    let mut out = String::from("LHVP_TYPE_NAME");
    for c in payload.trim_end_matches("Msg").chars() {
        if c.is_uppercase() {
            out.push('_');
        }
        out.push(c.to_ascii_uppercase());
    }
    out
}

/// The type names as macros (cbindgen does not export string constants).
fn type_name_defines() -> String {
    let mut s = String::from("\n/* The iceoryx2 type name of each payload. */\n");
    for (name, type_name) in PAYLOADS {
        s.push_str(&format!(
            "#define {} \"{type_name}\"\n",
            type_name_macro(name)
        ));
    }
    s
}

/// The header, generated from `crates/lhvp-msgs/src/types.rs`.
pub fn header() -> Result<String, cbindgen::Error> {
    let types = workspace_root().join("crates/lhvp-msgs/src/types.rs");
    let config = cbindgen::Config {
        language: cbindgen::Language::C,
        include_guard: Some("LHVP_MSGS_H".into()),
        header: Some(
            "/* lhvp-msgs: the payloads the executor and its peers exchange over\n \
             * iceoryx2, as the Rust crate lays them out (#[repr(C)]). Generated\n \
             * by `cargo run -p lhvp-gen-bindings` from crates/lhvp-msgs/src/types.rs:\n \
             * do not edit. A peer declares each payload under its type name, with\n \
             * this layout, or iceoryx2 refuses the connection. */"
                .into(),
        ),
        sys_includes: vec!["stdint.h".into()],
        no_includes: true,
        documentation: true,
        usize_is_size_t: true,
        cpp_compat: true,
        style: cbindgen::Style::Both,
        // The payloads are used by no function here: name them.
        export: cbindgen::ExportConfig {
            include: PAYLOADS.iter().map(|(n, _)| n.to_string()).collect(),
            rename: [("MAX_JOINTS".to_string(), "LHVP_MAX_JOINTS".to_string())]
                .into_iter()
                .collect(),
            ..cbindgen::ExportConfig::default()
        },
        after_includes: Some(type_name_defines()),
        ..cbindgen::Config::default()
    };
    let mut out = Vec::new();
    cbindgen::Builder::new()
        .with_config(config)
        .with_src(types)
        .generate()?
        .write(&mut out);
    Ok(String::from_utf8_lossy(&out).into_owned())
}
