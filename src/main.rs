//! hair-lookdev command line: parse the subcommand and hand over to the library.

use clap::{Parser, Subcommand};
use hair_lookdev::cli;

/// Real-time hair look development with dual scattering.
#[derive(Parser)]
#[command(version, about)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Bake a fibre's dual-scattering tables and print them (CSV).
    Tables(cli::tables::TablesArgs),
    /// Inspect or convert a groom (.hair, glTF, *.groom.ron or the groom of a *.scene.ron).
    Groom(cli::groom::GroomArgs),
    /// Render a scene on the CPU: path-traced ground truth, offline dual or single scattering.
    Reference(cli::reference::ReferenceArgs),
    /// Error of one render against a reference over hair pixels.
    Compare(cli::compare::CompareArgs),
    /// Export a scene for another renderer (Mitsuba 3).
    Export(cli::export::ExportArgs),
}

fn main() -> std::process::ExitCode {
    let result = match Cli::parse().command {
        Command::Tables(args) => cli::tables::run(&args).map_err(|e| e.to_string()),
        Command::Groom(args) => cli::groom::run(&args).map_err(|e| e.to_string()),
        Command::Reference(args) => cli::reference::run(&args).map_err(|e| e.to_string()),
        Command::Compare(args) => cli::compare::run(&args).map_err(|e| e.to_string()),
        Command::Export(args) => cli::export::run(&args).map_err(|e| e.to_string()),
    };
    match result {
        Ok(()) => std::process::ExitCode::SUCCESS,
        Err(message) => {
            eprintln!("error: {message}");
            std::process::ExitCode::FAILURE
        }
    }
}
