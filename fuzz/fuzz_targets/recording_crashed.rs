//! libFuzzer target: see `fuzz/cases.rs`, `recording_crashed`.
#![no_main]

#[allow(dead_code)]
#[path = "../cases.rs"]
mod cases;

static QUIET: std::sync::Once = std::sync::Once::new();

// As `recording`: a panic of the MCAP reader is caught and an error; one
// that escapes still aborts.
libfuzzer_sys::fuzz_target!(|data: &[u8]| {
    QUIET.call_once(|| std::panic::set_hook(Box::new(|_| {})));
    cases::recording_crashed(data)
});
