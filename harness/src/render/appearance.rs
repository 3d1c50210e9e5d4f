//! What the renderer draws a world as: the appearance (RLBench's rig and look, or the legacy flat
//! one) and the image-quality options.

use serde::{Deserialize, Serialize};

/// How scenes look to the cameras.
#[derive(
    Debug, Clone, Copy, PartialEq, Eq, Hash, Default, Serialize, Deserialize, clap::ValueEnum,
)]
#[serde(rename_all = "snake_case")]
pub enum Appearance {
    /// RLBench's camera rig, the room (floor, walls, table legs), procedural materials with
    /// highlights, shadows from the main light.
    #[default]
    Rlbench,
    /// The look before RLBench parity: estimated camera poses, flat Lambert shading, no room, no
    /// shadows. The shipped `mind-tiny` was trained on it.
    Legacy,
}

impl Appearance {
    pub fn name(self) -> &'static str {
        match self {
            Appearance::Rlbench => "rlbench",
            Appearance::Legacy => "legacy",
        }
    }

    /// The cameras a scene's `cameras` become: RLBench's rig as the scene declares it, or the
    /// poses and clip planes they had before it (`tasks::legacy_camera`).
    pub fn cameras(self, cameras: &[tasks::CameraSpec]) -> Vec<tasks::CameraSpec> {
        match self {
            Appearance::Rlbench => cameras.to_vec(),
            Appearance::Legacy => cameras
                .iter()
                .map(|c| tasks::legacy_camera(c, tasks::placement::TABLE_TOP))
                .collect(),
        }
    }

    /// Whether surfaces get their material's pattern and highlight, and the decor is drawn.
    pub fn materials(self) -> bool {
        self == Appearance::Rlbench
    }
}

impl std::fmt::Display for Appearance {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

/// Image settings. The default is what runs render: RLBench's appearance with shadows, no MSAA.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct RenderOptions {
    /// 4x multisampling of the RGB image.
    pub msaa: bool,
    /// A shadow map for the directional light.
    pub shadows: bool,
    pub appearance: Appearance,
}

impl Default for RenderOptions {
    fn default() -> RenderOptions {
        RenderOptions::for_appearance(Appearance::Rlbench)
    }
}

impl RenderOptions {
    /// What a run with `appearance` renders: shadows with RLBench's look, none with the legacy one.
    pub fn for_appearance(appearance: Appearance) -> RenderOptions {
        RenderOptions {
            msaa: false,
            shadows: appearance == Appearance::Rlbench,
            appearance,
        }
    }

    /// The legacy look (what every render was before RLBench parity).
    pub fn legacy() -> RenderOptions {
        RenderOptions::for_appearance(Appearance::Legacy)
    }
}
