//! openpi's msgpack-numpy frames on both sides: a server's response as `--policy remote` reads
//! it, and a client's observation as `harness serve` reads it.

use harness::serve::{expert_request, observation_from};
use policy::remote::client::decode_response;
use policy::remote::codec::{decode, encode, f32_array, get, u8_array};
use policy::ActionMode;
use rmpv::Value;

use super::Target;

const URL: &str = "ws://127.0.0.1:8000";

fn key(name: &str) -> Value {
    Value::String(name.into())
}

fn response(rows: usize, dim: usize, extra: bool) -> Vec<u8> {
    let values: Vec<f64> = (0..rows * dim).map(|i| 0.01 * i as f64 - 0.2).collect();
    let shape: Vec<usize> = if rows == 1 {
        vec![dim]
    } else {
        vec![rows, dim]
    };
    let mut map = vec![(key("actions"), f32_array(&values, &shape))];
    if extra {
        map.push((
            key("server_timing"),
            Value::Map(vec![(key("infer_ms"), Value::F64(12.5))]),
        ));
    }
    encode(&Value::Map(map))
}

fn observation(side: usize, robot_state: bool) -> Vec<u8> {
    let image: Vec<u8> = (0..side * side * 3).map(|i| (i * 7 % 251) as u8).collect();
    let mut map = vec![
        (key("observation/image"), u8_array(&image, &[side, side, 3])),
        (
            key("observation/wrist_image"),
            u8_array(&image, &[side, side, 3]),
        ),
        (key("prompt"), key("close the box")),
        (key("episode/task"), key("close_box")),
        (key("episode/variation"), Value::from(0u64)),
        (key("episode/seed"), Value::from(7u64)),
    ];
    map.push(if robot_state {
        let state: Vec<f64> = (0..37).map(|i| 0.01 * i as f64).collect();
        (key("observation/robot_state"), f32_array(&state, &[37]))
    } else {
        let state = [0.0, -0.78, 0.0, -2.35, 0.0, 1.57, 0.78, 0.04];
        (key("observation/state"), f32_array(&state, &[8]))
    });
    encode(&Value::Map(map))
}

fn client_target() -> Target {
    Target {
        name: &"remote_response",
        reads: "a policy server's msgpack response (`--policy remote`)",
        seeds: vec![
            response(8, 7, true),
            response(1, 7, false),
            response(16, 7, false),
        ],
        decode: Box::new(|bytes| decode_response(bytes, ActionMode::EeDelta, URL).map(|_| ())),
        names_input: Box::new(|m| m.contains(URL)),
    }
}

fn server_target() -> Target {
    Target {
        name: &"serve_request",
        reads: "a client's msgpack observation (`harness serve`)",
        seeds: vec![
            observation(16, false),
            observation(8, true),
            observation(128, false),
        ],
        decode: Box::new(|bytes| {
            let obs = decode(bytes)?;
            let prompt = get(&obs, "prompt")
                .and_then(Value::as_str)
                .unwrap_or_default();
            observation_from(&obs, 0, prompt.to_string())?;
            expert_request(&obs).map(|_| ())
        }),
        // The server answers a client, so an error names what in the frame is wrong.
        names_input: Box::new(|m| {
            m.contains("msgpack")
                || m.contains("observation")
                || m.contains("episode/")
                || m.contains("task")
        }),
    }
}

pub(super) fn targets() -> Vec<Target> {
    vec![client_target(), server_target()]
}
