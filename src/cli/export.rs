//! `hair-lookdev export --mitsuba --scene <file> --out <scene.xml> [--spp N]`: write the scene for Mitsuba 3
//! (`<scene>.xml` and `<scene>.curves.txt`), to validate the path tracer against an independent renderer.

use std::path::PathBuf;

use super::reference::ReferenceCliError;
use crate::reference::mitsuba::export;
use crate::scene::{FieldError, Scene, SceneError};

/// Arguments of `export`.
#[derive(clap::Args, Clone, Debug, PartialEq)]
pub struct ExportArgs {
    /// Export for Mitsuba 3 (the only target).
    #[arg(long, required = true)]
    pub mitsuba: bool,
    /// Scene to export (`*.scene.ron`).
    #[arg(long)]
    pub scene: PathBuf,
    /// Output scene XML; the curves go to `<stem>.curves.txt` beside it.
    #[arg(long)]
    pub out: PathBuf,
    /// Samples per pixel written into the XML; default the scene's `render.reference_samples`.
    #[arg(long)]
    pub spp: Option<u32>,
}

/// Runs `export`.
pub fn run(args: &ExportArgs) -> Result<(), ReferenceCliError> {
    let scene = Scene::load(&args.scene)?;
    if let Some(head) = &scene.head {
        return Err(SceneError::Field {
            path: args.scene.clone(),
            source: FieldError {
                field: "head".into(),
                value: format!("Some({head:?})"),
                expected: "must be left out to export for Mitsuba: a Mitsuba surface would light the hair and be \
                           shadowed by it, which the project's head (src/head.rs), like dual scattering, does not"
                    .into(),
            },
        }
        .into());
    }
    let strands = scene.strands(&args.scene)?;
    let fiber = scene.fiber_params(&args.scene)?;
    export(
        &scene,
        &strands,
        &fiber,
        args.spp.unwrap_or(scene.render.reference_samples),
        &args.out,
    )?;
    Ok(())
}
