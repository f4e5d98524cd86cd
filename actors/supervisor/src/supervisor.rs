//! The supervisor proper: spawn, watch, reap, clean, restart, stop.

use crate::policy::{Decision, Exit, Tracker};
use crate::stale::{Cleaned, clean_stale_resources};
use shared::cell_graph::{ActorDecl, CellGraph, GraphError};
use std::io::{BufRead, BufReader};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::sync::mpsc::{Receiver, Sender, channel};
use std::time::{Duration, Instant};

/// An actor's state, as `cellctl status` prints it.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ActorState {
    /// Spawned, not ready yet.
    Starting,
    /// It said `ready <name>` on stdout.
    Ready,
    /// Dead and not to be restarted (policy, or given up).
    Dead,
    /// Dead, restart scheduled.
    Restarting,
}

impl ActorState {
    /// `starting|ready|dead|restarting`.
    pub fn as_str(self) -> &'static str {
        match self {
            ActorState::Starting => "starting",
            ActorState::Ready => "ready",
            ActorState::Dead => "dead",
            ActorState::Restarting => "restarting",
        }
    }
}

/// Something the supervisor noticed (for the journal and the operator).
#[derive(Debug, Clone, PartialEq)]
pub enum Notice {
    /// The actor is ready.
    Ready {
        /// The actor.
        actor: String,
    },
    /// The actor's process ended; its process was reaped and the cell's stale iceoryx2
    /// resources removed (`cleaned`).
    Died {
        /// The actor.
        actor: String,
        /// How it ended.
        exit: Exit,
        /// What the cleaning removed.
        cleaned: Cleaned,
        /// Killed by [`Supervisor::halt_motion`] (an e-stop), not a fault: restarted after
        /// [`Options::halt_restart_after`], and not journaled (the operator's e-stop is).
        halted: bool,
    },
    /// A restart is scheduled after `after`.
    Restarting {
        /// The actor.
        actor: String,
        /// Backoff delay.
        after: Duration,
    },
    /// The actor was spawned again.
    Restarted {
        /// The actor.
        actor: String,
        /// New process id.
        pid: u32,
    },
    /// The policy leaves the actor down.
    Left {
        /// The actor.
        actor: String,
    },
    /// Too many restarts within the window: the actor is given up.
    GaveUp {
        /// The actor.
        actor: String,
        /// Restarts in the window.
        restarts: u32,
    },
    /// A restart failed to spawn.
    SpawnFailed {
        /// The actor.
        actor: String,
        /// Why.
        error: String,
    },
}

/// Why the supervisor cannot start or go on.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum SupervisorError {
    /// The cell graph does not check.
    #[error("cell graph: {0}")]
    Graph(#[from] GraphError),
    /// An actor's program cannot be found.
    #[error("actor {actor:?}: program {program:?} not found ({looked})")]
    Program {
        /// The actor.
        actor: String,
        /// The program as configured.
        program: String,
        /// Where it was looked for.
        looked: String,
    },
    /// Spawning failed.
    #[error("actor {actor:?}: cannot spawn {program}: {source}")]
    Spawn {
        /// The actor.
        actor: String,
        /// The program.
        program: PathBuf,
        /// The OS error.
        source: std::io::Error,
    },
    /// Actors not ready in time.
    #[error("actors not ready after {timeout:?}: {actors:?}")]
    NotReady {
        /// The actors still starting (or dead).
        actors: Vec<String>,
        /// The wait.
        timeout: Duration,
    },
}

/// How to run the actors.
#[derive(Debug, Clone)]
pub struct Options {
    /// The cell config file, passed to every actor as `--config`.
    pub config_path: PathBuf,
    /// Where bare program names are looked up (default: beside the running executable).
    pub program_dir: Option<PathBuf>,
    /// Extra environment for the actors.
    pub env: Vec<(String, String)>,
    /// How long an actor [`Supervisor::halt_motion`] killed stays down before its restart:
    /// a hand actor's successor talks to the Arduino at once, and any byte feeds the
    /// firmware's watchdog, which must first have stopped the motor (`cellctl run` gives
    /// twice `[hand] watchdog_ms`).
    pub halt_restart_after: Duration,
}

struct Slot {
    decl: ActorDecl,
    program: PathBuf,
    child: Option<Child>,
    generation: u64,
    state: ActorState,
    tracker: Tracker,
    restart_at: Option<Instant>,
    /// Killed by [`Supervisor::halt_motion`] (the e-stop's kill, not a fault): restarted after
    /// [`Options::halt_restart_after`], whatever the restart policy, and not counted against
    /// its budget.
    halted: bool,
}

/// The supervisor of one cell's actor processes. Dropping it kills and reaps them all.
pub struct Supervisor {
    cell: CellGraph,
    options: Options,
    slots: Vec<Slot>,
    tx: Sender<(usize, u64, String)>,
    rx: Receiver<(usize, u64, String)>,
    /// When the last e-stop halted the motions ([`cell_bus::actor::monotonic_ns`]),
    /// handed to every actor spawned after it ([`cell_bus::actor::ESTOP_ENV`]).
    estop_ns: Option<u64>,
}

/// How long [`Supervisor::halt_motion`] waits for a device actor's one-shot halt
/// ([`cell_bus::actor::HALT_FLAG`]) before it kills it. The arm's one-shot connects, then
/// sends `hello` and `stop`, each answered within the driver's reply timeout (2 s) and
/// retried once on a new connection; on a working controller it takes milliseconds.
pub const HALT_TIMEOUT: Duration = Duration::from_secs(10);

/// Run `cmd` to its end, up to `timeout` (then it is killed): `"done"`, or why not, with
/// the last line of its standard error, where it says what it did or why it failed.
fn run_once(mut cmd: Command, timeout: Duration) -> String {
    let mut child = match cmd
        .stdin(Stdio::null())
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
    {
        Ok(c) => c,
        Err(e) => return format!("cannot spawn: {e}"),
    };
    let stderr = child.stderr.take().expect("piped");
    let said = std::thread::spawn(move || {
        BufReader::new(stderr)
            .lines()
            .map_while(Result::ok)
            .filter(|l| !l.trim().is_empty())
            .last()
    });
    let (status, killed) = wait_or_kill(&mut child, Instant::now() + timeout);
    let said = said.join().ok().flatten().map_or(String::new(), |l| format!(" ({l})"));
    match status {
        _ if killed => format!("killed after {timeout:?}{said}"),
        Some(st) if st.success() => format!("done{said}"),
        Some(st) => format!("failed, {st}{said}"),
        None => format!("failed, its status unknown{said}"),
    }
}

/// Wait for `child` to exit until `deadline`, then kill it: its status, and whether it had
/// to be killed.
fn wait_or_kill(child: &mut Child, deadline: Instant) -> (Option<std::process::ExitStatus>, bool) {
    loop {
        match child.try_wait() {
            Ok(Some(st)) => return (Some(st), false),
            Ok(None) if Instant::now() < deadline => std::thread::sleep(Duration::from_millis(2)),
            _ => {
                let _ = child.kill();
                return (child.wait().ok(), true);
            }
        }
    }
}

/// Whether process `pid` will take `signal` as an actor of ours does: alive (not a zombie,
/// no SIGKILL pending: one killed as hung may not have exited yet) and its main thread
/// blocking the signal (its `SigBlk` in `/proc`). An actor that takes it with
/// `cell_bus::actor::on_signal` blocks it from the first lines of its `main`; before that,
/// the signal's default action would end the process.
fn takes_signal(pid: nix::unistd::Pid, signal: nix::sys::signal::Signal) -> bool {
    let Ok(status) = std::fs::read_to_string(format!("/proc/{pid}/status")) else {
        return false;
    };
    let field = |name: &str| status.lines().find_map(|l| l.strip_prefix(name)).map(str::trim);
    let mask = |name: &str| field(name).and_then(|h| u64::from_str_radix(h, 16).ok());
    let bit = |s: nix::sys::signal::Signal| 1u64 << (s as i32 - 1);
    let kill = bit(nix::sys::signal::Signal::SIGKILL);
    let dying = field("State:").is_none_or(|st| st.starts_with('Z') || st.starts_with('X'))
        || mask("SigPnd:").is_none_or(|m| m & kill != 0)
        || mask("ShdPnd:").is_none_or(|m| m & kill != 0);
    !dying && mask("SigBlk:").is_some_and(|m| m & bit(signal) != 0)
}

fn resolve(decl: &ActorDecl, dir: &Path) -> Result<PathBuf, SupervisorError> {
    let p = Path::new(&decl.program);
    let candidate = if p.components().count() > 1 || p.is_absolute() {
        p.to_path_buf()
    } else {
        dir.join(p)
    };
    if candidate.is_file() {
        Ok(candidate)
    } else {
        Err(SupervisorError::Program {
            actor: decl.name.clone(),
            program: decl.program.clone(),
            looked: format!("no file {}", candidate.display()),
        })
    }
}

impl Supervisor {
    /// Check the graph and find every actor's program; nothing is spawned yet.
    pub fn new(cell: &CellGraph, options: Options) -> Result<Self, SupervisorError> {
        cell.check()?;
        let dir = match &options.program_dir {
            Some(d) => d.clone(),
            None => std::env::current_exe()
                .ok()
                .and_then(|e| e.parent().map(Path::to_path_buf))
                .unwrap_or_default(),
        };
        let mut slots = Vec::new();
        for decl in &cell.actors {
            slots.push(Slot {
                program: resolve(decl, &dir)?,
                decl: decl.clone(),
                child: None,
                generation: 0,
                state: ActorState::Dead,
                tracker: Tracker::new(cell.restart_of(decl)),
                restart_at: None,
                halted: false,
            });
        }
        let (tx, rx) = channel();
        Ok(Self {
            cell: cell.clone(),
            options,
            slots,
            tx,
            rx,
            estop_ns: None,
        })
    }

    /// Spawn every actor, after cleaning the stale resources an earlier run of the cell
    /// left (a cell killed whole); returns what was cleaned.
    pub fn start(&mut self) -> Result<Cleaned, SupervisorError> {
        let cleaned = clean_stale_resources(&self.cell);
        for i in 0..self.slots.len() {
            self.spawn(i)?;
        }
        Ok(cleaned)
    }

    /// The command that runs actor `i`'s program: its `args`, `--config`, `--actor`, the
    /// extra environment and, after an e-stop, the e-stop's time.
    fn command(&self, i: usize) -> Command {
        let slot = &self.slots[i];
        let mut cmd = Command::new(&slot.program);
        cmd.args(&slot.decl.args)
            .arg("--config")
            .arg(&self.options.config_path)
            .arg("--actor")
            .arg(&slot.decl.name)
            .envs(self.options.env.iter().map(|(k, v)| (k, v)));
        // std keeps the parent's signal mask in the child, and `cellctl run` blocks its
        // operator signals (`cell_bus::actor::on_signal`): an actor with SIGTERM blocked never
        // ends on a stop (iceoryx2 never sees it) and one with SIGUSR1 blocked looks as if it
        // took the e-stop's signal; every actor starts with none blocked.
        // SAFETY: between fork and exec only `pthread_sigmask`, async-signal-safe, runs (no
        // allocation, no lock). The workspace denies unsafe code; this is its one exception in
        // the cell's processes, since std offers no safe way to set a child's signal mask.
        #[allow(unsafe_code)]
        unsafe {
            use std::os::unix::process::CommandExt;
            cmd.pre_exec(|| {
                use nix::sys::signal::{SigSet, SigmaskHow, pthread_sigmask};
                pthread_sigmask(SigmaskHow::SIG_SETMASK, Some(&SigSet::empty()), None).map_err(std::io::Error::from)
            });
        }
        if let Some(ns) = self.estop_ns {
            // the successor of an actor killed (or restarted) since an e-stop does not carry
            // out a motion sent before it, which it finds in the service's history
            cmd.env(cell_bus::actor::ESTOP_ENV, ns.to_string());
        }
        cmd
    }

    fn spawn(&mut self, i: usize) -> Result<u32, SupervisorError> {
        let mut cmd = self.command(i);
        cmd.stdin(Stdio::null()).stdout(Stdio::piped());
        let slot = &mut self.slots[i];
        let mut child = cmd.spawn().map_err(|source| SupervisorError::Spawn {
            actor: slot.decl.name.clone(),
            program: slot.program.clone(),
            source,
        })?;
        slot.generation += 1;
        let (tx, generation, name) = (self.tx.clone(), slot.generation, slot.decl.name.clone());
        let stdout = child.stdout.take().expect("piped");
        std::thread::spawn(move || {
            for line in BufReader::new(stdout).lines() {
                let Ok(line) = line else { break };
                if line != format!("ready {name}") {
                    eprintln!("[{name}] {line}");
                }
                if tx.send((i, generation, line)).is_err() {
                    break;
                }
            }
        });
        let pid = child.id();
        slot.child = Some(child);
        slot.state = ActorState::Starting;
        slot.restart_at = None;
        Ok(pid)
    }

    /// Look at every actor once, without blocking: read their output (readiness), reap
    /// the dead, clean their iceoryx2 resources, apply the restart policy, and spawn the
    /// restarts that are due.
    pub fn poll(&mut self) -> Vec<Notice> {
        let mut notices = Vec::new();
        while let Ok((i, generation, line)) = self.rx.try_recv() {
            let slot = &mut self.slots[i];
            if generation == slot.generation
                && slot.state == ActorState::Starting
                && line == format!("ready {}", slot.decl.name)
            {
                slot.state = ActorState::Ready;
                notices.push(Notice::Ready {
                    actor: slot.decl.name.clone(),
                });
            }
        }
        let now = Instant::now();
        for i in 0..self.slots.len() {
            let exited = match self.slots[i].child.as_mut().map(Child::try_wait) {
                Some(Ok(Some(status))) => Some(Exit::from_status(status)),
                Some(Err(_)) => Some(Exit::Code(-1)),
                _ => None,
            };
            if let Some(exit) = exited {
                self.slots[i].child = None;
                let cleaned = clean_stale_resources(&self.cell);
                let slot = &mut self.slots[i];
                let actor = slot.decl.name.clone();
                let halted = std::mem::take(&mut slot.halted);
                notices.push(Notice::Died {
                    actor: actor.clone(),
                    exit,
                    cleaned,
                    halted,
                });
                let decision = if halted {
                    Decision::Restart(self.options.halt_restart_after)
                } else {
                    slot.tracker.on_exit(exit, now)
                };
                match decision {
                    Decision::Restart(after) => {
                        slot.state = ActorState::Restarting;
                        slot.restart_at = Some(now + after);
                        notices.push(Notice::Restarting { actor, after });
                    }
                    Decision::Leave => {
                        slot.state = ActorState::Dead;
                        notices.push(Notice::Left { actor });
                    }
                    Decision::GiveUp { restarts } => {
                        slot.state = ActorState::Dead;
                        notices.push(Notice::GaveUp { actor, restarts });
                    }
                }
            }
            if self.slots[i].restart_at.is_some_and(|t| t <= now) {
                let actor = self.slots[i].decl.name.clone();
                match self.spawn(i) {
                    Ok(pid) => notices.push(Notice::Restarted { actor, pid }),
                    Err(e) => {
                        self.slots[i].state = ActorState::Dead;
                        self.slots[i].restart_at = None;
                        notices.push(Notice::SpawnFailed {
                            actor,
                            error: e.to_string(),
                        });
                    }
                }
            }
        }
        notices
    }

    /// Poll until every actor is ready, or fail naming those that are not.
    pub fn wait_ready(&mut self, timeout: Duration) -> Result<Vec<Notice>, SupervisorError> {
        let deadline = Instant::now() + timeout;
        let mut notices = Vec::new();
        loop {
            notices.extend(self.poll());
            let waiting: Vec<String> = self
                .slots
                .iter()
                .filter(|s| s.state != ActorState::Ready)
                .map(|s| s.decl.name.clone())
                .collect();
            if waiting.is_empty() {
                return Ok(notices);
            }
            if Instant::now() >= deadline {
                return Err(SupervisorError::NotReady {
                    actors: waiting,
                    timeout,
                });
            }
            std::thread::sleep(Duration::from_millis(10));
        }
    }

    /// Every actor's state, in declaration order.
    pub fn states(&self) -> Vec<(String, ActorState)> {
        self.slots.iter().map(|s| (s.decl.name.clone(), s.state)).collect()
    }

    /// The process id of a running actor.
    pub fn pid(&self, actor: &str) -> Option<u32> {
        self.slots
            .iter()
            .find(|s| s.decl.name == actor)
            .and_then(|s| s.child.as_ref().map(Child::id))
    }

    /// SIGKILL those of `actors` that run (actors that gave no answer within their
    /// deadline: alive but hung); the next [`Supervisor::poll`] reaps them, cleans their
    /// resources and restarts them by their policy, like any other death. SIGKILL ends a
    /// stopped (SIGSTOPped) process too. Returns the names of the actors killed.
    pub fn kill_hung(&mut self, actors: &[String]) -> Vec<String> {
        let mut killed = Vec::new();
        for s in &mut self.slots {
            if !actors.contains(&s.decl.name) {
                continue;
            }
            if let Some(c) = &mut s.child
                && c.kill().is_ok()
            {
                killed.push(s.decl.name.clone());
            }
        }
        killed
    }

    /// E-stop: halt every motion at once.
    ///
    /// * The arm actors get [`cell_bus::actor::ARM_ESTOP_SIGNAL`] (SIGUSR1: they trip their
    ///   e-stop latch and send the controller's `stop`, which cuts the running move short).
    /// * An arm actor that is not running (it died and awaits its restart, or is dead and not
    ///   yet reaped) cannot take a signal, and the controller finishes the move it began: its
    ///   program is run once with [`cell_bus::actor::HALT_FLAG`] instead, which sends the
    ///   `stop` and exits (waited for up to [`HALT_TIMEOUT`]). So is it for a successor just
    ///   spawned that does not block the signal yet (it would die of it, stopping nothing), or
    ///   one dying, after it is killed. The one-shots run after every signal and kill has been
    ///   sent. No arm actor runs meanwhile, so a one-shot and a successor never number
    ///   requests side by side.
    /// * The hand actors are SIGKILLed: the serial line falls silent and the firmware's
    ///   watchdog stops the motor within `[hand] watchdog_ms` (the motor is driven by the
    ///   Arduino, which only the hand actor talks to).
    ///
    /// The actors it kills are restarted after [`Options::halt_restart_after`], whatever the
    /// restart policy and outside its budget (an e-stop is no fault), told the e-stop's time ([`cell_bus::actor::ESTOP_ENV`])
    /// so that a motion sent before it and not yet taken is not carried out; what was under
    /// way is reconciled. Returns what was done, per actor.
    pub fn halt_motion(&mut self) -> Vec<String> {
        use nix::sys::signal::kill;
        use shared::cell_graph::ActorKind;
        self.estop_ns = Some(cell_bus::actor::monotonic_ns());
        let mut done = Vec::new();
        // First every signal and kill (the hand's motor must not wait for an arm's one-shot),
        // then the one-shots, one after the other.
        let mut one_shots = Vec::new();
        for (i, s) in self.slots.iter_mut().enumerate() {
            // `try_wait` reaps a dead child; `poll` then finds the cached status
            let running = s.child.as_mut().is_some_and(|c| matches!(c.try_wait(), Ok(None)));
            let alive = s.child.as_mut().filter(|_| running);
            match (s.decl.kind, alive) {
                (ActorKind::Arm, None) => one_shots.push((i, "not running")),
                (ActorKind::Arm, Some(c)) => {
                    let pid = nix::unistd::Pid::from_raw(c.id() as i32);
                    if takes_signal(pid, cell_bus::actor::ARM_ESTOP_SIGNAL) {
                        let r = kill(pid, cell_bus::actor::ARM_ESTOP_SIGNAL);
                        done.push(format!("{}: stop sent ({r:?})", s.decl.name));
                    } else {
                        // not yet past the first lines of its `main` (the signal's default
                        // action would end it and stop nothing), or already dying
                        let _ = c.kill();
                        let _ = c.wait();
                        s.halted = true;
                        one_shots.push((i, "not taking the e-stop signal, killed"));
                    }
                }
                (ActorKind::Hand, Some(c)) => {
                    let _ = c.kill();
                    s.halted = true;
                    done.push(format!(
                        "{}: killed, the firmware's watchdog stops the motor",
                        s.decl.name
                    ));
                }
                _ => {}
            }
        }
        for (i, why) in one_shots {
            let mut cmd = self.command(i);
            cmd.arg(format!("--{}", cell_bus::actor::HALT_FLAG));
            let s = &self.slots[i];
            done.push(format!(
                "{}: {why}, {} --{}: {}",
                s.decl.name,
                s.program.file_name().unwrap_or_default().to_string_lossy(),
                cell_bus::actor::HALT_FLAG,
                run_once(cmd, HALT_TIMEOUT)
            ));
        }
        done
    }

    /// Stop every actor: SIGTERM, up to `grace` for them to exit, then SIGKILL; every
    /// process is reaped and the cell's dead nodes cleaned. Returns the exits.
    pub fn stop(&mut self, grace: Duration) -> Vec<(String, Exit)> {
        for s in &mut self.slots {
            s.restart_at = None;
            if let Some(c) = &s.child {
                let _ = nix::sys::signal::kill(
                    nix::unistd::Pid::from_raw(c.id() as i32),
                    nix::sys::signal::Signal::SIGTERM,
                );
            }
        }
        let deadline = Instant::now() + grace;
        let mut exits = Vec::new();
        for s in &mut self.slots {
            let Some(mut c) = s.child.take() else { continue };
            let (status, _) = wait_or_kill(&mut c, deadline);
            s.state = ActorState::Dead;
            exits.push((s.decl.name.clone(), status.map_or(Exit::Code(-1), Exit::from_status)));
        }
        clean_stale_resources(&self.cell);
        exits
    }
}

impl Drop for Supervisor {
    fn drop(&mut self) {
        for s in &mut self.slots {
            if let Some(mut c) = s.child.take() {
                let _ = c.kill();
                let _ = c.wait();
            }
        }
    }
}

impl Notice {
    /// The journal event that records this notice, if it is a state change of the cell
    /// (an actor's death or its giving up; readiness and restarts are not, nor the kills of
    /// an e-stop, which the operator's e-stop records).
    pub fn event(&self) -> Option<shared::journal::Event> {
        use shared::journal::{Event, FaultKind};
        let message = match self {
            Notice::Died { halted: true, .. } => return None,
            Notice::Died {
                actor, exit, cleaned, ..
            } => {
                format!("actor {actor} {exit}; {cleaned}")
            }
            Notice::GaveUp { actor, restarts } => {
                format!("actor {actor} given up after {restarts} restarts within the window")
            }
            Notice::SpawnFailed { actor, error } => format!("actor {actor} could not be restarted: {error}"),
            Notice::Ready { .. } | Notice::Restarting { .. } | Notice::Restarted { .. } | Notice::Left { .. } => {
                return None;
            }
        };
        Some(Event::Fault {
            fault: FaultKind::ActorDead,
            message,
            measured: None,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use shared::journal::{Event, FaultKind};

    #[test]
    fn deaths_become_actor_dead_faults_and_readiness_and_estop_kills_do_not() {
        let died = |halted| Notice::Died {
            actor: "planner".into(),
            exit: Exit::Signal(9),
            cleaned: Cleaned {
                nodes: 1,
                abandoned_services: vec![],
            },
            halted,
        };
        assert_eq!(died(true).event(), None, "an e-stop's kill is no fault");
        match died(false).event() {
            Some(Event::Fault {
                fault: FaultKind::ActorDead,
                message,
                measured: None,
            }) => assert_eq!(
                message,
                "actor planner was killed by signal 9; 1 dead iceoryx2 node(s) cleaned"
            ),
            other => panic!("{other:?}"),
        }
        assert!(
            Notice::Ready {
                actor: "planner".into()
            }
            .event()
            .is_none()
        );
    }
}
