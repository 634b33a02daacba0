//! libFuzzer target: see `fuzz/cases.rs`, `robot`.
#![no_main]

#[allow(dead_code)]
#[path = "../cases.rs"]
mod cases;

libfuzzer_sys::fuzz_target!(|data: &[u8]| cases::robot(data));
