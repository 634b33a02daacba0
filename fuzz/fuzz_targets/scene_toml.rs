//! libFuzzer target: see `fuzz/cases.rs`, `scene_toml`.
#![no_main]

#[allow(dead_code)]
#[path = "../cases.rs"]
mod cases;

libfuzzer_sys::fuzz_target!(|data: &[u8]| cases::scene_toml(data));
