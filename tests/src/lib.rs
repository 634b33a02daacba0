//! End-to-end tests of lhvp live in `tests/tests/`.
