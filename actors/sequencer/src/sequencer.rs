//! [`Sequencer`]: carries out the journal's next action over the bus and journals the
//! outcome, one action per [`Sequencer::step`].

use crate::deadline::Deadlines;
use crate::ports::Ports;
use anyhow::{Context, Result, bail};
use cell_bus::messages::{
    ConfigMsg, ExecuteAck, ExecuteRequest, GraspMsg, InstructionMsg, ObserveRequest, PlanRequest, PolygonMsg,
    exec_command, exec_status, grasp_phase, method, plan_status, text,
};
use cell_bus::{Input, Output};
use journal_store::JournalStore;
use shared::journal::{CellState, Event, FaultKind, GraspPhase, NextAction, OperatorCommand, Stage};
use shared::{HandConfig, HandSpec, Instruction, simulate};
use std::path::PathBuf;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};
use supervisor::{ActorState, Notice, Supervisor};

/// Faults within one job after which it fails.
pub const MAX_FAULTS_PER_JOB: u32 = 5;

/// Who runs the actors: [`Supervisor`] for processes; [`Unsupervised`] when they run
/// elsewhere (threads of a test).
pub trait Supervision {
    /// Reap, clean, restart; what happened since the last poll.
    fn poll(&mut self) -> Vec<Notice>;
    /// Every actor's state.
    fn states(&self) -> Vec<(String, ActorState)>;
    /// E-stop: halt every motion at once; what was done, per actor.
    fn halt(&mut self) -> Vec<String>;
    /// Kill those of `actors` that run (hung: no answer within the deadline), to be
    /// restarted; the names killed.
    fn kill_hung(&mut self, actors: &[String]) -> Vec<String>;
}

impl Supervision for Supervisor {
    fn poll(&mut self) -> Vec<Notice> {
        Supervisor::poll(self)
    }
    fn states(&self) -> Vec<(String, ActorState)> {
        Supervisor::states(self)
    }
    fn halt(&mut self) -> Vec<String> {
        self.halt_motion()
    }
    fn kill_hung(&mut self, actors: &[String]) -> Vec<String> {
        Supervisor::kill_hung(self, actors)
    }
}

/// No supervised processes: the actors run elsewhere and report nothing.
pub struct Unsupervised;

impl Supervision for Unsupervised {
    fn poll(&mut self) -> Vec<Notice> {
        Vec::new()
    }
    fn states(&self) -> Vec<(String, ActorState)> {
        Vec::new()
    }
    fn halt(&mut self) -> Vec<String> {
        Vec::new()
    }
    fn kill_hung(&mut self, _actors: &[String]) -> Vec<String> {
        Vec::new()
    }
}

/// How the sequencer works.
pub struct Options {
    /// The hand (the validator checks every procedure against it).
    pub hand: HandSpec,
    /// Planning method of the adjustment procedures ([`method`]).
    pub method: u32,
    /// Longest wait for every actor to be ready at the start ([`Sequencer::run`]).
    pub ready_timeout: Duration,
    /// Longest wait for one answer (a motion, a grasp search).
    pub answer_timeout: Duration,
    /// The shorter waits of an adjustment step (from the time model), a measurement and a
    /// computation ([`Deadlines`]); never past `answer_timeout`.
    pub deadlines: Deadlines,
    /// Raised by SIGINT/SIGTERM: finish the instruction under way, then stop.
    pub stop: Arc<AtomicBool>,
    /// Raised by `cellctl estop` (SIGUSR1): journal the e-stop and halt every motion
    /// at once; nothing moves until a resume.
    pub estop: Arc<AtomicBool>,
    /// Raised by `cellctl resume` (SIGUSR2): the only way out of an e-stop.
    pub resume: Arc<AtomicBool>,
    /// How far at most the hand closes onto the object from the grasp's target
    /// configuration, mm (`[arm] grasp_open_mm`); less when a digit's lower limit is
    /// nearer.
    pub grasp_close_mm: f64,
    /// The planner's snap, mm ([`planner::PlanOptions::snap_mm`], half a motor step in a
    /// cell): a procedure is checked against the target as the planner snaps it
    /// ([`planner::snap_target`]), a finger whose relative error no turn can correct left
    /// where it is.
    pub snap_mm: f64,
    /// Where to write the actors' states for `cellctl status` (none: not written).
    pub actors_file: Option<PathBuf>,
}

/// One step of the cell, for the operator: what the sequencer does, with the fold
/// (job, stage, step k of K) it does it in.
pub struct Progress<'a> {
    /// Seconds since the sequencer started.
    pub elapsed_s: f64,
    /// The fold of the journal.
    pub state: &'a CellState,
    /// What happens.
    pub message: &'a str,
}

/// Which request port of [`Ports`].
type RequestPort = fn(&Ports) -> &Output<ExecuteRequest>;
/// Which acknowledgement port of [`Ports`].
type AckPort = fn(&Ports) -> &Input<ExecuteAck>;

/// The request for step `step` (its `instruction`, with the journal's belief before it)
/// under request number `seq`: `command` carries it out or measures what it did.
fn step_request(
    seq: u64,
    job: u64,
    step: usize,
    instruction: Instruction,
    command: u32,
    believed: &HandConfig,
    pressed: Option<usize>,
) -> Result<ExecuteRequest> {
    Ok(ExecuteRequest {
        seq,
        job,
        step: step as u32,
        instruction: InstructionMsg::from(instruction),
        command,
        believed: ConfigMsg::try_from(believed)?,
        pressed: pressed.unwrap_or(0) as u32,
        ..ExecuteRequest::default()
    })
}

/// Waits in a row that may end with hung actors killed before the cell stops: a
/// restarted actor that again gives no answer is not hung but cannot do what is asked
/// within the answer timeout (or is restarted into the same hang), and killing it again
/// would loop for ever.
pub const MAX_HANGS_IN_A_ROW: u32 = 3;

/// Why waiting for an answer ended without one.
enum Wait {
    /// No answer in time, and no actor to blame runs (nothing was killed).
    Timeout,
    /// No answer in time: the actors that answer were alive but silent (hung); they were
    /// killed, journaled, and the supervisor restarts them. Ask again once they are back.
    Hung,
    /// An actor died meanwhile (its answer may never come): ask again once it is back.
    Died,
    /// A stop or an e-stop was asked for.
    Stopped,
}

/// How the sequencer opens its ports, once every actor is ready: the actors create the
/// services they answer on, and an open beside a creation still under way fails when the
/// creation takes more than iceoryx2's creation timeout (a loaded disk's fsync, or an actor
/// killed in the middle, docs/cell.md), which would end the cell.
pub type OpenPorts = Box<dyn FnOnce() -> Result<Ports>>;

/// The sequencer: the journal, the actors' supervision and the ports. See the crate
/// documentation.
pub struct Sequencer<S: Supervision> {
    journal: JournalStore,
    sup: S,
    /// Open once every actor is ready ([`Sequencer::open_ports`]).
    ports: Option<Ports>,
    /// How to open them, until they are.
    open_ports: Option<OpenPorts>,
    opts: Options,
    next_id: u64,
    started: Instant,
    job_faults: u32,
    /// Waits in a row that ended with hung actors killed ([`MAX_HANGS_IN_A_ROW`]).
    hangs_in_a_row: u32,
    /// When each ready actor last sent its heartbeat (or became ready).
    last_beat: std::collections::HashMap<String, Instant>,
    /// The actors' states last written to [`Options::actors_file`] (JSON).
    actors_written: String,
    progress: Box<dyn FnMut(&Progress<'_>)>,
}

impl<S: Supervision> Sequencer<S> {
    /// A sequencer over an open journal, the actors' supervision and the ports;
    /// `progress` is called with every step the cell takes (the operator's view).
    pub fn new(
        journal: JournalStore,
        sup: S,
        open_ports: OpenPorts,
        opts: Options,
        progress: Box<dyn FnMut(&Progress<'_>)>,
    ) -> Self {
        Self {
            journal,
            sup,
            ports: None,
            open_ports: Some(open_ports),
            opts,
            // request ids of earlier runs must not match: start from the clock
            next_id: std::time::SystemTime::now()
                .duration_since(std::time::UNIX_EPOCH)
                .map_or(1, |d| d.as_nanos() as u64),
            started: Instant::now(),
            job_faults: 0,
            hangs_in_a_row: 0,
            last_beat: Default::default(),
            actors_written: String::new(),
            progress,
        }
    }

    /// The journal.
    pub fn journal(&self) -> &JournalStore {
        &self.journal
    }

    /// The stop flag (raised by SIGINT/SIGTERM in `cellctl run`).
    pub fn stop_flag(&self) -> &Arc<AtomicBool> {
        &self.opts.stop
    }

    /// The supervision.
    pub fn supervision(&mut self) -> &mut S {
        &mut self.sup
    }

    /// Once every actor is ready (`await_ready`: an e-stop meanwhile is
    /// carried out, a stop ends the wait), carry out the journal's next actions until there
    /// is nothing left to do or a stop was asked for; a stop is journaled (`operator stop`).
    pub fn run(&mut self) -> Result<()> {
        if self.await_ready()? {
            self.report("every actor is ready");
            while self.step()? {}
        }
        if self.opts.stop.load(Ordering::Relaxed) {
            self.append(Event::Operator {
                command: OperatorCommand::Stop,
            })?;
            self.report("stopped by the operator (journaled)");
        }
        Ok(())
    }

    /// Wait up to [`Options::ready_timeout`] for every actor to be ready, supervising (a
    /// death is journaled) and answering the operator meanwhile: an e-stop is journaled and
    /// halts every motion at once (an arm controller may still run a move a crashed cell's
    /// arm actor began; an arm actor not yet taking the e-stop's signal is killed and its
    /// program halts the controller, [`Supervisor::halt_motion`]), a stop ends the wait.
    /// Whether every actor is ready; after the wait (from the last e-stop, if one came), or
    /// as soon as an actor is down for good, an error naming them.
    fn await_ready(&mut self) -> Result<bool> {
        let mut deadline = Instant::now() + self.opts.ready_timeout;
        loop {
            self.supervise()?;
            if self.estop()? {
                // the actors it killed restart later: the wait starts again
                deadline = Instant::now() + self.opts.ready_timeout;
            }
            if self.opts.stop.load(Ordering::Relaxed) {
                return Ok(false);
            }
            let states = self.sup.states();
            let named = |want: fn(ActorState) -> bool| -> Vec<String> {
                states
                    .iter()
                    .filter(|(_, s)| want(*s))
                    .map(|(a, _)| a.clone())
                    .collect()
            };
            let down = named(|s| s == ActorState::Dead);
            if !down.is_empty() {
                bail!(
                    "the cell cannot start: actor(s) {down:?} down, not to be restarted (their restart policy, or a failed restart)"
                );
            }
            let waiting = named(|s| s != ActorState::Ready);
            if waiting.is_empty() {
                return Ok(true);
            }
            if Instant::now() >= deadline {
                bail!(supervisor::SupervisorError::NotReady {
                    actors: waiting,
                    timeout: self.opts.ready_timeout,
                });
            }
            std::thread::sleep(Duration::from_millis(20));
        }
    }

    /// The ports, opened at the first step ([`Sequencer::open_ports`]).
    fn ports(&self) -> &Ports {
        self.ports.as_ref().expect("the ports are opened before the first step")
    }

    /// Open the ports if they are not yet (the first step, once every actor is ready).
    fn open_ports(&mut self) -> Result<()> {
        if let Some(open) = self.open_ports.take() {
            self.ports = Some(open().context("opening the sequencer's ports")?);
        }
        Ok(())
    }

    /// Journal an event; its record number.
    pub fn append(&mut self, e: Event) -> Result<u64> {
        let r = self
            .journal
            .append(e.clone())
            .with_context(|| format!("journaling {}", e.kind()))?;
        Ok(r.seq)
    }

    /// The fold of the journal.
    pub fn state(&self) -> &CellState {
        self.journal.state()
    }

    fn request_id(&mut self) -> u64 {
        self.next_id += 1;
        self.next_id
    }

    /// Poll the supervision: journal deaths, write the actors' states. Returns whether
    /// an actor died.
    pub fn supervise(&mut self) -> Result<bool> {
        let mut died = false;
        for n in self.sup.poll() {
            // journaled first: a death, a give-up, a failed restart
            if let Some(fault) = n.event() {
                self.append(fault)?;
            }
            match &n {
                Notice::Died {
                    actor,
                    exit,
                    cleaned,
                    halted,
                } => {
                    died = true;
                    let by = if *halted { ", killed by the e-stop" } else { "" };
                    eprintln!("cell: actor {actor} died ({exit:?}{by}); {cleaned}");
                }
                Notice::GaveUp { actor, restarts } => {
                    bail!("actor {actor} given up after {restarts} restarts within the window")
                }
                Notice::Restarted { actor, pid } => eprintln!("cell: actor {actor} restarted (pid {pid})"),
                Notice::SpawnFailed { actor, error } => {
                    eprintln!("cell: actor {actor} could not be restarted: {error}")
                }
                Notice::Left { actor } => eprintln!("cell: actor {actor} left down by its restart policy"),
                Notice::Ready { .. } | Notice::Restarting { .. } => {}
            }
        }
        let states: serde_json::Map<String, serde_json::Value> = self
            .sup
            .states()
            .into_iter()
            .map(|(a, s)| (a, s.as_str().into()))
            .collect();
        let states = serde_json::Value::Object(states).to_string();
        if let Some(path) = &self.opts.actors_file
            && states != self.actors_written
        {
            // written when they change (the waits supervise every 20 to 100 ms)
            let tmp = path.with_extension("tmp");
            if std::fs::write(&tmp, &states).is_ok() && std::fs::rename(&tmp, path).is_ok() {
                self.actors_written = states;
            }
        }
        Ok(died)
    }

    /// Wait for the answer on `input` that `accept` recognises, supervising meanwhile, at
    /// most `timeout` (and never past the answer timeout): then the answerers are killed as
    /// hung ([`Sequencer::kill_hung`]).
    fn wait<M: cell_bus::CellMessage + Clone>(
        &mut self,
        which: fn(&Ports) -> &Input<M>,
        accept: impl Fn(&M) -> bool,
        stoppable: bool,
        timeout: Duration,
    ) -> Result<Result<M, Wait>> {
        let timeout = timeout.min(self.opts.answer_timeout);
        let deadline = Instant::now() + timeout;
        loop {
            while let Some(m) = which(self.ports()).take()? {
                if accept(&m) {
                    self.hangs_in_a_row = 0;
                    return Ok(Ok(m));
                }
            }
            // a restarted actor's input is connected only when a sender looks: a request
            // sent while it was down reaches it now (from the service's history)
            self.ports().update_connections()?;
            if self.estop()? {
                // the motion under way was halted: its step stays in flight, reconciled on resume
                return Ok(Err(Wait::Stopped));
            }
            if stoppable && self.opts.stop.load(Ordering::Relaxed) {
                return Ok(Err(Wait::Stopped));
            }
            if Instant::now() >= deadline {
                return self.kill_hung(self.ports().answerers(which(self.ports())).to_vec(), timeout);
            }
            let _ = which(self.ports())
                .listener()
                .timed_wait(|_| {}, Duration::from_millis(100));
            if self.supervise()? {
                // an actor died: its answer may never come; the caller goes on from the journal
                return Ok(Err(Wait::Died));
            }
            let waited_on = self.ports().answerers(which(self.ports())).to_vec();
            self.watch_heartbeats(&waited_on)?;
        }
    }

    /// Wait for the answer of a computation (photograph and polygon, grasp search, plan) that
    /// `accept` recognises: stoppable, at most the compute deadline ([`Deadlines::of_compute`]).
    fn wait_computed<M: cell_bus::CellMessage + Clone>(
        &mut self,
        which: fn(&Ports) -> &Input<M>,
        accept: impl Fn(&M) -> bool,
    ) -> Result<Result<M, Wait>> {
        let timeout = self.opts.deadlines.of_compute();
        self.wait(which, accept, true, timeout)
    }

    /// Wait for the measurement answering request `seq` on `ack`: a measurement moves
    /// nothing and gets the step deadline's margin ([`Deadlines::of_measure`]).
    fn wait_measured(&mut self, ack: AckPort, seq: u64) -> Result<Result<ExecuteAck, Wait>> {
        let timeout = self.opts.deadlines.of_measure();
        self.wait(ack, |a| a.answers(seq, exec_command::MEASURE), false, timeout)
    }

    /// Kill the ready actors, other than `waited_on`, that sent no heartbeat for
    /// `[cell] heartbeat_timeout_s`: a loop that no longer comes round is hung even when
    /// nothing is asked of the actor (an answer timeout would find it only when it is next
    /// asked). The actors the cell waits on are left to the answer timeout: they may be
    /// busy with a long motion. Each kill is journaled as an `actor_hung` fault; the
    /// supervisor restarts the actor by its policy, and its successor gets a whole timeout
    /// from when it is ready.
    fn watch_heartbeats(&mut self, waited_on: &[String]) -> Result<()> {
        let now = Instant::now();
        for actor in self.ports().heartbeats.drain()? {
            self.last_beat.insert(actor, now);
        }
        let timeout = self.ports().heartbeat_timeout;
        let mut silent = Vec::new();
        for (actor, state) in self.sup.states() {
            let last = *self.last_beat.entry(actor.clone()).or_insert(now);
            if state != ActorState::Ready {
                self.last_beat.insert(actor, now);
            } else if !waited_on.contains(&actor) && now.duration_since(last) > timeout {
                silent.push(actor);
            }
        }
        if silent.is_empty() {
            return Ok(());
        }
        for actor in self.sup.kill_hung(&silent) {
            self.last_beat.insert(actor.clone(), now);
            self.journal_hung(format!(
                "actor {actor} sent no heartbeat for {timeout:?} while the cell was not waiting on it: killed, to be restarted"
            ))?;
        }
        Ok(())
    }

    /// Say on standard error and journal, as an `actor_hung` fault, that an actor was
    /// killed as hung.
    fn journal_hung(&mut self, message: String) -> Result<()> {
        eprintln!("cell: {message}");
        self.append(Event::Fault {
            fault: FaultKind::ActorHung,
            message,
            measured: None,
        })?;
        Ok(())
    }

    /// No answer came within `timeout` from `actors`: kill the running ones (alive
    /// and silent: hung; a slow one is killed too, the deadline being the longest an
    /// answer may take), journal each as a fault, and say which [`Wait`] it was.
    fn kill_hung<M>(&mut self, actors: Vec<String>, timeout: Duration) -> Result<Result<M, Wait>> {
        let killed = self.sup.kill_hung(&actors);
        if !killed.is_empty() {
            self.hangs_in_a_row += 1;
        }
        for actor in &killed {
            self.journal_hung(format!(
                "actor {actor} gave no answer within {timeout:.1?}: killed, to be restarted"
            ))?;
        }
        if self.hangs_in_a_row >= MAX_HANGS_IN_A_ROW {
            bail!(
                "no answer from {} {} times in a row (the last wait {timeout:.1?}): the cell stops; the journal resumes it",
                killed.join(", "),
                self.hangs_in_a_row,
            );
        }
        Ok(Err(if killed.is_empty() { Wait::Timeout } else { Wait::Hung }))
    }

    fn report(&mut self, what: &str) {
        let p = Progress {
            elapsed_s: self.started.elapsed().as_secs_f64(),
            state: self.journal.state(),
            message: what,
        };
        (self.progress)(&p);
    }

    fn believed(&self) -> (HandConfig, Option<usize>) {
        let s = self.state();
        (
            s.hand.config.clone().unwrap_or_else(|| HandConfig::new(vec![], vec![])),
            s.hand.pressed,
        )
    }

    /// The journal record number of the last `instruction_started` or `grasp_started`
    /// (the request number sent with it).
    fn started_seq(&self) -> Result<u64> {
        let mut k = self.state().last_seq;
        while k > 0 {
            if let Some(r) = self.journal.get(k)?
                && matches!(r.event, Event::InstructionStarted { .. } | Event::GraspStarted { .. })
            {
                return Ok(k);
            }
            k -= 1;
        }
        bail!("the journal has no instruction_started or grasp_started record")
    }

    fn device(&self, i: &Instruction) -> (RequestPort, AckPort) {
        match i {
            Instruction::Turn { .. } => (|p| &p.hand_req, |p| &p.hand_ack),
            _ => (|p| &p.arm_req, |p| &p.arm_ack),
        }
    }

    fn fail_job(&mut self, job: u64, reason: String) -> Result<()> {
        self.report(&format!("FAILED: {reason}"));
        self.append(Event::JobFailed { job, reason })?;
        Ok(())
    }

    /// An e-stop asked for (the flag) is journaled first, then every motion halted.
    /// Returns whether it happened now (a wait for a motion's answer ends then; a
    /// measurement, which moves nothing, is still waited for while e-stopped).
    fn estop(&mut self) -> Result<bool> {
        let now = self.opts.estop.swap(false, Ordering::Relaxed) && !self.state().estopped;
        if now {
            self.append(Event::Operator {
                command: OperatorCommand::Estop,
            })?;
            let halted = self.sup.halt();
            self.report(&format!(
                "E-STOP (journaled): {}; `cellctl resume` to go on",
                if halted.is_empty() {
                    "nothing to halt".into()
                } else {
                    halted.join("; ")
                }
            ));
        }
        Ok(now)
    }

    /// E-stopped: wait for a resume (journaled, then the fold reconciles whatever was
    /// under way) or a stop. Returns whether to go on.
    fn await_resume(&mut self) -> Result<bool> {
        self.report("e-stopped: waiting for `cellctl resume`");
        loop {
            if self.opts.resume.swap(false, Ordering::Relaxed) {
                self.append(Event::Operator {
                    command: OperatorCommand::Resume,
                })?;
                self.report("resumed by the operator (journaled)");
                return Ok(true);
            }
            if self.opts.stop.load(Ordering::Relaxed) {
                return Ok(false);
            }
            std::thread::sleep(Duration::from_millis(50));
            self.supervise()?;
        }
    }

    /// One action; `Ok(false)` when there is nothing left to do (or a stop was asked).
    pub fn step(&mut self) -> Result<bool> {
        self.open_ports()?;
        self.supervise()?;
        self.estop()?;
        if !self.state().estopped && self.opts.resume.swap(false, Ordering::Relaxed) {
            self.report("resume asked for, but the cell is not e-stopped: ignored");
        }
        let action = self.state().next_action();
        let stopping = self.opts.stop.load(Ordering::Relaxed);
        if stopping && !matches!(action, NextAction::Reconcile { .. }) {
            return Ok(false);
        }
        match action {
            NextAction::Idle => return Ok(false),
            NextAction::AwaitResume => return self.await_resume(),
            NextAction::AwaitRun => {
                self.append(Event::Operator {
                    command: OperatorCommand::Run,
                })?;
            }
            NextAction::Home { reason } => {
                self.report(&format!("homing the hand ({reason})"));
                // the record's number is the request's (as an instruction's): a restarted
                // hand actor handed the request again from the history ignores it
                let seq = self.append(Event::HomingStarted { reason: reason.into() })?;
                let (q, _) = self.believed();
                let digits = self.opts.hand.digits();
                let req = ExecuteRequest {
                    seq,
                    command: exec_command::HOME,
                    believed: ConfigMsg {
                        digits: digits as u32,
                        ..ConfigMsg::try_from(&q).unwrap_or_default()
                    },
                    ..ExecuteRequest::default()
                };
                self.ports().hand_req.send(req)?;
                match self.wait(
                    |p| &p.hand_ack,
                    |a| a.answers(seq, exec_command::HOME),
                    false,
                    self.opts.answer_timeout,
                )? {
                    Ok(a) if a.status == exec_status::DONE && a.has_measured => {
                        let m = a.measured.to_config();
                        self.report(&format!("homed: {}", m));
                        self.append(Event::HomingDone { measured: m })?;
                    }
                    Ok(a) => bail!("homing failed: {}", a.detail),
                    // the hand actor died or hung (killed): homing is under way in the
                    // journal, and asked again
                    Err(Wait::Died | Wait::Hung | Wait::Stopped) => return Ok(true),
                    Err(Wait::Timeout) => {
                        bail!("homing: no answer from the hand within {:?}", self.opts.answer_timeout)
                    }
                }
            }
            NextAction::StartJob { job } => {
                self.job_faults = 0;
                self.append(Event::JobStarted { job })?;
                self.report("started");
            }
            NextAction::Observe { job } | NextAction::Polygonize { job, .. } => {
                let object = self.state().job.as_ref().map(|j| j.object.clone()).unwrap_or_default();
                self.report("observe");
                let id = self.request_id();
                self.ports().observe.send(ObserveRequest {
                    request_id: id,
                    job,
                    object: text(&object),
                })?;
                let p = match self.wait_computed(|p| &p.polygon, |m| m.request_id == id)? {
                    Ok(p) => p,
                    Err(Wait::Stopped) => return Ok(false),
                    // the actor died or hung (killed): the fold is unchanged, the next
                    // step asks again
                    Err(Wait::Died | Wait::Hung) => return Ok(true),
                    Err(Wait::Timeout) => {
                        self.fail_job(job, "no polygon from the camera and polygon actors".into())?;
                        return Ok(true);
                    }
                };
                if self.state().job.as_ref().is_some_and(|j| j.stage == Stage::Observe) {
                    self.append(Event::FrameUsed {
                        job,
                        frame: format!("{object}.png (frame {})", p.frame_id),
                        width_px: p.frame_width_px,
                        height_px: p.frame_height_px,
                    })?;
                }
                if p.status != 0 {
                    self.fail_job(job, format!("polygon: {}", p.error))?;
                    return Ok(true);
                }
                let vertices_mm: Vec<[f64; 2]> = p.vertices_mm.iter().copied().collect();
                self.report(&format!("polygon: {} vertices", vertices_mm.len()));
                self.append(Event::PolygonFound { job, vertices_mm })?;
            }
            NextAction::ChooseGrasp { job, polygon_mm } => {
                self.report("grasp search");
                let (q, _) = self.believed();
                let id = self.request_id();
                let mut req = PolygonMsg {
                    request_id: id,
                    job,
                    current: ConfigMsg::try_from(&q)?,
                    ..PolygonMsg::default()
                };
                for v in &polygon_mm {
                    use iceoryx2_bb_container::vector::Vector;
                    if req.vertices_mm.push(*v).is_err() {
                        bail!(
                            "the polygon has more than {} vertices",
                            cell_bus::messages::MAX_VERTICES
                        );
                    }
                }
                self.ports().grasp_req.send(req)?;
                let g = match self.wait_computed(|p| &p.grasp, |m| m.request_id == id)? {
                    Ok(g) => g,
                    Err(Wait::Stopped) => return Ok(false),
                    // the actor died or hung (killed): the fold is unchanged, the next
                    // step asks again
                    Err(Wait::Died | Wait::Hung) => return Ok(true),
                    Err(Wait::Timeout) => {
                        self.fail_job(job, "no answer from the grasp search".into())?;
                        return Ok(true);
                    }
                };
                if g.status != 0 {
                    self.fail_job(job, format!("grasp: {}", g.error))?;
                    return Ok(true);
                }
                let target = g.target.to_config();
                self.report(&format!(
                    "grasp: quality {:.4}, fingertip set {}, target {}",
                    g.quality, g.fingertip_set, target
                ));
                self.append(Event::GraspChosen {
                    job,
                    target,
                    quality: g.quality,
                    centre_mm: Some(g.centre_mm),
                    yaw_deg: Some(g.yaw_deg),
                    fingertip_set: Some(g.fingertip_set.to_string()),
                })?;
            }
            NextAction::Plan {
                job,
                from,
                pressed,
                target,
                replan,
            } => {
                self.report(&format!(
                    "{} from the measured configuration {}",
                    if replan { "replan the rest" } else { "plan" },
                    from
                ));
                let id = self.request_id();
                self.ports().plan_req.send(PlanRequest {
                    request_id: id,
                    job,
                    method: self.opts.method,
                    pressed: pressed.unwrap_or(0) as u32,
                    start: ConfigMsg::try_from(&from)?,
                    target: ConfigMsg::try_from(&target)?,
                })?;
                let p = match self.wait_computed(|p| &p.plan, |m| m.request_id == id)? {
                    Ok(p) => p,
                    Err(Wait::Stopped) => return Ok(false),
                    // the actor died or hung (killed): the fold is unchanged, the next
                    // step asks again
                    Err(Wait::Died | Wait::Hung) => return Ok(true),
                    Err(Wait::Timeout) => {
                        self.fail_job(job, "no answer from the planner".into())?;
                        return Ok(true);
                    }
                };
                if p.status != plan_status::OK {
                    self.fail_job(job, format!("planner: {}", p.error))?;
                    return Ok(true);
                }
                let steps = p.to_instructions()?;
                // a finger still pressed is released first; the validator starts unpressed
                let rest = match (pressed, steps.first()) {
                    (Some(f), Some(Instruction::Release { finger })) if *finger == f => &steps[1..],
                    _ => &steps[..],
                };
                let snapped = planner::snap_target(&self.opts.hand, &from, &target, self.opts.snap_mm);
                if let Err(e) = simulate(&self.opts.hand, &from, rest, Some(&snapped)) {
                    self.fail_job(job, format!("the planner's procedure does not validate: {e}"))?;
                    return Ok(true);
                }
                self.report(&format!(
                    "procedure: {} instructions ({} moves, {} presses, {:.1} s modelled)",
                    steps.len(),
                    p.moves,
                    p.presses,
                    p.time_s
                ));
                let m = match self.opts.method {
                    method::PAPER => "paper",
                    method::TIME => "time",
                    _ => "exact",
                };
                self.append(Event::PlanMade {
                    job,
                    method: m.into(),
                    start: from,
                    instructions: steps,
                })?;
            }
            NextAction::Execute {
                job,
                step,
                steps,
                instruction,
                believed,
            } => {
                let pressed = self.state().hand.pressed;
                self.report(&format!("adjust step {step} of {steps}: {instruction:?}"));
                // write-ahead: durable before the instruction is sent
                let seq = self.append(Event::InstructionStarted { job, step, instruction })?;
                let (out, ack) = self.device(&instruction);
                let req = step_request(
                    seq,
                    job,
                    step,
                    instruction,
                    exec_command::INSTRUCTION,
                    &believed,
                    pressed,
                )?;
                out(self.ports()).send(req)?;
                let timeout = self.opts.deadlines.of_step(&believed.theta_deg, &instruction);
                // not stoppable: an instruction is never cut in half by a stop
                match self.wait(ack, |a| a.answers(seq, exec_command::INSTRUCTION), false, timeout)? {
                    Ok(a) if a.status == exec_status::DONE && a.has_measured => {
                        self.append(Event::InstructionDone {
                            job,
                            step,
                            measured: a.measured.to_config(),
                        })?;
                    }
                    Ok(a) => self.after_fault(job, step, &believed, pressed, &a)?,
                    // the actor died or hangs: the next action is its reconciliation
                    Err(_) => self.report(&format!("step {step}: no acknowledgement; reconciling")),
                }
            }
            NextAction::Reconcile {
                job,
                step,
                instruction,
                believed,
                pressed,
            } => {
                let seq = self.started_seq()?;
                self.report(&format!(
                    "reconcile step {step} ({instruction:?}), started and not done, with the measured state"
                ));
                let (out, ack) = self.device(&instruction);
                // acknowledgements still queued (a halted move's, or the history a new
                // node is handed) carry the same number: they must not pass for the answer
                while ack(self.ports()).take()?.is_some() {}
                let req = step_request(seq, job, step, instruction, exec_command::MEASURE, &believed, pressed)?;
                out(self.ports()).send(req)?;
                match self.wait_measured(ack, seq)? {
                    Ok(a) if a.status == exec_status::DONE && a.has_measured => {
                        let executed = a.detail.as_bytes_const() == b"executed";
                        let measured = a.measured.to_config();
                        self.report(&format!("step {step} {}: measured {}", a.detail, measured));
                        self.append(Event::InstructionReconciled {
                            job,
                            step,
                            executed,
                            measured,
                            pressed: (a.pressed != 0).then_some(a.pressed as usize),
                        })?;
                    }
                    Ok(a) => {
                        // the hand was reset (or the arm is lost): the configuration is unknown
                        self.append(Event::InstructionReconciled {
                            job,
                            step,
                            executed: false,
                            measured: believed,
                            pressed,
                        })?;
                        self.append(Event::Fault {
                            fault: FaultKind::HandReset,
                            message: format!("reconciling step {step}: {}", a.detail),
                            measured: None,
                        })?;
                    }
                    Err(_) => self.report(&format!("step {step}: no measurement yet; trying again")),
                }
            }
            NextAction::GraspMotion { job, phase, resume } => return self.grasp_motion(job, phase, resume),
            NextAction::FinishJob { job } => {
                self.report("delivered at the drop-off; job done");
                self.append(Event::JobDone { job })?;
            }
        }
        Ok(true)
    }

    /// One phase of the grasp motion (report §V), write-ahead like an instruction:
    /// `grasp_started` is durable before the request goes to the arm (approach, carry,
    /// retreat) or the hand (close, open); `grasp_done` carries the hand's measured
    /// configuration. A phase interrupted (crash, e-stop, no answer) is sent again with
    /// [`exec_command::GRASP_RESUME`] under its own request number: the arm goes on from
    /// the pose it is at, the hand (measured first) to the phase's absolute extension.
    fn grasp_motion(&mut self, job: u64, phase: GraspPhase, resume: bool) -> Result<bool> {
        let j = self.state().job.clone().context("a grasp motion without a job")?;
        let missing = |what: &str| format!("the grasp motion needs {what}, which the journal does not have");
        let (Some(centre), Some(yaw), Some(target)) = (j.grasp_centre_mm, j.grasp_yaw_deg, j.target.clone()) else {
            self.fail_job(job, missing("the grasp's centre and yaw"))?;
            return Ok(true);
        };
        let Some(height) = j.object_height_mm else {
            self.fail_job(
                job,
                missing("the object's height (`object_height_m` in the objects folder's objects.json)"),
            )?;
            return Ok(true);
        };
        let (mut believed, pressed) = self.believed();
        if let Some(f) = pressed {
            self.fail_job(job, format!("finger {f} is still pressed: the hand cannot grasp"))?;
            return Ok(true);
        }
        // Close as far as `[arm] grasp_open_mm`, but never so far that a digit would pass
        // its lower limit if nothing were there (the fingertips stop at contact anyway;
        // the vision outline, a perspective silhouette, is larger than the footprint).
        let room = (0..target.d_mm.len())
            .map(|k| target.d_mm[k] - self.opts.hand.limits(k).lo_mm)
            .fold(f64::INFINITY, f64::min);
        let close_mm = self.opts.grasp_close_mm.min(room - 0.05).max(0.0);
        let hand = phase.is_hand();
        let (out, ack): (RequestPort, AckPort) = if hand {
            (|p| &p.hand_req, |p| &p.hand_ack)
        } else {
            (|p| &p.arm_req, |p| &p.arm_ack)
        };
        let seq = if resume {
            self.started_seq()?
        } else {
            self.append(Event::GraspStarted { job, phase })?
        };
        self.report(&format!(
            "grasp motion: {phase:?}{}",
            if resume {
                " (again, from where the devices are)"
            } else {
                ""
            }
        ));
        let mut g = GraspMsg {
            phase: match phase {
                GraspPhase::Approach => grasp_phase::APPROACH,
                GraspPhase::Close => grasp_phase::CLOSE,
                GraspPhase::Carry => grasp_phase::CARRY,
                GraspPhase::Open => grasp_phase::OPEN,
                GraspPhase::Retreat => grasp_phase::RETREAT,
            },
            centre_mm: centre,
            yaw_deg: yaw,
            object_height_mm: height,
            close_mm,
            target: ConfigMsg::try_from(&target)?,
            ..GraspMsg::default()
        };
        for v in &j.polygon_mm {
            use iceoryx2_bb_container::vector::Vector;
            if g.outline_mm.push(*v).is_err() {
                bail!(
                    "the polygon has more than {} vertices",
                    cell_bus::messages::MAX_VERTICES
                );
            }
        }
        let request = |command, believed: &HandConfig| -> Result<ExecuteRequest> {
            Ok(ExecuteRequest {
                seq,
                job,
                command,
                believed: ConfigMsg::try_from(believed)?,
                grasp: g.clone(),
                ..ExecuteRequest::default()
            })
        };
        while ack(self.ports()).take()?.is_some() {}
        if resume && hand {
            // the hand may have moved part of the way: measure it first
            out(self.ports()).send(request(exec_command::MEASURE, &believed)?)?;
            match self.wait_measured(ack, seq)? {
                Ok(a) if a.status == exec_status::DONE && a.has_measured => believed = a.measured.to_config(),
                Ok(a) => {
                    self.append(Event::Fault {
                        fault: FaultKind::HandReset,
                        message: format!("measuring the hand before {phase:?} again: {}", a.detail),
                        measured: None,
                    })?;
                    self.fail_job(
                        job,
                        format!("grasp {phase:?}: the hand's configuration is lost: {}", a.detail),
                    )?;
                    return Ok(true);
                }
                Err(_) => return Ok(true),
            }
        }
        let command = if resume {
            exec_command::GRASP_RESUME
        } else {
            exec_command::GRASP
        };
        out(self.ports()).send(request(command, &believed)?)?;
        match self.wait(ack, |a| a.answers(seq, command), false, self.opts.answer_timeout)? {
            Ok(a) if a.status == exec_status::DONE => {
                let measured = a.has_measured.then(|| a.measured.to_config());
                self.report(&format!("grasp motion: {phase:?} done: {}", a.detail));
                self.append(Event::GraspDone {
                    job,
                    phase,
                    measured,
                    detail: a.detail.to_string(),
                })?;
            }
            Ok(a) => {
                self.append(Event::Fault {
                    fault: if hand { FaultKind::Other } else { FaultKind::Arm },
                    message: format!("grasp {phase:?}: {}", a.detail),
                    measured: None,
                })?;
                self.fail_job(job, format!("grasp {phase:?}: {}", a.detail))?;
            }
            // no answer, a dead actor or an e-stop: the phase stays in flight, sent again
            Err(_) => self.report(&format!(
                "grasp {phase:?}: no acknowledgement; it will be carried out again"
            )),
        }
        Ok(true)
    }

    fn after_fault(
        &mut self,
        job: u64,
        step: usize,
        believed: &HandConfig,
        pressed: Option<usize>,
        a: &ExecuteAck,
    ) -> Result<()> {
        let measured = if a.has_measured {
            a.measured.to_config()
        } else {
            believed.clone()
        };
        let now_pressed = if a.has_measured {
            (a.pressed != 0).then_some(a.pressed as usize)
        } else {
            pressed
        };
        self.append(Event::InstructionReconciled {
            job,
            step,
            executed: false,
            measured: measured.clone(),
            pressed: now_pressed,
        })?;
        let kind = if a.status == exec_status::REFUSED {
            FaultKind::Guard
        } else if !a.has_measured {
            FaultKind::HandReset
        } else {
            FaultKind::Other
        };
        self.report(&format!("step {step}: {kind:?}: {}", a.detail));
        self.append(Event::Fault {
            fault: kind,
            message: format!("step {step}: {}", a.detail),
            measured: a.has_measured.then_some(measured),
        })?;
        self.job_faults += 1;
        if a.status == exec_status::REFUSED || self.job_faults > MAX_FAULTS_PER_JOB {
            self.fail_job(job, format!("step {step}: {}", a.detail))?;
        }
        Ok(())
    }
}
