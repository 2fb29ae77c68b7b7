//! cargo-fuzz target `learner_config`: see `harness::learner_config`.
#![no_main]

#[path = "../harness.rs"]
mod harness;

libfuzzer_sys::fuzz_target!(|data: &[u8]| harness::learner_config(data));
