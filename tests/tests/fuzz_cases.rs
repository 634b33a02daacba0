//! Every kept fuzz case, replayed on each test run: the seeds, the corpus
//! the fuzzers grew (`fuzz/run.sh`), and the crashes they found
//! (`fuzz/regressions/`), through what each target does (`fuzz/cases.rs`).

#[allow(dead_code, missing_docs)]
#[path = "../../fuzz/cases.rs"]
mod cases;

use std::path::Path;

fn each_case(target: &str, f: fn(&[u8])) -> usize {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../fuzz");
    let mut n = 0;
    for kind in ["seeds", "corpus", "regressions"] {
        let Ok(dir) = std::fs::read_dir(root.join(kind).join(target)) else {
            continue;
        };
        let mut files: Vec<_> = dir.flatten().map(|e| e.path()).collect();
        files.sort();
        for file in files {
            let bytes = std::fs::read(&file).unwrap_or_else(|e| panic!("{}: {e}", file.display()));
            f(&bytes);
            n += 1;
        }
    }
    n
}

#[test]
fn every_kept_fuzz_case_passes() {
    for (target, f) in [
        ("msgs", cases::msgs as fn(&[u8])),
        ("scene_toml", cases::scene_toml),
        ("robot", cases::robot),
        ("mesh", cases::mesh),
        ("recording", cases::recording),
    ] {
        let n = each_case(target, f);
        println!("{target}: {n} cases");
        assert!(n > 0, "{target}: no cases kept");
    }
}

/// The crash the recording fuzzer found: a channel record whose topic
/// string claims 3.4 GB in a 200-byte file. The MCAP reader allocated it
/// before reading; the recording reader now refuses it by name first.
#[test]
fn a_length_prefix_beyond_its_record_is_refused_before_any_allocation() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../fuzz/regressions/recording");
    let mut seen = 0;
    for e in std::fs::read_dir(&dir)
        .unwrap_or_else(|e| panic!("{e}"))
        .flatten()
    {
        let bytes = std::fs::read(e.path()).unwrap_or_else(|e| panic!("{e}"));
        let err = lhvp_exec::record::read_recording(&bytes)
            .err()
            .unwrap_or_else(|| panic!("{} was read", e.path().display()))
            .to_string();
        assert!(
            err.contains("runs past") || err.contains("beyond any recording"),
            "{err}"
        );
        seen += 1;
    }
    assert!(seen > 0);
}
