//! Off-screen rendering with wgpu: cameras, RGB, metric depth and segmentation, headless on a GPU
//! or on Mesa's software rasterisers (GL llvmpipe, Vulkan lavapipe).
//!
//! - [`gpu`]: adapter and device selection (`WGPU_BACKEND` honoured) with errors that say what to
//!   install;
//! - [`renderer`]: the renderer of a [`crate::sim::World`]; [`pipelines`]: its GPU state;
//! - [`camera`]: intrinsics, extrinsics and projection;
//! - [`mesh`]: shapes as triangles; [`shadow`]: the light's view, fitted to the shadow casters;
//!   PNG output is `results::png`.

pub mod appearance;
pub mod camera;
pub mod gpu;

pub mod mesh;
pub mod pipelines;
pub mod renderer;
pub mod shadow;

pub use appearance::{Appearance, RenderOptions};
pub use camera::{camera_view, CameraView, Intrinsics};
pub use gpu::{Gpu, RenderError};
pub use renderer::{CameraRequest, Frame, Outputs, Renderer};
