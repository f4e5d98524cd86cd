//! Message latency between two actor processes (issue 7), each against a Unix-socket
//! baseline measured in the same run:
//!
//! * `control/*`: round trip of a control message (an [`ExecuteRequest`] out, an
//!   [`ExecuteAck`] back) over iceoryx2 with event wake-ups (the bus's default: the
//!   peer sleeps in `Listener::blocking_wait`, no busy polling), against the same bytes
//!   over a Unix stream socket.
//! * `frame/*`: a 640×480×3 frame out (a zero-copy slice: the peer reads it in place
//!   and sums a byte per row so it really touches it), a small ack back; against writing
//!   the 921,600 bytes over a Unix stream socket and reading them on the other side.
//!
//! The peer is this same executable re-run with `CELL_BUS_BENCH_PEER` set; it is
//! killed when the benchmark ends. The summary prints the means and the ratios.

use cell_bus::Endpoint;
use cell_bus::messages::{ExecuteAck, ExecuteRequest, FrameHeader, MAX_FRAME_BYTES};
use criterion::{Criterion, criterion_group};
use iceoryx2::prelude::{CallbackProgression, WaitSetBuilder, ipc};
use shared::cell_graph::CellGraph;
use std::collections::BTreeMap;
use std::io::{Read, Write};
use std::os::unix::net::{UnixListener, UnixStream};
use std::process::{Child, Command, Stdio};
use std::sync::Mutex;
use std::time::{Duration, Instant};

const PEER_ENV: &str = "CELL_BUS_BENCH_PEER";
const CONTROL_BYTES: usize = std::mem::size_of::<ExecuteRequest>();
const ACK_BYTES: usize = std::mem::size_of::<ExecuteAck>();

static TOTALS: Mutex<BTreeMap<&'static str, (u64, Duration)>> = Mutex::new(BTreeMap::new());

fn record(name: &'static str, n: u64, d: Duration) -> Duration {
    let mut m = TOTALS.lock().unwrap();
    let e = m.entry(name).or_default();
    e.0 += n;
    e.1 += d;
    d
}

fn graph(cell: &str) -> CellGraph {
    CellGraph {
        name: cell.into(),
        ..CellGraph::default()
    }
}

fn names(cell: &str) -> [String; 4] {
    ["ping", "pong", "frame", "frame-ack"].map(|s| format!("{cell}/bench/{s}"))
}

/// The peer process: echo control messages, ack frames, serve the socket baseline.
fn peer(cell: &str, socket: &str) {
    let g = graph(cell);
    let bus = Endpoint::new(&g, "peer").unwrap();
    let [ping, pong, frame, frame_ack] = names(cell);
    let ping = bus.input_on::<ExecuteRequest>(&ping).unwrap();
    let pong = bus.output_on::<ExecuteAck>(&pong).unwrap();
    let frames = bus.frame_input_on(&frame).unwrap();
    let frame_ack = bus.output_on::<ExecuteAck>(&frame_ack).unwrap();
    // The socket baseline on its own thread.
    let listener = UnixListener::bind(socket).unwrap();
    std::thread::spawn(move || {
        for stream in listener.incoming() {
            let mut s = stream.unwrap();
            let mut head = [0u8; 1];
            let mut ctl = vec![0u8; CONTROL_BYTES];
            let mut big = vec![0u8; MAX_FRAME_BYTES];
            let ack = vec![0u8; ACK_BYTES];
            while s.read_exact(&mut head).is_ok() {
                let buf = if head[0] == b'c' { &mut ctl } else { &mut big };
                s.read_exact(buf).unwrap();
                s.write_all(&ack).unwrap();
            }
        }
    });
    println!("ready");
    std::io::stdout().flush().unwrap();
    // One WaitSet wakes on either listener (no busy polling).
    let ws = WaitSetBuilder::new().create::<ipc::Service>().unwrap();
    let _a = ws.attach_notification(ping.listener()).unwrap();
    let _b = ws.attach_notification(frames.listener()).unwrap();
    loop {
        let _ = ping.drain_events();
        while let Some(r) = ping.take().unwrap() {
            pong.send(ExecuteAck {
                seq: r.seq,
                ..ExecuteAck::default()
            })
            .unwrap();
        }
        let _ = frames.drain_events();
        while let Some(sum) = frames
            .with_next(|h, px| {
                let row = (h.width_px * h.channels) as usize;
                (
                    h.frame_id,
                    px.iter().step_by(row.max(1)).map(|&b| u64::from(b)).sum::<u64>(),
                )
            })
            .unwrap()
        {
            frame_ack
                .send(ExecuteAck {
                    seq: sum.0,
                    job: sum.1,
                    ..ExecuteAck::default()
                })
                .unwrap();
        }
        ws.wait_and_process_once_with_timeout(|_| CallbackProgression::Continue, Duration::from_secs(1))
            .unwrap();
    }
}

struct Peer(Child);

impl Drop for Peer {
    fn drop(&mut self) {
        let _ = self.0.kill();
        let _ = self.0.wait();
    }
}

fn wait_for(input: &cell_bus::Input<ExecuteAck>, seq: u64) {
    loop {
        while let Some(a) = input.take().unwrap() {
            if a.seq == seq {
                return;
            }
        }
        let _ = input.listener().timed_wait(|_| {}, Duration::from_millis(100));
    }
}

fn latency(c: &mut Criterion) {
    let cell = format!("bench-{}", std::process::id());
    let socket = std::env::temp_dir().join(format!("{cell}.sock"));
    let _ = std::fs::remove_file(&socket);
    let mut child = Command::new(std::env::current_exe().unwrap())
        .env(PEER_ENV, format!("{cell} {}", socket.display()))
        .env("IOX2_LOG_LEVEL", "Error")
        .stdout(Stdio::piped())
        .spawn()
        .unwrap();
    let mut line = String::new();
    std::io::BufRead::read_line(&mut std::io::BufReader::new(child.stdout.take().unwrap()), &mut line).unwrap();
    assert_eq!(line.trim(), "ready");
    let _peer = Peer(child);

    let g = graph(&cell);
    let bus = Endpoint::new(&g, "bench").unwrap();
    let [ping, pong, frame, frame_ack] = names(&cell);
    let ping = bus.output_on::<ExecuteRequest>(&ping).unwrap();
    let pong = bus.input_on::<ExecuteAck>(&pong).unwrap();
    let frames = bus.frame_output_on(&frame).unwrap();
    let frame_ack = bus.input_on::<ExecuteAck>(&frame_ack).unwrap();
    let mut sock = UnixStream::connect(&socket).unwrap();
    let pixels: Vec<u8> = (0..MAX_FRAME_BYTES).map(|i| (i % 253) as u8).collect();
    let mut seq = 0u64;

    let mut g = c.benchmark_group("control");
    g.sample_size(30).measurement_time(Duration::from_secs(4));
    g.bench_function("iceoryx2_event_round_trip", |b| {
        b.iter_custom(|n| {
            let t = Instant::now();
            for _ in 0..n {
                seq += 1;
                ping.send(ExecuteRequest {
                    seq,
                    ..ExecuteRequest::default()
                })
                .unwrap();
                wait_for(&pong, seq);
            }
            record("control iceoryx2", n, t.elapsed())
        })
    });
    g.bench_function("unix_socket_round_trip", |b| {
        let mut msg = vec![0u8; CONTROL_BYTES + 1];
        msg[0] = b'c';
        let mut ack = vec![0u8; ACK_BYTES];
        b.iter_custom(|n| {
            let t = Instant::now();
            for _ in 0..n {
                sock.write_all(&msg).unwrap();
                sock.read_exact(&mut ack).unwrap();
            }
            record("control unix socket", n, t.elapsed())
        })
    });
    g.finish();

    let mut g = c.benchmark_group("frame");
    g.sample_size(20).measurement_time(Duration::from_secs(5));
    g.bench_function("iceoryx2_640x480x3", |b| {
        b.iter_custom(|n| {
            let t = Instant::now();
            for _ in 0..n {
                seq += 1;
                let header = FrameHeader {
                    frame_id: seq,
                    width_px: 640,
                    height_px: 480,
                    channels: 3,
                    ..FrameHeader::default()
                };
                frames.send(header, &pixels).unwrap();
                wait_for(&frame_ack, seq);
            }
            record("frame iceoryx2", n, t.elapsed())
        })
    });
    g.bench_function("unix_socket_640x480x3", |b| {
        let mut msg = vec![b'f'];
        msg.extend_from_slice(&pixels);
        let mut ack = vec![0u8; ACK_BYTES];
        b.iter_custom(|n| {
            let t = Instant::now();
            for _ in 0..n {
                sock.write_all(&msg).unwrap();
                sock.read_exact(&mut ack).unwrap();
            }
            record("frame unix socket", n, t.elapsed())
        })
    });
    g.finish();
    drop(sock);
    let _ = std::fs::remove_file(&socket);
}

fn summary() {
    let m = TOTALS.lock().unwrap();
    let mean = |k: &str| m.get(k).map(|(n, d)| d.as_secs_f64() * 1e6 / *n as f64);
    println!("\n== bus latency summary (means over all criterion samples, round trips) ==");
    for (what, a, b) in [
        ("control message", "control iceoryx2", "control unix socket"),
        ("640x480x3 frame", "frame iceoryx2", "frame unix socket"),
    ] {
        if let (Some(x), Some(y)) = (mean(a), mean(b)) {
            println!(
                "{what}: iceoryx2 {x:.1} us, Unix socket {y:.1} us, iceoryx2 takes {:.2}x the socket's time",
                x / y
            );
        }
    }
}

criterion_group!(benches, latency);

fn main() {
    if let Ok(v) = std::env::var(PEER_ENV) {
        let (cell, socket) = v.split_once(' ').expect("cell and socket");
        peer(cell, socket);
        return;
    }
    benches();
    Criterion::default().configure_from_args().final_summary();
    summary();
}
