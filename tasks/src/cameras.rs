//! RLBench's camera rig: front, left and right shoulder and wrist cameras at the poses, fields of
//! view and clip planes recorded in PerAct's datasets (`misc['<cam>_extrinsics']`, `_intrinsics`;
//! `../shared/reference/rlbench-cameras-and-appearance.md`), converted to the OpenCV convention the
//! harness uses (x right, y down, z along the view): RLBench's camera frame has x to the image's
//! left and y up, so E_cv = E_rlbench * diag(-1, -1, 1, 1). The overhead camera's pose is in no
//! public source; it stays this project's estimate, and [`OVERHEAD_IS_ESTIMATED`] says so.

use nalgebra::{Isometry3, Point3, Rotation3, UnitQuaternion, Vector3};

use crate::scene::{CameraMount, CameraSpec};

/// RLBench's world puts the table top at this height; camera positions below are relative to it.
const RLBENCH_TABLE_TOP: f64 = 0.752;

/// The overhead camera is placed by this project (no public source records RLBench's).
pub const OVERHEAD_IS_ESTIMATED: &str = "overhead";

/// A world-fixed camera from RLBench's extrinsics: its position, viewing direction (the third
/// column) and x axis (the first column, pointing to the image's left in RLBench's convention).
pub fn from_rlbench_extrinsics(
    name: &str,
    position: [f64; 3],
    viewing_direction: [f64; 3],
    rlbench_x_axis: [f64; 3],
    fov_y_degrees: f64,
    clip: [f64; 2],
) -> CameraSpec {
    // The recorded axes carry five digits: orthonormalise them (z exact, x made perpendicular).
    let forward = Vector3::from(viewing_direction).normalize();
    let left = Vector3::from(rlbench_x_axis);
    let left = (left - forward * left.dot(&forward)).normalize();
    let right = -left;
    let down = forward.cross(&right);
    let rotation = Rotation3::from_basis_unchecked(&[right, down, forward]);
    CameraSpec {
        name: name.to_string(),
        mount: CameraMount::World,
        pose: Isometry3::from_parts(
            Point3::from(position).into(),
            UnitQuaternion::from_rotation_matrix(&rotation),
        ),
        fov_y: fov_y_degrees.to_radians(),
        near: clip[0],
        far: clip[1],
    }
}

/// RLBench's five cameras for a table top at `table_z` (positions shift with the table).
pub fn rlbench_cameras(table_z: f64) -> Vec<CameraSpec> {
    let lift = table_z - RLBENCH_TABLE_TOP;
    let at = |x: f64, y: f64, z: f64| [x, y, z + lift];
    vec![
        from_rlbench_extrinsics(
            "front",
            at(1.35, 0.0, 1.58),
            [-0.90631, 0.0, -0.42262],
            [0.0, -1.0, 0.0],
            40.0,
            [0.01, 4.5],
        ),
        overhead_camera(table_z),
        from_rlbench_extrinsics(
            "left_shoulder",
            at(-0.175, 0.2, 1.97999),
            [0.41620, -0.07339, -0.90631],
            [0.17365, 0.98481, 0.0],
            40.0,
            [0.01, 3.2],
        ),
        from_rlbench_extrinsics(
            "right_shoulder",
            at(-0.175, -0.2, 1.97999),
            [0.41620, 0.07339, -0.90631],
            [-0.17365, 0.98481, 0.0],
            40.0,
            [0.01, 3.2],
        ),
        wrist_camera(),
    ]
}

/// This project's estimate of RLBench's overhead camera: above the workspace, looking straight
/// down at its centre, RLBench's 40 degrees.
pub fn overhead_camera(table_z: f64) -> CameraSpec {
    let lift = table_z - RLBENCH_TABLE_TOP;
    CameraSpec {
        near: 0.01,
        far: 4.5,
        ..CameraSpec::looking_at(
            OVERHEAD_IS_ESTIMATED,
            Point3::new(0.25, 0.0, 2.2 + lift),
            Point3::new(0.25, 0.0, table_z),
            40f64.to_radians(),
        )
    }
}

/// RLBench's `cam_wrist` on the TCP, looking along the approach direction: tip frame
/// (-0.050, 0.002, -0.092), 60 degrees, clip planes 0.01 / 3.5. Its image x axis is the TCP's y
/// axis (the fingers' travel): at RLBench's start pose the recorded camera x axis is world +y
/// (image-left), which is the TCP's -y there.
pub fn wrist_camera() -> CameraSpec {
    CameraSpec {
        name: "wrist".to_string(),
        mount: CameraMount::RobotLink("panda_hand_tcp".to_string()),
        pose: Isometry3::from_parts(
            nalgebra::Translation3::new(-0.050, 0.002, -0.092),
            UnitQuaternion::from_axis_angle(&Vector3::z_axis(), std::f64::consts::FRAC_PI_2),
        ),
        fov_y: 60.0_f64.to_radians(),
        near: 0.01,
        far: 3.5,
    }
}

/// The same camera as the harness placed it before its rig followed RLBench's recorded
/// extrinsics (all cameras clipped at 10 m; front, overhead and shoulders looking at the
/// workspace centre from estimated positions). Policies trained on those renders (the shipped
/// `mind-tiny`) see what they were trained on with the `legacy` appearance. Cameras of other rigs
/// only get the old clip plane.
pub fn legacy_camera(spec: &CameraSpec, table_z: f64) -> CameraSpec {
    let legacy_far = CameraSpec {
        far: 10.0,
        ..spec.clone()
    };
    if spec.mount == wrist_camera().mount && spec.pose == wrist_camera().pose {
        // Before parity the wrist camera's image x axis was the TCP's x axis.
        return CameraSpec {
            pose: Isometry3::translation(-0.050, 0.002, -0.092),
            ..legacy_far
        };
    }
    let Some(index) = rlbench_cameras(table_z).iter().position(|c| c == spec) else {
        return legacy_far;
    };
    let centre = Point3::new(0.25, 0.0, table_z);
    let lift = table_z - RLBENCH_TABLE_TOP;
    let deg = std::f64::consts::PI / 180.0;
    let eye = match spec.name.as_str() {
        "front" => Point3::new(1.35, 0.0, 1.58 + lift),
        "overhead" => Point3::new(0.25, 0.0, 2.2 + lift),
        "left_shoulder" => Point3::new(-0.2, 0.45, 1.75 + lift),
        "right_shoulder" => Point3::new(-0.2, -0.45, 1.75 + lift),
        _ => return legacy_far,
    };
    debug_assert!(index < 4);
    CameraSpec::looking_at(&spec.name, eye, centre, 40.0 * deg)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// RLBench's (PyRep's) pinhole: negative focal lengths, principal point at the centre.
    fn rlbench_project(
        position: [f64; 3],
        z_axis: [f64; 3],
        x_axis: [f64; 3],
        fov_deg: f64,
        world: Point3<f64>,
    ) -> [f64; 2] {
        let z = Vector3::from(z_axis).normalize();
        let x = Vector3::from(x_axis);
        let x = (x - z * x.dot(&z)).normalize();
        let y = z.cross(&x);
        let d = world - Point3::from(position);
        let camera = Vector3::new(d.dot(&x), d.dot(&y), d.dot(&z));
        let f = -(64.0 / (fov_deg.to_radians() / 2.0).tan());
        [
            f * camera.x / camera.z + 64.0,
            f * camera.y / camera.z + 64.0,
        ]
    }

    fn cv_project(spec: &CameraSpec, world: Point3<f64>) -> [f64; 2] {
        let p = spec.pose.inverse() * world;
        let f = 64.0 / (spec.fov_y / 2.0).tan();
        [f * p.x / p.z + 64.0, f * p.y / p.z + 64.0]
    }

    #[test]
    fn world_points_land_where_rlbench_extrinsics_and_intrinsics_put_them() {
        let rig = rlbench_cameras(RLBENCH_TABLE_TOP);
        let recorded = [
            (
                "front",
                [1.35, 0.0, 1.58],
                [-0.90631, 0.0, -0.42262],
                [0.0, -1.0, 0.0],
            ),
            (
                "left_shoulder",
                [-0.175, 0.2, 1.97999],
                [0.41620, -0.07339, -0.90631],
                [0.17365, 0.98481, 0.0],
            ),
            (
                "right_shoulder",
                [-0.175, -0.2, 1.97999],
                [0.41620, 0.07339, -0.90631],
                [-0.17365, 0.98481, 0.0],
            ),
        ];
        let points = [
            Point3::new(0.25, 0.0, 0.752),
            Point3::new(0.4, 0.2, 0.752),
            Point3::new(0.1, -0.25, 0.9),
            Point3::new(0.3, 0.1, 1.1),
        ];
        for (name, position, z, x) in recorded {
            let spec = rig.iter().find(|c| c.name == name).unwrap();
            for p in points {
                let want = rlbench_project(position, z, x, 40.0, p);
                let got = cv_project(spec, p);
                assert!(
                    (want[0] - got[0]).abs() < 1e-6 && (want[1] - got[1]).abs() < 1e-6,
                    "{name}: {p} at {got:?}, RLBench puts it at {want:?}"
                );
            }
        }
        // The reference's check: for the front camera image-right is world +y, image-down mostly -z.
        let front = &rig[0];
        let centre = cv_project(front, Point3::new(0.25, 0.0, 0.752));
        let right = cv_project(front, Point3::new(0.25, 0.1, 0.752));
        let up = cv_project(front, Point3::new(0.25, 0.0, 0.852));
        assert!(right[0] > centre[0] + 5.0 && (right[1] - centre[1]).abs() < 1e-6);
        assert!(up[1] < centre[1] - 5.0);
        // The workspace centre is in view, a little below the image centre (25 degrees down).
        assert!((0.0..128.0).contains(&centre[0]) && (64.0..128.0).contains(&centre[1]));
    }

    #[test]
    fn legacy_cameras_are_the_rig_before_rlbench_parity() {
        let rig = rlbench_cameras(RLBENCH_TABLE_TOP);
        for spec in &rig {
            let legacy = legacy_camera(spec, RLBENCH_TABLE_TOP);
            assert_eq!(legacy.far, 10.0);
            assert_eq!(legacy.name, spec.name);
            // The overhead estimate kept its pose.
            if spec.name == "overhead" {
                assert_eq!(legacy.pose, spec.pose);
            } else {
                assert_ne!(legacy.pose, spec.pose, "{}", spec.name);
            }
        }
        let other = CameraSpec::looking_at(
            "front",
            Point3::new(1.5, 0.0, 1.0),
            Point3::new(0.3, 0.0, 0.5),
            0.8,
        );
        assert_eq!(legacy_camera(&other, RLBENCH_TABLE_TOP), other);
    }
}
