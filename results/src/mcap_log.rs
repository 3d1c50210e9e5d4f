//! One episode as an MCAP file for Foxglove: cameras as `foxglove.CompressedImage` (PNG) with
//! `foxglove.CameraCalibration`, every frame as `foxglove.FrameTransforms`, the scene as
//! `foxglove.SceneUpdate`, joints as `foxglove.JointStates`, and the harness's own actions and task
//! progress; the episode's facts as a metadata record. JSON messages with JSON-schema schemas
//! (protobuf would need a FileDescriptorSet per schema). Timestamps are simulated time, the writer's
//! library string is fixed and compression is single-threaded, so one seed gives identical bytes.
//! Chunks close every step, so a crash leaves a file readable up to the last finished step.

use std::collections::BTreeMap;
use std::fs::File;
use std::io::BufWriter;
use std::path::Path;

use serde_json::{json, Value};

/// Topics and the schema each carries.
pub const TOPICS: [(&str, &str); 7] = [
    ("/tf", "foxglove.FrameTransforms"),
    ("/scene", "foxglove.SceneUpdate"),
    ("/robot/joint_states", "foxglove.JointStates"),
    ("/policy/action", "harness.Action"),
    ("/task/progress", "harness.TaskProgress"),
    ("/camera/{name}/image", "foxglove.CompressedImage"),
    ("/camera/{name}/calibration", "foxglove.CameraCalibration"),
];

#[derive(Debug, thiserror::Error)]
pub enum LogError {
    #[error("{0}")]
    Io(#[from] std::io::Error),
    #[error("MCAP: {0}")]
    Mcap(#[from] mcap::McapError),
}

/// A pose as translation and unit quaternion (x, y, z, w), in the parent frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Transform {
    pub translation: [f64; 3],
    pub rotation_xyzw: [f64; 4],
}

/// A primitive of the scene, in its frame.
#[derive(Debug, Clone, PartialEq)]
pub enum Primitive {
    /// Full sizes (m).
    Cube {
        pose: Transform,
        size: [f64; 3],
    },
    Sphere {
        pose: Transform,
        diameter: f64,
    },
    /// Along the pose's z: diameter and height.
    Cylinder {
        pose: Transform,
        diameter: f64,
        height: f64,
    },
}

/// One body or link drawn in Foxglove's 3D panel, attached to its frame.
#[derive(Debug, Clone, PartialEq)]
pub struct Entity {
    pub frame: String,
    pub color: [f32; 4],
    pub primitives: Vec<Primitive>,
}

/// A pinhole camera's calibration (no distortion).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Calibration {
    pub width: u32,
    pub height: u32,
    pub fx: f64,
    pub fy: f64,
    pub cx: f64,
    pub cy: f64,
}

/// What one control step records.
#[derive(Debug, Clone, PartialEq)]
pub struct StepLog {
    /// Simulated nanoseconds of the observation.
    pub time_ns: u64,
    pub step: usize,
    /// (camera, PNG bytes) in the order of the cameras given at creation.
    pub images: Vec<(String, Vec<u8>)>,
    /// (parent, child, transform) of every frame.
    pub transforms: Vec<(String, String, Transform)>,
    pub joint_names: Vec<String>,
    pub joint_positions: Vec<f64>,
    pub joint_velocities: Vec<f64>,
    pub action: Vec<f64>,
    /// After the action: simulated time, success, graded progress, the world's state hash.
    pub after_ns: u64,
    pub success: bool,
    pub progress: Option<f64>,
    pub state_hash: u64,
}

pub struct EpisodeLog {
    writer: mcap::Writer<BufWriter<File>>,
    channels: BTreeMap<String, u16>,
    sequence: u32,
    cameras: Vec<(String, Calibration)>,
    action_mode: String,
}

fn stamp(ns: u64) -> Value {
    json!({ "sec": ns / 1_000_000_000, "nsec": ns % 1_000_000_000 })
}

fn pose_json(t: &Transform) -> Value {
    let [x, y, z] = t.translation;
    let [qx, qy, qz, qw] = t.rotation_xyzw;
    json!({
        "position": { "x": x, "y": y, "z": z },
        "orientation": { "x": qx, "y": qy, "z": qz, "w": qw },
    })
}

fn color_json(c: [f32; 4]) -> Value {
    json!({ "r": c[0], "g": c[1], "b": c[2], "a": c[3] })
}

impl EpisodeLog {
    /// Creates the file and its channels; `cameras` are the image topics to expect.
    pub fn create(
        path: &Path,
        cameras: &[(String, Calibration)],
        action_mode: &str,
    ) -> Result<EpisodeLog, LogError> {
        let file = BufWriter::new(File::create(path)?);
        let mut writer = mcap::WriteOptions::new()
            .compression(Some(mcap::Compression::Zstd))
            .compression_threads(0)
            .chunk_size(None)
            .profile("")
            .library("mind-harness")
            .create(file)?;
        let mut channels = BTreeMap::new();
        let mut add = |writer: &mut mcap::Writer<BufWriter<File>>,
                       topic: String,
                       schema: &str|
         -> Result<(), LogError> {
            let schema_id = writer.add_schema(
                schema,
                "jsonschema",
                super::mcap_schemas::schema(schema).as_bytes(),
            )?;
            let channel = writer.add_channel(schema_id, &topic, "json", &BTreeMap::new())?;
            channels.insert(topic, channel);
            Ok(())
        };
        for (topic, schema) in &TOPICS[..5] {
            add(&mut writer, topic.to_string(), schema)?;
        }
        for (name, _) in cameras {
            add(&mut writer, format!("/camera/{name}/image"), TOPICS[5].1)?;
            add(
                &mut writer,
                format!("/camera/{name}/calibration"),
                TOPICS[6].1,
            )?;
        }
        Ok(EpisodeLog {
            writer,
            channels,
            sequence: 0,
            cameras: cameras.to_vec(),
            action_mode: action_mode.to_string(),
        })
    }

    fn write(&mut self, topic: &str, time_ns: u64, message: &Value) -> Result<(), LogError> {
        let channel_id = self.channels[topic];
        let data = serde_json::to_vec(message).expect("serialisable");
        self.writer.write_to_known_channel(
            &mcap::records::MessageHeader {
                channel_id,
                sequence: self.sequence,
                log_time: time_ns,
                publish_time: time_ns,
            },
            &data,
        )?;
        self.sequence += 1;
        Ok(())
    }

    /// The scene's bodies and links, once at the start (they follow their frames from then on).
    pub fn scene(&mut self, time_ns: u64, entities: &[Entity]) -> Result<(), LogError> {
        let entities: Vec<Value> = entities
            .iter()
            .map(|e| {
                let (mut cubes, mut spheres, mut cylinders) = (vec![], vec![], vec![]);
                for p in &e.primitives {
                    match p {
                        Primitive::Cube { pose, size } => cubes.push(json!({
                            "pose": pose_json(pose),
                            "size": { "x": size[0], "y": size[1], "z": size[2] },
                            "color": color_json(e.color),
                        })),
                        Primitive::Sphere { pose, diameter } => spheres.push(json!({
                            "pose": pose_json(pose),
                            "size": { "x": diameter, "y": diameter, "z": diameter },
                            "color": color_json(e.color),
                        })),
                        Primitive::Cylinder {
                            pose,
                            diameter,
                            height,
                        } => cylinders.push(json!({
                            "pose": pose_json(pose),
                            "size": { "x": diameter, "y": diameter, "z": height },
                            "bottom_scale": 1.0,
                            "top_scale": 1.0,
                            "color": color_json(e.color),
                        })),
                    }
                }
                json!({
                    "timestamp": stamp(time_ns),
                    "frame_id": e.frame,
                    "id": e.frame,
                    "lifetime": { "sec": 0, "nsec": 0 },
                    "frame_locked": true,
                    "metadata": [],
                    "arrows": [], "cubes": cubes, "spheres": spheres, "cylinders": cylinders,
                    "lines": [], "triangles": [], "texts": [], "models": [],
                })
            })
            .collect();
        self.write(
            "/scene",
            time_ns,
            &json!({ "deletions": [], "entities": entities }),
        )
    }

    /// One control step; the chunk is closed after it.
    pub fn step(&mut self, s: &StepLog) -> Result<(), LogError> {
        let t = s.time_ns;
        let transforms: Vec<Value> = s
            .transforms
            .iter()
            .map(|(parent, child, tf)| {
                let [x, y, z] = tf.translation;
                let [qx, qy, qz, qw] = tf.rotation_xyzw;
                json!({
                    "timestamp": stamp(t),
                    "parent_frame_id": parent,
                    "child_frame_id": child,
                    "translation": { "x": x, "y": y, "z": z },
                    "rotation": { "x": qx, "y": qy, "z": qz, "w": qw },
                })
            })
            .collect();
        self.write("/tf", t, &json!({ "transforms": transforms }))?;
        let joints: Vec<Value> = s
            .joint_names
            .iter()
            .zip(&s.joint_positions)
            .zip(&s.joint_velocities)
            .map(|((n, p), v)| json!({ "name": n, "position": p, "velocity": v }))
            .collect();
        self.write(
            "/robot/joint_states",
            t,
            &json!({ "timestamp": stamp(t), "joints": joints }),
        )?;
        let cameras = self.cameras.clone();
        for (name, png) in &s.images {
            let Some((_, c)) = cameras.iter().find(|(n, _)| n == name) else {
                continue;
            };
            use base64::Engine;
            let frame = format!("camera_{name}");
            self.write(
                &format!("/camera/{name}/image"),
                t,
                &json!({
                    "timestamp": stamp(t),
                    "frame_id": frame,
                    "data": base64::engine::general_purpose::STANDARD.encode(png),
                    "format": "png",
                }),
            )?;
            self.write(
                &format!("/camera/{name}/calibration"),
                t,
                &json!({
                    "timestamp": stamp(t),
                    "frame_id": frame,
                    "width": c.width,
                    "height": c.height,
                    "distortion_model": "plumb_bob",
                    "D": [0.0, 0.0, 0.0, 0.0, 0.0],
                    "K": [c.fx, 0.0, c.cx, 0.0, c.fy, c.cy, 0.0, 0.0, 1.0],
                    "R": [1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0],
                    "P": [c.fx, 0.0, c.cx, 0.0, 0.0, c.fy, c.cy, 0.0, 0.0, 0.0, 1.0, 0.0],
                }),
            )?;
        }
        let mode = self.action_mode.clone();
        self.write(
            "/policy/action",
            t,
            &json!({ "timestamp": stamp(t), "step": s.step, "mode": mode, "values": s.action }),
        )?;
        self.write(
            "/task/progress",
            s.after_ns,
            &json!({
                "timestamp": stamp(s.after_ns),
                "step": s.step,
                "success": s.success,
                "progress": s.progress,
                "state_hash": format!("{:016x}", s.state_hash),
            }),
        )?;
        // Close the chunk: what is written survives a crash.
        self.writer.flush()?;
        Ok(())
    }

    /// Writes the episode's metadata record, the summary and the footer.
    pub fn finish(mut self, metadata: BTreeMap<String, String>) -> Result<(), LogError> {
        self.writer.write_metadata(&mcap::records::Metadata {
            name: "episode".to_string(),
            metadata,
        })?;
        self.writer.finish()?;
        Ok(())
    }
}

/// What `harness replay` needs from a recording.
#[derive(Debug, Clone, PartialEq)]
pub struct Recorded {
    pub metadata: BTreeMap<String, String>,
    /// The actions in order.
    pub actions: Vec<Vec<f64>>,
    /// The world's state hash after each action.
    pub state_hashes: Vec<u64>,
    /// Messages per topic.
    pub counts: BTreeMap<String, usize>,
}

#[derive(Debug, thiserror::Error)]
pub enum ReadError {
    #[error("not a readable MCAP file: {0}")]
    Format(String),
    #[error("{topic} message {index} is not what the harness writes: {why}")]
    Message {
        topic: String,
        index: usize,
        why: String,
    },
    #[error("the file has no episode metadata record (was its writing cut short?)")]
    NoMetadata,
}

/// A recording's metadata, actions and state hashes (through [`crate::mcap_read`], which checks
/// every length before it reads).
pub fn read(bytes: &[u8]) -> Result<Recorded, ReadError> {
    let mut metadata = None;
    let mut recorded = Recorded {
        metadata: BTreeMap::new(),
        actions: Vec::new(),
        state_hashes: Vec::new(),
        counts: BTreeMap::new(),
    };
    let mut message_error = None;
    crate::mcap_read::read(bytes, &mut |item| {
        let (topic, data) = match item {
            crate::mcap_read::Item::Metadata { name, values } => {
                if name == "episode" {
                    metadata = Some(values);
                }
                return Ok(());
            }
            crate::mcap_read::Item::Message { topic, data } => (topic, data),
        };
        let index = recorded.counts.get(topic).copied().unwrap_or(0);
        *recorded.counts.entry(topic.to_string()).or_default() += 1;
        let bad = |why: String| ReadError::Message {
            topic: topic.to_string(),
            index,
            why,
        };
        let parsed = match topic {
            "/policy/action" => serde_json::from_slice::<Value>(data)
                .map_err(|e| bad(e.to_string()))
                .and_then(|v| {
                    v["values"]
                        .as_array()
                        .ok_or_else(|| bad("no values".into()))?
                        .iter()
                        .map(|x| {
                            x.as_f64()
                                .ok_or_else(|| bad("a value is not a number".into()))
                        })
                        .collect::<Result<Vec<f64>, _>>()
                })
                .map(|values| recorded.actions.push(values)),
            "/task/progress" => serde_json::from_slice::<Value>(data)
                .map_err(|e| bad(e.to_string()))
                .and_then(|v| {
                    v["state_hash"]
                        .as_str()
                        .and_then(|h| u64::from_str_radix(h, 16).ok())
                        .ok_or_else(|| bad("no state_hash".into()))
                })
                .map(|hash| recorded.state_hashes.push(hash)),
            _ => Ok(()),
        };
        parsed.map_err(|e| {
            let text = e.to_string();
            message_error = Some(e);
            text
        })
    })
    .map_err(|e| {
        message_error
            .take()
            .unwrap_or(ReadError::Format(e.to_string()))
    })?;
    recorded.metadata = metadata.ok_or(ReadError::NoMetadata)?;
    Ok(recorded)
}
