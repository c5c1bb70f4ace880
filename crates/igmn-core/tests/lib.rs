//! Integration tests of igmn-core: one test binary (each binary costs link time), one module per concern.

mod common;
mod edges;
mod errors;
mod invariants;
mod operations;
mod persistence;
mod quality;
mod regression;
mod round_trip;
