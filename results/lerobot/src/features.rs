//! The dataset's features as `meta/info.json` declares them: names, dtypes, shapes.

use policy::ActionMode;
use serde_json::{json, Map, Value};

use crate::{Version, Video};

/// `observation.state`: the measured joints and the gripper opening (m), as the Python
/// environments' `agent_pos`, which LeRobot's evaluation feeds a policy as `observation.state`.
pub const STATE_NAMES: [&str; 8] = [
    "joint_1",
    "joint_2",
    "joint_3",
    "joint_4",
    "joint_5",
    "joint_6",
    "joint_7",
    "gripper_opening",
];

/// `harness.tcp_pose`: the measured TCP pose in the world frame, position and w-first
/// quaternion, which MinD's state also reads. Outside `observation.*`, so that LeRobot's policies
/// do not take it as an input the environments do not give them.
pub const TCP_KEY: &str = "harness.tcp_pose";
pub const TCP_NAMES: [&str; 7] = ["x", "y", "z", "qw", "qx", "qy", "qz"];

/// The names of `action`'s values in `mode`; an import recognises the mode by them.
pub fn action_names(mode: ActionMode) -> Vec<String> {
    let joints = |suffix: &'static str| (1..=7).map(move |i| format!("joint_{i}{suffix}"));
    let mut names: Vec<String> = match mode {
        ActionMode::JointVelocity => joints("_velocity").collect(),
        ActionMode::JointPosition => joints("").collect(),
        ActionMode::JointPositionDelta => joints("_delta").collect(),
        ActionMode::EeDelta => ["dx", "dy", "dz", "droll", "dpitch", "dyaw"]
            .map(String::from)
            .to_vec(),
        ActionMode::EePose => ["x", "y", "z", "qw", "qx", "qy", "qz"]
            .map(String::from)
            .to_vec(),
    };
    names.push("gripper".into());
    names
}

pub fn mode_from_action_names(names: &[String]) -> Option<ActionMode> {
    ActionMode::ALL
        .into_iter()
        .find(|&mode| action_names(mode) == names)
}

/// The key of a camera's feature.
pub fn image_key(camera: &str) -> String {
    format!("observation.images.{camera}")
}

pub struct Shape {
    pub cameras: Vec<String>,
    pub image_size: u32,
    pub mode: ActionMode,
    pub fps: u32,
}

/// The `features` object of `meta/info.json`, in the order the columns are written.
pub fn features(shape: &Shape, video: Video, version: Version) -> Map<String, Value> {
    let fps = shape.fps;
    let mut features = Map::new();
    let numeric = |dtype: &str, n: usize, names: Value| {
        let mut f = json!({"dtype": dtype, "shape": [n], "names": names});
        if version == Version::V30 {
            f["fps"] = json!(fps);
        }
        f
    };
    features.insert(
        "observation.state".into(),
        numeric("float32", STATE_NAMES.len(), json!(STATE_NAMES)),
    );
    features.insert(
        TCP_KEY.into(),
        numeric("float32", TCP_NAMES.len(), json!(TCP_NAMES)),
    );
    features.insert(
        "action".into(),
        numeric("float32", shape.mode.dim(), json!(action_names(shape.mode))),
    );
    let side = shape.image_size;
    for camera in &shape.cameras {
        let names = json!(["height", "width", "channels"]);
        let feature = match video {
            Video::None => json!({"dtype": "image", "shape": [side, side, 3], "names": names}),
            Video::Av1 {
                gop,
                quantizer,
                speed,
            } => {
                let mut info = json!({
                    "video.height": side,
                    "video.width": side,
                    "video.codec": "av1",
                    "video.pix_fmt": "yuv420p",
                    "video.is_depth_map": false,
                    "video.fps": fps,
                    "video.channels": 3,
                    "has_audio": false,
                });
                if version == Version::V30 {
                    info["video.g"] = json!(gop);
                    info["video.extra_options"] =
                        json!({"encoder": "rav1e", "quantizer": quantizer, "speed": speed});
                }
                json!({"dtype": "video", "shape": [side, side, 3], "names": names, "info": info})
            }
        };
        features.insert(image_key(camera), feature);
    }
    for (name, dtype) in [
        ("timestamp", "float32"),
        ("frame_index", "int64"),
        ("episode_index", "int64"),
        ("index", "int64"),
        ("task_index", "int64"),
    ] {
        features.insert(name.into(), numeric(dtype, 1, Value::Null));
    }
    features
}
