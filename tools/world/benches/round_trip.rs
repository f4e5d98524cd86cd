//! Command round trip (`ENC` and its reply) through the world's throttled pseudo-terminal
//! at 115200 baud, against the line's physical limit (bits on the wire / baud: 10 bits a
//! byte, both lines), and against the same exchange on an unthrottled line (10 Mbaud)
//! measured in the same run, which is the software's own overhead. A third case adds
//! the file memory's fsync before every command.

use criterion::{Criterion, criterion_group, criterion_main};
use hand::protocol::{Answer, Command, FirmwareLine, HostLine};
use hand::{Driver, DriverConfig, FileMemory, HandMemory, VolatileMemory};
use shared::{HandConfig, HandSection, HandSpec};
use std::time::{Duration, Instant};
use world::{FaultSpec, World, WorldOptions};

fn world(dir: &std::path::Path, name: &str, baud: u32) -> (World, HandSection) {
    let section = HandSection {
        port: dir.join(name).display().to_string(),
        baud,
        ..HandSection::default()
    };
    let w = World::start(WorldOptions {
        spec: HandSpec::uniform(3, [40.0, 120.0], [35.0, 125.0], 45.0).unwrap(),
        hand: section.clone(),
        start: HandConfig::new(vec![0.0, 120.0, 240.0], vec![80.0, 70.0, 90.0]),
        time_scale: 1.0,
        faults: FaultSpec::default(),
        seed: 1,
        motor_mm_s: 10.0,
        physics: world::object::Physics::default(),
    })
    .unwrap();
    (w, section)
}

fn open<M: HandMemory>(s: &HandSection, m: M) -> Driver<M> {
    Driver::open(
        DriverConfig::from_section(s),
        HandSpec::uniform(3, [40.0, 120.0], [35.0, 125.0], 45.0).unwrap(),
        m,
    )
    .unwrap()
}

fn mean_rtt<M: HandMemory>(d: &mut Driver<M>, n: usize) -> Duration {
    let t = Instant::now();
    for _ in 0..n {
        d.read_encoder().unwrap();
    }
    t.elapsed() / n as u32
}

fn bench(c: &mut Criterion) {
    let dir = tempfile::tempdir().unwrap();
    let (_w1, s1) = world(dir.path(), "tty1", 115_200);
    let (_w2, s2) = world(dir.path(), "tty2", 10_000_000);
    let (_w3, s3) = world(dir.path(), "tty3", 115_200);
    let mut slow = open(&s1, VolatileMemory::default());
    let mut fast = open(&s2, VolatileMemory::default());
    let mut synced = open(&s3, FileMemory::new(dir.path().join("mem.json")));

    let mut g = c.benchmark_group("enc_round_trip");
    g.warm_up_time(Duration::from_secs(1))
        .measurement_time(Duration::from_secs(3));
    g.bench_function("115200_baud", |b| b.iter(|| slow.read_encoder().unwrap()));
    g.bench_function("unthrottled", |b| b.iter(|| fast.read_encoder().unwrap()));
    g.bench_function("115200_baud_fsync_memory", |b| {
        b.iter(|| synced.read_encoder().unwrap())
    });
    g.finish();

    // the same run's figures, as ratios
    let n = 400;
    let seq = slow.next_seq() + n as u64 / 2; // the sequence numbers' length counts
    let rtt = mean_rtt(&mut slow, n);
    let base = mean_rtt(&mut fast, n);
    let rtt_sync = mean_rtt(&mut synced, n / 4);
    let q = HostLine::Command {
        seq,
        cmd: Command::Encoder,
    }
    .encode()
    .len();
    let a = FirmwareLine::Reply {
        seq,
        answer: Answer::Encoder(0),
    }
    .encode()
    .len();
    let physical = Duration::from_secs_f64(((q + a) * 10) as f64 / 115_200.0);
    println!(
        "enc round trip at 115200 baud: {:.3} ms; physical limit ({q}+{a} bytes x 10 bits / 115200) {:.3} ms; ratio {:.2}",
        rtt.as_secs_f64() * 1e3,
        physical.as_secs_f64() * 1e3,
        rtt.as_secs_f64() / physical.as_secs_f64()
    );
    println!(
        "unthrottled line (software overhead, same run): {:.3} ms; with fsync'd memory: {:.3} ms ({:.2}x the volatile one)",
        base.as_secs_f64() * 1e3,
        rtt_sync.as_secs_f64() * 1e3,
        rtt_sync.as_secs_f64() / rtt.as_secs_f64()
    );
}

criterion_group!(benches, bench);
criterion_main!(benches);
