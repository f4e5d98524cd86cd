//! `cellctl run --config config/cell.toml --state DIR [--objects DIR]`: the cell. This
//! process is the graph's `sequencer` node: it holds the journal (the only writer),
//! spawns the actors through the supervisor, and carries out the journal's next action
//! ([`CellState::next_action`]) over the bus until the queue is done, journaling every
//! state change. A fresh state directory gets one job per object image (and the hand is
//! homed first); a state directory with unfinished work resumes it: an instruction that
//! was started and never done is reconciled with the hand's and the arm's measured state
//! and the rest of the procedure replanned from there (the journal says so).
//!
//! SIGINT/SIGTERM (`cellctl stop`): the instruction under way is finished, `operator
//! stop` is journaled, the actors are stopped. SIGUSR1 (`cellctl estop`): `operator
//! estop` is journaled and every motion halted at once; the cell waits, its actors up,
//! until SIGUSR2 (`cellctl resume`). Exit 0 when the queue is done.

use anyhow::{Context, Result, bail};
use cell_bus::Endpoint;
use cell_bus::messages::method;
use clap::Args as ClapArgs;
use journal_store::{JournalStore, OpenOptions};
use sequencer::{Ports, Progress, Sequencer};
use shared::CellConfig;
use shared::cell_graph::SEQUENCER;
use shared::journal::Event;
use std::path::PathBuf;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Duration;
use supervisor::{Options, Supervisor};

/// Run the cell: one journaled job per object image, homing first on a fresh state.
#[derive(ClapArgs)]
#[command(
    after_help = "Examples:\n  cellctl run --config config/cell.toml --state /tmp/cell\n  \
                        cellctl run --config /etc/handcell/cell.toml --state /var/lib/handcell --objects /var/lib/handcell/objects"
)]
pub struct Args {
    /// The cell configuration.
    #[arg(long, default_value = "config/cell.toml")]
    config: PathBuf,
    /// The state directory (the journal).
    #[arg(long)]
    state: PathBuf,
    /// Object images (`NAME.png`, one job each; default: the folder of `[camera] path`).
    #[arg(long)]
    objects: Option<PathBuf>,
    /// Where the actor programs are (default: beside cellctl).
    #[arg(long)]
    programs: Option<PathBuf>,
    /// Wait this long for every actor to be ready, seconds (at most a day).
    #[arg(long, value_parser = super::positive_seconds, allow_hyphen_values = true, default_value_t = 60.0)]
    ready_timeout_s: f64,
    /// Longest wait for one answer (a motion, a grasp search), seconds (at most a day).
    #[arg(long, value_parser = super::positive_seconds, allow_hyphen_values = true, default_value_t = 300.0)]
    answer_timeout_s: f64,
    /// Planning method of the adjustment procedure: paper, exact, time.
    #[arg(long, default_value = "exact")]
    method: String,
}

/// The file holding the running cell's pid (for `cellctl stop`).
pub const PID_FILE: &str = "cell.pid";
/// The signal `cellctl estop` sends the running cell.
pub const ESTOP_SIGNAL: nix::sys::signal::Signal = nix::sys::signal::Signal::SIGUSR1;
/// The signal `cellctl resume` sends the running cell.
pub const RESUME_SIGNAL: nix::sys::signal::Signal = nix::sys::signal::Signal::SIGUSR2;
/// The file holding the actors' states (for `cellctl status`).
pub const ACTORS_FILE: &str = "actors.json";

/// One line per step of the cell, with the job's progress bar: the stage, and step k of
/// K of the adjustment or phase p of the grasp motion's 5:
/// `[  12.3 s] job 1/4 011_banana  adjust       [#######.............]  7/20  adjust step 7 of 20: …`.
fn print_progress(p: &Progress<'_>) {
    use shared::journal::{GraspPhase, Stage};
    let s = p.state;
    let Some(j) = &s.job else {
        println!("[{:7.1} s] {}", p.elapsed_s, p.message);
        return;
    };
    let total = j.id as usize + s.queue.len();
    let (done, of) = match j.stage {
        Stage::Adjust => (j.steps_done, j.plan.len()),
        Stage::GraspMotion => (
            j.grasp_done
                .and_then(|d| GraspPhase::ALL.iter().position(|p| *p == d))
                .map_or(0, |i| i + 1),
            GraspPhase::ALL.len(),
        ),
        _ => (0, 0),
    };
    let bar = if of > 0 {
        let n = (20 * done).div_ceil(of).min(20);
        format!("[{}{}] {done:>2}/{of:<2}", "#".repeat(n), ".".repeat(20 - n))
    } else {
        format!("{:28}", "")
    };
    let stage = serde_json::to_value(j.stage)
        .ok()
        .and_then(|v| v.as_str().map(String::from))
        .unwrap_or_default();
    println!(
        "[{:7.1} s] job {}/{total} {:<20} {stage:<12} {bar}  {}",
        p.elapsed_s, j.id, j.object, p.message
    );
}

/// `job N: report PATH`, or a warning saying why a job has no page.
fn print_reports(written: Vec<(u64, Result<PathBuf>)>) {
    for (job, r) in written {
        match r {
            Ok(path) => println!("job {job}: report {}", path.display()),
            Err(e) => eprintln!("cellctl: warning: job {job}: no report page: {e:#}"),
        }
    }
}

/// Run the subcommand.
pub fn run(args: Args) -> Result<()> {
    // The operator's signals, blocked before any thread starts (the journal's, the
    // supervisor's) and taken by a thread of their own: a signal handler would be replaced by
    // iceoryx2's, should a WaitSet ever be built in this process, and `cellctl estop` during
    // the start-up would have killed the cell (the pid file is written before the loop).
    let stop = Arc::new(AtomicBool::new(false));
    let (estop, resume) = (Arc::new(AtomicBool::new(false)), Arc::new(AtomicBool::new(false)));
    {
        use nix::sys::signal::Signal;
        let (stop, estop, resume) = (stop.clone(), estop.clone(), resume.clone());
        cell_bus::actor::on_signal(
            &[Signal::SIGTERM, Signal::SIGINT, ESTOP_SIGNAL, RESUME_SIGNAL],
            move |s| match s {
                ESTOP_SIGNAL => estop.store(true, Ordering::SeqCst),
                RESUME_SIGNAL => resume.store(true, Ordering::SeqCst),
                _ => stop.store(true, Ordering::SeqCst),
            },
        )
        .map_err(anyhow::Error::msg)?;
    }
    let cfg = CellConfig::load(&args.config)?;
    let hand_path = &cfg.cell.hand;
    let hand = super::load_cell_hand(&cfg, hand_path, || format!("the hand file {}", hand_path.display()))?;
    super::check_calibration(&cfg).with_context(|| args.config.display().to_string())?;
    super::check_arm_poses(&cfg).with_context(|| args.config.display().to_string())?;
    let method = match args.method.as_str() {
        "paper" => method::PAPER,
        "exact" => method::EXACT,
        "time" => method::TIME,
        m => bail!("--method {m:?}: paper, exact or time"),
    };
    std::fs::create_dir_all(&args.state).with_context(|| format!("state directory {}", args.state.display()))?;
    let (mut journal, report) = JournalStore::open(&args.state, OpenOptions::default())?;
    let objects = camera::actor::objects_dir(&cfg.camera, args.objects.clone());
    let fresh = report.records == 0;
    if fresh {
        // the objects' heights (the grasp motion's), from the folder's objects.json
        let heights: std::collections::BTreeMap<String, f64> = if objects.join("objects.json").is_file() {
            polygon::dataset::load(&objects)?
                .into_iter()
                .filter_map(|g| Some((g.name, g.object_height_mm?)))
                .collect()
        } else {
            Default::default()
        };
        let names = cellctl::soak::object_images(&objects)?
            .into_iter()
            .filter_map(|p| p.file_stem()?.to_str().map(String::from));
        for (k, object) in names.enumerate() {
            let object_height_mm = heights.get(&object).copied();
            journal.append(Event::JobAccepted {
                job: k as u64 + 1,
                object,
                fingertip_set: "chosen by the grasp search".into(),
                object_height_mm,
            })?;
        }
    }
    let s = journal.state();
    println!(
        "cell {:?}: journal {} ({} records{}), {} job(s) queued, {} finished, hand {}",
        cfg.cell.name,
        args.state.display(),
        s.last_seq,
        if fresh { ", fresh" } else { "" },
        s.queue.len() + usize::from(s.job.is_some()),
        s.finished.len(),
        s.hand.config.as_ref().map_or("unknown".into(), ToString::to_string)
    );
    if let Some(j) = &s.job {
        println!(
            "resuming job {} ({}) at stage {:?}, step {} of {}: next {}",
            j.id,
            j.object,
            j.stage,
            j.steps_done,
            j.plan.len(),
            serde_json::to_string(&s.next_action())?
        );
    }
    let _pid_file = PidFile::write(args.state.join(PID_FILE))?;
    // absolute as the cell read it (not canonical: a symlinked config's paths stay relative
    // to the link's folder, for the actors as for the checks above)
    let config_path = std::path::absolute(&args.config)?;
    let mut sup = Supervisor::new(
        &cfg.cell,
        Options {
            config_path,
            program_dir: args.programs.clone(),
            env: vec![
                (
                    camera::actor::OBJECTS_ENV.into(),
                    std::fs::canonicalize(&objects)?.display().to_string(),
                ),
                // the actors' per-instruction records live with the journal they belong to
                (
                    cell_bus::actor::STATE_ENV.into(),
                    std::fs::canonicalize(&args.state)?.display().to_string(),
                ),
            ],
            // the hand's successor must not feed the firmware's watchdog before it fires
            halt_restart_after: Duration::from_millis(2 * cfg.hand.watchdog_ms),
        },
    )?;
    let cleaned = sup.start()?;
    if cleaned != supervisor::Cleaned::default() {
        eprintln!("cell: an earlier run's stale resources: {cleaned}");
    }
    // the sequencer waits for the actors to be ready, an e-stop or a stop answered meanwhile,
    // then opens its ports on the services they created (the node lives as long as the run)
    let bus = std::rc::Rc::new(Endpoint::new(&cfg.cell, SEQUENCER)?);
    let open_ports: sequencer::OpenPorts = {
        let (bus, graph) = (bus.clone(), cfg.cell.clone());
        Box::new(move || Ports::open(&bus, &graph))
    };
    // a report page per job as it ends (HTML, readable offline), its path printed
    let reports = std::rc::Rc::new(std::cell::RefCell::new(cellctl::report::JobReports::new(
        &args.config,
        &args.state,
        &objects,
        journal.state(),
    )));
    let pages = reports.clone();
    let progress = move |p: &Progress<'_>| {
        print_progress(p);
        print_reports(pages.borrow_mut().write_finished(p.state));
    };
    let mut seq = Sequencer::new(
        journal,
        sup,
        open_ports,
        sequencer::Options {
            hand,
            method,
            ready_timeout: Duration::from_secs_f64(args.ready_timeout_s),
            answer_timeout: Duration::from_secs_f64(args.answer_timeout_s),
            deadlines: sequencer::Deadlines::of_config(&cfg.cell, &cfg.time_model),
            stop,
            estop,
            resume,
            grasp_close_mm: cfg.arm.grasp_open_mm,
            snap_mm: planner::half_step_mm(&cfg),
            actors_file: Some(args.state.join(ACTORS_FILE)),
        },
        Box::new(progress),
    );
    let result = seq.run();
    print_reports(reports.borrow_mut().write_finished(seq.journal().state()));
    let exits = seq.supervision().stop(Duration::from_secs(3));
    seq.supervise().ok();
    result?;
    summary(seq.journal(), &cfg.time_model, &exits)
}

/// The running cell's pid file (`cellctl estop`, `stop`, `resume` and `status` find the cell
/// by it), removed however `run` ends, unless it names another process by then (the journal's
/// lock is released before this guard drops, and a `run` waiting for it may have written its
/// own).
struct PidFile(PathBuf);

impl PidFile {
    fn write(path: PathBuf) -> Result<Self> {
        std::fs::write(&path, std::process::id().to_string()).with_context(|| format!("{}", path.display()))?;
        Ok(Self(path))
    }
}

impl Drop for PidFile {
    fn drop(&mut self) {
        if std::fs::read_to_string(&self.0).is_ok_and(|p| p.trim() == std::process::id().to_string()) {
            let _ = std::fs::remove_file(&self.0);
        }
    }
}

fn summary(journal: &JournalStore, time: &shared::TimeModel, exits: &[(String, supervisor::Exit)]) -> Result<()> {
    let s = journal.state();
    let records: Vec<_> = (1..=s.last_seq).filter_map(|k| journal.get(k).ok().flatten()).collect();
    // the report's §V table: object, grasp quality, presses, modelled and executed
    // reconfiguration time, success; then the journal's counts
    println!(
        "\n{:>4}  {:<22} {:>7} {:>7} {:>10} {:>10} {:>7}  {:>5} {:>7} {:>10}  outcome",
        "job", "object", "quality", "presses", "modelled s", "executed s", "contact", "plans", "started", "reconciled"
    );
    let f = |x: Option<f64>, p: usize| x.map_or("-".to_string(), |x| format!("{x:.p$}"));
    for j in sequencer::job_summaries(&records, time) {
        println!(
            "{:>4}  {:<22} {:>7} {:>7} {:>10} {:>10} {:>7}  {:>5} {:>7} {:>10}  {}",
            j.job,
            j.object,
            f(j.quality, 3),
            j.presses,
            f(j.modelled_s, 1),
            f(j.executed_s, 1),
            j.contact.map_or("-", |c| if c { "yes" } else { "no" }),
            j.plans,
            j.started,
            j.reconciled,
            j.outcome
        );
    }
    println!(
        "journal: {} records, {} fault(s); hand {}; actors stopped: {}",
        s.last_seq,
        s.faults,
        s.hand.config.as_ref().map_or("unknown".into(), ToString::to_string),
        exits
            .iter()
            .map(|(a, e)| format!("{a} {e:?}"))
            .collect::<Vec<_>>()
            .join(", ")
    );
    Ok(())
}
