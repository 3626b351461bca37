//! `hair-lookdev tables`: bake the dual-scattering tables of a fibre file and print them as CSV.

use std::io::Write;
use std::path::PathBuf;

use crate::dual::{DualTables, TableDims, bake_tables};
use crate::fiber::{FiberFileError, FiberParams};

/// Arguments of `tables`.
#[derive(Debug, clap::Args)]
pub struct TablesArgs {
    /// Fibre look, a RON file (see README: "Fibre files").
    #[arg(long)]
    pub fiber: PathBuf,
    /// Samples over θ (and φ); default 64.
    #[arg(long, value_parser = clap::value_parser!(u32).range(4..=4096))]
    pub dims: Option<u32>,
    /// Print CSV (the only output format).
    #[arg(long)]
    pub csv: bool,
}

/// The CSV header, one row per θ sample and channel.
pub const CSV_HEADER: &str = "model,channel,theta_deg,a_f,a_b,alpha_f_deg,alpha_b_deg,beta_f2,beta_b2,A_b_paper,A_b_all_orders,delta_b_deg,sigma_b2";

/// Writes the tables as CSV (angles in degrees, variances in radians²).
pub fn write_csv(t: &DualTables, out: &mut impl Write) -> std::io::Result<()> {
    writeln!(out, "{CSV_HEADER}")?;
    for k in 0..t.dims.theta {
        for (c, name) in ["r", "g", "b"].iter().enumerate() {
            writeln!(
                out,
                "{},{name},{:.4},{:.6},{:.6},{:.4},{:.4},{:.6e},{:.6e},{:.6},{:.6},{:.4},{:.6e}",
                t.fiber.model_name(),
                t.dims.theta_at(k).to_degrees(),
                t.a_f[k][c],
                t.a_b[k][c],
                t.alpha_f[k][c].to_degrees(),
                t.alpha_b[k][c].to_degrees(),
                t.beta_f2[k][c],
                t.beta_b2[k][c],
                t.a_b_paper[k][c],
                t.a_b_all_orders[k][c],
                t.delta_b[k][c].to_degrees(),
                t.sigma_b2[k][c],
            )?;
        }
    }
    Ok(())
}

/// Runs `tables`: loads and validates the fibre, bakes, prints CSV to stdout.
pub fn run(args: &TablesArgs) -> Result<(), FiberFileError> {
    let params = FiberParams::load(&args.fiber)?;
    let mut dims = TableDims::default();
    if let Some(n) = args.dims {
        dims.theta = n as usize;
        dims.phi = n as usize;
    }
    let tables = bake_tables(&params, dims);
    let stdout = std::io::stdout();
    let mut lock = stdout.lock();
    // A closed pipe (`| head`) is not an error worth a message.
    match write_csv(&tables, &mut lock) {
        Err(e) if e.kind() != std::io::ErrorKind::BrokenPipe => Err(FiberFileError::Io {
            path: PathBuf::from("<stdout>"),
            source: e,
        }),
        _ => Ok(()),
    }
}
