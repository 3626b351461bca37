//! hair-lookdev command line: the lookdev window by default, or a subcommand; the work is in the library.

use std::path::PathBuf;

use clap::{Parser, Subcommand};
use hair_lookdev::{app, cli};

/// Real-time hair look development with dual scattering.
#[derive(Parser)]
#[command(version, about)]
struct Cli {
    #[command(subcommand)]
    command: Option<Command>,
}

#[derive(Subcommand)]
enum Command {
    /// Open the lookdev window (the default): the embedded default scene, or `--scene`.
    Gui {
        /// Scene file (`*.scene.ron`).
        #[arg(long)]
        scene: Option<PathBuf>,
        /// Self-test: write a screenshot, change β as the slider does, write a second one; given a third path, turn
        /// the Reference view on, wait for a few samples, print its error, flip to it and write a third, then turn
        /// Auto on and print its plan; exit.
        #[arg(long, num_args = 2..=3, value_names = ["BEFORE", "AFTER", "REFERENCE"])]
        screenshot_test: Option<Vec<PathBuf>>,
    },
    /// Bake a fibre's dual-scattering tables and print them (CSV).
    Tables(cli::tables::TablesArgs),
    /// Inspect or convert a groom (.hair, glTF, *.groom.ron or the groom of a *.scene.ron).
    Groom(cli::groom::GroomArgs),
    /// Render a scene with the real-time renderer, offscreen, and write PNG (and EXR).
    Render(cli::render::RenderArgs),
    /// Frame costs of the real-time renderer: dual vs single scattering, rebuild vs depth pass.
    Bench(cli::bench::BenchArgs),
    /// Render a scene on the CPU: path-traced ground truth, offline dual or single scattering.
    Reference(cli::reference::ReferenceArgs),
    /// Speed against error of every method (CPU and real-time) versus a path-traced reference: SVG chart, CSV, Pareto front.
    Chart(cli::chart::ChartArgs),
    /// The cheapest real-time configuration of a scene within a tolerance of the full model, each choice measured.
    Plan(cli::plan::PlanArgs),
    /// The accuracy suite: every scene with every CPU method against a converged path trace (tables, heat map).
    Suite(cli::suite::SuiteArgs),
    /// Where each CPU method breaks: sweeps of absorption, lobe width, light inclination and density.
    Stability(cli::stability::StabilityArgs),
    /// Error of one render against a reference over hair pixels.
    Compare(cli::compare::CompareArgs),
    /// Export a scene for another renderer (Mitsuba 3).
    Export(cli::export::ExportArgs),
}

fn main() -> std::process::ExitCode {
    let command = Cli::parse().command.unwrap_or(Command::Gui {
        scene: None,
        screenshot_test: None,
    });
    let result = match command {
        Command::Gui { scene, screenshot_test } => {
            let screenshot_test = screenshot_test.map(|v| app::ScreenshotPaths {
                before: v[0].clone(),
                after: v[1].clone(),
                reference: v.get(2).cloned(),
            });
            app::run(app::AppOptions { scene, screenshot_test }).map_err(|e| e.to_string())
        }
        Command::Tables(args) => cli::tables::run(&args).map_err(|e| e.to_string()),
        Command::Groom(args) => cli::groom::run(&args).map_err(|e| e.to_string()),
        Command::Render(args) => cli::render::run(&args).map_err(|e| e.to_string()),
        Command::Bench(args) => cli::bench::run(&args).map_err(|e| e.to_string()),
        Command::Reference(args) => cli::reference::run(&args).map_err(|e| e.to_string()),
        Command::Chart(args) => cli::chart::run(&args).map_err(|e| e.to_string()),
        Command::Plan(args) => cli::plan::run(&args).map_err(|e| e.to_string()),
        Command::Suite(args) => cli::suite::run(&args).map_err(|e| e.to_string()),
        Command::Stability(args) => cli::stability::run(&args).map_err(|e| e.to_string()),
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
