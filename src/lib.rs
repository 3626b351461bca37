//! hair-lookdev: real-time hair look development with dual scattering (Zinke et al. 2008).
//!
//! `fiber` and `dual` are pure physics (glam only); the Bevy glue lives around them.
#![forbid(unsafe_code)]
#![warn(missing_docs)]

pub mod app;
pub mod cli;
pub mod dual;
pub mod fiber;
pub mod head;
pub mod linear_image;
pub mod presets;
pub mod reference;
pub mod render;
pub mod rig;
pub mod scene;
pub mod strands;
pub mod ui;

/// The package's root folder: the one cargo names at run time (it sets `CARGO_MANIFEST_DIR` for `cargo test`
/// and `cargo run`), else the one it was built in. Tests find the shipped assets through it, because a target
/// folder shared by clones at different paths (CI's cache) reuses binaries built in another clone.
pub fn package_dir() -> std::path::PathBuf {
    std::env::var_os("CARGO_MANIFEST_DIR")
        .unwrap_or_else(|| env!("CARGO_MANIFEST_DIR").into())
        .into()
}
