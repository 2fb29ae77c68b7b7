//! Replays the committed fuzz corpus (`fuzz/corpus/<target>/*`) through the same
//! harnesses the cargo-fuzz targets run (`fuzz/harness.rs`), on stable, as ordinary
//! tests: every input that once found a bug, and every seed, must go through without a
//! panic. Fuzz longer with `cargo +nightly fuzz run <target>` (see the README).

#[path = "../fuzz/harness.rs"]
mod harness;

use std::path::PathBuf;

fn corpus(target: &str) -> Vec<PathBuf> {
    let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("fuzz/corpus")
        .join(target);
    let mut files: Vec<PathBuf> = std::fs::read_dir(&dir)
        .unwrap_or_else(|e| panic!("{}: {e}", dir.display()))
        .map(|e| e.unwrap().path())
        .filter(|p| p.is_file())
        .collect();
    files.sort();
    files
}

#[test]
fn every_target_has_a_seed_corpus_and_replays_it_without_a_panic() {
    for (target, harness) in harness::TARGETS {
        let files = corpus(target);
        assert!(files.len() >= 3, "{target}: only {} seeds", files.len());
        for file in files {
            let data = std::fs::read(&file).unwrap();
            let r = std::panic::catch_unwind(|| harness(&data));
            assert!(r.is_ok(), "{target}: {} panicked", file.display());
        }
    }
}
