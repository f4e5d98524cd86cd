//! Journal benchmarks, each against a baseline measured in the same run:
//!
//! * `append/*`: durable appends per second (sled flush + fdatasync of sled's files,
//!   and sled flush alone) against raw rates of a plain file on the same disk (the
//!   target directory's): `write + fdatasync` and `write + fsync` appending to the file
//!   (each grows the file, so ext4 must also commit its journal), and
//!   `pwrite + fdatasync` overwriting the same 4 KiB block (no metadata change: the
//!   device's flush latency alone, the floor for any durable write).
//! * `recovery/*`: opening a journal of 100,000 events (verify every record and fold),
//!   against reading the same entries from sled without decoding them.
//!
//! The disk's flush latency on a shared machine varies by several times from one
//! second to the next (other processes' writes), so after criterion's report the
//! summary also measures the append rates *interleaved*: rounds of 25 operations of
//! each kind in turn, so that every kind sees the same conditions, and prints the rates
//! and the ratios from those.

use criterion::{Criterion, criterion_group};
use journal_store::{Durability, JournalStore, OpenOptions, RECORDS_TREE, Recovery};
use shared::journal::{Record, synth};
use std::collections::BTreeMap;
use std::io::Write;
use std::path::{Path, PathBuf};
use std::sync::Mutex;
use std::time::{Duration, Instant};

/// (iterations, total time) per benchmark, summed over criterion's samples.
static TOTALS: Mutex<BTreeMap<&'static str, (u64, Duration)>> = Mutex::new(BTreeMap::new());

fn timed(name: &'static str, iters: u64, mut f: impl FnMut()) -> Duration {
    let t = Instant::now();
    for _ in 0..iters {
        f();
    }
    let e = t.elapsed();
    let mut m = TOTALS.lock().unwrap();
    let slot = m.entry(name).or_default();
    slot.0 += iters;
    slot.1 += e;
    e
}

fn bench_dir(name: &str) -> PathBuf {
    let d = Path::new(env!("CARGO_TARGET_TMPDIR")).join("journal-bench").join(name);
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn open(dir: &Path, durability: Durability) -> JournalStore {
    JournalStore::open(
        dir,
        OpenOptions {
            recovery: Recovery::Refuse,
            durability,
        },
    )
    .unwrap()
    .0
}

fn append(c: &mut Criterion) {
    let mut g = c.benchmark_group("append");
    g.sample_size(20)
        .warm_up_time(Duration::from_secs(1))
        .measurement_time(Duration::from_secs(6));
    // A typical record: the hand driver's reservation of a command sequence number.
    let line = Record::new(
        1,
        1_765_000_000_000,
        shared::journal::Event::HandSeqReserved { boot_id: 7, seq: 1 },
    )
    .encode();

    let dir = bench_dir("raw");
    let mut f = std::fs::File::create(dir.join("raw.log")).unwrap();
    g.bench_function("raw_write_fdatasync", |b| {
        b.iter_custom(|n| {
            timed("raw_write_fdatasync", n, || {
                f.write_all(&line).unwrap();
                f.sync_data().unwrap();
            })
        })
    });
    let block = std::fs::File::create(dir.join("block")).unwrap();
    block.set_len(4096).unwrap();
    block.sync_all().unwrap();
    g.bench_function("raw_overwrite_fdatasync", |b| {
        b.iter_custom(|n| {
            timed("raw_overwrite_fdatasync", n, || {
                std::os::unix::fs::FileExt::write_all_at(&block, &line, 0).unwrap();
                block.sync_data().unwrap();
            })
        })
    });
    g.bench_function("raw_write_fsync", |b| {
        b.iter_custom(|n| {
            timed("raw_write_fsync", n, || {
                f.write_all(&line).unwrap();
                f.sync_all().unwrap();
            })
        })
    });
    for (name, durability) in [
        ("journal_flush_fdatasync", Durability::PowerCut),
        ("journal_flush_only", Durability::ProcessCrash),
    ] {
        let dir = bench_dir(name);
        let mut j = open(&dir, durability);
        j.record_hand_boot(7, "bench").unwrap();
        g.bench_function(name, |b| {
            b.iter_custom(|n| {
                timed(name, n, || {
                    j.reserve_hand_seq(7).unwrap();
                })
            })
        });
    }
    g.finish();
}

const RECOVERY_EVENTS: usize = 100_000;

fn recovery(c: &mut Criterion) {
    let dir = bench_dir("recovery");
    {
        // Setup, not measured: the same encoding the store writes, inserted in batches.
        let db = sled::open(&dir).unwrap();
        let t = db.open_tree(RECORDS_TREE).unwrap();
        let events = synth::seeded(RECOVERY_EVENTS, 11);
        for (chunk_i, chunk) in events[..RECOVERY_EVENTS].chunks(10_000).enumerate() {
            let mut batch = sled::Batch::default();
            for (i, e) in chunk.iter().enumerate() {
                let seq = (chunk_i * 10_000 + i + 1) as u64;
                batch.insert(
                    &Record::key(seq),
                    Record::new(seq, 1_765_000_000_000 + seq, e.clone()).encode(),
                );
            }
            t.apply_batch(batch).unwrap();
        }
        db.flush().unwrap();
    }
    let mut g = c.benchmark_group("recovery");
    g.sample_size(10)
        .warm_up_time(Duration::from_secs(1))
        .measurement_time(Duration::from_secs(10));
    g.bench_function("open_verify_fold_100k", |b| {
        b.iter_custom(|n| {
            timed("open_verify_fold_100k", n, || {
                let j = open(&dir, Durability::PowerCut);
                assert_eq!(j.state().last_seq, RECOVERY_EVENTS as u64);
            })
        })
    });
    g.bench_function("sled_open_iterate_100k", |b| {
        b.iter_custom(|n| {
            timed("sled_open_iterate_100k", n, || {
                let db = sled::open(&dir).unwrap();
                let t = db.open_tree(RECORDS_TREE).unwrap();
                let bytes: usize = t.iter().map(|kv| kv.unwrap().1.len()).sum();
                assert!(bytes > 0);
            })
        })
    });
    g.finish();
}

/// Rates of every append kind measured in interleaved rounds (same disk conditions).
fn interleaved() -> BTreeMap<&'static str, f64> {
    const ROUNDS: usize = 40;
    const PER: usize = 25;
    let dir = bench_dir("interleaved");
    let line = Record::new(
        1,
        1_765_000_000_000,
        shared::journal::Event::HandSeqReserved { boot_id: 7, seq: 1 },
    )
    .encode();
    let mut grow = std::fs::File::create(dir.join("raw.log")).unwrap();
    let block = std::fs::File::create(dir.join("block")).unwrap();
    block.set_len(4096).unwrap();
    block.sync_all().unwrap();
    let mut durable = open(&dir.join("durable"), Durability::PowerCut);
    let mut flushed = open(&dir.join("flushed"), Durability::ProcessCrash);
    durable.record_hand_boot(7, "bench").unwrap();
    flushed.record_hand_boot(7, "bench").unwrap();
    let mut totals: BTreeMap<&'static str, Duration> = BTreeMap::new();
    for _ in 0..ROUNDS {
        let mut run = |name: &'static str, f: &mut dyn FnMut()| {
            let t = Instant::now();
            for _ in 0..PER {
                f();
            }
            *totals.entry(name).or_default() += t.elapsed();
        };
        run("raw append write+fdatasync", &mut || {
            grow.write_all(&line).unwrap();
            grow.sync_data().unwrap();
        });
        run("raw append write+fsync", &mut || {
            grow.write_all(&line).unwrap();
            grow.sync_all().unwrap();
        });
        run("raw overwrite pwrite+fdatasync", &mut || {
            std::os::unix::fs::FileExt::write_all_at(&block, &line, 0).unwrap();
            block.sync_data().unwrap();
        });
        run("journal flush+fdatasync", &mut || {
            durable.reserve_hand_seq(7).unwrap();
        });
        run("journal flush only", &mut || {
            flushed.reserve_hand_seq(7).unwrap();
        });
    }
    totals
        .into_iter()
        .map(|(k, d)| (k, (ROUNDS * PER) as f64 / d.as_secs_f64()))
        .collect()
}

fn summary() {
    let m = TOTALS.lock().unwrap();
    let mean = |k: &str| m.get(k).map(|(n, d)| d.as_secs_f64() / *n as f64);
    println!("\n== journal summary ==");
    println!("criterion samples (each kind measured at a different moment):");
    for (k, (n, d)) in m.iter() {
        println!("  {k:<26} {:>9.0} /s", *n as f64 / d.as_secs_f64());
    }
    let rates = interleaved();
    println!("interleaved rounds (same moments for every kind):");
    for (k, r) in &rates {
        println!("  {k:<32} {r:>9.0} /s");
    }
    let raw = rates["raw append write+fsync"];
    for k in ["journal flush+fdatasync", "journal flush only"] {
        println!(
            "  {k:<24} = {:.2}x raw append+fsync, {:.2}x raw append+fdatasync, {:.2}x raw overwrite+fdatasync",
            rates[k] / raw,
            rates[k] / rates["raw append write+fdatasync"],
            rates[k] / rates["raw overwrite pwrite+fdatasync"]
        );
    }
    println!(
        "  cost of power-cut durability: flush+fdatasync runs at {:.2}x the rate of flush only",
        rates["journal flush+fdatasync"] / rates["journal flush only"]
    );
    if let (Some(open), Some(base)) = (mean("open_verify_fold_100k"), mean("sled_open_iterate_100k")) {
        println!(
            "recovery of {RECOVERY_EVENTS} events: open+verify+fold {:.3} s ({:.0} events/s), sled open+iterate {:.3} s, ratio {:.2}x",
            open,
            RECOVERY_EVENTS as f64 / open,
            base,
            open / base
        );
    }
}

criterion_group!(benches, append, recovery);

fn main() {
    benches();
    Criterion::default().configure_from_args().final_summary();
    summary();
}
