//! libFuzzer target: see `fuzz/cases.rs`, `mesh`.
#![no_main]

#[allow(dead_code)]
#[path = "../cases.rs"]
mod cases;

libfuzzer_sys::fuzz_target!(|data: &[u8]| cases::mesh(data));
