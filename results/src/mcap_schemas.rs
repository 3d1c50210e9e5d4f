//! JSON Schemas of the recorded messages: Foxglove's well-known message types (by name and field
//! layout, so Foxglove's panels recognise them) and the harness's own two.

const TIME: &str = r#"{"type":"object","properties":{"sec":{"type":"integer","minimum":0},"nsec":{"type":"integer","minimum":0,"maximum":999999999}}}"#;
const VECTOR3: &str = r#"{"type":"object","properties":{"x":{"type":"number"},"y":{"type":"number"},"z":{"type":"number"}}}"#;
const QUATERNION: &str = r#"{"type":"object","properties":{"x":{"type":"number"},"y":{"type":"number"},"z":{"type":"number"},"w":{"type":"number"}}}"#;
const COLOR: &str = r#"{"type":"object","properties":{"r":{"type":"number"},"g":{"type":"number"},"b":{"type":"number"},"a":{"type":"number"}}}"#;

fn object(title: &str, properties: &[(&str, String)]) -> String {
    let props: Vec<String> = properties
        .iter()
        .map(|(name, schema)| format!("\"{name}\":{schema}"))
        .collect();
    format!(
        "{{\"title\":\"{title}\",\"type\":\"object\",\"properties\":{{{}}}}}",
        props.join(",")
    )
}

fn array(items: &str) -> String {
    format!("{{\"type\":\"array\",\"items\":{items}}}")
}

fn pose() -> String {
    object(
        "foxglove.Pose",
        &[
            ("position", VECTOR3.into()),
            ("orientation", QUATERNION.into()),
        ],
    )
}

fn primitive(title: &str, extra: &[(&str, String)]) -> String {
    let mut props = vec![
        ("pose", pose()),
        ("size", VECTOR3.to_string()),
        ("color", COLOR.to_string()),
    ];
    props.extend(extra.iter().cloned());
    object(title, &props)
}

const NUMBER: &str = r#"{"type":"number"}"#;
const STRING: &str = r#"{"type":"string"}"#;
const INTEGER: &str = r#"{"type":"integer"}"#;
const BOOLEAN: &str = r#"{"type":"boolean"}"#;

/// The JSON Schema document of a recorded schema name.
pub fn schema(name: &str) -> String {
    let s = |v: &str| v.to_string();
    match name {
        "foxglove.FrameTransforms" => object(
            name,
            &[(
                "transforms",
                array(&object(
                    "foxglove.FrameTransform",
                    &[
                        ("timestamp", s(TIME)),
                        ("parent_frame_id", s(STRING)),
                        ("child_frame_id", s(STRING)),
                        ("translation", s(VECTOR3)),
                        ("rotation", s(QUATERNION)),
                    ],
                )),
            )],
        ),
        "foxglove.SceneUpdate" => object(
            name,
            &[
                (
                    "deletions",
                    array(&object(
                        "foxglove.SceneEntityDeletion",
                        &[
                            ("timestamp", s(TIME)),
                            ("type", s(INTEGER)),
                            ("id", s(STRING)),
                        ],
                    )),
                ),
                (
                    "entities",
                    array(&object(
                        "foxglove.SceneEntity",
                        &[
                            ("timestamp", s(TIME)),
                            ("frame_id", s(STRING)),
                            ("id", s(STRING)),
                            ("lifetime", s(TIME)),
                            ("frame_locked", s(BOOLEAN)),
                            ("metadata", array(r#"{"type":"object"}"#)),
                            ("arrows", array(r#"{"type":"object"}"#)),
                            ("cubes", array(&primitive("foxglove.CubePrimitive", &[]))),
                            (
                                "spheres",
                                array(&primitive("foxglove.SpherePrimitive", &[])),
                            ),
                            (
                                "cylinders",
                                array(&primitive(
                                    "foxglove.CylinderPrimitive",
                                    &[("bottom_scale", s(NUMBER)), ("top_scale", s(NUMBER))],
                                )),
                            ),
                            ("lines", array(r#"{"type":"object"}"#)),
                            ("triangles", array(r#"{"type":"object"}"#)),
                            ("texts", array(r#"{"type":"object"}"#)),
                            ("models", array(r#"{"type":"object"}"#)),
                        ],
                    )),
                ),
            ],
        ),
        "foxglove.JointStates" => object(
            name,
            &[
                ("timestamp", s(TIME)),
                (
                    "joints",
                    array(&object(
                        "foxglove.JointState",
                        &[
                            ("name", s(STRING)),
                            ("position", s(NUMBER)),
                            ("velocity", s(NUMBER)),
                        ],
                    )),
                ),
            ],
        ),
        "foxglove.CompressedImage" => object(
            name,
            &[
                ("timestamp", s(TIME)),
                ("frame_id", s(STRING)),
                ("data", s(r#"{"type":"string","contentEncoding":"base64"}"#)),
                ("format", s(STRING)),
            ],
        ),
        "foxglove.CameraCalibration" => object(
            name,
            &[
                ("timestamp", s(TIME)),
                ("frame_id", s(STRING)),
                ("width", s(INTEGER)),
                ("height", s(INTEGER)),
                ("distortion_model", s(STRING)),
                ("D", array(NUMBER)),
                ("K", array(NUMBER)),
                ("R", array(NUMBER)),
                ("P", array(NUMBER)),
            ],
        ),
        "harness.Action" => object(
            name,
            &[
                ("timestamp", s(TIME)),
                ("step", s(INTEGER)),
                ("mode", s(STRING)),
                ("values", array(NUMBER)),
            ],
        ),
        "harness.TaskProgress" => object(
            name,
            &[
                ("timestamp", s(TIME)),
                ("step", s(INTEGER)),
                ("success", s(BOOLEAN)),
                ("progress", s(r#"{"type":["number","null"]}"#)),
                ("state_hash", s(STRING)),
            ],
        ),
        other => panic!("no schema for {other}"),
    }
}

#[cfg(test)]
mod tests {
    #[test]
    fn every_schema_is_valid_json() {
        for (_, name) in super::super::mcap_log::TOPICS {
            let text = super::schema(name);
            let value: serde_json::Value = serde_json::from_str(&text).unwrap();
            assert_eq!(value["title"], name);
        }
    }
}
