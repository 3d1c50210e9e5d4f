//! `--policy remote` end to end against openpi-protocol servers: the Python example server built on
//! the real `openpi-client` codec and `websockets` (when CI provides them), and in-process servers
//! that misbehave: killed mid-episode, never answering, malformed msgpack, a wrong action shape, a
//! server error. Each gives its documented error status, no hang past the timeout, and every
//! episode's row.

use std::net::{TcpListener, TcpStream};
use std::path::Path;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};

use e2e::{harness, stderr};
use policy::remote::codec::{decode, decode_array, encode, f32_array, get};
use rmpv::Value;
use tungstenite::protocol::frame::coding::CloseCode;
use tungstenite::protocol::CloseFrame;
use tungstenite::Message;

#[derive(Clone, Copy, PartialEq)]
enum Behaviour {
    Good,
    /// Answers this many requests, then drops the connection and stops listening.
    DiesAfter(usize),
    NeverAnswers,
    Malformed,
    WrongShape,
    ServerError,
    /// A frame header announcing 2^40 bytes.
    Oversized,
    /// A whole response, one byte every 100 ms (30 s in all).
    Trickles,
    /// Half a response frame, then the connection closes.
    ClosesMidFrame,
}

/// A server-to-client (unmasked) binary frame.
fn raw_frame(payload: &[u8]) -> Vec<u8> {
    let mut frame = vec![0x82];
    if payload.len() < 126 {
        frame.push(payload.len() as u8);
    } else {
        frame.push(126);
        frame.extend_from_slice(&(payload.len() as u16).to_be_bytes());
    }
    frame.extend_from_slice(payload);
    frame
}

fn response(rows: usize, dim: usize) -> Vec<u8> {
    let mut values = vec![0.0; rows * dim];
    for r in 0..rows {
        values[r * dim + dim - 1] = 1.0;
    }
    encode(&Value::Map(vec![(
        Value::String("actions".into()),
        f32_array(&values, &[rows, dim]),
    )]))
}

/// A server on a free port; returns its URL and the count of requests it answered.
fn serve(behaviour: Behaviour) -> (String, Arc<AtomicUsize>) {
    let listener = TcpListener::bind("127.0.0.1:0").unwrap();
    let url = format!("ws://{}", listener.local_addr().unwrap());
    let answered = Arc::new(AtomicUsize::new(0));
    let count = answered.clone();
    std::thread::spawn(move || {
        for stream in listener.incoming() {
            let Ok(stream) = stream else { continue };
            let mut socket = tungstenite::accept(stream).unwrap();
            let metadata = encode(&Value::Map(vec![]));
            if socket.send(Message::Binary(metadata.into())).is_err() {
                continue;
            }
            loop {
                let Ok(Message::Binary(bytes)) = socket.read() else {
                    break;
                };
                let obs = decode(&bytes).unwrap();
                let image = decode_array(get(&obs, "observation/image").unwrap()).unwrap();
                assert_eq!(
                    (image.shape.as_slice(), image.dtype.as_str()),
                    (&[128, 128, 3][..], "|u1")
                );
                let state = decode_array(get(&obs, "observation/state").unwrap()).unwrap();
                assert_eq!(state.shape, [8]);
                assert!(get(&obs, "prompt").and_then(Value::as_str).is_some());
                let n = count.fetch_add(1, Ordering::SeqCst);
                let reply = match behaviour {
                    Behaviour::DiesAfter(k) if n >= k => return,
                    Behaviour::NeverAnswers => {
                        std::thread::sleep(Duration::from_secs(30));
                        return;
                    }
                    Behaviour::Malformed => Message::Binary(vec![0x82, 0xa7, b'a'].into()),
                    Behaviour::WrongShape => Message::Binary(response(10, 3).into()),
                    Behaviour::Oversized => {
                        use std::io::Write;
                        let header = [0x82, 127, 0, 0, 1, 0, 0, 0, 0, 0];
                        let _ = socket.get_mut().write_all(&header);
                        break;
                    }
                    Behaviour::Trickles | Behaviour::ClosesMidFrame => {
                        use std::io::Write;
                        let frame = raw_frame(&response(10, 7));
                        if behaviour == Behaviour::ClosesMidFrame {
                            let _ = socket.get_mut().write_all(&frame[..frame.len() / 2]);
                            let _ = socket.get_mut().shutdown(std::net::Shutdown::Both);
                            break;
                        }
                        for byte in frame {
                            if socket.get_mut().write_all(&[byte]).is_err() {
                                break;
                            }
                            std::thread::sleep(Duration::from_millis(100));
                        }
                        break;
                    }
                    Behaviour::ServerError => {
                        let _ = socket.send(Message::Text(
                            "Traceback: KeyError('observation/image')".into(),
                        ));
                        let _ = socket.close(Some(CloseFrame {
                            code: CloseCode::Error,
                            reason: "internal error".into(),
                        }));
                        let _ = socket.flush();
                        break;
                    }
                    _ => Message::Binary(response(10, 7).into()),
                };
                if socket.send(reply).is_err() {
                    break;
                }
            }
        }
    });
    (url, answered)
}

fn records(dir: &Path) -> Vec<results::EpisodeRecord> {
    let (mut records, _) = results::episodes_csv::read(&dir.join("episodes.csv")).unwrap();
    records.sort_by_key(|r| r.key());
    records
}

fn run(
    url: &str,
    out: &Path,
    extra: &[&str],
) -> (std::process::Output, Vec<results::EpisodeRecord>) {
    let mut args = vec![
        "--task",
        "unplug_charger",
        "--policy",
        "remote",
        "--policy-url",
        url,
        "--trials",
        "2",
        "--max-steps",
        "12",
        "--workers",
        "1",
        "--out",
        out.to_str().unwrap(),
    ];
    args.extend_from_slice(extra);
    let output = harness(&args);
    assert!(output.status.success(), "{}", stderr(&output));
    let records = records(out);
    assert_eq!(records.len(), 2, "every episode has its row");
    (output, records)
}

#[test]
fn a_good_server_drives_whole_episodes() {
    let tmp = tempfile::tempdir().unwrap();
    let (url, answered) = serve(Behaviour::Good);
    let (_, rs) = run(&url, &tmp.path().join("run"), &[]);
    for r in &rs {
        assert_eq!(
            (r.status, r.steps),
            (results::Status::Timeout, 12),
            "{}",
            r.error
        );
        assert_eq!(r.policy, "remote");
    }
    // 12 steps, 5 actions of each 10-action chunk: 3 requests per episode.
    assert_eq!(answered.load(Ordering::SeqCst), 6);
}

#[test]
fn faults_end_their_episode_with_the_cause_and_the_run_goes_on() {
    let tmp = tempfile::tempdir().unwrap();
    let cases = [
        (Behaviour::DiesAfter(1), "closed", "cannot connect"),
        (
            Behaviour::Malformed,
            "malformed msgpack",
            "malformed msgpack",
        ),
        (
            Behaviour::WrongShape,
            "`actions` has shape [10, 3]",
            "`actions` has shape [10, 3]",
        ),
        (
            Behaviour::ServerError,
            "the server failed: Traceback",
            "the server failed",
        ),
    ];
    for (i, (behaviour, first, second)) in cases.into_iter().enumerate() {
        let (url, _) = serve(behaviour);
        let (_, rs) = run(
            &url,
            &tmp.path().join(i.to_string()),
            &["--policy-timeout", "2"],
        );
        assert_eq!(rs[0].status, results::Status::Error);
        assert!(rs[0].error.contains(first), "case {i}: {}", rs[0].error);
        assert_eq!(rs[1].status, results::Status::Error);
        assert!(rs[1].error.contains(second), "case {i}: {}", rs[1].error);
    }
}

#[test]
fn a_server_that_never_answers_times_out() {
    let tmp = tempfile::tempdir().unwrap();
    let (url, _) = serve(Behaviour::NeverAnswers);
    let began = Instant::now();
    let (_, rs) = run(&url, &tmp.path().join("run"), &["--policy-timeout", "1"]);
    assert!(
        began.elapsed() < Duration::from_secs(20),
        "took {:?}",
        began.elapsed()
    );
    assert!(
        rs[0].error.contains("no answer within 1 s"),
        "{}",
        rs[0].error
    );
}

#[test]
fn an_oversized_a_trickling_and_a_cut_short_answer_end_the_episode_in_time() {
    let tmp = tempfile::tempdir().unwrap();
    let cases = [
        (Behaviour::Oversized, "over the 16 MiB limit"),
        (Behaviour::Trickles, "no answer within 1 s"),
        (
            Behaviour::ClosesMidFrame,
            "the server closed the connection",
        ),
    ];
    for (i, (behaviour, error)) in cases.into_iter().enumerate() {
        let (url, _) = serve(behaviour);
        let began = Instant::now();
        let (_, rs) = run(
            &url,
            &tmp.path().join(i.to_string()),
            &["--policy-timeout", "1"],
        );
        // Two episodes, each ended by the fault within the timeout (plus a reconnection).
        assert!(
            began.elapsed() < Duration::from_secs(15),
            "case {i} took {:?}",
            began.elapsed()
        );
        for r in &rs {
            assert_eq!(r.status, results::Status::Error);
            assert!(r.error.contains(error), "case {i}: {}", r.error);
        }
    }
}

#[test]
fn remote_options_are_checked() {
    let tmp = tempfile::tempdir().unwrap();
    let o = tmp.path().join("x");
    let o = o.to_str().unwrap();
    for (args, message) in [
        (
            vec!["--task", "close_box", "--policy", "remote", "--out", o],
            "--policy-url",
        ),
        (
            vec![
                "--task",
                "close_box",
                "--policy",
                "remote",
                "--policy-url",
                "http://x",
                "--out",
                o,
            ],
            "ws://",
        ),
        (
            vec![
                "--task",
                "close_box",
                "--policy-url",
                "ws://x:1",
                "--out",
                o,
            ],
            "only --policy remote",
        ),
        (
            vec![
                "--task",
                "close_box",
                "--policy",
                "remote",
                "--policy-url",
                "ws://x:1",
                "--obs-keys",
                "eye=a",
                "--out",
                o,
            ],
            "unknown name 'eye'",
        ),
    ] {
        let output = harness(&args);
        assert_eq!(output.status.code(), Some(2), "{args:?}");
        assert!(
            stderr(&output).contains(message),
            "{args:?}: {}",
            stderr(&output)
        );
    }
}

/// The example server on openpi-client's own codec and websockets, as a Python user runs it.
#[test]
fn the_python_example_server_drives_episodes() {
    let Some(python) = e2e::required_env("HARNESS_PYTHON", "the openpi-client interop check")
    else {
        return;
    };
    let port = free_port();
    let script = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../examples/python/policy_server.py"
    );
    let mut server = std::process::Command::new(python)
        .args([script, "--port", &port.to_string(), "--action-dim", "7"])
        .spawn()
        .unwrap();
    wait_for(port);
    let tmp = tempfile::tempdir().unwrap();
    let url = format!("ws://127.0.0.1:{port}");
    let (_, rs) = run(&url, &tmp.path().join("run"), &[]);
    let _ = server.kill();
    let _ = server.wait();
    for r in &rs {
        assert_eq!(
            (r.status, r.steps),
            (results::Status::Timeout, 12),
            "{}",
            r.error
        );
    }
}

fn free_port() -> u16 {
    TcpListener::bind("127.0.0.1:0")
        .unwrap()
        .local_addr()
        .unwrap()
        .port()
}

fn wait_for(port: u16) {
    let began = Instant::now();
    while TcpStream::connect(("127.0.0.1", port)).is_err() {
        assert!(
            began.elapsed() < Duration::from_secs(30),
            "nothing listens on {port}"
        );
        std::thread::sleep(Duration::from_millis(50));
    }
}

#[test]
fn harness_serve_expert_drives_the_harness_client_to_success() {
    let port = free_port();
    let mut server = std::process::Command::new(e2e::harness_bin())
        .args(["serve", "--policy", "expert", "--port", &port.to_string()])
        .spawn()
        .unwrap();
    wait_for(port);
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("run");
    let url = format!("ws://127.0.0.1:{port}");
    let output = harness(&[
        "--task",
        "close_box",
        "--policy",
        "remote",
        "--policy-url",
        &url,
        "--replan-steps",
        "15",
        "--trials",
        "3",
        "--workers",
        "1",
        "--cameras",
        "front",
        "--out",
        out.to_str().unwrap(),
    ]);
    let _ = server.kill();
    let _ = server.wait();
    assert!(output.status.success(), "{}", stderr(&output));
    let rs = records(&out);
    assert!(
        rs.iter().all(|r| r.success_once),
        "{:?}",
        rs.iter().map(|r| &r.error).collect::<Vec<_>>()
    );
}

/// openpi-client's WebsocketClientPolicy against `harness serve --policy mind`.
#[test]
fn websocket_client_policy_gets_mind_chunks_from_harness_serve() {
    let Some(python) = e2e::required_env("HARNESS_PYTHON", "the openpi-client interop check")
    else {
        return;
    };
    let port = free_port();
    let mut server = std::process::Command::new(e2e::harness_bin())
        .args([
            "serve",
            "--policy",
            "mind",
            "--random-init",
            "--port",
            &port.to_string(),
        ])
        .spawn()
        .unwrap();
    wait_for(port);
    let script = concat!(env!("CARGO_MANIFEST_DIR"), "/../examples/python/client.py");
    let output = std::process::Command::new(python)
        .args([script, "--port", &port.to_string(), "--calls", "2"])
        .output()
        .unwrap();
    let _ = server.kill();
    let _ = server.wait();
    assert!(
        output.status.success(),
        "{}",
        String::from_utf8_lossy(&output.stderr)
    );
    let report: serde_json::Value = serde_json::from_slice(&output.stdout).unwrap();
    assert_eq!(report["actions_shape"], serde_json::json!([8, 7]));
    assert_eq!(report["actions_dtype"], "float32");
    assert_eq!(report["finite"], true);
    assert_eq!(report["metadata"]["action_dim"], 7);
}
