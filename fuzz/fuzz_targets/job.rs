//! Fuzz target `job`: see `entries::job`.
#![no_main]

#[allow(dead_code)] // each target uses one entry point
#[path = "../entries.rs"]
mod entries;

libfuzzer_sys::fuzz_target!(|data: &[u8]| entries::job(data));
