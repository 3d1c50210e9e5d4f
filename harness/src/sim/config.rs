//! Simulation settings: rates, solver, contacts, grasping and the arm's controller gains.

use serde::{Deserialize, Serialize};

#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum GraspMode {
    /// RLBench's fake grasp: on close, a graspable body in the detection volume between the fingers
    /// is welded to the hand until the gripper opens.
    Attach,
    /// Friction only: the fingers have to hold the object.
    Physical,
}

impl GraspMode {
    pub const ALL: [GraspMode; 2] = [GraspMode::Attach, GraspMode::Physical];

    pub fn name(self) -> &'static str {
        match self {
            GraspMode::Attach => "attach",
            GraspMode::Physical => "physical",
        }
    }

    /// A mode by name, or an error that lists them.
    pub fn parse(name: &str) -> Result<GraspMode, String> {
        GraspMode::ALL
            .into_iter()
            .find(|m| m.name() == name)
            .ok_or_else(|| format!("unknown grasp mode '{name}'; use attach or physical"))
    }
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SimConfig {
    /// Physics steps per simulated second.
    pub physics_hz: f64,
    /// Control steps (actions) per simulated second; RLBench's dt = 0.05 s is 20 Hz.
    pub control_hz: f64,
    /// rapier's substeps per physics step (`num_solver_iterations`). Fidelity follows the substep's
    /// length: 2 at 240 Hz (2.1 ms substeps) keep every expert's outcome and the physical-grasp and
    /// contact tests of 4 (1.0 ms) at half the cost; 1 at 240 Hz lets a friction grasp slip 11 mm
    /// over a 20 cm lift (README, Benchmarks).
    pub solver_iterations: usize,
    /// Contact softness against dynamic bodies: natural frequency (Hz) and damping ratio. rapier's
    /// default of 30 Hz lets a 20 N grip sink about 12 mm into a 0.2 kg cube; 120 Hz keeps it under 1 mm.
    pub contact_natural_frequency: f32,
    pub contact_damping_ratio: f32,
    pub grasp: GraspMode,
    /// Force limit of each finger's motor (N); RLBench's Panda uses 20 N.
    pub finger_force: f32,
    /// Finger speed when opening or closing (m/s); Franka's limit and RLBench's actuation speed.
    pub finger_speed: f64,
    /// Joint PD gains of the arm's motors (N*m/rad, N*m*s/rad), torque-limited to Franka's efforts.
    pub arm_stiffness: [f32; 7],
    pub arm_damping: [f32; 7],
    /// Rotor inertia added to each arm joint (kg*m^2); steadies the stiff PD loop.
    pub arm_armature: f32,
    /// Inertia added to each finger's slide (kg); 0 by default. 0.1 keeps the 15 g fingers within
    /// their limits and their coupling when pressed between an obstacle and an arm driven at full
    /// torque (the known finger explosions under random actions), but it also changes how the arm
    /// settles after a keyframe (137 of the expert's 275 baseline episodes take other control
    /// steps, one fails), which is not understood yet.
    #[serde(default)]
    pub finger_armature: f32,
    /// The force (N) an `attach` weld carries before its body slips out of the hand. RLBench's
    /// weld holds whatever the arm does; here a body that the arm drives into the scene hard enough
    /// for the solver to throw it is released instead. The default is about twice the most any
    /// weld carried in the expert's 275 baseline episodes (506 N: the stiff weld carries the
    /// solver's corrections as well as the load).
    #[serde(default = "default_weld_force_limit")]
    pub weld_force_limit: f64,
    /// Joint velocity and acceleration limits for `ee_pose` keyframe paths (rad/s, rad/s^2):
    /// RLBench's `arm_max_velocity` and `arm_max_acceleration` defaults.
    pub path_max_velocity: f64,
    pub path_max_acceleration: f64,
    /// Bodies farther than this from the world origin end the episode with an error (m).
    pub workspace_radius: f64,
    /// A body any point of which moves faster than this ends the episode with an error (m/s).
    pub max_linear_speed: f64,
}

fn default_weld_force_limit() -> f64 {
    1000.0
}

impl Default for SimConfig {
    fn default() -> Self {
        SimConfig {
            physics_hz: 240.0,
            control_hz: 20.0,
            solver_iterations: 2,
            contact_natural_frequency: 120.0,
            contact_damping_ratio: 5.0,
            grasp: GraspMode::Attach,
            finger_force: 20.0,
            finger_speed: 0.2,
            arm_stiffness: [4500.0, 4500.0, 3500.0, 3500.0, 2000.0, 2000.0, 2000.0],
            arm_damping: [450.0, 450.0, 350.0, 350.0, 200.0, 200.0, 200.0],
            arm_armature: 0.1,
            finger_armature: 0.0,
            weld_force_limit: default_weld_force_limit(),
            path_max_velocity: 1.0,
            path_max_acceleration: 4.0,
            workspace_radius: 5.0,
            max_linear_speed: 25.0,
        }
    }
}

impl SimConfig {
    /// Physics steps per control step (rounded; at least 1).
    pub fn substeps(&self) -> usize {
        ((self.physics_hz / self.control_hz).round() as usize).max(1)
    }

    pub fn physics_dt(&self) -> f64 {
        1.0 / self.physics_hz
    }

    pub fn control_dt(&self) -> f64 {
        self.substeps() as f64 / self.physics_hz
    }

    /// Checks the numbers a user can set; the message names the field.
    pub fn validate(&self) -> Result<(), String> {
        let positive = [
            ("physics_hz", self.physics_hz),
            ("control_hz", self.control_hz),
            ("finger_speed", self.finger_speed),
            ("path_max_velocity", self.path_max_velocity),
            ("path_max_acceleration", self.path_max_acceleration),
            ("workspace_radius", self.workspace_radius),
            (
                "contact_natural_frequency",
                self.contact_natural_frequency as f64,
            ),
            ("contact_damping_ratio", self.contact_damping_ratio as f64),
            ("finger_force", self.finger_force as f64),
            ("weld_force_limit", self.weld_force_limit),
        ];
        for (name, value) in positive {
            if !(value.is_finite() && value > 0.0) {
                return Err(format!("{name} must be a number > 0, got {value}"));
            }
        }
        if self.control_hz > self.physics_hz {
            return Err(format!(
                "control_hz ({}) must not exceed physics_hz ({})",
                self.control_hz, self.physics_hz
            ));
        }
        if self.solver_iterations == 0 {
            return Err("solver_iterations must be at least 1".to_string());
        }
        for (name, value) in [
            ("arm_armature", self.arm_armature),
            ("finger_armature", self.finger_armature),
        ] {
            if !(value.is_finite() && value >= 0.0) {
                return Err(format!("{name} must be a number >= 0, got {value}"));
            }
        }
        Ok(())
    }
}
