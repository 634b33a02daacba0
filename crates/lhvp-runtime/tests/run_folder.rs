//! A run folder belongs to one run at a time and never mixes two.

use lhvp_runtime::run_folder::{RUN_FILES, claim};

#[path = "../../../tests/support/skip.rs"]
mod skip;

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

fn fresh(tag: &str) -> std::path::PathBuf {
    let dir = std::env::temp_dir().join(format!("lhvp-claim-{tag}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap_or_else(|e| panic!("{e}"));
    dir
}

/// A `.lock` that is a symbolic link is refused, not followed: the file
/// it points to is neither truncated nor written.
#[test]
fn a_lock_that_is_a_symbolic_link_is_refused_and_its_target_left_alone() {
    let dir = fresh("symlink");
    let victim = dir.with_extension("victim");
    std::fs::write(&victim, "precious").unwrap_or_else(|e| panic!("{e}"));
    std::os::unix::fs::symlink(&victim, dir.join(".lock")).unwrap_or_else(|e| panic!("{e}"));
    let why = claim(&dir)
        .err()
        .unwrap_or_else(|| panic!("a symlinked lock was taken"))
        .to_string();
    assert!(
        why.contains(".lock") && why.contains("is a symbolic link: lhvp does not follow it"),
        "{why}"
    );
    assert_eq!(
        std::fs::read_to_string(&victim).unwrap_or_default(),
        "precious"
    );
    let _ = std::fs::remove_file(&victim);
    let _ = std::fs::remove_dir_all(&dir);
}

/// A folder that exists already is made the owner's alone, as a new one
/// is (0700), and so is its lock (0600); one that others can write to is
/// refused (they may have put links in it), and left as it was.
#[test]
fn a_pre_existing_run_folder_is_made_the_owners_alone() {
    use std::os::unix::fs::{MetadataExt, PermissionsExt};
    let dir = fresh("mode");
    for shared in [0o777, 0o1777, 0o770, 0o702] {
        std::fs::set_permissions(&dir, std::fs::Permissions::from_mode(shared))
            .unwrap_or_else(|e| panic!("{e}"));
        let why = claim(&dir)
            .err()
            .unwrap_or_else(|| panic!("a folder of mode {shared:o} was taken"))
            .to_string();
        assert!(
            why.contains("can be written by others") && why.contains(&format!("{shared:o}")),
            "{why}"
        );
        let md = std::fs::metadata(&dir).unwrap_or_else(|e| panic!("{e}"));
        assert_eq!(md.mode() & 0o7777, shared);
        assert!(!dir.join(".lock").exists());
    }
    std::fs::set_permissions(&dir, std::fs::Permissions::from_mode(0o755))
        .unwrap_or_else(|e| panic!("{e}"));
    std::fs::write(dir.join(".lock"), "").unwrap_or_else(|e| panic!("{e}"));
    std::fs::set_permissions(dir.join(".lock"), std::fs::Permissions::from_mode(0o666))
        .unwrap_or_else(|e| panic!("{e}"));
    let claimed = claim(&dir).unwrap_or_else(|e| panic!("{e}"));
    let mode = |p: &std::path::Path| {
        std::fs::metadata(p)
            .unwrap_or_else(|e| panic!("{e}"))
            .mode()
            & 0o777
    };
    assert_eq!(mode(&dir), 0o700);
    assert_eq!(mode(&dir.join(".lock")), 0o600);
    drop(claimed);
    let _ = std::fs::remove_dir_all(&dir);
}

/// A folder, or a lock in it, that belongs to another user is refused: its
/// owner could put links in it that the run would write through. (Needs
/// root, to give them away.)
#[test]
fn a_run_folder_or_lock_of_another_user_is_refused() {
    if skip::skipped(
        "run_folder::a_run_folder_or_lock_of_another_user_is_refused",
        skip::root_to("give a folder to another user"),
    ) {
        return;
    }
    let other = rustix::process::Uid::from_raw(54321);
    for what in ["folder", "lock"] {
        let dir = fresh(what);
        std::fs::write(dir.join(".lock"), "").unwrap_or_else(|e| panic!("{e}"));
        let p = if what == "folder" {
            dir.clone()
        } else {
            dir.join(".lock")
        };
        rustix::fs::chown(&p, Some(other), None).unwrap_or_else(|e| panic!("{e}"));
        let why = claim(&dir)
            .err()
            .unwrap_or_else(|| panic!("a {what} of user 54321 was taken"))
            .to_string();
        assert!(why.contains("belongs to user 54321"), "{what}: {why}");
        let _ = std::fs::remove_dir_all(&dir);
    }
}

/// A summary of another layout, or not one at all, is refused with the
/// file named; `update` changes only what it is told to.
#[test]
fn a_summary_of_another_layout_is_refused_and_update_keeps_the_rest() {
    use lhvp_runtime::summary::{self, SCHEMA_VERSION};
    let dir = std::env::temp_dir().join(format!("lhvp-summary-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap_or_else(|e| panic!("{e}"));
    let file = dir.join("summary.json");
    let e = summary::read(&dir)
        .err()
        .unwrap_or_else(|| panic!("no file, read"));
    assert!(e.to_string().contains("summary.json"), "{e}");
    std::fs::write(&file, "{\"schema_version\": 1}").unwrap_or_else(|e| panic!("{e}"));
    let e = summary::read(&dir)
        .err()
        .unwrap_or_else(|| panic!("half a summary, read"));
    assert!(e.to_string().contains("schema version"), "{e}");
    // A whole one, written by a sim run's summary of the layout.
    let text = include_str!("summary_v1.json");
    std::fs::write(&file, text).unwrap_or_else(|e| panic!("{e}"));
    let s = summary::read(&dir).unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(s.schema_version, SCHEMA_VERSION);
    let u =
        summary::update(&dir, |s| s.safety.limit_violations = 7).unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(u.safety.limit_violations, 7);
    let mut want = s.clone();
    want.safety.limit_violations = 7;
    assert_eq!(summary::read(&dir).unwrap_or_else(|e| panic!("{e}")), want);
    std::fs::write(
        &file,
        text.replace("\"schema_version\": 1", "\"schema_version\": 2"),
    )
    .unwrap_or_else(|e| panic!("{e}"));
    let e = summary::read(&dir)
        .err()
        .unwrap_or_else(|| panic!("version 2, read"));
    assert!(e.to_string().contains("it says version 2"), "{e}");
    let _ = std::fs::remove_dir_all(&dir);
}

/// Every float of a summary reads back bit for bit: a run's replay is
/// compared with it whole, and the JSON reader's fast path was one bit off
/// on some values (1.2710804549999999 read back as 1.271080455).
#[test]
fn a_summary_reads_back_bit_for_bit() {
    use lhvp_runtime::summary;
    let dir = std::env::temp_dir().join(format!("lhvp-summary-bits-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap_or_else(|e| panic!("{e}"));
    std::fs::write(dir.join("summary.json"), include_str!("summary_v1.json"))
        .unwrap_or_else(|e| panic!("{e}"));
    let mut s = summary::read(&dir).unwrap_or_else(|e| panic!("{e}"));
    for wall in [
        1.271_080_454_999_999_9,
        0.1 + 0.2,
        std::f64::consts::PI,
        1e-300 / 3.0,
        f64::MAX,
    ] {
        s.wall_s = wall;
        summary::write(&dir, &s).unwrap_or_else(|e| panic!("{e}"));
        let back = summary::read(&dir).unwrap_or_else(|e| panic!("{e}"));
        assert_eq!(back.wall_s.to_bits(), wall.to_bits(), "{wall:?}");
        assert_eq!(back, s);
    }
    let _ = std::fs::remove_dir_all(&dir);
}
