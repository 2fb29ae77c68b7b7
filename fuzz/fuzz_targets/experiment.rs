//! cargo-fuzz target `experiment`: see `harness::experiment`.
#![no_main]

#[path = "../harness.rs"]
mod harness;

libfuzzer_sys::fuzz_target!(|data: &[u8]| harness::experiment(data));
