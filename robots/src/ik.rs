//! Damped-least-squares inverse kinematics to a full pose, with joint-limit clamping, a null-space pull
//! toward a rest posture, step clamping, adaptive damping and seeded random restarts.
//!
//! The result is a pure function of (chain, target, start, options): restarts draw from a ChaCha8
//! stream seeded by [`IkOptions::seed`], so the same call always returns the same joints.

use nalgebra::{DVector, Isometry3, Matrix6, Matrix6xX, Vector6};
use rand_chacha::rand_core::SeedableRng;
use rand_chacha::ChaCha8Rng;
use serde::Serialize;

use crate::kinematics::SerialChain;

#[derive(Debug, Clone, PartialEq)]
pub struct IkOptions {
    /// Converged when the tip position is within this distance of the target (m).
    pub position_tolerance: f64,
    /// ... and the tip orientation within this angle of the target (rad).
    pub orientation_tolerance: f64,
    /// Iterations per attempt.
    pub max_iterations: usize,
    /// Initial damping lambda of `dq = J^T (J J^T + lambda^2 I)^-1 e`; adapted per iteration.
    pub damping: f64,
    /// Largest change of any joint in one iteration (rad or m); larger steps are scaled down whole.
    pub max_step: f64,
    /// Gain of the null-space pull toward `rest` (per iteration, unitless).
    pub nullspace_gain: f64,
    /// The posture the redundancy is pulled toward; `None` means the start.
    pub rest: Option<Vec<f64>>,
    /// Attempts from random in-limit configurations after the one from the start.
    pub restarts: usize,
    pub seed: u64,
}

impl Default for IkOptions {
    fn default() -> Self {
        IkOptions {
            position_tolerance: 1e-4,
            orientation_tolerance: 1e-3,
            max_iterations: 100,
            damping: 0.05,
            max_step: 0.3,
            nullspace_gain: 0.02,
            rest: None,
            restarts: 40,
            seed: 0,
        }
    }
}

#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct IkSolution {
    /// One value per chain variable.
    pub joints: Vec<f64>,
    /// Distance from the target position (m).
    pub position_error: f64,
    /// Angle from the target orientation (rad).
    pub orientation_error: f64,
    /// Iterations over all attempts.
    pub iterations: usize,
    /// Attempts made, the one from the start included.
    pub attempts: usize,
}

#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum IkError {
    #[error(
        "target unreachable: best attempt is {:.2} mm and {:.4} rad away after {} attempts \
         (tolerance {:.2} mm, {:.4} rad)",
        best.position_error * 1e3, best.orientation_error, best.attempts,
        tolerance.0 * 1e3, tolerance.1
    )]
    Unreachable {
        best: IkSolution,
        tolerance: (f64, f64),
    },
    #[error("the start has {got} joint values, the chain has {expected} ({names})")]
    WrongStart {
        expected: usize,
        got: usize,
        names: String,
    },
    #[error("the target pose or the start joints contain a non-finite number")]
    NonFinite,
}

/// Position and rotation-vector error of `pose` toward `target`, both in the root frame.
pub fn pose_error(pose: &Isometry3<f64>, target: &Isometry3<f64>) -> Vector6<f64> {
    let dp = target.translation.vector - pose.translation.vector;
    let dr = (target.rotation * pose.rotation.inverse()).scaled_axis();
    Vector6::new(dp.x, dp.y, dp.z, dr.x, dr.y, dr.z)
}

fn split_error(e: &Vector6<f64>) -> (f64, f64) {
    (e.fixed_rows::<3>(0).norm(), e.fixed_rows::<3>(3).norm())
}

/// Solves for joints that put the chain's tip at `target`, starting from `start`.
pub fn solve(
    chain: &SerialChain,
    target: &Isometry3<f64>,
    start: &[f64],
    options: &IkOptions,
) -> Result<IkSolution, IkError> {
    let n = chain.dof_count();
    if start.len() != n {
        return Err(IkError::WrongStart {
            expected: n,
            got: start.len(),
            names: chain.names.join(", "),
        });
    }
    let finite_target = target.translation.vector.iter().all(|v| v.is_finite())
        && target.rotation.coords.iter().all(|v| v.is_finite());
    if !finite_target || !start.iter().all(|v| v.is_finite()) {
        return Err(IkError::NonFinite);
    }
    let mut rest = options.rest.clone().unwrap_or_else(|| start.to_vec());
    rest.resize(n, 0.0);
    chain.clamp(&mut rest);

    let mut rng = ChaCha8Rng::seed_from_u64(options.seed);
    let mut best: Option<IkSolution> = None;
    let mut iterations = 0;
    for attempt in 0..=options.restarts {
        let mut q = if attempt == 0 {
            start.to_vec()
        } else {
            random_configuration(chain, &mut rng)
        };
        chain.clamp(&mut q);
        // The pull toward rest serves the attempt from the start; from a random configuration it
        // only fights the descent (measured: fewer first-try solutions), so restarts go without.
        let gain = if attempt == 0 {
            options.nullspace_gain
        } else {
            0.0
        };
        let (q, used) = descend(chain, target, q, &rest, gain, options);
        iterations += used;
        let (position_error, orientation_error) =
            split_error(&pose_error(&chain.forward(&q), target));
        let candidate = IkSolution {
            joints: q,
            position_error,
            orientation_error,
            iterations,
            attempts: attempt + 1,
        };
        let converged = position_error <= options.position_tolerance
            && orientation_error <= options.orientation_tolerance;
        if converged {
            return Ok(candidate);
        }
        let score = |s: &IkSolution| s.position_error + 0.1 * s.orientation_error;
        if best.as_ref().is_none_or(|b| score(&candidate) < score(b)) {
            best = Some(candidate);
        }
    }
    let mut best = best.expect("at least one attempt");
    best.iterations = iterations;
    best.attempts = options.restarts + 1;
    Err(IkError::Unreachable {
        best,
        tolerance: (options.position_tolerance, options.orientation_tolerance),
    })
}

/// One Levenberg-Marquardt style descent: a step is kept only if it lowers the error; damping falls
/// after a kept step and rises after a rejected one, and the attempt ends when damping runs away.
fn descend(
    chain: &SerialChain,
    target: &Isometry3<f64>,
    mut q: Vec<f64>,
    rest: &[f64],
    nullspace_gain: f64,
    options: &IkOptions,
) -> (Vec<f64>, usize) {
    const MIN_DAMPING: f64 = 1e-4;
    const MAX_DAMPING: f64 = 10.0;
    let n = q.len();
    let (pose, mut jacobian) = chain.forward_with_jacobian(&q);
    let mut error = pose_error(&pose, target);
    let mut damping = options.damping;
    let mut iterations = 0;
    let mut candidate = vec![0.0; n];
    while iterations < options.max_iterations {
        let (p, r) = split_error(&error);
        if p <= options.position_tolerance && r <= options.orientation_tolerance {
            break;
        }
        iterations += 1;
        // Joints pinned at a limit that the step would push further out are taken out of the
        // Jacobian (an active set), so the others make the move instead of the step being clamped away.
        let mut active = jacobian.clone();
        let mut dq = DVector::zeros(n);
        let mut solved = false;
        for _pass in 0..2 {
            let jjt = gram(&active) + Matrix6::identity() * (damping * damping);
            let Some(cholesky) = jjt.cholesky() else {
                break;
            };
            dq = active.transpose() * cholesky.solve(&error);
            if nullspace_gain > 0.0 {
                // N = I - J^+ J with the damped pseudo-inverse J^+ = J^T (J J^T + lambda^2 I)^-1,
                // applied to the pull as matrix-vector products (see `gram` for why).
                let pull =
                    DVector::from_iterator(n, (0..n).map(|i| nullspace_gain * (rest[i] - q[i])));
                let through = active.transpose() * cholesky.solve(&(&active * &pull));
                dq += &pull - through;
            }
            solved = true;
            let mut pinned = false;
            for i in 0..n {
                let at_lower = q[i] <= chain.lower[i] && dq[i] < 0.0;
                let at_upper = q[i] >= chain.upper[i] && dq[i] > 0.0;
                if (at_lower || at_upper) && active.column(i).iter().any(|&v| v != 0.0) {
                    active.column_mut(i).fill(0.0);
                    pinned = true;
                }
            }
            if !pinned {
                break;
            }
        }
        if !solved {
            damping *= 4.0;
            continue;
        }
        let largest = dq.amax();
        if largest > options.max_step {
            dq *= options.max_step / largest;
        }
        for i in 0..n {
            candidate[i] = q[i] + dq[i];
        }
        chain.clamp(&mut candidate);
        let (next_pose, next_jacobian) = chain.forward_with_jacobian(&candidate);
        let next_error = pose_error(&next_pose, target);
        if next_error.norm_squared() < error.norm_squared() {
            q.copy_from_slice(&candidate);
            (jacobian, error) = (next_jacobian, next_error);
            damping = (damping * 0.5).max(MIN_DAMPING);
        } else {
            damping *= 3.0;
            if damping > MAX_DAMPING {
                break;
            }
        }
    }
    (q, iterations)
}

/// `J J^T`, summed in a fixed order. nalgebra hands a product of dynamically sized matrices
/// larger than 5x5 to matrixmultiply, which picks an AVX2+FMA, AVX or SSE kernel at run time, so
/// the same IK call gave joints differing in the last bits from one CPU to another (and a MinD
/// episode diverged). Matrix-vector products stay in nalgebra's own loops and need no care.
fn gram(jacobian: &Matrix6xX<f64>) -> Matrix6<f64> {
    Matrix6::from_fn(|i, j| {
        let mut sum = 0.0;
        for k in 0..jacobian.ncols() {
            sum += jacobian[(i, k)] * jacobian[(j, k)];
        }
        sum
    })
}

/// Uniform in the position limits; unlimited joints draw from [-pi, pi].
fn random_configuration(chain: &SerialChain, rng: &mut ChaCha8Rng) -> Vec<f64> {
    (0..chain.dof_count())
        .map(|i| {
            let (lo, hi) = (chain.lower[i], chain.upper[i]);
            let (lo, hi) = if lo.is_finite() && hi.is_finite() {
                (lo, hi)
            } else {
                (-std::f64::consts::PI, std::f64::consts::PI)
            };
            lo + (hi - lo) * unit_interval(rng)
        })
        .collect()
}

pub use crate::random::unit_interval;
