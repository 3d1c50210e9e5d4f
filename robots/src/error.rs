use std::path::PathBuf;

/// Everything that can go wrong while turning a URDF into a [`crate::RobotModel`].
///
/// Each variant names the file, link, joint or mesh at fault so that the message alone tells the user
/// what to fix.
#[derive(Debug, thiserror::Error)]
pub enum UrdfError {
    #[error("cannot read URDF {path}: {source}")]
    Read {
        path: PathBuf,
        source: std::io::Error,
    },
    #[error("URDF {origin} is not valid URDF XML: {message}")]
    Parse { origin: String, message: String },
    #[error("URDF {origin}: {message}")]
    Invalid { origin: String, message: String },
    #[error(
        "URDF {origin}: link '{link}' uses mesh '{filename}' from package '{package}', but no package root \
         was given; pass --package-root DIR so that package://{package}/... resolves to DIR/{package}/..."
    )]
    NoPackageRoot {
        origin: String,
        link: String,
        filename: String,
        package: String,
    },
    #[error("URDF {origin}: link '{link}': mesh '{filename}' ({path}) cannot be loaded: {reason}")]
    Mesh {
        origin: String,
        link: String,
        filename: String,
        path: PathBuf,
        reason: String,
    },
}

/// A frame, joint or joint vector that does not fit the robot it was given to.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum KinematicsError {
    #[error("robot '{robot}' has no link or frame named '{name}' (known: {known})")]
    UnknownFrame {
        robot: String,
        name: String,
        known: String,
    },
    #[error("expected {expected} joint values ({names}), got {got}")]
    WrongJointCount {
        expected: String,
        names: String,
        got: usize,
    },
    #[error("joint value {index} ({name}) is not a finite number: {value}")]
    NonFiniteJoint {
        index: usize,
        name: String,
        value: f64,
    },
    #[error("frame '{tip}' is not below '{base}' in the kinematic tree")]
    NotAChain { base: String, tip: String },
}
