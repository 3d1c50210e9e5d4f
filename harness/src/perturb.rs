//! Perturbations of an episode's scene (`--perturb FACTOR[=LEVEL],...`), after the Colosseum
//! benchmark's factors. Visual ones (colours and textures, the light, the camera poses, distractor
//! objects) leave physics alone; physical ones change object sizes, masses and frictions and the
//! robot's initial joints. Each factor draws its values from its own stream of the episode's seed,
//! so an episode stays a pure function of (task, variation, seed, policy, config) and adding a
//! factor does not change what another one draws.

use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};
use robots::random::{index, uniform, ChaCha8Rng, SeedableRng};
use serde::{Deserialize, Serialize};
use tasks::{Body, BodyKind, CameraMount, Geometry, Material, Scene, Shape};

/// One perturbation factor. LEVEL scales its range: 1 is the range stated here, 0.5 half of it;
/// levels run from 0 (excluded) to 2.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub enum Factor {
    /// The table's colour moves toward a random colour (all the way at level 1).
    TableColor,
    /// The table's material: another of wood, tiles, matte, plastic, paint (with probability
    /// LEVEL, at most 1).
    TableTexture,
    /// Each task object's colour moves toward a random colour of its own.
    ObjectColor,
    /// The walls' and the floor's colours move toward random colours.
    BackgroundColor,
    /// The light's direction turns by up to 35 degrees (staying above the table).
    LightDirection,
    /// The light's intensity is scaled by 0.5..1.5.
    LightIntensity,
    /// The light's colour moves halfway toward a random saturated colour.
    LightColor,
    /// Every camera fixed in the world moves by up to 0.1 m along each axis and turns by up to
    /// 0.05 rad about each (Colosseum's ranges); the wrist camera stays on the hand.
    CameraPose,
    /// Three distractor objects (boxes, cylinders, balls of 3-7 cm in random colours) on the table,
    /// seen by the cameras and passed through by everything else.
    Distractors,
    /// Each free task object (dynamic, on no joint) scaled by 0.9..1.1 about its origin, resting
    /// where it rested; its mass stays.
    ObjectSize,
    /// Each dynamic body's mass scaled by 1/1.5..1.5 (log-uniform; level 2: 1/2..2).
    ObjectMass,
    /// Each task body's friction coefficient scaled by 1/1.5..1.5 (log-uniform), the table's not.
    ObjectFriction,
    /// Each arm joint's initial angle moved by up to 0.05 rad, inside the joint limits.
    RobotPose,
}

pub const FACTORS: [Factor; 13] = [
    Factor::TableColor,
    Factor::TableTexture,
    Factor::ObjectColor,
    Factor::BackgroundColor,
    Factor::LightDirection,
    Factor::LightIntensity,
    Factor::LightColor,
    Factor::CameraPose,
    Factor::Distractors,
    Factor::ObjectSize,
    Factor::ObjectMass,
    Factor::ObjectFriction,
    Factor::RobotPose,
];

impl Factor {
    pub fn name(self) -> &'static str {
        match self {
            Factor::TableColor => "table_color",
            Factor::TableTexture => "table_texture",
            Factor::ObjectColor => "object_color",
            Factor::BackgroundColor => "background_color",
            Factor::LightDirection => "light_direction",
            Factor::LightIntensity => "light_intensity",
            Factor::LightColor => "light_color",
            Factor::CameraPose => "camera_pose",
            Factor::Distractors => "distractors",
            Factor::ObjectSize => "object_size",
            Factor::ObjectMass => "object_mass",
            Factor::ObjectFriction => "object_friction",
            Factor::RobotPose => "robot_pose",
        }
    }

    /// Whether the factor changes the simulation (not only what the cameras see).
    pub fn is_physical(self) -> bool {
        matches!(
            self,
            Factor::ObjectSize | Factor::ObjectMass | Factor::ObjectFriction | Factor::RobotPose
        )
    }

    fn parse(name: &str) -> Option<Factor> {
        FACTORS.into_iter().find(|f| f.name() == name)
    }
}

/// The factors of a run with their levels, in [`FACTORS`]' order; empty: no perturbation.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(try_from = "String", into = "String")]
pub struct Perturbations {
    pub factors: Vec<(Factor, f64)>,
}

impl TryFrom<String> for Perturbations {
    type Error = String;
    fn try_from(text: String) -> Result<Perturbations, String> {
        Perturbations::parse(&text)
    }
}

impl From<Perturbations> for String {
    fn from(p: Perturbations) -> String {
        p.to_string()
    }
}

impl std::fmt::Display for Perturbations {
    /// `factor=level,...` (the canonical form results record; empty for none).
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let items: Vec<String> = self
            .factors
            .iter()
            .map(|(factor, level)| format!("{}={level}", factor.name()))
            .collect();
        f.write_str(&items.join(","))
    }
}

impl Perturbations {
    /// `FACTOR[=LEVEL],...` (LEVEL 1 when left out), `all` for every factor, `none` or nothing for
    /// none; an unknown factor, a level outside (0, 2] or a factor given twice is an error naming it.
    pub fn parse(text: &str) -> Result<Perturbations, String> {
        let mut factors: Vec<(Factor, f64)> = Vec::new();
        for item in text.split(',').map(str::trim).filter(|s| !s.is_empty()) {
            if item == "none" {
                continue;
            }
            let (name, level) = match item.split_once('=') {
                Some((name, level)) => {
                    let value: f64 = level.trim().parse().map_err(|_| {
                        format!("--perturb {item}: the level '{level}' is not a number")
                    })?;
                    (name.trim(), value)
                }
                None => (item, 1.0),
            };
            if !(level.is_finite() && level > 0.0 && level <= 2.0) {
                return Err(format!("--perturb {item}: the level must be in (0, 2]"));
            }
            let chosen: Vec<Factor> = if let Some(group) = group(name) {
                group
            } else {
                vec![Factor::parse(name).ok_or_else(|| {
                    let known: Vec<&str> = FACTORS.iter().map(|f| f.name()).collect();
                    format!(
                        "--perturb: unknown factor '{name}'; the factors are {} (or all, \
                         visual, physical)",
                        known.join(", ")
                    )
                })?]
            };
            for factor in chosen {
                if factors.iter().any(|(f, _)| *f == factor) {
                    return Err(format!("--perturb: {} is given twice", factor.name()));
                }
                factors.push((factor, level));
            }
        }
        factors.sort_by_key(|(f, _)| *f);
        Ok(Perturbations { factors })
    }

    pub fn is_empty(&self) -> bool {
        self.factors.is_empty()
    }

    /// Applies every factor to `scene` with values drawn from `seed`.
    pub fn apply(&self, scene: &mut Scene, seed: u64) {
        for &(factor, level) in &self.factors {
            let mut rng = ChaCha8Rng::seed_from_u64(stream(seed, factor));
            apply(factor, level, scene, &mut rng);
        }
    }
}

/// `all`, `visual` or `physical`: the factors they name.
pub fn group(name: &str) -> Option<Vec<Factor>> {
    let of = |physical: bool| {
        FACTORS
            .into_iter()
            .filter(move |f| f.is_physical() == physical)
    };
    match name {
        "all" => Some(FACTORS.to_vec()),
        "visual" => Some(of(false).collect()),
        "physical" => Some(of(true).collect()),
        _ => None,
    }
}

/// Factor names or groups, comma-separated (`harness robustness --factors`).
pub fn parse_factor_list(text: &str) -> Result<Vec<Factor>, String> {
    let mut out: Vec<Factor> = Vec::new();
    for name in text.split(',').map(str::trim).filter(|s| !s.is_empty()) {
        let chosen = group(name).or_else(|| Factor::parse(name).map(|f| vec![f]));
        let chosen = chosen.ok_or_else(|| {
            let known: Vec<&str> = FACTORS.iter().map(|f| f.name()).collect();
            format!(
                "--factors: unknown factor '{name}'; the factors are {} (or all, visual, physical)",
                known.join(", ")
            )
        })?;
        for f in chosen {
            if !out.contains(&f) {
                out.push(f);
            }
        }
    }
    if out.is_empty() {
        return Err("--factors names no factor".into());
    }
    out.sort();
    Ok(out)
}

/// The factor's own seed: FNV-1a of the episode seed and the factor's name.
fn stream(seed: u64, factor: Factor) -> u64 {
    let mut hash: u64 = 0xcbf2_9ce4_8422_2325;
    for &b in seed.to_le_bytes().iter().chain(factor.name().as_bytes()) {
        hash ^= b as u64;
        hash = hash.wrapping_mul(0x0100_0000_01b3);
    }
    hash
}

fn random_color(rng: &mut ChaCha8Rng) -> [f32; 3] {
    [0, 1, 2].map(|_| uniform(rng, 0.08, 0.92) as f32)
}

fn toward(color: [f32; 4], target: [f32; 3], amount: f64) -> [f32; 4] {
    let t = amount.min(1.0) as f32;
    [
        color[0] + (target[0] - color[0]) * t,
        color[1] + (target[1] - color[1]) * t,
        color[2] + (target[2] - color[2]) * t,
        color[3],
    ]
}

/// The scene's table: the body named `table` (every task's).
fn table(scene: &mut Scene) -> Option<&mut Body> {
    scene.bodies.iter_mut().find(|b| b.name == "table")
}

fn apply(factor: Factor, level: f64, scene: &mut Scene, rng: &mut ChaCha8Rng) {
    if factor.is_physical() {
        return apply_physical(factor, level, scene, rng);
    }
    match factor {
        Factor::TableColor => {
            let target = random_color(rng);
            if let Some(table) = table(scene) {
                table.color = toward(table.color, target, level);
            }
        }
        Factor::TableTexture => {
            let change = uniform(rng, 0.0, 1.0) < level;
            let materials = [
                Material::Wood,
                Material::Tiles,
                Material::Matte,
                Material::Plastic,
                Material::Paint,
            ];
            let pick = index(rng, materials.len() - 1);
            if let Some(table) = table(scene).filter(|_| change) {
                let others: Vec<Material> = materials
                    .into_iter()
                    .filter(|m| *m != table.material)
                    .collect();
                table.material = others[pick.min(others.len() - 1)];
            }
        }
        Factor::ObjectColor => {
            for body in scene.bodies.iter_mut().filter(|b| b.name != "table") {
                let target = random_color(rng);
                body.color = toward(body.color, target, level);
            }
        }
        Factor::BackgroundColor => {
            let (walls, floor) = (random_color(rng), random_color(rng));
            for body in &mut scene.decor {
                let target = if body.name == "floor" { floor } else { walls };
                if !body.name.starts_with("table_leg") {
                    body.color = toward(body.color, target, level);
                }
            }
        }
        Factor::LightDirection => {
            let axis = Vector3::new(uniform(rng, -1.0, 1.0), uniform(rng, -1.0, 1.0), 0.0);
            let angle = uniform(rng, 0.0, 35f64.to_radians() * level);
            let direction = Vector3::from(scene.light.direction).normalize();
            if let Some(axis) = nalgebra::Unit::try_new(axis, 1e-9) {
                let turned = UnitQuaternion::from_axis_angle(&axis, angle) * direction;
                // Keep the light above the table: it must travel downward.
                if turned.z < -0.2 {
                    scene.light.direction = turned.into();
                }
            }
        }
        Factor::LightIntensity => {
            scene.light.intensity *= uniform(rng, 1.0 - 0.5 * level.min(1.0), 1.0 + 0.5 * level);
        }
        Factor::LightColor => {
            let hue = uniform(rng, 0.0, 1.0);
            let saturated = hue_color(hue);
            let amount = (0.5 * level).min(1.0) as f32;
            for (c, s) in scene.light.color.iter_mut().zip(saturated) {
                *c += (s - *c) * amount;
            }
        }
        Factor::CameraPose => {
            for camera in &mut scene.cameras {
                let offset = Vector3::from_fn(|_, _| uniform(rng, -0.1, 0.1) * level);
                let turn = Vector3::from_fn(|_, _| uniform(rng, -0.05, 0.05) * level);
                if camera.mount == CameraMount::World {
                    let rotation = UnitQuaternion::from_scaled_axis(turn);
                    camera.pose = Isometry3::from_parts(
                        Translation3::from(camera.pose.translation.vector + offset),
                        rotation * camera.pose.rotation,
                    );
                }
            }
        }
        Factor::Distractors => {
            let count = ((3.0 * level).round() as usize).max(1);
            let top = table_top(scene);
            let occupied: Vec<Vector3<f64>> = scene
                .bodies
                .iter()
                .filter(|b| b.name != "table")
                .map(|b| b.pose.translation.vector)
                .collect();
            for i in 0..count {
                let size = uniform(rng, 0.015, 0.035);
                let kind = index(rng, 3);
                let color = random_color(rng);
                // Up to 20 draws for a spot at least 10 cm from every task object.
                let mut spot = (0.2, 0.0);
                for _ in 0..20 {
                    spot = (uniform(rng, 0.0, 0.55), uniform(rng, -0.45, 0.45));
                    let clear = occupied
                        .iter()
                        .all(|p| ((p.x - spot.0).powi(2) + (p.y - spot.1).powi(2)).sqrt() > 0.10);
                    if clear {
                        break;
                    }
                }
                let geometry = match kind {
                    0 => Geometry::Cuboid {
                        half_extents: Vector3::new(size, size, size),
                    },
                    1 => Geometry::Cylinder {
                        radius: size,
                        half_height: size * 1.4,
                    },
                    _ => Geometry::Sphere { radius: size },
                };
                let half_height = match kind {
                    1 => size * 1.4,
                    _ => size,
                };
                scene.bodies.push(
                    Body::compound(
                        &format!("distractor{i}"),
                        BodyKind::Fixed,
                        Isometry3::translation(spot.0, spot.1, top + half_height),
                        vec![Shape::at(geometry, [0.0; 3])],
                    )
                    .with_color([color[0], color[1], color[2], 1.0])
                    .without_collisions(),
                );
            }
        }
        _ => unreachable!("{} is a physical factor", factor.name()),
    }
}

/// A scale drawn log-uniformly from [1 / (1 + 0.5 level), 1 + 0.5 level].
fn log_scale(rng: &mut ChaCha8Rng, level: f64) -> f64 {
    let bound = (1.0 + 0.5 * level).ln();
    uniform(rng, -bound, bound).exp()
}

/// Free task objects: dynamic bodies no joint holds (a jointed part cannot change size without
/// moving its hinge).
fn free_objects<'a>(scene: &'a mut Scene) -> impl Iterator<Item = &'a mut Body> + 'a {
    let jointed: Vec<String> = scene
        .joints
        .iter()
        .flat_map(|j| [j.parent.clone(), j.child.clone()])
        .collect();
    scene
        .bodies
        .iter_mut()
        .filter(move |b| b.kind == BodyKind::Dynamic && !jointed.contains(&b.name))
}

fn apply_physical(factor: Factor, level: f64, scene: &mut Scene, rng: &mut ChaCha8Rng) {
    match factor {
        Factor::ObjectSize => {
            for body in free_objects(scene) {
                let scale = uniform(rng, 1.0 - 0.1 * level, 1.0 + 0.1 * level);
                let before = lowest_point(body);
                for shape in &mut body.shapes {
                    shape.local_pose.translation.vector *= scale;
                    scale_geometry(&mut shape.geometry, scale);
                }
                body.pose.translation.vector.z += before - lowest_point(body);
            }
        }
        Factor::ObjectMass => {
            for body in scene
                .bodies
                .iter_mut()
                .filter(|b| b.kind == BodyKind::Dynamic)
            {
                body.mass *= log_scale(rng, level);
            }
        }
        Factor::ObjectFriction => {
            for body in scene
                .bodies
                .iter_mut()
                .filter(|b| b.name != "table" && b.collides)
            {
                body.friction *= log_scale(rng, level);
            }
        }
        Factor::RobotPose => {
            let joints = &mut scene.robot.arm_joints;
            for q in joints.iter_mut() {
                *q += uniform(rng, -0.05 * level, 0.05 * level);
            }
            robots::panda::Panda::shared().arm.clamp(joints);
        }
        _ => unreachable!("{} is a visual factor", factor.name()),
    }
}

fn scale_geometry(geometry: &mut Geometry, scale: f64) {
    match geometry {
        Geometry::Cuboid { half_extents } => *half_extents *= scale,
        Geometry::Sphere { radius } => *radius *= scale,
        Geometry::Cylinder {
            radius,
            half_height,
        }
        | Geometry::Capsule {
            radius,
            half_height,
        } => {
            *radius *= scale;
            *half_height *= scale;
        }
        Geometry::ConvexHull { points } => points.iter_mut().for_each(|p| p.coords *= scale),
        Geometry::TriMesh { vertices, .. } => vertices.iter_mut().for_each(|p| p.coords *= scale),
    }
}

/// The lowest world height of a body's shapes.
fn lowest_point(body: &Body) -> f64 {
    body.shapes
        .iter()
        .map(|shape| {
            let pose = body.pose * shape.local_pose;
            let centre = pose.translation.vector.z;
            let rotation = pose.rotation.to_rotation_matrix();
            let row = rotation.matrix().row(2);
            match &shape.geometry {
                Geometry::Cuboid { half_extents } => {
                    centre - (0..3).map(|i| row[i].abs() * half_extents[i]).sum::<f64>()
                }
                Geometry::Sphere { radius } => centre - radius,
                Geometry::Cylinder {
                    radius,
                    half_height,
                } => {
                    let up = row[2].abs();
                    centre - up * half_height - radius * (1.0 - up * up).max(0.0).sqrt()
                }
                Geometry::Capsule {
                    radius,
                    half_height,
                } => centre - row[2].abs() * half_height - radius,
                Geometry::ConvexHull { points: vertices } | Geometry::TriMesh { vertices, .. } => {
                    vertices
                        .iter()
                        .map(|p| (pose * p).z)
                        .fold(f64::INFINITY, f64::min)
                }
            }
        })
        .fold(f64::INFINITY, f64::min)
}

/// The height of the table's top face (RLBench's 0.752 when the scene has no cuboid table).
pub fn table_top(scene: &Scene) -> f64 {
    scene
        .bodies
        .iter()
        .find(|b| b.name == "table")
        .and_then(|b| {
            let shape = b.shapes.first()?;
            let Geometry::Cuboid { half_extents } = shape.geometry else {
                return None;
            };
            Some((b.pose * shape.local_pose).translation.vector.z + half_extents.z)
        })
        .unwrap_or(tasks::placement::TABLE_TOP)
}

/// A fully saturated colour of hue `h` in [0, 1) (HSV with full saturation and value).
fn hue_color(h: f64) -> [f32; 3] {
    let scaled = h.rem_euclid(1.0) * 6.0;
    let f = (scaled - scaled.floor()) as f32;
    match scaled.floor() as u32 {
        0 => [1.0, f, 0.0],
        1 => [1.0 - f, 1.0, 0.0],
        2 => [0.0, 1.0, f],
        3 => [0.0, 1.0 - f, 1.0],
        4 => [f, 0.0, 1.0],
        _ => [1.0, 0.0, 1.0 - f],
    }
}

#[cfg(test)]
mod tests;
