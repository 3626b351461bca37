//! Command-line subcommands as library functions (the binary's clap `Subcommand` wires them in).

pub mod groom;
