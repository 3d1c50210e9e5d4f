//! `harness serve` under load, on loopback: 16 clients at once for `SERVE_LOAD_SECONDS` (default
//! 60), each checking that every answer is the one for its own request (the expert's keyframes
//! of the seed it asked for), per-request latency (p50, p99), the server's resident memory over
//! the run, a client that disconnects mid-frame while the others go on, and the connection limit
//! refusing a 17th client with a reason; and `--idle-timeout` freeing the slot of a silent client.

use std::io::{Read, Write};
use std::net::TcpStream;
use std::process::{Child, Command, Stdio};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};

use e2e::harness_bin;
use policy::remote::codec::{decode, decode_array, encode, f32_array, get};
use rmpv::Value;
use tungstenite::Message;

const CLIENTS: usize = 16;

struct Server(Child);

impl Drop for Server {
    fn drop(&mut self) {
        let _ = self.0.kill();
        let _ = self.0.wait();
    }
}

fn start(port: u16, options: &[&str]) -> Server {
    let child = Command::new(harness_bin())
        .args(["serve", "--policy", "expert", "--port", &port.to_string()])
        .args(options)
        .env_remove("RUST_LOG")
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    let began = Instant::now();
    while TcpStream::connect(("127.0.0.1", port)).is_err() {
        assert!(
            began.elapsed() < Duration::from_secs(30),
            "the server never listened"
        );
        std::thread::sleep(Duration::from_millis(50));
    }
    Server(child)
}

fn resident_mib(pid: u32) -> f64 {
    let status = std::fs::read_to_string(format!("/proc/{pid}/status")).unwrap_or_default();
    status
        .lines()
        .find_map(|l| l.strip_prefix("VmRSS:"))
        .and_then(|v| v.trim().trim_end_matches("kB").trim().parse::<f64>().ok())
        .map_or(f64::NAN, |kb| kb / 1024.0)
}

fn request(seed: u64) -> Vec<u8> {
    let key = |k: &str| Value::String(k.into());
    encode(&Value::Map(vec![
        (key("episode/task"), key("close_box")),
        (key("episode/variation"), Value::from(0u64)),
        (key("episode/seed"), Value::from(seed)),
        (key("prompt"), key("close box")),
        (
            key("observation/state"),
            f32_array(&[0.0, -0.78, 0.0, -2.35, 0.0, 1.57, 0.78, 0.04], &[8]),
        ),
    ]))
}

/// The answer the expert owes `seed`: its keyframes, as float32.
fn expected(seed: u64) -> Vec<f64> {
    let task = tasks::lookup("close_box").unwrap();
    let episode = tasks::episode(task.as_ref(), 0, seed).unwrap();
    episode
        .expert
        .iter()
        .flat_map(|k| k.action().to_vec())
        .map(|v| v as f32 as f64)
        .collect()
}

type Socket = tungstenite::WebSocket<TcpStream>;

fn connect(port: u16) -> Result<Socket, String> {
    let stream = TcpStream::connect(("127.0.0.1", port)).map_err(|e| e.to_string())?;
    stream
        .set_read_timeout(Some(Duration::from_secs(30)))
        .unwrap();
    let (mut socket, _) =
        tungstenite::client(format!("ws://127.0.0.1:{port}"), stream).map_err(|e| e.to_string())?;
    match socket.read() {
        Ok(Message::Binary(_)) => Ok(socket),
        other => Err(format!("no metadata frame: {other:?}")),
    }
}

/// One client's requests until `stop`: (latencies in ms, answers checked).
fn client(port: u16, id: u64, stop: Arc<AtomicBool>, cut_once: bool) -> Vec<f64> {
    // The start-up probe's connection may still hold a slot for a moment on a loaded machine.
    let mut socket = connect_within(port, Duration::from_secs(10));
    let mut latencies = Vec::new();
    let mut cut = cut_once;
    let mut n = 0u64;
    while !stop.load(Ordering::Relaxed) {
        let seed = id * 1_000_000 + n;
        n += 1;
        if cut && n == 20 {
            // Half a frame (the header announces the whole request), then gone.
            let frame = request(seed);
            let mut header = vec![0x82u8, 0x80 | 126];
            header.extend_from_slice(&(frame.len() as u16).to_be_bytes());
            header.extend_from_slice(&[0, 0, 0, 0]);
            header.extend_from_slice(&frame[..frame.len() / 2]);
            socket.get_mut().write_all(&header).unwrap();
            drop(socket);
            cut = false;
            socket = connect_within(port, Duration::from_secs(10));
            continue;
        }
        let t = Instant::now();
        socket.send(Message::Binary(request(seed).into())).unwrap();
        let answer = match socket.read().unwrap() {
            Message::Binary(bytes) => decode(&bytes).unwrap(),
            other => panic!("client {id}: {other:?}"),
        };
        latencies.push(t.elapsed().as_secs_f64() * 1e3);
        let actions = decode_array(get(&answer, "actions").unwrap()).unwrap();
        assert_eq!(
            actions.values,
            expected(seed),
            "client {id} seed {seed}: another's answer"
        );
    }
    latencies
}

fn percentile(sorted: &[f64], q: f64) -> f64 {
    sorted[((sorted.len() - 1) as f64 * q).round() as usize]
}

#[test]
fn sixteen_clients_get_their_own_answers_with_flat_memory_and_a_connection_limit() {
    let seconds: u64 = std::env::var("SERVE_LOAD_SECONDS")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(60);
    let port = std::net::TcpListener::bind("127.0.0.1:0")
        .unwrap()
        .local_addr()
        .unwrap()
        .port();
    let server = start(port, &["--max-connections", &CLIENTS.to_string()]);
    let pid = server.0.id();
    let stop = Arc::new(AtomicBool::new(false));
    let clients: Vec<_> = (0..CLIENTS as u64)
        .map(|id| {
            let stop = stop.clone();
            std::thread::spawn(move || client(port, id, stop, id == 0))
        })
        .collect();
    let began = Instant::now();
    let mut memory = Vec::new();
    let mut refused = None;
    while began.elapsed() < Duration::from_secs(seconds) {
        std::thread::sleep(Duration::from_secs(1));
        memory.push(resident_mib(pid));
        if refused.is_none() && began.elapsed() > Duration::from_secs(seconds / 2) {
            // A 17th client while the 16 are connected.
            let mut stream = TcpStream::connect(("127.0.0.1", port)).unwrap();
            stream
                .set_read_timeout(Some(Duration::from_secs(10)))
                .unwrap();
            stream
                .write_all(
                    b"GET / HTTP/1.1\r\nHost: 127.0.0.1\r\nUpgrade: websocket\r\nConnection: Upgrade\r\n\
                      Sec-WebSocket-Key: dGhlIHNhbXBsZSBub25jZQ==\r\nSec-WebSocket-Version: 13\r\n\r\n",
                )
                .unwrap();
            let mut answer = String::new();
            let _ = stream.read_to_string(&mut answer);
            refused = Some(answer);
        }
    }
    stop.store(true, Ordering::Relaxed);
    let mut latencies: Vec<f64> = clients
        .into_iter()
        .flat_map(|c| c.join().expect("a client failed (above)"))
        .collect();
    latencies.sort_by(f64::total_cmp);
    let refused = refused.expect("the 17th client was tried");
    assert!(refused.starts_with("HTTP/1.1 503"), "{refused}");
    assert!(
        refused.contains("all 16 connections are in use"),
        "{refused}"
    );
    // Memory: the second half of the run against the first (allocator caches settle early).
    let half = memory.len() / 2;
    let first = memory[..half].iter().cloned().fold(f64::MIN, f64::max);
    let last = memory[half..].iter().cloned().fold(f64::MIN, f64::max);
    eprintln!(
        "serve load: {CLIENTS} clients, {} requests in {seconds} s ({:.0}/s); latency p50 {:.2} ms, \
         p99 {:.2} ms, max {:.2} ms; resident memory {:.1} MiB after 1 s, peak {first:.1} MiB in \
         the first half, {last:.1} MiB in the second",
        latencies.len(),
        latencies.len() as f64 / seconds as f64,
        percentile(&latencies, 0.5),
        percentile(&latencies, 0.99),
        latencies.last().unwrap(),
        memory[0],
    );
    assert!(
        latencies.len() > CLIENTS * 10,
        "{} requests",
        latencies.len()
    );
    assert!(
        last <= first * 1.1 + 8.0,
        "memory grew: {first:.1} MiB, then {last:.1} MiB ({memory:?})"
    );
}

fn connect_within(port: u16, limit: Duration) -> Socket {
    let began = Instant::now();
    loop {
        match connect(port) {
            Ok(socket) => return socket,
            Err(_) if began.elapsed() < limit => std::thread::sleep(Duration::from_millis(100)),
            Err(e) => panic!("no connection within {limit:?}: {e}"),
        }
    }
}

fn free_port() -> u16 {
    std::net::TcpListener::bind("127.0.0.1:0")
        .unwrap()
        .local_addr()
        .unwrap()
        .port()
}

#[test]
fn an_idle_client_is_closed_after_the_idle_timeout_and_its_slot_serves_another() {
    let port = free_port();
    let _server = start(port, &["--max-connections", "1", "--idle-timeout", "1"]);
    // The start-up probe's connection may still hold the one slot for a moment.
    let mut silent = connect_within(port, Duration::from_secs(10));
    // While the silent client holds the only slot, a second one is refused.
    let refused = connect(port);
    assert!(refused.is_err(), "a second client got in beside the first");
    let began = Instant::now();
    let closed = loop {
        match silent.read() {
            Ok(Message::Close(frame)) => break frame,
            Ok(other) => panic!("the server sent {other:?} to a silent client"),
            Err(e) => panic!("no close frame: {e}"),
        }
    };
    let waited = began.elapsed();
    assert!(
        waited >= Duration::from_millis(500) && waited < Duration::from_secs(20),
        "closed after {waited:?}"
    );
    let reason = closed.expect("a close frame with a reason").reason;
    assert!(reason.contains("--idle-timeout"), "{reason}");
    drop(silent);
    // The slot is free again.
    let mut next = connect_within(port, Duration::from_secs(10));
    next.send(Message::Binary(request(3).into())).unwrap();
    match next.read().unwrap() {
        Message::Binary(answer) => {
            let value = decode(&answer).unwrap();
            let actions = decode_array(get(&value, "actions").unwrap()).unwrap();
            assert_eq!(actions.values, expected(3));
        }
        other => panic!("no answer: {other:?}"),
    }
}
