//! `harness robot info|fk|ik`: the robot model as the harness sees it, for the built-in Panda or a
//! user's own URDF.

use std::fmt::Write as _;
use std::path::PathBuf;

use clap::{Args, Subcommand};
use nalgebra::Isometry3;
use robots::ik::{self, IkError, IkOptions};
use robots::kinematics::{link_poses, SerialChain};
use robots::panda::{self, resolve_frame};
use robots::pose::{pose_from_xyz_wxyz, PlainPose};
use robots::{JointKind, LinkId, LoadOptions, RobotModel};
use serde::Serialize;

use crate::failure::{input, Failure};

#[derive(Debug, Subcommand)]
pub enum RobotCommand {
    /// Links, joints, limits, degrees of freedom and collision shapes per link.
    Info {
        #[command(flatten)]
        source: RobotSource,
        /// Print JSON instead of text.
        #[arg(long)]
        json: bool,
    },
    /// Forward kinematics: the pose of a frame for given joint values.
    Fk {
        #[command(flatten)]
        source: RobotSource,
        /// Joint values in rad (m for prismatic joints), comma-separated: one per joint on the chain
        /// to the frame (for the Panda's tcp: joint1..joint7), or one per DoF of the whole robot.
        #[arg(
            long,
            value_delimiter = ',',
            allow_negative_numbers = true,
            required = true
        )]
        joints: Vec<f64>,
        /// The frame: a link name, or tcp, flange, hand.
        #[arg(long, default_value = "tcp")]
        frame: String,
        #[arg(long)]
        json: bool,
    },
    /// Inverse kinematics: joint values that put a frame at a pose.
    Ik {
        #[command(flatten)]
        source: RobotSource,
        /// Target pose in the robot base frame: x,y,z (m), qw,qx,qy,qz (normalised for you).
        #[arg(
            long,
            value_delimiter = ',',
            allow_negative_numbers = true,
            required = true
        )]
        pose: Vec<f64>,
        /// Joint values to start from, one per chain joint [default: the Panda's ready pose; for
        /// other URDFs each joint at 0 clamped into its limits].
        #[arg(long, value_delimiter = ',', allow_negative_numbers = true)]
        start_joints: Option<Vec<f64>>,
        /// The frame to place: a link name, or tcp, flange, hand.
        #[arg(long, default_value = "tcp")]
        frame: String,
        /// Accepted position error (m).
        #[arg(long, default_value_t = IkOptions::default().position_tolerance)]
        position_tolerance: f64,
        /// Accepted orientation error (rad).
        #[arg(long, default_value_t = IkOptions::default().orientation_tolerance)]
        orientation_tolerance: f64,
        /// Seed of the random restarts (the answer is a pure function of the inputs and this seed).
        #[arg(long, default_value_t = 0)]
        seed: u64,
        #[arg(long)]
        json: bool,
    },
}

/// Which robot: the built-in Panda unless `--urdf` is given.
#[derive(Debug, Args)]
pub struct RobotSource {
    /// A URDF file to use instead of the built-in Franka Panda.
    #[arg(long, value_name = "PATH")]
    pub urdf: Option<PathBuf>,
    /// Folder holding ROS packages: package://NAME/... resolves to DIR/NAME/...
    #[arg(long, value_name = "DIR", requires = "urdf")]
    pub package_root: Option<PathBuf>,
}

impl RobotSource {
    fn load(&self) -> Result<RobotModel, Failure> {
        match &self.urdf {
            None => Ok(panda::Panda::new().model),
            Some(path) => {
                if let Some(root) = &self.package_root {
                    if !root.is_dir() {
                        return Err(Failure::Input(format!(
                            "--package-root {} is not a folder",
                            root.display()
                        )));
                    }
                }
                let options = LoadOptions {
                    package_root: self.package_root.clone(),
                };
                robots::load_urdf_file(path, &options).map_err(input)
            }
        }
    }

    fn is_builtin(&self) -> bool {
        self.urdf.is_none()
    }
}

pub fn run(command: RobotCommand) -> Result<(), Failure> {
    match command {
        RobotCommand::Info { source, json } => {
            let model = source.load()?;
            let report = InfoReport::new(&model);
            if json {
                print_json(&report);
            } else {
                print!("{}", report.to_text());
            }
            Ok(())
        }
        RobotCommand::Fk {
            source,
            joints,
            frame,
            json,
        } => fk(&source, &joints, &frame, json),
        RobotCommand::Ik {
            source,
            pose,
            start_joints,
            frame,
            position_tolerance,
            orientation_tolerance,
            seed,
            json,
        } => ik(
            &source,
            &pose,
            start_joints,
            &frame,
            IkOptions {
                position_tolerance,
                orientation_tolerance,
                seed,
                ..IkOptions::default()
            },
            json,
        ),
    }
}

fn fk(source: &RobotSource, joints: &[f64], frame: &str, json: bool) -> Result<(), Failure> {
    let report = fk_report(source, joints, frame)?;
    if json {
        print_json(&report);
    } else {
        println!("frame {}", report.frame);
        print_pose(&report.pose);
    }
    Ok(())
}

/// `harness robot fk`'s answer: `--joints` checked against the robot, then the frame's pose.
pub fn fk_report(source: &RobotSource, joints: &[f64], frame: &str) -> Result<FkReport, Failure> {
    let model = source.load()?;
    let tip = frame_link(&model, frame)?;
    let q = model_joint_vector(&model, tip, joints)?;
    let poses = link_poses(&model, &q).map_err(input)?;
    let report = FkReport {
        frame: model.links[tip].name.clone(),
        pose: PlainPose::from(&poses[tip]),
        joints: JointValue::list(model.dof_names().into_iter().map(String::from), &q),
    };
    for (joint, value) in model.dofs.iter().zip(&q) {
        let limits = model.joints[*joint].limits;
        if !limits.contains(*value) {
            tracing::warn!(
                "{} = {value} is outside its limits [{}, {}]; the pose is computed anyway",
                model.joints[*joint].name,
                limits.lower,
                limits.upper
            );
        }
    }
    Ok(report)
}

fn ik(
    source: &RobotSource,
    pose: &[f64],
    start_joints: Option<Vec<f64>>,
    frame: &str,
    options: IkOptions,
    json: bool,
) -> Result<(), Failure> {
    let model = source.load()?;
    let tip = frame_link(&model, frame)?;
    let chain = SerialChain::new(&model, tip);
    if chain.dof_count() == 0 {
        return Err(Failure::Input(format!(
            "frame '{}' has no movable joint above it; nothing to solve",
            model.links[tip].name
        )));
    }
    let target = target_pose(pose)?;
    let start = match start_joints {
        Some(start) => {
            check_values(&start, chain.dof_count(), &chain.names, "--start-joints")?;
            start
        }
        None if source.is_builtin() && chain.dof_count() == panda::READY.len() => {
            panda::READY.to_vec()
        }
        None => {
            let mut start = vec![0.0; chain.dof_count()];
            chain.clamp(&mut start);
            start
        }
    };
    for (tol, name) in [
        (options.position_tolerance, "--position-tolerance"),
        (options.orientation_tolerance, "--orientation-tolerance"),
    ] {
        if !(tol.is_finite() && tol > 0.0) {
            return Err(Failure::Input(format!(
                "{name} must be a number > 0, got {tol}"
            )));
        }
    }
    let result = ik::solve(&chain, &target, &start, &options);
    let (solution, converged) = match &result {
        Ok(solution) => (solution.clone(), true),
        Err(IkError::Unreachable { best, .. }) => (best.clone(), false),
        Err(other) => return Err(input(other)),
    };
    let report = IkReport {
        frame: model.links[tip].name.clone(),
        converged,
        joints: JointValue::list(chain.names.iter().cloned(), &solution.joints),
        position_error_m: solution.position_error,
        orientation_error_rad: solution.orientation_error,
        iterations: solution.iterations,
        attempts: solution.attempts,
        reached: PlainPose::from(&chain.forward(&solution.joints)),
    };
    if json {
        print_json(&report);
    } else if converged {
        println!("frame {}", report.frame);
        println!("joints (rad or m): {}", join(&solution.joints, 6));
        for joint in &report.joints {
            println!("  {:<24} {:>10.6}", joint.name, joint.value);
        }
        println!(
            "residual: {:.4} mm, {:.6} rad ({} iterations, {} attempts)",
            report.position_error_m * 1e3,
            report.orientation_error_rad,
            report.iterations,
            report.attempts
        );
    }
    match result {
        Ok(_) => Ok(()),
        Err(err) => Err(Failure::Negative(format!(
            "IK for frame '{}': {err}; closest joints found: {}",
            report.frame,
            join(&solution.joints, 4)
        ))),
    }
}

fn frame_link(model: &RobotModel, frame: &str) -> Result<LinkId, Failure> {
    resolve_frame(model, frame).ok_or_else(|| {
        let names: Vec<&str> = model.links.iter().map(|l| l.name.as_str()).collect();
        Failure::Input(format!(
            "robot '{}' has no frame '{frame}'; use a link name ({}) or tcp, flange, hand where the \
             robot has such a link",
            model.name,
            names.join(", ")
        ))
    })
}

fn check_values(
    values: &[f64],
    expected: usize,
    names: &[String],
    flag: &str,
) -> Result<(), Failure> {
    if values.len() != expected {
        return Err(Failure::Input(format!(
            "{flag} takes {expected} values ({}), got {}",
            names.join(", "),
            values.len()
        )));
    }
    if let Some((i, v)) = values.iter().enumerate().find(|(_, v)| !v.is_finite()) {
        return Err(Failure::Input(format!(
            "{flag}: value {} ({}) is not finite: {v}",
            i + 1,
            names[i]
        )));
    }
    Ok(())
}

/// Accepts one value per chain joint (others 0) or one per DoF of the whole robot.
fn model_joint_vector(
    model: &RobotModel,
    tip: LinkId,
    values: &[f64],
) -> Result<Vec<f64>, Failure> {
    let chain = SerialChain::new(model, tip);
    let mut q = vec![0.0; model.dofs.len()];
    if values.len() == model.dofs.len() {
        let names: Vec<String> = model.dof_names().into_iter().map(String::from).collect();
        check_values(values, names.len(), &names, "--joints")?;
        q.copy_from_slice(values);
    } else if values.len() == chain.dof_count() {
        check_values(values, chain.dof_count(), &chain.names, "--joints")?;
        chain.to_model_q(values, &mut q);
    } else {
        return Err(Failure::Input(format!(
            "--joints takes {} values for frame '{}' ({}) or {} for the whole robot ({}); got {}",
            chain.dof_count(),
            model.links[tip].name,
            chain.names.join(", "),
            model.dofs.len(),
            model.dof_names().join(", "),
            values.len()
        )));
    }
    Ok(q)
}

/// `--pose` x,y,z,qw,qx,qy,qz as a pose (the quaternion normalised).
pub fn target_pose(pose: &[f64]) -> Result<Isometry3<f64>, Failure> {
    let values: [f64; 7] = pose.try_into().map_err(|_| {
        Failure::Input(format!(
            "--pose takes 7 comma-separated numbers x,y,z,qw,qx,qy,qz; got {}",
            pose.len()
        ))
    })?;
    pose_from_xyz_wxyz(values).ok_or_else(|| {
        Failure::Input("--pose must be finite numbers with a non-zero quaternion".to_string())
    })
}

/// Drops the sign of values that print as zero, so -0.000000 reads 0.000000.
fn tidy(v: f64) -> f64 {
    if v.abs() < 5e-10 {
        0.0
    } else {
        v
    }
}

fn join(values: &[f64], digits: usize) -> String {
    values
        .iter()
        .map(|v| format!("{:.digits$}", tidy(*v)))
        .collect::<Vec<_>>()
        .join(",")
}

fn print_pose(pose: &PlainPose) {
    let [x, y, z] = pose.position.map(tidy);
    let [w, qx, qy, qz] = pose.quaternion_wxyz.map(tidy);
    println!("position (m): {x:.6} {y:.6} {z:.6}");
    println!("quaternion (w, x, y, z): {w:.6} {qx:.6} {qy:.6} {qz:.6}");
}

fn print_json<T: Serialize>(value: &T) {
    println!(
        "{}",
        serde_json::to_string_pretty(value).expect("reports serialise")
    );
}

#[derive(Serialize)]
struct JointValue {
    name: String,
    value: f64,
}

impl JointValue {
    fn list(names: impl Iterator<Item = String>, values: &[f64]) -> Vec<JointValue> {
        names
            .zip(values)
            .map(|(name, &value)| JointValue { name, value })
            .collect()
    }
}

#[derive(Serialize)]
pub struct FkReport {
    frame: String,
    #[serde(flatten)]
    pose: PlainPose,
    joints: Vec<JointValue>,
}

#[derive(Serialize)]
struct IkReport {
    frame: String,
    converged: bool,
    joints: Vec<JointValue>,
    position_error_m: f64,
    orientation_error_rad: f64,
    iterations: usize,
    attempts: usize,
    reached: PlainPose,
}

#[derive(Serialize)]
struct InfoReport {
    name: String,
    source: String,
    root: String,
    dof: Vec<String>,
    links: Vec<LinkInfo>,
    joints: Vec<JointInfo>,
}

#[derive(Serialize)]
struct LinkInfo {
    name: String,
    mass_kg: Option<f64>,
    collision: Vec<String>,
    visual: Vec<String>,
}

#[derive(Serialize)]
struct JointInfo {
    name: String,
    #[serde(rename = "type")]
    kind: &'static str,
    parent: String,
    child: String,
    axis: [f64; 3],
    /// `null` where unlimited.
    lower: Option<f64>,
    upper: Option<f64>,
    velocity: f64,
    effort: f64,
    mimic: Option<String>,
}

impl InfoReport {
    fn new(model: &RobotModel) -> InfoReport {
        let finite = |v: f64| v.is_finite().then_some(v);
        InfoReport {
            name: model.name.clone(),
            source: model.origin.clone(),
            root: model.links[model.root].name.clone(),
            dof: model.dof_names().into_iter().map(String::from).collect(),
            links: model
                .links
                .iter()
                .map(|l| LinkInfo {
                    name: l.name.clone(),
                    mass_kg: l.inertial.as_ref().map(|i| i.mass),
                    collision: l.collisions.iter().map(|c| c.geometry.describe()).collect(),
                    visual: l.visuals.iter().map(|v| v.geometry.describe()).collect(),
                })
                .collect(),
            joints: model
                .joints
                .iter()
                .map(|j| JointInfo {
                    name: j.name.clone(),
                    kind: j.kind.as_str(),
                    parent: model.links[j.parent].name.clone(),
                    child: model.links[j.child].name.clone(),
                    axis: [j.axis.x, j.axis.y, j.axis.z],
                    lower: finite(j.limits.lower),
                    upper: finite(j.limits.upper),
                    velocity: j.limits.velocity,
                    effort: j.limits.effort,
                    mimic: j.mimic.map(|m| {
                        format!(
                            "{} * {} + {}",
                            m.multiplier, model.joints[m.joint].name, m.offset
                        )
                    }),
                })
                .collect(),
        }
    }

    fn to_text(&self) -> String {
        let mut out = String::new();
        let _ = writeln!(out, "robot {} ({})", self.name, self.source);
        let _ = writeln!(
            out,
            "{} links, {} joints, {} DoF: {}",
            self.links.len(),
            self.joints.len(),
            self.dof.len(),
            self.dof.join(", ")
        );
        let _ = writeln!(out, "root link: {}", self.root);
        let _ = writeln!(
            out,
            "\njoints (limits in rad or m; velocity rad/s or m/s; effort N*m or N):"
        );
        let _ = writeln!(
            out,
            "  {:<22} {:<10} {:<36} {:>9} {:>9} {:>8} {:>7}  axis / mimic",
            "name", "type", "parent -> child", "lower", "upper", "velocity", "effort"
        );
        for j in &self.joints {
            let bound = |v: Option<f64>| v.map_or("-".to_string(), |v| format!("{v:.4}"));
            let (lower, upper, velocity, effort) = if j.kind == JointKind::Fixed.as_str() {
                ("".into(), "".into(), "".into(), "".into())
            } else {
                (
                    bound(j.lower),
                    bound(j.upper),
                    format!("{:.3}", j.velocity),
                    format!("{:.1}", j.effort),
                )
            };
            let extra = if j.kind == JointKind::Fixed.as_str() {
                String::new()
            } else {
                let axis = format!("({:.3}, {:.3}, {:.3})", j.axis[0], j.axis[1], j.axis[2]);
                match &j.mimic {
                    Some(m) => format!("{axis} mimic {m}"),
                    None => axis,
                }
            };
            let _ = writeln!(
                out,
                "  {:<22} {:<10} {:<36} {:>9} {:>9} {:>8} {:>7}  {}",
                j.name,
                j.kind,
                format!("{} -> {}", j.parent, j.child),
                lower,
                upper,
                velocity,
                effort,
                extra
            );
        }
        let _ = writeln!(
            out,
            "\nlinks (mass in kg; collision shapes in m, capsules and cylinders along z):"
        );
        for l in &self.links {
            let mass = l.mass_kg.map_or("-".to_string(), |m| format!("{m:.4}"));
            let shapes = if l.collision.is_empty() {
                "no collision shapes".to_string()
            } else {
                l.collision.join("; ")
            };
            let _ = writeln!(out, "  {:<22} {:>8}  {}", l.name, mass, shapes);
        }
        out
    }
}
