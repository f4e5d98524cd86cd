//! The process shell every actor binary shares: its command line
//! (`--config CELL.toml --actor NAME`), the `ready NAME` line the supervisor waits for,
//! and the WaitSet loop that sleeps until one of the actor's inputs wakes it (or a
//! termination request ends it). The actor's own logic is a plain function from request
//! to reply in its crate's library; this is only the loop around it.

use crate::messages::CellMessage;
use crate::{BusError, Endpoint, Input, Output};
use iceoryx2::port::listener::Listener;
use iceoryx2::prelude::*;
use iceoryx2::waitset::WaitSetRunResult;
use std::io::Write;
use std::path::PathBuf;
use std::time::Duration;

/// An actor's command line.
#[derive(Debug, Clone, PartialEq)]
pub struct ActorArgs {
    /// The cell config file.
    pub config: PathBuf,
    /// The actor's name in the cell graph.
    pub actor: String,
    /// The actor's own `--key value` options (from `[[cell.actors]] args`).
    pub options: std::collections::BTreeMap<String, String>,
    /// The actor's own `--flag`s that were given (without the dashes).
    pub flags: std::collections::BTreeSet<String>,
}

impl ActorArgs {
    /// Parse `--config CELL.toml [--actor NAME]` from `args` (without the program name);
    /// `default_actor` when `--actor` is absent. `Ok(None)`: `--help` was printed.
    pub fn parse(
        program: &str,
        default_actor: &str,
        args: impl IntoIterator<Item = String>,
    ) -> Result<Option<Self>, String> {
        Self::parse_with(program, default_actor, &[], &[], args)
    }

    /// [`ActorArgs::parse`], also taking the `--key value` options named in `allowed`
    /// into [`ActorArgs::options`] and the `--flag`s named in `flags` into
    /// [`ActorArgs::flags`] (both without the dashes).
    pub fn parse_with(
        program: &str,
        default_actor: &str,
        allowed: &[&str],
        flags: &[&str],
        args: impl IntoIterator<Item = String>,
    ) -> Result<Option<Self>, String> {
        let extra: String = allowed
            .iter()
            .map(|k| format!(" [--{k} VALUE]"))
            .chain(flags.iter().map(|f| format!(" [--{f}]")))
            .collect();
        let usage = format!("usage: {program} --config CELL.toml [--actor NAME]{extra}");
        let (mut config, mut actor) = (None, None);
        let (mut options, mut given) = (std::collections::BTreeMap::new(), std::collections::BTreeSet::new());
        let mut it = args.into_iter();
        while let Some(a) = it.next() {
            match a.as_str() {
                "--config" => config = Some(PathBuf::from(it.next().ok_or("--config needs a file")?)),
                "--actor" => actor = Some(it.next().ok_or("--actor needs a name")?),
                k if k.strip_prefix("--").is_some_and(|k| allowed.contains(&k)) => {
                    let v = it.next().ok_or(format!("{k} needs a value"))?;
                    options.insert(k[2..].to_string(), v);
                }
                k if k.strip_prefix("--").is_some_and(|k| flags.contains(&k)) => {
                    given.insert(k[2..].to_string());
                }
                "--help" | "-h" => {
                    println!("{usage}");
                    return Ok(None);
                }
                other => return Err(format!("unknown argument {other:?} ({usage})")),
            }
        }
        Ok(Some(Self {
            config: config.ok_or(format!("--config CELL.toml is required ({usage})"))?,
            actor: actor.unwrap_or_else(|| default_actor.to_string()),
            options,
            flags: given,
        }))
    }
}

/// `CLOCK_MONOTONIC` now, in nanoseconds: one clock for every process of the machine,
/// never set back, so that a time one process stamps and another reads compare (what
/// [`EstopLatch`] needs; `Instant` cannot cross a process).
pub fn monotonic_ns() -> u64 {
    let t = nix::time::clock_gettime(nix::time::ClockId::CLOCK_MONOTONIC).expect("CLOCK_MONOTONIC is always there");
    t.tv_sec() as u64 * 1_000_000_000 + t.tv_nsec() as u64
}

/// The flag (`--halt`) that turns a device actor's program into a one-shot that halts its
/// device and exits, without serving: `Supervisor::halt_motion` runs the arm actor's
/// program so at an e-stop that finds no arm actor taking its signal (it crashed and awaits
/// its restart, or was just spawned and does not block the signal yet, or is dying: the
/// last two are killed first), since the controller finishes a move a dead actor began.
pub const HALT_FLAG: &str = "halt";

/// The signal the supervisor sends an arm actor at an e-stop (`Supervisor::halt_motion`),
/// taken by [`on_signal`].
pub const ARM_ESTOP_SIGNAL: nix::sys::signal::Signal = nix::sys::signal::Signal::SIGUSR1;

/// Run `f` in a thread of its own each time one of `signals` is delivered to the process,
/// with the signal, and no signal handler: the signals are blocked in the calling thread (and
/// so in every thread started after it, which inherit the mask) and taken by `sigwait`. Call
/// it first in `main`, before any thread starts, and once. A handler would not do:
/// iceoryx2's signal handler, installed lazily by its WaitSet ([`serve`]), replaces every
/// handler of SIGUSR1, SIGTERM, SIGINT and of the other signals it captures, whenever they
/// were installed (an arm actor's e-stop signal once never reached its thread, and the arm
/// went on moving). A signal that comes before the thread runs waits, blocked, instead of
/// taking its default action. Processes spawned later inherit the mask (std keeps it): the
/// supervisor clears it for the actors it spawns.
pub fn on_signal(
    signals: &[nix::sys::signal::Signal],
    mut f: impl FnMut(nix::sys::signal::Signal) + Send + 'static,
) -> Result<(), String> {
    use nix::sys::signal::{SigSet, SigmaskHow, pthread_sigmask};
    // a thread started before would leave the signal unblocked there, and the kernel
    // could hand it to that thread (its default action ends the process)
    let threads = std::fs::read_dir("/proc/self/task").map(Iterator::count).unwrap_or(1);
    if threads > 1 {
        return Err(format!(
            "on_signal({signals:?}) called with {threads} threads running: it must come first in main"
        ));
    }
    let mut set = SigSet::empty();
    for &s in signals {
        set.add(s);
    }
    pthread_sigmask(SigmaskHow::SIG_BLOCK, Some(&set), None).map_err(|e| format!("blocking {signals:?}: {e}"))?;
    std::thread::spawn(move || {
        while let Ok(s) = set.wait() {
            f(s);
        }
    });
    Ok(())
}

/// A device actor's e-stop latch. The signal of an e-stop ([`EstopLatch::trip`], from
/// the actor's signal thread) halts the motion under way *and* every motion request sent
/// before it (stamped by the sequencer, `ExecuteRequest::sent_ns`), whether the actor had
/// taken it, was planning it or was between two of its moves: a controller's `stop`
/// cuts only the move running, so the next move would otherwise start. A request sent
/// after the e-stop (after `cellctl resume`: the cell sends no motion while e-stopped)
/// is carried out.
#[derive(Debug, Clone, Default)]
pub struct EstopLatch(std::sync::Arc<std::sync::atomic::AtomicU64>);

/// The detail of a motion request [`EstopLatch::refuses`]: nothing moved.
pub const HALTED_BEFORE: &str = "an e-stop came after this request was sent: nothing moved";

/// The environment variable through which the supervisor hands every actor it spawns
/// after an e-stop the e-stop's time ([`monotonic_ns`]): [`EstopLatch::from_env`].
pub const ESTOP_ENV: &str = "HANDCELL_ESTOP_NS";

impl EstopLatch {
    /// A latch tripped at the time [`ESTOP_ENV`] gives (the actor is the successor of one
    /// killed or restarted since an e-stop, and the service's history may hand it a motion
    /// sent before it), else untripped. A value that is not a number is an error naming it.
    pub fn from_env() -> Result<Self, String> {
        Self::from_value(std::env::var_os(ESTOP_ENV))
    }

    /// [`EstopLatch::from_env`] on the variable's value.
    fn from_value(v: Option<std::ffi::OsString>) -> Result<Self, String> {
        let latch = Self::default();
        if let Some(v) = v {
            let ns: u64 = v
                .to_str()
                .and_then(|v| v.parse().ok())
                .ok_or_else(|| format!("{ESTOP_ENV} = {v:?}: not a time in nanoseconds"))?;
            latch.trip_at(ns);
        }
        Ok(latch)
    }

    /// An e-stop arrived now.
    pub fn trip(&self) {
        self.trip_at(monotonic_ns());
    }

    /// An e-stop arrived at `ns` ([`monotonic_ns`]).
    pub fn trip_at(&self, ns: u64) {
        self.0.fetch_max(ns, std::sync::atomic::Ordering::SeqCst);
    }

    /// When the last e-stop arrived ([`monotonic_ns`]; 0: none).
    pub fn last_ns(&self) -> u64 {
        self.0.load(std::sync::atomic::Ordering::SeqCst)
    }

    /// Whether `req` is a motion ([`ExecuteRequest::is_motion`]) that must not move, sent
    /// before an e-stop: answered [`HALTED_BEFORE`] by a device actor before anything else.
    ///
    /// [`ExecuteRequest::is_motion`]: crate::messages::ExecuteRequest::is_motion
    pub fn refuses(&self, req: &crate::messages::ExecuteRequest) -> bool {
        req.is_motion() && self.halts(req.sent_ns)
    }

    /// Whether a motion sent at `sent_ns` ([`monotonic_ns`]; 0: not stamped, halted by any
    /// e-stop) must not move: an e-stop came at or after the time it was sent.
    pub fn halts(&self, sent_ns: u64) -> bool {
        let last = self.last_ns();
        last != 0 && last >= sent_ns
    }
}

/// The environment variable through which the cell hands every actor its state
/// directory (the journal's folder; `cellctl run` sets it via `supervisor::Options::env`).
pub const STATE_ENV: &str = "HANDCELL_STATE";

/// Replace the record file `path` by `text` atomically: write a temporary file beside it,
/// fsync it, rename it over `path`, fsync the directory. A crash or a power cut leaves the
/// old record or the new one, never a torn one. The error names the file.
pub fn write_atomic(path: &std::path::Path, text: &str) -> Result<(), String> {
    use std::io::Write;
    let err = |e: std::io::Error| format!("{}: {e}", path.display());
    let tmp = path.with_extension("tmp");
    let mut f = std::fs::File::create(&tmp).map_err(err)?;
    f.write_all(text.as_bytes()).map_err(err)?;
    f.sync_all().map_err(err)?;
    std::fs::rename(&tmp, path).map_err(err)?;
    if let Some(d) = path.parent() {
        let _ = std::fs::File::open(d).and_then(|d| d.sync_all());
    }
    Ok(())
}

/// Where an actor keeps its per-instruction record `file` (the hand's step record, the
/// arm's motion record): in the cell's state directory ([`STATE_ENV`]), so the records
/// belong to the journal whose request numbers they hold. A fresh state directory
/// starts with no records: a record left by another journal, whose numbers are
/// unrelated, would make the actor take a new request for one it has already done.
/// Without [`STATE_ENV`] (an actor run outside a cell) it is `fallback`, and a warning
/// says so on standard error.
pub fn record_path(actor: &str, file: &str, fallback: PathBuf) -> PathBuf {
    match std::env::var_os(STATE_ENV) {
        Some(dir) if !dir.is_empty() => PathBuf::from(dir).join(file),
        _ => {
            eprintln!(
                "{actor}: {STATE_ENV} is not set: records in {} (not tied to a journal; stale records of another \
                 journal would be taken for this one's)",
                fallback.display()
            );
            fallback
        }
    }
}

/// Why the loop ended with an error.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum ServeError {
    /// iceoryx2's WaitSet failed.
    #[error("actor {actor:?}: WaitSet: {message}")]
    WaitSet {
        /// The actor.
        actor: String,
        /// iceoryx2's error.
        message: String,
    },
    /// The actor's handler failed.
    #[error("actor {actor:?}: {message}")]
    Handler {
        /// The actor.
        actor: String,
        /// What failed.
        message: String,
    },
    /// The actor's heartbeat could not be opened or sent (the error names actor and service).
    #[error("heartbeat: {0}")]
    Heartbeat(#[from] BusError),
}

/// The longest wait of [`serve`]'s loop between two heartbeats.
pub const MAX_TICK: Duration = Duration::from_secs(1);

/// Print `ready ACTOR`, then call `on_wake` once at once and again whenever one of
/// `listeners` is notified (or every `tick`, at most [`MAX_TICK`]), until SIGTERM or
/// SIGINT (then `Ok`), or until the parent process is gone: a supervisor killed outright
/// cannot stop its actors, so an orphaned actor ends itself after the request under way
/// (the next cell's supervisor spawns its own).
/// `on_wake` drains its inputs and answers; an error from it ends the loop (the
/// supervisor restarts the actor by its policy). Before each wait the loop sends the
/// actor's heartbeat on `bus` ([`Endpoint::heartbeat`]): an actor whose loop is stuck
/// falls silent, and the cell kills it when it is not waiting on it
/// (`[cell] heartbeat_timeout_s`).
pub fn serve<E: std::fmt::Display>(
    bus: &Endpoint,
    listeners: &[&Listener<ipc::Service>],
    tick: Duration,
    mut on_wake: impl FnMut() -> Result<(), E>,
) -> Result<(), ServeError> {
    let actor = bus.actor();
    let tick = tick.min(MAX_TICK);
    let ws_err = |e: &dyn std::fmt::Display| ServeError::WaitSet {
        actor: actor.to_string(),
        message: e.to_string(),
    };
    let waitset = WaitSetBuilder::new()
        .signal_handling_mode(SignalHandlingMode::HandleTerminationRequests)
        .create::<ipc::Service>()
        .map_err(|e| ws_err(&e))?;
    let mut guards = Vec::new();
    for l in listeners {
        guards.push(waitset.attach_notification(*l).map_err(|e| ws_err(&e))?);
    }
    let heartbeat = bus.heartbeat()?;
    let parent = std::os::unix::process::parent_id();
    // a supervisor gone already leaves a broken pipe: not a panic
    let _ = writeln!(std::io::stdout(), "ready {actor}").and_then(|()| std::io::stdout().flush());
    loop {
        if std::os::unix::process::parent_id() != parent {
            eprintln!("{actor}: the supervisor (pid {parent}) is gone; exiting");
            return Ok(());
        }
        on_wake().map_err(|e| ServeError::Handler {
            actor: actor.to_string(),
            message: e.to_string(),
        })?;
        heartbeat.beat()?;
        let r = waitset
            .wait_and_process_once_with_timeout(|_| CallbackProgression::Continue, tick)
            .map_err(|e| ws_err(&e))?;
        // SIGTERM/SIGINT end the actor; any other signal only interrupts the wait
        if matches!(r, WaitSetRunResult::TerminationRequest) {
            return Ok(());
        }
    }
}

/// One wake of a request-answer actor: clear `input`'s notifications, then take every
/// request waiting (those published before the actor attached arrive as history) and
/// publish `answer`'s reply to each; `None` sends nothing (a redelivered request the
/// actor has already taken). The body of [`serve`]'s `on_wake` for such actors.
pub fn answer_each<Q: CellMessage + Clone, A: CellMessage>(
    input: &Input<Q>,
    output: &Output<A>,
    mut answer: impl FnMut(&Q) -> Option<A>,
) -> Result<(), BusError> {
    input.drain_events()?;
    while let Some(req) = input.take()? {
        if let Some(a) = answer(&req) {
            output.send(a)?;
        }
    }
    Ok(())
}

/// The exit status of a process from its `run()`: success, or the error ([`error_text`]) on
/// standard error under `program`'s name, and failure. Every actor's `main` is
/// `exit_code("NAME", run())`, and so is `cellctl`'s.
pub fn exit_code(program: &str, result: anyhow::Result<()>) -> std::process::ExitCode {
    match result {
        Ok(()) => std::process::ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("{program}: error: {}", error_text(&e));
            std::process::ExitCode::FAILURE
        }
    }
}

/// An error and its causes, outermost first, joined by `": "`, saying each thing once: an
/// error whose message already quotes its source (`journal D: no sled journal here`), or a
/// context the cause repeats (`journal D`), would print twice in anyhow's `{:#}`. A cause
/// whose text the line already holds is left out; one that holds the whole line so far
/// replaces it.
pub fn error_text(e: &anyhow::Error) -> String {
    let mut out = String::new();
    for cause in e.chain() {
        let t = cause.to_string();
        if out.contains(&t) {
            continue;
        }
        if t.contains(&out) {
            out = t;
        } else {
            out = format!("{out}: {t}");
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_estop_latch_halts_what_was_sent_before_it_and_reads_the_supervisors_time() {
        let latch = EstopLatch::default();
        assert!(!latch.halts(0) && !latch.halts(5), "untripped: nothing halted");
        latch.trip_at(100);
        assert!(latch.halts(0) && latch.halts(99) && latch.halts(100));
        assert!(!latch.halts(101), "sent after the e-stop");
        latch.trip_at(50);
        assert_eq!(latch.last_ns(), 100, "an older time does not move it back");
        assert_eq!(EstopLatch::from_value(None).unwrap().last_ns(), 0);
        assert_eq!(EstopLatch::from_value(Some("12345".into())).unwrap().last_ns(), 12345);
        for bad in ["", "soon", "-3", "1.5"] {
            let e = EstopLatch::from_value(Some(bad.into())).unwrap_err();
            assert!(
                e.contains(ESTOP_ENV) && e.contains("not a time in nanoseconds"),
                "{bad}: {e}"
            );
        }
        let (a, b) = (monotonic_ns(), monotonic_ns());
        assert!(0 < a && a <= b);
    }

    #[test]
    fn on_signal_refuses_to_run_once_other_threads_exist() {
        // the test harness runs this on a thread of its own: there are at least two
        let e = on_signal(&[nix::sys::signal::Signal::SIGUSR2], |_| {}).unwrap_err();
        assert!(e.contains("must come first in main"), "{e}");
    }

    #[test]
    fn an_error_chain_says_each_thing_once() {
        #[derive(Debug, thiserror::Error)]
        #[error("journal D: {source}")]
        struct Quoting {
            source: std::io::Error,
        }
        let io = std::io::Error::other("no sled journal here");
        let e = anyhow::Error::new(Quoting { source: io }).context("journal D");
        assert_eq!(
            format!("{e:#}"),
            "journal D: journal D: no sled journal here: no sled journal here"
        );
        assert_eq!(error_text(&e), "journal D: no sled journal here");
        // Distinct causes are all kept, outermost first.
        let e = anyhow::anyhow!("bad digit")
            .context("hand.toml")
            .context("cellctl grasp");
        assert_eq!(error_text(&e), "cellctl grasp: hand.toml: bad digit");
    }

    fn args(v: &[&str]) -> Vec<String> {
        v.iter().map(|s| s.to_string()).collect()
    }

    #[test]
    fn the_command_line_is_parsed_and_bad_arguments_are_named() {
        let a = ActorArgs::parse("x", "camera", args(&["--config", "c/cell.toml"]))
            .unwrap()
            .unwrap();
        assert_eq!(
            (a.actor.as_str(), a.config.as_path()),
            ("camera", std::path::Path::new("c/cell.toml"))
        );
        let a = ActorArgs::parse("x", "camera", args(&["--config", "c.toml", "--actor", "cam2"]))
            .unwrap()
            .unwrap();
        assert_eq!(a.actor, "cam2");
        let a = ActorArgs::parse_with(
            "x",
            "arm",
            &["controller"],
            &[HALT_FLAG],
            args(&["--controller", "h:1", "--config", "c"]),
        )
        .unwrap()
        .unwrap();
        assert_eq!(a.options["controller"], "h:1");
        assert!(a.flags.is_empty());
        let a = ActorArgs::parse_with("x", "arm", &[], &[HALT_FLAG], args(&["--config", "c", "--halt"]))
            .unwrap()
            .unwrap();
        assert!(a.flags.contains(HALT_FLAG), "{a:?}");
        let e = ActorArgs::parse("x", "camera", args(&["--config", "c", "--halt"])).unwrap_err();
        assert!(e.contains("\"--halt\""), "an actor that takes no flag refuses it: {e}");
        let e = ActorArgs::parse("x", "camera", args(&["--bogus"])).unwrap_err();
        assert!(e.contains("\"--bogus\""), "{e}");
        let e = ActorArgs::parse("x", "camera", args(&[])).unwrap_err();
        assert!(e.contains("--config"), "{e}");
    }
}
