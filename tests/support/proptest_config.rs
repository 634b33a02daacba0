//! The proptest settings of the property tests: fixed seeds and case
//! counts in CI, so a failure reproduces; `LHVP_PROPTEST_FRESH=1` draws a
//! fresh seed per run (printed on failure), and `PROPTEST_CASES=N` sets
//! the number of cases.

use proptest::test_runner::{Config as ProptestConfig, RngSeed};

/// `cases` cases from the fixed `seed`, unless the environment says
/// otherwise.
pub fn config(cases: u32, seed: u64) -> ProptestConfig {
    let fresh = std::env::var("LHVP_PROPTEST_FRESH").is_ok_and(|v| v == "1");
    ProptestConfig {
        cases: std::env::var("PROPTEST_CASES")
            .ok()
            .and_then(|v| v.parse().ok())
            .unwrap_or(cases),
        rng_seed: if fresh {
            RngSeed::Random
        } else {
            RngSeed::Fixed(seed)
        },
        ..ProptestConfig::default()
    }
}
