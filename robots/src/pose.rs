//! Pose conventions shared by the CLI, records and policies: position in metres, quaternion (w, x, y, z).

use nalgebra::{Isometry3, Quaternion, Translation3, UnitQuaternion};
use serde::Serialize;

/// A pose as plain numbers. The quaternion sign is fixed so that its first component with
/// |c| > 1e-9 is positive, which makes printed poses comparable across tools.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct PlainPose {
    pub position: [f64; 3],
    pub quaternion_wxyz: [f64; 4],
}

impl From<&Isometry3<f64>> for PlainPose {
    fn from(pose: &Isometry3<f64>) -> Self {
        let q = pose.rotation.quaternion();
        let mut wxyz = [q.w, q.i, q.j, q.k];
        if let Some(first) = wxyz.iter().find(|c| c.abs() > 1e-9) {
            if *first < 0.0 {
                wxyz = wxyz.map(|c| -c);
            }
        }
        let t = pose.translation.vector;
        PlainPose {
            position: [t.x, t.y, t.z],
            quaternion_wxyz: wxyz,
        }
    }
}

/// Builds a pose from x, y, z, qw, qx, qy, qz; the quaternion is normalised. `None` if any value is
/// non-finite or the quaternion is (nearly) zero.
pub fn pose_from_xyz_wxyz(v: [f64; 7]) -> Option<Isometry3<f64>> {
    if !v.iter().all(|c| c.is_finite()) {
        return None;
    }
    let q = Quaternion::new(v[3], v[4], v[5], v[6]);
    if q.norm() < 1e-9 {
        return None;
    }
    Some(Isometry3::from_parts(
        Translation3::new(v[0], v[1], v[2]),
        UnitQuaternion::from_quaternion(q),
    ))
}
