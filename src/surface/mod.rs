//! Surface reconstruction from particles, as in the eSPH slides: an implicit function from
//! the SPH kernels, smoothing by mean-curvature flow (Osher & Fedkiw 2002), then contour
//! extraction.
//!
//! Pipeline: [`SurfaceKernel::transforms`] (isotropic, eSPH velocity ellipsoids, or Yu & Turk
//! 2013 anisotropic kernels) → [`colour_field`] on a [`Grid`] → [`mean_curvature::smooth`] →
//! [`marching_squares::contours`] (2D polylines) or [`marching_tetrahedra::iso_surface`] (3D
//! mesh). [`export`] writes SVG (2D) and PLY (3D); [`TestShape`] provides shapes with known
//! surfaces for measuring it all.

pub mod export;
mod grid;
mod implicit;
mod kernel_shapes;
pub mod marching_squares;
pub mod marching_tetrahedra;
pub mod mean_curvature;
mod test_shapes;

pub use grid::{Grid, for_each_node_in_box};
pub use implicit::colour_field;
pub use kernel_shapes::{SurfaceKernel, support_radius};
pub use test_shapes::TestShape;
