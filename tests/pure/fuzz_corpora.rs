//! Every file of the fuzz corpora (`fuzz/corpus/TARGET/`: the seeds, what the
//! fuzzers kept, and each input that once crashed) replayed through the fuzz
//! targets' own entry points (`fuzz/entries.rs`), as ordinary tests: a fix that
//! regresses fails here without a fuzzer.

#[allow(dead_code)] // the fuzz targets' helpers
#[path = "../../fuzz/entries.rs"]
mod entries;

use std::path::Path;

fn replay(target: &str) {
    let entry = entries::TARGETS.iter().find(|(name, _)| *name == target).expect("a target").1;
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("fuzz/corpus").join(target);
    let mut files: Vec<_> = std::fs::read_dir(&dir).unwrap().map(|e| e.unwrap().path()).collect();
    files.sort();
    assert!(files.len() >= 3, "{}: {} files", dir.display(), files.len());
    for file in &files {
        let data = std::fs::read(file).unwrap();
        if let Err(panic) = std::panic::catch_unwind(|| entry(&data)) {
            entries::remove_scratch();
            std::panic::resume_unwind(Box::new(format!("{}: {panic:?}", file.display())));
        }
    }
    entries::remove_scratch();
}

macro_rules! corpus {
    ($($target:ident),*) => {$(
        #[test]
        fn $target() {
            replay(stringify!($target));
        }
    )*};
}

mod replay {
    use super::replay;
    corpus!(scene, job, suite_toml, png, obj, gltf, texture, serve);
}

#[test]
fn every_target_has_a_corpus_and_a_test() {
    let corpus = Path::new(env!("CARGO_MANIFEST_DIR")).join("fuzz/corpus");
    let mut on_disk: Vec<String> =
        std::fs::read_dir(corpus).unwrap().map(|e| e.unwrap().file_name().to_string_lossy().into_owned()).collect();
    on_disk.sort();
    let mut targets: Vec<String> = entries::TARGETS.iter().map(|(n, _)| n.to_string()).collect();
    targets.sort();
    assert_eq!(on_disk, targets);
}
