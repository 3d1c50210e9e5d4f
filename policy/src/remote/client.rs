//! The harness as a client of an openpi-style policy server: connect (bounded retries), read the
//! server's metadata frame, then strictly alternate one observation and one response per chunk;
//! the response's `actions` chunk runs for `replan_steps` steps. Every failure (refused
//! connection, timeout, a closed connection, a text frame with the server's error, malformed
//! msgpack, a wrong shape or dtype, NaN) ends that episode with an error naming the cause; the
//! next episode reconnects.

use std::collections::VecDeque;
use std::io::{Read, Write};
use std::net::{TcpStream, ToSocketAddrs};
use std::time::{Duration, Instant};

use rmpv::Value;
use serde::{Deserialize, Serialize};
use tungstenite::protocol::WebSocketConfig;
use tungstenite::{Message, WebSocket};

/// The largest server message the client accepts: a response is an action chunk of a few
/// kilobytes; a frame announcing more is refused from its header, before anything is allocated.
pub const MAX_RESPONSE_BYTES: usize = 16 << 20;

/// The TCP stream with one deadline for a whole answer: each read waits only for the time left,
/// so a server that trickles bytes cannot hold an episode past `--policy-timeout`.
pub struct DeadlineStream {
    stream: TcpStream,
    deadline: Option<Instant>,
}

impl Read for DeadlineStream {
    fn read(&mut self, buf: &mut [u8]) -> std::io::Result<usize> {
        if let Some(deadline) = self.deadline {
            let left = deadline.saturating_duration_since(Instant::now());
            if left.is_zero() {
                return Err(std::io::ErrorKind::TimedOut.into());
            }
            self.stream.set_read_timeout(Some(left))?;
        }
        self.stream.read(buf)
    }
}

impl Write for DeadlineStream {
    fn write(&mut self, buf: &[u8]) -> std::io::Result<usize> {
        self.stream.write(buf)
    }

    fn flush(&mut self) -> std::io::Result<()> {
        self.stream.flush()
    }
}

use super::codec::{decode, decode_array, encode, f32_array, get, u8_array};
use crate::action::ActionMode;
use crate::observation::Observation;
use crate::policy::{EpisodeStart, Policy, PolicyError};

/// The observation's key names (openpi's LIBERO convention by default).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RemoteKeys {
    /// The `front` camera, uint8 HWC.
    pub image: String,
    /// The `wrist` camera, uint8 HWC.
    pub wrist_image: String,
    /// float32 [8]: the seven arm joints (rad) and the finger opening (m).
    pub state: String,
    pub prompt: String,
}

impl Default for RemoteKeys {
    fn default() -> Self {
        RemoteKeys {
            image: "observation/image".into(),
            wrist_image: "observation/wrist_image".into(),
            state: "observation/state".into(),
            prompt: "prompt".into(),
        }
    }
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RemoteConfig {
    /// `ws://host:port[/path]`.
    pub url: String,
    /// Actions of each response's chunk executed before the next request (LIBERO's 5).
    pub replan_steps: usize,
    /// Seconds to wait for a connection or a response.
    pub timeout_s: f64,
    /// Connection attempts per episode before it fails.
    pub connect_attempts: usize,
    pub keys: RemoteKeys,
}

pub struct RemotePolicy {
    config: RemoteConfig,
    socket: Option<WebSocket<DeadlineStream>>,
    queue: VecDeque<Vec<f64>>,
    mode: ActionMode,
    /// The episode's task, variation and seed, sent as `episode/*` keys (servers that need no
    /// privileged information ignore them; `harness serve --policy expert` plans from them).
    episode: (String, usize, u64),
    /// The server's metadata frame (openpi sends e.g. `reset_pose`).
    pub metadata: Option<Value>,
}

fn host_port(url: &str) -> Result<String, String> {
    let rest = url
        .strip_prefix("ws://")
        .ok_or_else(|| format!("--policy-url {url}: only ws:// URLs are supported"))?;
    let authority = rest.split('/').next().unwrap_or_default();
    if authority.is_empty() {
        return Err(format!("--policy-url {url}: no host"));
    }
    Ok(if authority.contains(':') {
        authority.to_string()
    } else {
        format!("{authority}:80")
    })
}

/// Checks a `--policy-url` without connecting.
pub fn check_url(url: &str) -> Result<(), String> {
    host_port(url).map(|_| ())
}

impl RemotePolicy {
    pub fn new(config: RemoteConfig) -> Result<RemotePolicy, String> {
        check_url(&config.url)?;
        if config.replan_steps == 0 {
            return Err("--replan-steps must be at least 1".into());
        }
        Ok(RemotePolicy {
            config,
            socket: None,
            queue: VecDeque::new(),
            mode: ActionMode::EeDelta,
            episode: (String::new(), 0, 0),
            metadata: None,
        })
    }

    fn timeout(&self) -> Duration {
        Duration::from_secs_f64(self.config.timeout_s.max(0.001))
    }

    fn connect_once(&self) -> Result<(WebSocket<DeadlineStream>, Value), String> {
        let url = &self.config.url;
        let address = host_port(url)?;
        let addrs: Vec<_> = address
            .to_socket_addrs()
            .map_err(|e| format!("{url}: cannot resolve {address}: {e}"))?
            .collect();
        let mut last = format!("{url}: no address");
        for addr in addrs {
            match TcpStream::connect_timeout(&addr, self.timeout()) {
                Ok(stream) => {
                    stream
                        .set_read_timeout(Some(self.timeout()))
                        .and_then(|_| stream.set_write_timeout(Some(self.timeout())))
                        .and_then(|_| stream.set_nodelay(true))
                        .map_err(|e| format!("{url}: {e}"))?;
                    let stream = DeadlineStream {
                        stream,
                        deadline: None,
                    };
                    let limits = WebSocketConfig::default()
                        .max_message_size(Some(MAX_RESPONSE_BYTES))
                        .max_frame_size(Some(MAX_RESPONSE_BYTES));
                    let (mut socket, _) =
                        tungstenite::client::client_with_config(url.as_str(), stream, Some(limits))
                            .map_err(|e| format!("{url}: websocket handshake failed: {e}"))?;
                    let metadata = match read(&mut socket, url, self.config.timeout_s)? {
                        Value::Map(m) => Value::Map(m),
                        other => {
                            return Err(format!(
                                "{url}: the server's first frame is not a metadata map: {other}"
                            ))
                        }
                    };
                    return Ok((socket, metadata));
                }
                Err(e) => last = format!("{url}: cannot connect: {e}"),
            }
        }
        Err(last)
    }

    fn connect(&mut self) -> Result<(), String> {
        let mut error = String::new();
        for attempt in 0..self.config.connect_attempts.max(1) {
            if attempt > 0 {
                std::thread::sleep(Duration::from_millis(250 << attempt.min(4)));
            }
            match self.connect_once() {
                Ok((socket, metadata)) => {
                    self.socket = Some(socket);
                    self.metadata = Some(metadata);
                    return Ok(());
                }
                Err(e) => error = e,
            }
        }
        Err(format!(
            "{error} (after {} attempts)",
            self.config.connect_attempts.max(1)
        ))
    }

    fn request(&mut self, observation: &Observation) -> Result<Vec<Vec<f64>>, String> {
        let keys = &self.config.keys;
        let mut map = Vec::new();
        for image in &observation.images {
            let key = match image.camera.as_str() {
                "front" => keys.image.clone(),
                "wrist" => keys.wrist_image.clone(),
                other => format!("observation/{other}_image"),
            };
            map.push((
                Value::String(key.into()),
                u8_array(
                    &image.rgb,
                    &[image.height as usize, image.width as usize, 3],
                ),
            ));
        }
        let state = &observation.state;
        let mut values = state.joints.to_vec();
        values.push(state.gripper_opening);
        map.push((
            Value::String(keys.state.clone().into()),
            f32_array(&values, &[8]),
        ));
        map.push((
            Value::String(keys.prompt.clone().into()),
            Value::String(observation.instruction.clone().into()),
        ));
        let (task, variation, seed) = &self.episode;
        map.push((
            Value::String("episode/task".into()),
            Value::String(task.clone().into()),
        ));
        map.push((
            Value::String("episode/variation".into()),
            Value::from(*variation as u64),
        ));
        map.push((Value::String("episode/seed".into()), Value::from(*seed)));
        let url = self.config.url.clone();
        let timeout = self.config.timeout_s;
        let socket = self.socket.as_mut().expect("connected in reset");
        socket
            .send(Message::Binary(encode(&Value::Map(map)).into()))
            .map_err(|e| format!("{url}: cannot send the observation: {e}"))?;
        let response = read(socket, &url, timeout)?;
        actions_of(&response, self.mode, &url)
    }
}

/// The `actions` chunk of a server's decoded response, one row per action in `mode`; the error
/// names the server (`url`) and what is wrong.
pub fn actions_of(response: &Value, mode: ActionMode, url: &str) -> Result<Vec<Vec<f64>>, String> {
    let actions = get(response, "actions")
        .ok_or_else(|| format!("{url}: the response has no `actions` key"))?;
    let array = decode_array(actions).map_err(|e| format!("{url}: response key `actions`: {e}"))?;
    let dim = mode.dim();
    let rows: Vec<Vec<f64>> = match array.shape.as_slice() {
        [d] if *d == dim => vec![array.values.clone()],
        [h, d] if *d == dim && *h > 0 => array.values.chunks(dim).map(<[f64]>::to_vec).collect(),
        shape => {
            return Err(format!(
                "{url}: response key `actions` has shape {shape:?}; {} takes [horizon, {dim}]",
                mode.name()
            ))
        }
    };
    if array.values.iter().any(|v| !v.is_finite()) {
        return Err(format!(
            "{url}: response key `actions` holds NaN or infinity"
        ));
    }
    Ok(rows)
}

/// A server's frame as [`RemotePolicy`] reads it: msgpack, then its `actions` (the client side
/// of the protocol's decoding, in one function for the fuzz tests).
pub fn decode_response(bytes: &[u8], mode: ActionMode, url: &str) -> Result<Vec<Vec<f64>>, String> {
    let response = decode(bytes).map_err(|e| format!("{url}: {e}"))?;
    actions_of(&response, mode, url)
}

/// The next data frame: binary msgpack; a text frame is the server's error (openpi sends its
/// traceback, then closes with 1011).
fn read(
    socket: &mut WebSocket<DeadlineStream>,
    url: &str,
    timeout_s: f64,
) -> Result<Value, String> {
    socket.get_mut().deadline =
        Some(Instant::now() + Duration::from_secs_f64(timeout_s.max(0.001)));
    loop {
        match socket.read() {
            Ok(Message::Binary(bytes)) => {
                return decode(&bytes).map_err(|e| format!("{url}: {e}"));
            }
            Ok(Message::Text(text)) => {
                return Err(format!(
                    "{url}: the server failed: {}",
                    text.as_str().trim()
                ))
            }
            Ok(Message::Close(frame)) => {
                let why = frame.map_or(String::new(), |f| {
                    format!(" (code {}: {})", u16::from(f.code), f.reason)
                });
                return Err(format!("{url}: the server closed the connection{why}"));
            }
            Ok(_) => continue,
            Err(tungstenite::Error::Io(e))
                if matches!(
                    e.kind(),
                    std::io::ErrorKind::WouldBlock | std::io::ErrorKind::TimedOut
                ) =>
            {
                return Err(format!("{url}: no answer within {timeout_s} s"))
            }
            Err(tungstenite::Error::Capacity(e)) => {
                return Err(format!(
                    "{url}: the server's message is over the {} MiB limit ({e})",
                    MAX_RESPONSE_BYTES >> 20
                ))
            }
            Err(
                e @ (tungstenite::Error::ConnectionClosed
                | tungstenite::Error::AlreadyClosed
                | tungstenite::Error::Protocol(_)),
            ) => return Err(format!("{url}: the server closed the connection ({e})")),
            Err(e) => return Err(format!("{url}: the connection failed: {e}")),
        }
    }
}

impl Policy for RemotePolicy {
    fn name(&self) -> &str {
        "remote"
    }

    fn reset(&mut self, start: &EpisodeStart) -> Result<(), PolicyError> {
        self.mode = start.action_mode;
        self.episode = (start.task.clone(), start.variation, start.seed);
        self.queue.clear();
        if self.socket.is_none() {
            self.connect().map_err(PolicyError::Failed)?;
        }
        Ok(())
    }

    fn act(&mut self, observation: &Observation) -> Result<Vec<f64>, PolicyError> {
        if self.queue.is_empty() {
            if self.socket.is_none() {
                self.connect().map_err(PolicyError::Failed)?;
            }
            match self.request(observation) {
                Ok(rows) => self
                    .queue
                    .extend(rows.into_iter().take(self.config.replan_steps)),
                Err(e) => {
                    // The connection's state is unknown after a failure: the next episode reconnects.
                    self.socket = None;
                    return Err(PolicyError::Failed(e));
                }
            }
        }
        Ok(self.queue.pop_front().expect("a non-empty chunk"))
    }
}
