//! Unit tests of internals that used to be tested through the public API before those
//! modules became private (kept in files of their own, apart from the modules they test).

mod ncg;
