//! `cellctl journal DIR list | show SEQ | tail [-f] | verify | export [--json] | truncate`:
//! read the cell's journal. Every subcommand but `truncate` reads a snapshot copy
//! ([`journal_store::ReadView`]), so it works while the cell holds the journal open and
//! never writes to it. `truncate` is the explicit repair: it needs the cell stopped.

use anyhow::{Context, bail};
use cellctl::journal_text::line;
use journal_store::{JournalStore, OpenOptions, ReadView, Recovery};
use shared::journal::Record;
use std::path::{Path, PathBuf};
use std::time::Duration;

/// Read the cell's journal (a sled directory).
#[derive(clap::Args)]
#[command(
    after_help = "Examples:\n  cellctl journal /tmp/cell list\n  cellctl journal /tmp/cell tail -f\n  cellctl journal /tmp/cell verify\n  cellctl journal /tmp/cell export --mcap run.mcap"
)]
pub struct Args {
    /// The journal directory.
    pub dir: PathBuf,
    /// What to do.
    #[command(subcommand)]
    pub action: Action,
}

/// `cellctl journal DIR …` subcommands.
#[derive(clap::Subcommand)]
pub enum Action {
    /// One line per record: sequence number, time (UTC), kind, details.
    #[command(after_help = "Example:\n  cellctl journal /tmp/cell list | grep instruction_")]
    List,
    /// One record in full, as pretty JSON with its checksum.
    #[command(after_help = "Example:\n  cellctl journal /tmp/cell show 12")]
    Show {
        /// Sequence number of the record.
        seq: u64,
    },
    /// The last records; with -f, keep printing new ones until interrupted.
    #[command(after_help = "Example:\n  cellctl journal /tmp/cell tail -n 20 -f")]
    Tail {
        /// Follow: poll for new records and print them as they are appended.
        #[arg(short = 'f', long)]
        follow: bool,
        /// How many records to print first.
        #[arg(short = 'n', long, default_value_t = 10)]
        lines: usize,
        /// Poll interval with -f, milliseconds.
        #[arg(long, default_value_t = 200)]
        poll_ms: u64,
    },
    /// Verify every record (checksum, sequence, decoding) and the fold; exits non-zero
    /// on a problem, saying at which sequence number. Also prints the action the cell
    /// would resume with (JSON).
    #[command(after_help = "Example:\n  cellctl journal /tmp/cell verify")]
    Verify,
    /// Every record as JSON: one JSON array with --json, JSON lines without; with
    /// --mcap OUT.mcap, an MCAP file for Foxglove (topics /journal, /hand, /polygon, /camera,
    /// /camera/annotations).
    #[command(after_help = "Examples:\n  cellctl journal state export --json > journal.json\n  \
                            cellctl journal state export --mcap run.mcap --objects config/objects")]
    Export {
        /// One JSON array instead of one object per line.
        #[arg(long, conflicts_with = "mcap")]
        json: bool,
        /// Write an MCAP file instead (the records, measured hand configurations, polygons
        /// and the job's images as foxglove.CompressedImage); prints what it wrote.
        #[arg(long, value_name = "OUT.mcap")]
        mcap: Option<PathBuf>,
        /// With --mcap: the folder of the object images the journal's frames name.
        #[arg(long, default_value = "config/objects", requires = "mcap")]
        objects: PathBuf,
        /// With --mcap: the cell config (its `[cell_geometry]` puts the journal's outlines,
        /// in the cell's table frame, back into the camera's to draw them on the images).
        #[arg(long, default_value = "config/cell.toml", requires = "mcap")]
        config: PathBuf,
    },
    /// Repair a corrupted journal: keep the records up to the last good one, move every
    /// entry after it to the quarantine tree (nothing is deleted) and append a
    /// `journal_truncated` marker. Refused while the cell holds the journal.
    #[command(after_help = "Example:\n  cellctl journal /tmp/cell truncate   # with the cell stopped")]
    Truncate,
}

/// Run `cellctl journal`.
pub fn run(args: Args) -> anyhow::Result<()> {
    match args.action {
        Action::List => {
            let view = read(&args.dir)?;
            for r in &view.records {
                println!("{}", line(r));
            }
            fail_if_corrupt(&args.dir, &view)
        }
        Action::Show { seq } => {
            let view = read(&args.dir)?;
            match view.records.iter().find(|r| r.seq == seq) {
                Some(r) => {
                    println!("{}", serde_json::to_string_pretty(&r.to_json())?);
                    Ok(())
                }
                None => {
                    fail_if_corrupt(&args.dir, &view)?;
                    bail!(
                        "{}: no record {seq} (the journal has 1..={})",
                        args.dir.display(),
                        view.state.last_seq
                    )
                }
            }
        }
        Action::Tail { follow, lines, poll_ms } => tail(&args.dir, follow, lines, Duration::from_millis(poll_ms)),
        Action::Verify => {
            let view = read(&args.dir)?;
            fail_if_corrupt(&args.dir, &view)?;
            let s = &view.state;
            let job = match &s.job {
                Some(j) => format!(
                    ", job {} ({}) stage {:?} step {} of {}",
                    j.id,
                    j.object,
                    j.stage,
                    j.steps_done + usize::from(j.in_flight.is_some()),
                    j.plan.len()
                ),
                None => String::new(),
            };
            println!(
                "{}: ok, {} records (seq 1..={}), checksums, sequence and fold verified; state {:?}{job}; {} jobs finished, {} queued, {} truncation(s)",
                args.dir.display(),
                view.records.len(),
                s.last_seq,
                s.run_state(),
                s.finished.len(),
                s.queue.len(),
                s.truncations
            );
            println!("next action on resume: {}", serde_json::to_string(&s.next_action())?);
            Ok(())
        }
        Action::Export {
            mcap: Some(out),
            objects,
            config,
            ..
        } => {
            let view = read(&args.dir)?;
            fail_if_corrupt(&args.dir, &view)?;
            let geometry = shared::CellConfig::load(&config)?.cell_geometry;
            let summary = cellctl::export_mcap::export_file(&view.records, &objects, &geometry, &out)?;
            let counts: Vec<String> = summary.messages.iter().map(|(t, n)| format!("{t} {n}")).collect();
            println!("{}: {}", out.display(), counts.join(", "));
            for m in &summary.missing_images {
                eprintln!("cellctl: warning: image not exported: {m}");
            }
            if !summary.missing_annotations.is_empty() {
                eprintln!(
                    "cellctl: warning: {} polygon(s) not drawn over an image (first: {})",
                    summary.missing_annotations.len(),
                    summary.missing_annotations[0]
                );
            }
            Ok(())
        }
        Action::Export { json, mcap: None, .. } => {
            let view = read(&args.dir)?;
            if json {
                let all: Vec<_> = view.records.iter().map(Record::to_json).collect();
                println!("{}", serde_json::to_string(&all)?);
            } else {
                for r in &view.records {
                    println!("{}", r.to_json());
                }
            }
            fail_if_corrupt(&args.dir, &view)
        }
        Action::Truncate => {
            let options = OpenOptions {
                recovery: Recovery::TruncateAtLastGood,
                ..OpenOptions::default()
            };
            let (j, report) = JournalStore::open(&args.dir, options)
                .with_context(|| format!("opening the journal in {} to truncate it", args.dir.display()))?;
            match report.truncation {
                None => println!(
                    "{}: verifies, nothing to truncate ({} records)",
                    args.dir.display(),
                    report.records
                ),
                Some(t) => println!(
                    "{}: {}; kept records 1..={}, moved {} entries to quarantine, marker journal_truncated at seq {}",
                    args.dir.display(),
                    t.finding,
                    t.finding.last_good(),
                    t.dropped,
                    t.marker_seq
                ),
            }
            for p in &report.snapshots_set_aside {
                println!(
                    "{}: sled's snapshot, which it could not read, set aside as {}",
                    args.dir.display(),
                    p.display()
                );
            }
            drop(j);
            Ok(())
        }
    }
}

fn read(dir: &Path) -> anyhow::Result<ReadView> {
    ReadView::open(dir).with_context(|| format!("reading the journal in {}", dir.display()))
}

fn fail_if_corrupt(dir: &Path, view: &ReadView) -> anyhow::Result<()> {
    match &view.finding {
        None => Ok(()),
        Some(f) => bail!(
            "{}: {f}; {} stored entries from there on are not shown",
            dir.display(),
            view.bad_entries
        ),
    }
}

fn tail(dir: &Path, follow: bool, lines: usize, poll: Duration) -> anyhow::Result<()> {
    // The fingerprint before the first read: a record written between the two is then both
    // in the view and a change (read again, nothing printed twice); taken after the read, a
    // record written in between was in neither and never printed.
    let mut fingerprint = ReadView::fingerprint(dir)?;
    let view = read(dir)?;
    let skip = view.records.len().saturating_sub(lines);
    for r in &view.records[skip..] {
        println!("{}", line(r));
    }
    if !follow {
        return fail_if_corrupt(dir, &view);
    }
    let mut warned = view.finding.clone();
    if let Some(f) = &warned {
        eprintln!("cellctl: warning: {}: {f}", dir.display());
    }
    let mut last = view.state.last_seq;
    // A file's modification time has the kernel's coarse clock granularity (a few ms)
    // and sled's log file does not always grow, so a write in the same tick as the
    // fingerprint leaves it unchanged: after every change, and after the first read, read
    // once more.
    let mut settle = true;
    loop {
        std::thread::sleep(poll);
        let now = ReadView::fingerprint(dir)?;
        if now == fingerprint && !settle {
            continue;
        }
        settle = now != fingerprint;
        fingerprint = now;
        let view = read(dir)?;
        if view.state.last_seq < last {
            eprintln!(
                "cellctl: warning: {}: the journal now ends at {} (it ended at {last})",
                dir.display(),
                view.state.last_seq
            );
        }
        for r in view.records.iter().filter(|r| r.seq > last) {
            println!("{}", line(r));
        }
        last = view.state.last_seq;
        if view.finding != warned {
            if let Some(f) = &view.finding {
                eprintln!("cellctl: warning: {}: {f}", dir.display());
            }
            warned = view.finding;
        }
    }
}
