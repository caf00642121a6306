//! Property-based fuzzing of every parser that reads outside text: random inputs and mutations
//! of valid ones (actions with noise, truncated plans, real trace lines, real theme files,
//! damaged store files). Each input must be handled without a panic, within a deadline (a
//! watchdog aborts on a hang) and within a memory bound (a counting allocator), and round
//! trips must hold where a parser has an inverse.
//!
//! `INFOSEEKER_FUZZ_CASES` sets the inputs per target (scaled by the target's weight); the
//! default is a short pass for the normal test run. `INFOSEEKER_FUZZ_SEED` changes the seed.

mod actions;
mod harness;
mod plans;
mod store;
mod text_formats;
mod traces;
