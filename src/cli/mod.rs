//! Command-line subcommands, as library functions so tests can call them.

pub mod groom;
pub mod render;
pub mod tables;
