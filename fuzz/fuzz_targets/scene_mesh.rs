//! libFuzzer target: see `fuzz/cases.rs`, `scene_mesh`.
#![no_main]

#[allow(dead_code)]
#[path = "../cases.rs"]
mod cases;

libfuzzer_sys::fuzz_target!(|data: &[u8]| cases::scene_mesh(data));
