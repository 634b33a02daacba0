//! libFuzzer target: see `fuzz/cases.rs`, `recording`.
//!
//! `read_recording` catches a panic of the MCAP reader (third-party code
//! that indexes by lengths from the file) and returns an error, as `lhvp
//! replay` then says. libFuzzer's panic hook aborts on any panic, caught or
//! not, so it is replaced by a silent one here: a panic that escapes (this
//! project's own decoding or replay) still reaches libFuzzer's wrapper,
//! which aborts and reports it.
#![no_main]

#[allow(dead_code)]
#[path = "../cases.rs"]
mod cases;

static QUIET: std::sync::Once = std::sync::Once::new();

libfuzzer_sys::fuzz_target!(|data: &[u8]| {
    QUIET.call_once(|| std::panic::set_hook(Box::new(|_| {})));
    cases::recording(data)
});
