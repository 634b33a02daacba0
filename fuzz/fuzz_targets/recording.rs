//! libFuzzer target: see `fuzz/cases.rs`, `recording` (and `quiet_panics`).
#![no_main]

#[allow(dead_code)]
#[path = "../cases.rs"]
mod cases;

libfuzzer_sys::fuzz_target!(|data: &[u8]| {
    cases::quiet_panics();
    cases::recording(data)
});
