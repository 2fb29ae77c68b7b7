//! cargo-fuzz target `sweep`: see `harness::sweep`.
#![no_main]

#[path = "../harness.rs"]
mod harness;

libfuzzer_sys::fuzz_target!(|data: &[u8]| harness::sweep(data));
