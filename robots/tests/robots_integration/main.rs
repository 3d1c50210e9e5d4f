//! Kinematics, IK and URDF loading, one module per concern in one test binary.

mod ik;
mod panda_fk;
mod urdf_loading;
