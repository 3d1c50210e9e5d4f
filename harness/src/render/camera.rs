//! Pinhole cameras: intrinsics and extrinsics for policies and recordings, matrices for the GPU.

use nalgebra::{Isometry3, Matrix4};
use serde::Serialize;

/// Intrinsics in pixels (OpenCV convention, principal point at the image centre).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Intrinsics {
    pub width: u32,
    pub height: u32,
    pub fx: f64,
    pub fy: f64,
    pub cx: f64,
    pub cy: f64,
}

impl Intrinsics {
    pub fn from_fov(width: u32, height: u32, fov_y: f64) -> Intrinsics {
        let fy = (height as f64 / 2.0) / (fov_y / 2.0).tan();
        Intrinsics {
            width,
            height,
            fx: fy,
            fy,
            cx: width as f64 / 2.0,
            cy: height as f64 / 2.0,
        }
    }
}

/// A camera at one instant: its world pose (x right, y down, z forward) and intrinsics.
#[derive(Debug, Clone, PartialEq)]
pub struct CameraView {
    pub name: String,
    pub pose: Isometry3<f64>,
    pub intrinsics: Intrinsics,
    pub near: f64,
    pub far: f64,
}

impl CameraView {
    /// World -> camera frame.
    pub fn view_matrix(&self) -> Matrix4<f64> {
        self.pose.inverse().to_homogeneous()
    }

    /// Camera frame -> wgpu clip space (y up, depth 0 at `near` and 1 at `far`).
    pub fn projection_matrix(&self) -> Matrix4<f64> {
        let k = &self.intrinsics;
        let (w, h) = (k.width as f64, k.height as f64);
        let (n, f) = (self.near, self.far);
        // x_ndc = (fx x / z + cx) / (w / 2) - 1, y_ndc = 1 - (fy y / z + cy) / (h / 2), clip w = z.
        Matrix4::new(
            2.0 * k.fx / w,
            0.0,
            2.0 * k.cx / w - 1.0,
            0.0,
            0.0,
            -2.0 * k.fy / h,
            1.0 - 2.0 * k.cy / h,
            0.0,
            0.0,
            0.0,
            f / (f - n),
            -f * n / (f - n),
            0.0,
            0.0,
            1.0,
            0.0,
        )
    }
}

/// A scene camera of `world` at its current pose with intrinsics for `width` x `height` pixels.
pub fn camera_view(
    world: &crate::sim::World,
    name: &str,
    width: u32,
    height: u32,
) -> Option<CameraView> {
    view_of(world, &world.cameras, name, width, height)
}

/// Camera `name` of `cameras` on `world` (its mount's pose now).
pub(crate) fn view_of(
    world: &crate::sim::World,
    cameras: &[tasks::CameraSpec],
    name: &str,
    width: u32,
    height: u32,
) -> Option<CameraView> {
    let spec = cameras.iter().find(|c| c.name == name)?;
    let mount = match &spec.mount {
        tasks::CameraMount::World => nalgebra::Isometry3::identity(),
        tasks::CameraMount::RobotLink(link) => tasks::WorldView::link_pose(world, link)?,
    };
    Some(CameraView {
        name: spec.name.clone(),
        pose: mount * spec.pose,
        intrinsics: Intrinsics::from_fov(width, height, spec.fov_y),
        near: spec.near,
        far: spec.far,
    })
}
