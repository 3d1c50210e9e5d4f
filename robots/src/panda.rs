//! The built-in Franka Panda: the project's own URDF, its named frames and postures.

use std::path::Path;

use crate::kinematics::SerialChain;
use crate::model::{LinkId, RobotModel};
use crate::urdf::{load_urdf_str, LoadOptions};

/// The URDF text, compiled in so that the binary works from any folder.
pub const URDF: &str = include_str!("../assets/franka_panda/panda.urdf");
/// Where the same file lives in the source tree, for users who want to read or copy it.
pub const URDF_SOURCE_PATH: &str = "robots/assets/franka_panda/panda.urdf";

pub const TCP_LINK: &str = "panda_hand_tcp";
pub const FLANGE_LINK: &str = "panda_link8";
pub const HAND_LINK: &str = "panda_hand";
pub const ARM_JOINTS: [&str; 7] = [
    "panda_joint1",
    "panda_joint2",
    "panda_joint3",
    "panda_joint4",
    "panda_joint5",
    "panda_joint6",
    "panda_joint7",
];
pub const FINGER_JOINT: &str = "panda_finger_joint1";

/// Franka's "ready" posture (franka_ros start_pose.yaml).
pub const READY: [f64; 7] = [
    0.0,
    -std::f64::consts::FRAC_PI_4,
    0.0,
    -3.0 * std::f64::consts::FRAC_PI_4,
    0.0,
    std::f64::consts::FRAC_PI_2,
    std::f64::consts::FRAC_PI_4,
];
/// RLBench's initial arm configuration (reference: rlbench-tasks.md, fingers open at 0.04), as RLBench
/// writes it: 0.7854 is its rounded pi/4, kept so that starts match RLBench's to the digit.
#[allow(clippy::approx_constant)]
pub const RLBENCH_START: [f64; 7] = [0.0, 0.1745, 0.0, -0.8727, 0.0, 1.2217, 0.7854];
/// Finger travel when fully open (m per finger; the jaw opens 2x this).
pub const FINGER_OPEN: f64 = 0.04;

/// The built-in model with its arm chain (root to TCP, the 7 arm joints).
#[derive(Debug, Clone)]
pub struct Panda {
    pub model: RobotModel,
    pub arm: SerialChain,
    pub tcp: LinkId,
}

impl Panda {
    /// One parsed copy for the whole process (the URDF is parsed once, not per episode).
    pub fn shared() -> &'static Panda {
        static SHARED: std::sync::OnceLock<Panda> = std::sync::OnceLock::new();
        SHARED.get_or_init(Panda::new)
    }

    pub fn new() -> Panda {
        let model = load_urdf_str(
            URDF,
            &format!("<built-in {URDF_SOURCE_PATH}>"),
            Path::new("."),
            &LoadOptions::default(),
        )
        .expect("the built-in Panda URDF is valid (tested)");
        let tcp = model
            .link_id(TCP_LINK)
            .expect("built-in Panda has a TCP link");
        let arm = SerialChain::new(&model, tcp);
        Panda { model, arm, tcp }
    }
}

impl Default for Panda {
    fn default() -> Self {
        Panda::new()
    }
}

/// Resolves a frame name: a link name, or one of the aliases `tcp`, `flange`, `hand`, which match the
/// Panda's links and, in other URDFs, the one link whose name is or ends with `hand_tcp`/`tcp`,
/// `link8`/`flange`, or `hand`.
pub fn resolve_frame(model: &RobotModel, name: &str) -> Option<LinkId> {
    if let Some(id) = model.link_id(name) {
        return Some(id);
    }
    let patterns: &[&str] = match name {
        "tcp" => &["hand_tcp", "tcp"],
        "flange" => &["link8", "flange"],
        "hand" => &["hand"],
        _ => return None,
    };
    for pattern in patterns {
        let matches: Vec<LinkId> = (0..model.links.len())
            .filter(|&l| model.links[l].name.ends_with(pattern))
            .collect();
        if let [only] = matches.as_slice() {
            return Some(*only);
        }
    }
    None
}
