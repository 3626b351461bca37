//! Dual scattering (Zinke, Yuksel, Weber, Keyser 2008), pure: the precomputed tables, the exact and
//! closed-form backscatter series, and the shading of one sample (the CPU twin of the WGSL).

pub mod deflection;
pub mod intercept;
pub mod neighbours;
pub mod series;
pub mod shading;
pub mod tables;

pub use shading::{ShadeTerms, ShadowPath, Terms, shade, shade_terms};
pub use tables::{DualTables, TableDims, bake_tables};
