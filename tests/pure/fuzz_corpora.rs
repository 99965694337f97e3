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

/// The findings, each kept in its corpus and named here with the error it now gets.
#[test]
fn a_png_header_asking_for_2_tb_is_refused_before_its_pixels_are_allocated() {
    // Was: "memory allocation of 2061584180160 bytes failed", an abort (160 × 4294967042).
    // The fuzzer's input (crash-2tb-header) has a wrong CRC, which a fuzzing build of
    // the png crate does not check; this is it with the CRCs right.
    let corpus = Path::new(env!("CARGO_MANIFEST_DIR")).join("fuzz/corpus/png/crash-2tb-header-valid-crc");
    let e = bumpmap::png_io::decode_png(&std::fs::read(&corpus).unwrap()).unwrap_err();
    assert_eq!(e, "the image is 160x4294967042, more pixels than the largest image bumpmap makes (16384x16384)");
    let golden = bumpmap::regress::golden::read_golden(&corpus).unwrap_err().to_string();
    assert!(golden.contains("more pixels than the largest image bumpmap makes"), "{golden}");
}

#[test]
fn a_png_header_its_image_data_cannot_fill_is_refused_before_its_pixels_are_allocated() {
    // Was: 500 MB allocated and zeroed for 30 × 4 194 334 pixels, then "Corrupt deflate
    // stream" (a libFuzzer timeout at 14 s on a loaded core; 1.4 s, 520 MB on its own).
    // As crash-2tb-header: the fuzzer's input with its CRCs made right.
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("fuzz/corpus/png");
    let e =
        bumpmap::png_io::decode_png(&std::fs::read(dir.join("timeout-126-megapixels-in-154-bytes-valid-crc")).unwrap())
            .unwrap_err();
    assert!(e.starts_with("invalid PNG: its image data is 82 bytes, which no deflate stream expands"), "{e}");
    assert!(e.ends_with("to the 503320080 bytes of a 30x4194334 image (at most 1032 to 1)"), "{e}");
    // Its twin, 51 Mpx in 99 bytes (a slow unit of the same run).
    let e = bumpmap::png_io::decode_png(&std::fs::read(dir.join("slow-51-megapixels-in-99-bytes-valid-crc")).unwrap())
        .unwrap_err();
    assert!(e.contains("bytes of a 1835008x28 image"), "{e}");
    // The second find: 5 × 50 331 654 palette pixels in 44 bytes whose one IDAT chunk
    // declares 11 MB and holds 3 (was: 755 MB of RGB allocated, 0.86 s, 743 MB).
    let e =
        bumpmap::png_io::decode_png(&std::fs::read(dir.join("timeout-252-megapixels-in-44-bytes-valid-crc")).unwrap())
            .unwrap_err();
    assert_eq!(
        e,
        "invalid PNG: its image data is 3 bytes, which no deflate stream expands to the 251658270 bytes of a \
         5x50331654 image (at most 1032 to 1)"
    );
}

#[test]
fn a_gltf_primitive_naming_a_missing_position_accessor_is_an_error_not_a_panic() {
    // Was: a panic in gltf-json 1.4.1 ("index out of bounds: the len is 0 but the index is 1").
    let corpus = Path::new(env!("CARGO_MANIFEST_DIR")).join("fuzz/corpus/gltf/crash-position-accessor-out-of-range");
    let e = bumpmap::asset::load_gltf(&corpus, &Default::default()).unwrap_err().to_string();
    assert!(e.contains("meshes[0].primitives[0] names accessor 1, and the file has 0"), "{e}");
}

#[test]
fn a_gltf_image_in_a_buffer_view_without_a_mime_type_is_an_error_not_a_panic() {
    // Was: a panic in gltf 1.4.1, `Image::source` ("called `Option::unwrap()` on a `None` value").
    let corpus = Path::new(env!("CARGO_MANIFEST_DIR")).join("fuzz/corpus/gltf/crash-image-view-without-mime-type");
    let e = bumpmap::asset::load_gltf(&corpus, &Default::default()).unwrap_err().to_string();
    assert!(
        e.contains("has a bufferView without a mimeType") || e.contains("has neither a uri nor a bufferView"),
        "{e}"
    );
}
