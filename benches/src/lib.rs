//! Criterion benchmarks of lhvp live in `benches/benches/`.
