//! A run folder belongs to one run at a time and never mixes two.

use lhvp_exec::run_folder::{RUN_FILES, claim};

#[test]
fn a_claimed_run_folder_is_refused_to_a_second_run_and_cleared_for_the_next() {
    let dir = std::env::temp_dir().join(format!("lhvp-claim-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let first = claim(&dir).unwrap_or_else(|e| panic!("{e}"));
    std::fs::write(dir.join("summary.json"), "{}").unwrap_or_else(|e| panic!("{e}"));
    std::fs::write(dir.join("mine.txt"), "kept").unwrap_or_else(|e| panic!("{e}"));
    let why = claim(&dir)
        .err()
        .unwrap_or_else(|| panic!("two runs shared a folder"))
        .to_string();
    assert!(
        why.contains("in use by another run")
            && why.contains(&std::process::id().to_string())
            && why.contains(&dir.display().to_string()),
        "{why}"
    );
    assert!(
        dir.join("summary.json").exists(),
        "the refused run touched it"
    );
    drop(first);
    // The next run has it, without the last run's files (and with the
    // user's own).
    let _next = claim(&dir).unwrap_or_else(|e| panic!("{e}"));
    assert!(RUN_FILES.iter().all(|f| !dir.join(f).exists()));
    assert!(dir.join("mine.txt").exists());
    let _ = std::fs::remove_dir_all(&dir);
}
