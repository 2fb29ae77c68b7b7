//! cargo-fuzz target `saved_model`: see `harness::saved_model`.
#![no_main]

#[path = "../harness.rs"]
mod harness;

libfuzzer_sys::fuzz_target!(|data: &[u8]| harness::saved_model(data));
