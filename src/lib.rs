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
