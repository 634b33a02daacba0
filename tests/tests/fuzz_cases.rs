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
        ("scene_mesh", cases::scene_mesh),
        ("recording_crashed", cases::recording_crashed),
    ] {
        let n = each_case(target, f);
        println!("{target}: {n} cases");
        assert!(n > 0, "{target}: no cases kept");
    }
}

/// The crashes the recording fuzzer found in the MCAP reader: a channel
/// record whose topic string claims 3.4 GB in a 200-byte file (allocated
/// before reading), a record longer than its chunk and a record length of
/// 2^64 − 1 (both indexed past a buffer), and a chunk index whose table is
/// not whole entries (read on past it, into a string length of 2.6 GB).
/// Each is refused by name: before the reader sees it, by its lengths or
/// by a chunk's CRC; or, the one whose last chunk runs past the file, read
/// up to that chunk's last whole record and refused for what it holds.
#[test]
fn every_recording_the_fuzzer_broke_the_reader_with_is_refused_by_name() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../fuzz/regressions/recording");
    let mut seen = 0;
    for e in std::fs::read_dir(&dir)
        .unwrap_or_else(|e| panic!("{e}"))
        .flatten()
    {
        let mut bytes = std::fs::read(e.path()).unwrap_or_else(|e| panic!("{e}"));
        // Written by an earlier wire encoding: renamed to today's (same
        // length), so that the reader gets past the channel's encoding to
        // what it was broken with.
        for at in 0..bytes.len().saturating_sub(12) {
            if &bytes[at..at + 12] == b"lhvp-wire-v2" {
                bytes[at..at + 12].copy_from_slice(lhvp_record::record::ENCODING.as_bytes());
            }
        }
        let err = lhvp_record::record::read_recording(&bytes)
            .err()
            .unwrap_or_else(|| panic!("{} was read", e.path().display()))
            .to_string();
        // Refused by the length check, before the MCAP reader runs; or,
        // where the file ends inside a chunk (which the reader now closes
        // after its last whole record), by what those records hold.
        assert!(
            (err.starts_with("MCAP: ")
                && (err.contains("runs past")
                    || err.contains("beyond any recording")
                    || err.contains("not whole entries")
                    || err.contains("do not match its CRC")))
                || err.starts_with("/lhvp/"),
            "{}: {err}",
            e.path().display()
        );
        seen += 1;
    }
    assert!(seen > 0);
}
