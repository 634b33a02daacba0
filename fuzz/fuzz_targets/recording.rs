//! libFuzzer target: see `fuzz/cases.rs`, `recording`.
#![no_main]

#[path = "../cases.rs"]
mod cases;

libfuzzer_sys::fuzz_target!(|data: &[u8]| cases::recording(data));
