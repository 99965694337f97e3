//! Fuzz target `texture`: see `entries::texture`.
#![no_main]

#[allow(dead_code)] // each target uses one entry point
#[path = "../entries.rs"]
mod entries;

libfuzzer_sys::fuzz_target!(|data: &[u8]| entries::texture(data));
