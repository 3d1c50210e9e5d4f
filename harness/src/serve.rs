//! The policy server behind `harness serve`: this project's policies over openpi's websocket +
//! msgpack-numpy protocol, for Python clients (openpi-client's `WebsocketClientPolicy`). Each connection gets its own
//! policy instance; after the metadata frame every observation is answered with an `actions`
//! chunk [horizon, action_dim] (float32); an error is a text frame and close code 1011; GET
//! /healthz answers `OK`.
//!
//! - MinD (from a checkpoint or random weights): the episode restarts when the
//!   prompt or `episode/seed` changes. Observation: `observation/image` (and
//!   `observation/wrist_image`) uint8 HWC, `observation/state` float32 [8] (joints, finger
//!   opening) or `observation/robot_state` (the harness's full state as float32 [37]: joints,
//!   joint velocities, joint targets, TCP pose, commanded TCP pose, opening, gripper command),
//!   `prompt`. The chunk is MinD's executed part (`hidiff.execute_steps` actions).
//! - the expert: the scripted expert's keyframes of `episode/task`, `episode/variation`
//!   and `episode/seed` as one `ee_pose` chunk (the expert is open-loop in keyframes).

use std::io::{Read, Write};
use std::net::{TcpListener, TcpStream};
use std::time::Instant;

use mind::policy::MindPolicy;
use policy::remote::codec::{decode, decode_array, encode, f32_array, get};
use policy::{ActionMode, EpisodeStart, Image, Observation, Policy, RobotState};
use rmpv::Value;
use tungstenite::protocol::frame::coding::CloseCode;
use tungstenite::protocol::CloseFrame;
use tungstenite::Message;

use crate::run::config::PolicySpec;

/// What a server serves.
#[derive(Debug, Clone, PartialEq)]
pub struct ServeConfig {
    /// [`PolicySpec::Expert`] or [`PolicySpec::Mind`].
    pub policy: PolicySpec,
    /// The action mode MinD acts in; `None`: the checkpoint's own, or `ee_delta` for a
    /// checkpoint with a model per mode (the shipped one) and for random weights.
    pub action_mode: Option<ActionMode>,
    /// Stop after this many connections (for tests); `None`: serve forever.
    pub connections: Option<usize>,
    /// Connections served at once; one more is refused with HTTP 503 and a reason.
    pub max_connections: usize,
    /// How long a connected client may send nothing before the server closes its connection
    /// (a client that vanished without closing would otherwise hold its slot for good); `None`:
    /// as long as it likes.
    pub idle_timeout: Option<std::time::Duration>,
}

/// The largest observation a client may send: two 2048-px RGB cameras fit with room to spare; a
/// frame announcing more is refused from its header, before anything is allocated.
pub const MAX_OBSERVATION_BYTES: usize = 64 << 20;

/// How long a new connection may take to send its HTTP request (a port probe or a stuck client
/// does not hold a thread longer).
const HANDSHAKE_TIMEOUT: std::time::Duration = std::time::Duration::from_secs(10);

fn string(value: &Value, key: &str) -> Option<String> {
    get(value, key).and_then(Value::as_str).map(str::to_string)
}

fn number(value: &Value, key: &str) -> Option<u64> {
    get(value, key).and_then(|v| {
        v.as_u64().or_else(|| {
            decode_array(v)
                .ok()
                .and_then(|a| a.values.first().map(|x| *x as u64))
        })
    })
}

fn image(value: &Value, key: &str, camera: &str) -> Result<Option<Image>, String> {
    let Some(v) = get(value, key) else {
        return Ok(None);
    };
    let array = decode_array(v).map_err(|e| format!("observation key `{key}`: {e}"))?;
    match (array.dtype.as_str(), array.shape.as_slice()) {
        ("|u1", [h, w, 3]) => Ok(Some(Image {
            camera: camera.into(),
            width: *w as u32,
            height: *h as u32,
            rgb: array.values.iter().map(|&v| v as u8).collect(),
        })),
        (dtype, shape) => Err(format!(
            "observation key `{key}`: expected uint8 [H, W, 3], got {dtype} {shape:?}"
        )),
    }
}

fn robot_state(value: &Value) -> Result<RobotState, String> {
    let pick = |v: &[f64], from: usize| -> [f64; 7] { std::array::from_fn(|i| v[from + i]) };
    if let Some(v) = get(value, "observation/robot_state") {
        let a = decode_array(v)
            .map_err(|e| format!("observation key `observation/robot_state`: {e}"))?;
        if a.values.len() != 37 {
            return Err(format!(
                "observation key `observation/robot_state`: {} values, expected 37",
                a.values.len()
            ));
        }
        let v = &a.values;
        return Ok(RobotState {
            joints: pick(v, 0),
            joint_velocities: pick(v, 7),
            joint_command: pick(v, 14),
            tcp_pose: pick(v, 21),
            tcp_command: pick(v, 28),
            gripper_opening: v[35],
            gripper_open: v[36] > 0.5,
        });
    }
    let v = get(value, "observation/state")
        .ok_or("the observation has neither `observation/state` nor `observation/robot_state`")?;
    let a = decode_array(v).map_err(|e| format!("observation key `observation/state`: {e}"))?;
    if a.values.len() != 8 {
        return Err(format!(
            "observation key `observation/state`: {} values, expected 8 (joints, opening)",
            a.values.len()
        ));
    }
    let joints = pick(&a.values, 0);
    // The world-frame TCP needs the robot's base pose, which 8 values do not carry: zeros (send
    // `observation/robot_state` for the full state).
    let identity = [0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0];
    Ok(RobotState {
        joints,
        joint_velocities: [0.0; 7],
        joint_command: joints,
        tcp_pose: identity,
        tcp_command: identity,
        gripper_opening: a.values[7],
        gripper_open: a.values[7] > 0.04,
    })
}

struct Session {
    /// MinD's instance; none for the expert, which answers from the task's plan.
    policy: Option<MindPolicy>,
    mode: ActionMode,
    episode: Option<(String, u64)>,
    step: usize,
}

fn chunk_value(rows: &[Vec<f64>], started: Instant) -> Value {
    let dim = rows.first().map_or(0, Vec::len);
    let flat: Vec<f64> = rows.iter().flatten().copied().collect();
    Value::Map(vec![
        (
            Value::String("actions".into()),
            f32_array(&flat, &[rows.len(), dim]),
        ),
        (
            Value::String("server_timing".into()),
            Value::Map(vec![(
                Value::String("infer_ms".into()),
                Value::F64(1e3 * started.elapsed().as_secs_f64()),
            )]),
        ),
    ])
}

/// The episode an expert request names: `episode/task` (a task name), `episode/variation` (a
/// variation index, 0 when absent, checked by [`tasks::episode`]) and `episode/seed`.
pub fn expert_request(obs: &Value) -> Result<(Box<dyn tasks::Task>, usize, u64), String> {
    let task_name = string(obs, "episode/task").ok_or("the expert needs `episode/task`")?;
    let seed = number(obs, "episode/seed").ok_or("the expert needs `episode/seed`")?;
    let variation = number(obs, "episode/variation").unwrap_or(0) as usize;
    Ok((tasks::lookup(&task_name)?, variation, seed))
}

/// A client's observation as MinD reads it: the cameras, the robot state and the prompt; the
/// error names the observation key at fault.
pub fn observation_from(obs: &Value, step: usize, prompt: String) -> Result<Observation, String> {
    let images: Vec<Image> = [
        image(obs, "observation/image", "front")?,
        image(obs, "observation/wrist_image", "wrist")?,
    ]
    .into_iter()
    .flatten()
    .collect();
    Ok(Observation {
        step,
        time: 0.0,
        instruction: prompt,
        images,
        state: robot_state(obs)?,
    })
}

fn infer(config: &ServeConfig, session: &mut Session, obs: &Value) -> Result<Value, String> {
    let started = Instant::now();
    if config.policy == PolicySpec::Expert {
        let (task, variation, seed) = expert_request(obs)?;
        let episode = tasks::episode(task.as_ref(), variation, seed)?;
        let rows: Vec<Vec<f64>> = episode.expert.iter().map(|k| k.action().to_vec()).collect();
        return Ok(chunk_value(&rows, started));
    }
    let policy = session
        .policy
        .as_mut()
        .expect("MinD serves through its policy");
    let prompt = string(obs, "prompt").unwrap_or_default();
    let seed = number(obs, "episode/seed").unwrap_or(0);
    if session.episode.as_ref() != Some(&(prompt.clone(), seed)) {
        let sim = crate::sim::SimConfig::default();
        let start = EpisodeStart {
            task: string(obs, "episode/task").unwrap_or_default(),
            variation: 0,
            seed,
            instruction: prompt.clone(),
            action_mode: session.mode,
            control_dt: sim.control_dt(),
            gripper_travel_time: robots::panda::FINGER_OPEN / sim.finger_speed,
            expert_plan: Vec::new(),
        };
        policy.reset(&start).map_err(|e| e.to_string())?;
        session.episode = Some((prompt.clone(), seed));
        session.step = 0;
    }
    let mut observation = observation_from(obs, session.step, prompt)?;
    // MinD plans a chunk and runs its first `hidiff.execute_steps` open-loop: that part is the
    // answer.
    let horizon = policy.model().map_or(1, |m| m.config.hidiff.execute_steps);
    let mut rows = Vec::new();
    for i in 0..horizon {
        observation.step = session.step + i;
        rows.push(policy.act(&observation).map_err(|e| e.to_string())?);
    }
    session.step += horizon;
    Ok(chunk_value(&rows, started))
}

/// A connection's policy and action mode: the expert answers from the task's plan in `infer`,
/// MinD through its policy, in `--action-mode` or its checkpoint's own mode.
fn session(config: &ServeConfig) -> Result<Session, String> {
    let forced = config.action_mode;
    let spec = match &config.policy {
        PolicySpec::Mind(spec) => spec,
        _ => {
            return Ok(Session {
                policy: None,
                mode: forced.unwrap_or(ActionMode::EePose),
                episode: None,
                step: 0,
            })
        }
    };
    // Random weights for a connection are drawn from seed 0.
    let weights = crate::run::policies::mind_weights(spec, 0);
    let policy = MindPolicy::new(weights, None, spec.device).map_err(|e| e.to_string())?;
    let mode = match (forced, policy.checkpoint_modes().as_slice()) {
        (Some(mode), _) => mode,
        (None, [only]) => *only,
        (None, _) => ActionMode::EeDelta,
    };
    Ok(Session {
        policy: Some(policy),
        mode,
        episode: None,
        step: 0,
    })
}

fn handle(config: &ServeConfig, mut stream: TcpStream) -> Result<(), String> {
    stream
        .set_read_timeout(Some(HANDSHAKE_TIMEOUT))
        .map_err(|e| format!("handshake: {e}"))?;
    let mut head = [0u8; 16];
    let n = stream.peek(&mut head).map_err(|e| e.to_string())?;
    if head[..n].starts_with(b"GET /healthz") {
        let mut buffer = [0u8; 1024];
        let _ = stream.read(&mut buffer);
        let _ = stream
            .write_all(b"HTTP/1.1 200 OK\r\nContent-Length: 3\r\nConnection: close\r\n\r\nOK\n");
        return Ok(());
    }
    let limits = tungstenite::protocol::WebSocketConfig::default()
        .max_message_size(Some(MAX_OBSERVATION_BYTES))
        .max_frame_size(Some(MAX_OBSERVATION_BYTES));
    let mut socket = tungstenite::accept_with_config(stream, Some(limits))
        .map_err(|e| format!("handshake: {e}"))?;
    // Past the handshake a client may think as long as it likes between observations, or up to
    // the idle timeout.
    socket
        .get_mut()
        .set_read_timeout(config.idle_timeout)
        .map_err(|e| e.to_string())?;
    let session = session(config)?;
    let (policy, mode) = (&session.policy, session.mode);
    let name = policy.as_ref().map_or("expert", |p| p.name()).to_string();
    let metadata = Value::Map(vec![
        (Value::String("policy".into()), Value::String(name.into())),
        (
            Value::String("action_mode".into()),
            Value::String(mode.name().into()),
        ),
        (
            Value::String("action_dim".into()),
            Value::from(mode.dim() as u64),
        ),
    ]);
    socket
        .send(Message::Binary(encode(&metadata).into()))
        .map_err(|e| e.to_string())?;
    let mut session = session;
    loop {
        let message = match socket.read() {
            Ok(Message::Binary(bytes)) => bytes,
            Err(tungstenite::Error::Io(e))
                if matches!(
                    e.kind(),
                    std::io::ErrorKind::WouldBlock | std::io::ErrorKind::TimedOut
                ) =>
            {
                let seconds = config.idle_timeout.map_or(0.0, |t| t.as_secs_f64());
                tracing::info!("closed a connection idle for {seconds} s (--idle-timeout)");
                let _ = socket.close(Some(CloseFrame {
                    code: CloseCode::Away,
                    reason: format!("idle for {seconds} s (--idle-timeout)").into(),
                }));
                let _ = socket.flush();
                return Ok(());
            }
            Ok(Message::Close(_)) | Err(_) => return Ok(()),
            Ok(_) => continue,
        };
        let answer = decode(&message).and_then(|obs| infer(config, &mut session, &obs));
        match answer {
            Ok(value) => socket
                .send(Message::Binary(encode(&value).into()))
                .map_err(|e| e.to_string())?,
            Err(error) => {
                let _ = socket.send(Message::Text(error.clone().into()));
                let _ = socket.close(Some(CloseFrame {
                    code: CloseCode::Error,
                    reason: "internal error".into(),
                }));
                let _ = socket.flush();
                return Err(error);
            }
        }
    }
}

/// Answers a connection over the limit: HTTP 503 with the reason (a websocket client reports the
/// status; curl shows the text), after reading its request so that the answer is not lost to a
/// reset.
fn refuse(mut stream: TcpStream, limit: usize) {
    let _ = stream.set_read_timeout(Some(std::time::Duration::from_secs(2)));
    let mut request = [0u8; 4096];
    let _ = stream.read(&mut request);
    let body = format!(
        "harness serve: all {limit} connections are in use (--max-connections); try again later\n"
    );
    let _ = write!(
        stream,
        "HTTP/1.1 503 Service Unavailable\r\nContent-Type: text/plain\r\nContent-Length: {}\r\n\
         Retry-After: 1\r\nConnection: close\r\n\r\n{body}",
        body.len()
    );
    let _ = stream.flush();
}

/// Serves connections on `listener` until `config.connections` have been handled (or forever),
/// each on its own thread with its own policy instance, at most `config.max_connections` at once.
pub fn serve(listener: TcpListener, config: &ServeConfig) {
    use std::sync::atomic::{AtomicUsize, Ordering};
    let active = AtomicUsize::new(0);
    std::thread::scope(|scope| {
        for (i, stream) in listener.incoming().enumerate() {
            let Ok(stream) = stream else { continue };
            if active.load(Ordering::SeqCst) >= config.max_connections {
                tracing::warn!(
                    "refused a connection: {} are in use (--max-connections)",
                    config.max_connections
                );
                let limit = config.max_connections;
                scope.spawn(move || refuse(stream, limit));
                continue;
            }
            active.fetch_add(1, Ordering::SeqCst);
            let active = &active;
            scope.spawn(move || {
                match handle(config, stream) {
                    // Port probes and health checks that never upgrade.
                    Err(e) if e.starts_with("handshake") => tracing::debug!("connection: {e}"),
                    Err(e) => tracing::warn!("connection: {e}"),
                    Ok(()) => {}
                }
                active.fetch_sub(1, Ordering::SeqCst);
            });
            if config.connections.is_some_and(|n| i + 1 >= n) {
                break;
            }
        }
    });
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::run::config::MindSpec;
    use policy::remote::codec::u8_array;

    fn serving(checkpoint: &std::path::Path) -> ServeConfig {
        ServeConfig {
            policy: PolicySpec::Mind(MindSpec {
                checkpoint: Some(checkpoint.to_path_buf()),
                checkpoint_hash: String::new(),
                random_init: None,
                intervention: None,
                device: mind::device::MindDevice::Cpu,
            }),
            action_mode: None,
            connections: None,
            max_connections: 4,
            idle_timeout: None,
        }
    }

    #[test]
    fn mind_answers_in_its_checkpoints_mode_with_its_execute_steps() {
        let mut config = mind::config::MindConfig::preset("tiny", ActionMode::EePose).unwrap();
        config.hidiff.execute_steps = 3;
        let dir = tempfile::tempdir().unwrap();
        mind::model::Mind::random_init(config, 1)
            .unwrap()
            .save(dir.path())
            .unwrap();
        let config = serving(dir.path());
        let mut session = session(&config).unwrap();
        assert_eq!(
            session.mode,
            ActionMode::EePose,
            "the checkpoint's own mode"
        );
        let observation = Value::Map(vec![
            (
                Value::String("observation/image".into()),
                u8_array(&vec![100; 128 * 128 * 3], &[128, 128, 3]),
            ),
            (
                Value::String("observation/state".into()),
                f32_array(&[0.0, -0.3, 0.0, -2.2, 0.0, 2.0, 0.8, 0.04], &[8]),
            ),
            (
                Value::String("prompt".into()),
                Value::String("close the box".into()),
            ),
        ]);
        let answer = infer(&config, &mut session, &observation).unwrap();
        let actions = decode_array(get(&answer, "actions").unwrap()).unwrap();
        assert_eq!(actions.shape, [3, ActionMode::EePose.dim()]);
    }
}
