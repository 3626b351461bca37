//! Command-line subcommands, as library functions so tests can call them.

pub mod bench;
pub mod chart;
pub mod compare;
pub mod export;
pub mod groom;
pub mod plan;
pub mod reference;
pub mod render;
pub mod stability;
pub mod suite;
pub mod suite_report;
pub mod tables;
pub mod temporal;
