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
//! stop` is journaled, the actors are stopped. Exit 0 when the queue is done.

use anyhow::{Context, Result, bail};
use cell_bus::messages::{
    ConfigMsg, ExecuteAck, ExecuteRequest, GraspChoice, InstructionMsg, ObserveRequest, PlanRequest, PolygonMsg,
    Procedure, exec_command, exec_status, method, plan_status, text,
};
use cell_bus::{Endpoint, Input, Output};
use clap::Args as ClapArgs;
use journal_store::{JournalStore, OpenOptions};
use shared::cell_graph::{ActorKind, CellGraph, MessageType, SEQUENCER};
use shared::journal::{CellState, Event, FaultKind, NextAction, OperatorCommand, Stage};
use shared::{CellConfig, HandConfig, HandFile, HandSpec, Instruction, simulate};
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};
use supervisor::{Notice, Options, Supervisor};

/// Run the cell: one journaled job per object image, homing first on a fresh state.
#[derive(ClapArgs)]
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
    /// Wait this long for every actor to be ready, seconds.
    #[arg(long, default_value_t = 60.0)]
    ready_timeout_s: f64,
    /// Longest wait for one answer (a motion, a grasp search), seconds.
    #[arg(long, default_value_t = 300.0)]
    answer_timeout_s: f64,
    /// Planning method of the adjustment procedure: paper, exact, time.
    #[arg(long, default_value = "exact")]
    method: String,
}

/// The file holding the running cell's pid (for `cellctl stop`).
pub const PID_FILE: &str = "cell.pid";
/// The file holding the actors' states (for `cellctl status`).
pub const ACTORS_FILE: &str = "actors.json";
/// Faults within one job after which it fails.
const MAX_FAULTS_PER_JOB: u32 = 5;

/// The bundled object images of a folder: `*.png`, by name.
pub fn object_images(dir: &Path) -> Result<Vec<String>> {
    let mut v: Vec<String> = std::fs::read_dir(dir)
        .with_context(|| format!("objects folder {}", dir.display()))?
        .filter_map(|e| e.ok())
        .filter_map(|e| {
            let p = e.path();
            (p.extension().is_some_and(|x| x == "png")).then(|| p.file_stem()?.to_str().map(String::from))?
        })
        .collect();
    v.sort();
    if v.is_empty() {
        bail!("objects folder {}: no .png image", dir.display());
    }
    Ok(v)
}

/// The sequencer's ports, from the graph.
struct Ports {
    observe: Output<ObserveRequest>,
    polygon: Input<PolygonMsg>,
    grasp_req: Output<PolygonMsg>,
    grasp: Input<GraspChoice>,
    plan_req: Output<PlanRequest>,
    plan: Input<Procedure>,
    arm_req: Output<ExecuteRequest>,
    arm_ack: Input<ExecuteAck>,
    hand_req: Output<ExecuteRequest>,
    hand_ack: Input<ExecuteAck>,
}

/// The full name of the service between the sequencer and the actor of `kind`, of type `ty`.
fn service(graph: &CellGraph, kind: ActorKind, ty: MessageType, to_actor: bool) -> Result<String> {
    let actor = graph
        .actors
        .iter()
        .find(|a| a.kind == kind)
        .with_context(|| format!("the cell graph has no {kind:?} actor"))?;
    graph
        .connections
        .iter()
        .filter(|c| {
            if to_actor {
                c.from == SEQUENCER && c.to == actor.name
            } else {
                c.from == actor.name && c.to == SEQUENCER
            }
        })
        .find(|c| graph.services.iter().any(|s| s.name == c.service && s.ty == ty))
        .map(|c| graph.service_name(&c.service))
        .with_context(|| format!("no {ty} service between the sequencer and actor {:?}", actor.name))
}

impl Ports {
    fn open(bus: &Endpoint, g: &CellGraph) -> Result<Self> {
        use ActorKind as K;
        use MessageType as M;
        Ok(Self {
            observe: bus.output_on(&service(g, K::Camera, M::ObserveRequest, true)?)?,
            polygon: bus.input_on(&service(g, K::Polygon, M::Polygon, false)?)?,
            grasp_req: bus.output_on(&service(g, K::Grasp, M::Polygon, true)?)?,
            grasp: bus.input_on(&service(g, K::Grasp, M::GraspChoice, false)?)?,
            plan_req: bus.output_on(&service(g, K::Planner, M::PlanRequest, true)?)?,
            plan: bus.input_on(&service(g, K::Planner, M::Procedure, false)?)?,
            arm_req: bus.output_on(&service(g, K::Arm, M::ExecuteRequest, true)?)?,
            arm_ack: bus.input_on(&service(g, K::Arm, M::ExecuteAck, false)?)?,
            hand_req: bus.output_on(&service(g, K::Hand, M::ExecuteRequest, true)?)?,
            hand_ack: bus.input_on(&service(g, K::Hand, M::ExecuteAck, false)?)?,
        })
    }
}

/// Which request port of [`Ports`].
type RequestPort = fn(&Ports) -> &Output<ExecuteRequest>;
/// Which acknowledgement port of [`Ports`].
type AckPort = fn(&Ports) -> &Input<ExecuteAck>;

/// Why waiting for an answer ended without one.
enum Wait {
    /// No answer in time.
    Timeout,
    /// A stop was asked for.
    Stopped,
}

struct Sequencer {
    journal: JournalStore,
    sup: Supervisor,
    ports: Ports,
    hand: HandSpec,
    method: u32,
    next_id: u64,
    stop: Arc<AtomicBool>,
    answer_timeout: Duration,
    state_dir: PathBuf,
    started: Instant,
    job_faults: u32,
}

impl Sequencer {
    fn append(&mut self, e: Event) -> Result<u64> {
        let r = self
            .journal
            .append(e.clone())
            .with_context(|| format!("journaling {}", e.kind()))?;
        Ok(r.seq)
    }

    fn state(&self) -> &CellState {
        self.journal.state()
    }

    fn request_id(&mut self) -> u64 {
        self.next_id += 1;
        self.next_id
    }

    /// Poll the supervisor: journal deaths, write the actors' states. Returns whether
    /// an actor died.
    fn supervise(&mut self) -> Result<bool> {
        let mut died = false;
        for n in self.sup.poll() {
            match &n {
                Notice::Died { actor, exit, cleaned } => {
                    died = true;
                    eprintln!("cell: actor {actor} died ({exit:?}); {cleaned} dead node(s) cleaned");
                    self.append(Event::Fault {
                        fault: FaultKind::ActorDead,
                        message: format!("actor {actor}: {exit:?}, {cleaned} dead iceoryx2 node(s) cleaned"),
                        measured: None,
                    })?;
                }
                Notice::GaveUp { actor, restarts } => {
                    bail!("actor {actor} given up after {restarts} restarts within the window")
                }
                Notice::Restarted { actor, pid } => eprintln!("cell: actor {actor} restarted (pid {pid})"),
                _ => {}
            }
        }
        let states: serde_json::Map<String, serde_json::Value> = self
            .sup
            .states()
            .into_iter()
            .map(|(a, s)| (a, s.as_str().into()))
            .collect();
        let tmp = self.state_dir.join(format!("{ACTORS_FILE}.tmp"));
        if std::fs::write(&tmp, serde_json::Value::Object(states).to_string()).is_ok() {
            let _ = std::fs::rename(&tmp, self.state_dir.join(ACTORS_FILE));
        }
        Ok(died)
    }

    /// Wait for the answer on `input` that `accept` recognises, supervising meanwhile.
    fn wait<M: cell_bus::CellMessage + Clone>(
        &mut self,
        which: fn(&Ports) -> &Input<M>,
        accept: impl Fn(&M) -> bool,
        stoppable: bool,
    ) -> Result<Result<M, Wait>> {
        let deadline = Instant::now() + self.answer_timeout;
        loop {
            let input = which(&self.ports);
            while let Some(m) = input.take()? {
                if accept(&m) {
                    return Ok(Ok(m));
                }
            }
            if stoppable && self.stop.load(Ordering::Relaxed) {
                return Ok(Err(Wait::Stopped));
            }
            if Instant::now() >= deadline {
                return Ok(Err(Wait::Timeout));
            }
            let _ = input.listener().timed_wait(|_| {}, Duration::from_millis(100));
            if self.supervise()? {
                // an actor died: its answer may never come; the caller goes on from the journal
                return Ok(Err(Wait::Timeout));
            }
        }
    }

    fn progress(&self, what: &str) {
        let s = self.state();
        let job = s
            .job
            .as_ref()
            .map_or(String::from("-"), |j| format!("job {} ({})", j.id, j.object));
        println!("[{:7.1} s] {job}: {what}", self.started.elapsed().as_secs_f64());
    }

    fn believed(&self) -> (HandConfig, Option<usize>) {
        let s = self.state();
        (
            s.hand.config.clone().unwrap_or_else(|| HandConfig::new(vec![], vec![])),
            s.hand.pressed,
        )
    }

    /// The journal record number of the last `instruction_started` (the request number
    /// sent with it).
    fn started_seq(&self) -> Result<u64> {
        let mut k = self.state().last_seq;
        while k > 0 {
            if let Some(r) = self.journal.get(k)?
                && matches!(r.event, Event::InstructionStarted { .. })
            {
                return Ok(k);
            }
            k -= 1;
        }
        bail!("the journal has no instruction_started record")
    }

    fn device(&self, i: &Instruction) -> (RequestPort, AckPort) {
        match i {
            Instruction::Turn { .. } => (|p| &p.hand_req, |p| &p.hand_ack),
            _ => (|p| &p.arm_req, |p| &p.arm_ack),
        }
    }

    fn fail_job(&mut self, job: u64, reason: String) -> Result<()> {
        self.progress(&format!("FAILED: {reason}"));
        self.append(Event::JobFailed { job, reason })?;
        Ok(())
    }

    /// One action; `Ok(false)` when there is nothing left to do (or a stop was asked).
    fn step(&mut self) -> Result<bool> {
        self.supervise()?;
        let action = self.state().next_action();
        let stopping = self.stop.load(Ordering::Relaxed);
        if stopping && !matches!(action, NextAction::Reconcile { .. }) {
            return Ok(false);
        }
        match action {
            NextAction::Idle => return Ok(false),
            NextAction::AwaitResume => bail!("the cell is e-stopped: `cellctl resume --state DIR` first"),
            NextAction::AwaitRun => {
                self.append(Event::Operator {
                    command: OperatorCommand::Run,
                })?;
            }
            NextAction::Home { reason } => {
                self.progress(&format!("homing the hand ({reason})"));
                self.append(Event::HomingStarted { reason: reason.into() })?;
                let (q, _) = self.believed();
                let digits = self.hand.digits();
                let seq = self.request_id();
                let req = ExecuteRequest {
                    seq,
                    command: exec_command::HOME,
                    believed: ConfigMsg {
                        digits: digits as u32,
                        ..ConfigMsg::try_from(&q).unwrap_or_default()
                    },
                    ..ExecuteRequest::default()
                };
                self.ports.hand_req.send(req)?;
                match self.wait(|p| &p.hand_ack, |a| a.seq == seq, false)? {
                    Ok(a) if a.status == exec_status::DONE && a.has_measured => {
                        let m = a.measured.to_config();
                        self.progress(&format!("homed: {}", super::format_config(&m)));
                        self.append(Event::HomingDone { measured: m })?;
                    }
                    Ok(a) => bail!("homing failed: {}", a.detail),
                    Err(_) => bail!("homing: no answer from the hand within {:?}", self.answer_timeout),
                }
            }
            NextAction::StartJob { job } => {
                self.job_faults = 0;
                self.append(Event::JobStarted { job })?;
                self.progress("started");
            }
            NextAction::Observe { job } | NextAction::Polygonize { job, .. } => {
                let object = self.state().job.as_ref().map(|j| j.object.clone()).unwrap_or_default();
                self.progress("observe");
                let id = self.request_id();
                self.ports.observe.send(ObserveRequest {
                    request_id: id,
                    job,
                    object: text(&object),
                })?;
                let p = match self.wait(|p| &p.polygon, |m| m.request_id == id, true)? {
                    Ok(p) => p,
                    Err(Wait::Stopped) => return Ok(false),
                    Err(Wait::Timeout) => {
                        self.fail_job(job, "no polygon from the camera and polygon actors".into())?;
                        return Ok(true);
                    }
                };
                if self.state().job.as_ref().is_some_and(|j| j.stage == Stage::Observe) {
                    self.append(Event::FrameUsed {
                        job,
                        frame: format!("{object}.png (frame {})", p.frame_id),
                        width_px: 0,
                        height_px: 0,
                    })?;
                }
                if p.status != 0 {
                    self.fail_job(job, format!("polygon: {}", p.error))?;
                    return Ok(true);
                }
                let vertices_mm: Vec<[f64; 2]> = p.vertices_mm.iter().copied().collect();
                self.progress(&format!("polygon: {} vertices", vertices_mm.len()));
                self.append(Event::PolygonFound { job, vertices_mm })?;
            }
            NextAction::ChooseGrasp { job, polygon_mm } => {
                self.progress("grasp search");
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
                self.ports.grasp_req.send(req)?;
                let g = match self.wait(|p| &p.grasp, |m| m.request_id == id, true)? {
                    Ok(g) => g,
                    Err(Wait::Stopped) => return Ok(false),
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
                self.progress(&format!(
                    "grasp: quality {:.4}, fingertip set {}, target {}",
                    g.quality,
                    g.fingertip_set,
                    super::format_config(&target)
                ));
                self.append(Event::GraspChosen {
                    job,
                    target,
                    quality: g.quality,
                })?;
            }
            NextAction::Plan {
                job,
                from,
                pressed,
                target,
                replan,
            } => {
                self.progress(&format!(
                    "{} from the measured configuration {}",
                    if replan { "replan the rest" } else { "plan" },
                    super::format_config(&from)
                ));
                let id = self.request_id();
                self.ports.plan_req.send(PlanRequest {
                    request_id: id,
                    job,
                    method: self.method,
                    pressed: pressed.unwrap_or(0) as u32,
                    start: ConfigMsg::try_from(&from)?,
                    target: ConfigMsg::try_from(&target)?,
                })?;
                let p = match self.wait(|p| &p.plan, |m| m.request_id == id, true)? {
                    Ok(p) => p,
                    Err(Wait::Stopped) => return Ok(false),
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
                if let Err(e) = simulate(&self.hand, &from, rest, Some(&target)) {
                    self.fail_job(job, format!("the planner's procedure does not validate: {e}"))?;
                    return Ok(true);
                }
                self.progress(&format!(
                    "procedure: {} instructions ({} moves, {} presses, {:.1} s modelled)",
                    steps.len(),
                    p.moves,
                    p.presses,
                    p.time_s
                ));
                let m = match self.method {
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
                self.progress(&format!("adjust step {step} of {steps}: {instruction:?}"));
                // write-ahead: durable before the instruction is sent
                let seq = self.append(Event::InstructionStarted { job, step, instruction })?;
                let (out, ack) = self.device(&instruction);
                out(&self.ports).send(ExecuteRequest {
                    seq,
                    job,
                    step: step as u32,
                    instruction: InstructionMsg::from(instruction),
                    command: exec_command::INSTRUCTION,
                    believed: ConfigMsg::try_from(&believed)?,
                    pressed: pressed.unwrap_or(0) as u32,
                })?;
                // not stoppable: an instruction is never cut in half by a stop
                match self.wait(ack, |a| a.seq == seq, false)? {
                    Ok(a) if a.status == exec_status::DONE && a.has_measured => {
                        self.append(Event::InstructionDone {
                            job,
                            step,
                            measured: a.measured.to_config(),
                        })?;
                    }
                    Ok(a) => self.after_fault(job, step, &believed, pressed, &a)?,
                    // the actor died or hangs: the next action is its reconciliation
                    Err(_) => self.progress(&format!("step {step}: no acknowledgement; reconciling")),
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
                self.progress(&format!(
                    "reconcile step {step} ({instruction:?}), started and not done, with the measured state"
                ));
                let (out, ack) = self.device(&instruction);
                out(&self.ports).send(ExecuteRequest {
                    seq,
                    job,
                    step: step as u32,
                    instruction: InstructionMsg::from(instruction),
                    command: exec_command::MEASURE,
                    believed: ConfigMsg::try_from(&believed)?,
                    pressed: pressed.unwrap_or(0) as u32,
                })?;
                match self.wait(ack, |a| a.seq == seq, false)? {
                    Ok(a) if a.status == exec_status::DONE && a.has_measured => {
                        let executed = a.detail.as_bytes_const() == b"executed";
                        let measured = a.measured.to_config();
                        self.progress(&format!(
                            "step {step} {}: measured {}",
                            a.detail,
                            super::format_config(&measured)
                        ));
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
                    Err(_) => self.progress(&format!("step {step}: no measurement yet; trying again")),
                }
            }
            NextAction::GraspMotion { job } => {
                // The grasp motion (close, lift, place, open) is not driven yet: the
                // adjustment ends at the target configuration and the job is done.
                self.progress("adjusted to the target configuration; job done");
                self.append(Event::JobDone { job })?;
            }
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
        self.progress(&format!("step {step}: {kind:?}: {}", a.detail));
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

/// Run the subcommand.
pub fn run(args: Args) -> Result<()> {
    let cfg = CellConfig::load(&args.config)?;
    let hand_path = CellConfig::resolve(&args.config, &cfg.cell.hand);
    let hand = HandFile::load(&hand_path)
        .and_then(|f| f.to_spec())
        .with_context(|| format!("the hand file {}", hand_path.display()))?;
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
        for (k, object) in object_images(&objects)?.into_iter().enumerate() {
            journal.append(Event::JobAccepted {
                job: k as u64 + 1,
                object,
                fingertip_set: "chosen by the grasp search".into(),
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
        s.hand.config.as_ref().map_or("unknown".into(), super::format_config)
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
    std::fs::write(args.state.join(PID_FILE), std::process::id().to_string())?;
    let stop = Arc::new(AtomicBool::new(false));
    signal_hook::flag::register(signal_hook::consts::SIGTERM, stop.clone())?;
    signal_hook::flag::register(signal_hook::consts::SIGINT, stop.clone())?;
    let config_path = std::fs::canonicalize(&args.config)?;
    let mut sup = Supervisor::new(
        &cfg.cell,
        Options {
            config_path,
            program_dir: args.programs.clone(),
            env: vec![(
                camera::actor::OBJECTS_ENV.into(),
                std::fs::canonicalize(&objects)?.display().to_string(),
            )],
        },
    )?;
    sup.start()?;
    sup.wait_ready(Duration::from_secs_f64(args.ready_timeout_s))?;
    let bus = Endpoint::new(&cfg.cell, SEQUENCER)?;
    let ports = Ports::open(&bus, &cfg.cell)?;
    let mut seq = Sequencer {
        journal,
        sup,
        ports,
        hand,
        method,
        next_id: std::time::SystemTime::now()
            .duration_since(std::time::UNIX_EPOCH)
            .map_or(1, |d| d.as_nanos() as u64),
        stop: stop.clone(),
        answer_timeout: Duration::from_secs_f64(args.answer_timeout_s),
        state_dir: args.state.clone(),
        started: Instant::now(),
        job_faults: 0,
    };
    seq.progress("every actor is ready");
    let result = (|| -> Result<()> {
        while seq.step()? {}
        Ok(())
    })();
    if stop.load(Ordering::Relaxed) && result.is_ok() {
        seq.append(Event::Operator {
            command: OperatorCommand::Stop,
        })?;
        seq.progress("stopped by the operator (journaled)");
    }
    let exits = seq.sup.stop(Duration::from_secs(3));
    seq.supervise().ok();
    let _ = std::fs::remove_file(args.state.join(PID_FILE));
    result?;
    summary(&seq.journal, &exits)
}

/// One job's figures, read off the journal.
#[derive(Debug, Default, Clone, serde::Serialize)]
pub struct JobSummary {
    /// Job id.
    pub job: u64,
    /// Object.
    pub object: String,
    /// `done`, `failed: …`, or the stage it is at.
    pub outcome: String,
    /// `plan_made` events (1 + replans).
    pub plans: u32,
    /// Instructions started.
    pub started: u32,
    /// Instructions done.
    pub done: u32,
    /// Instructions reconciled after a crash or a fault.
    pub reconciled: u32,
}

/// Every job's figures from the journal's records.
pub fn job_summaries(records: &[shared::journal::Record]) -> Vec<JobSummary> {
    let mut v: Vec<JobSummary> = Vec::new();
    let at = |job: u64, v: &mut Vec<JobSummary>| -> usize {
        match v.iter().position(|j| j.job == job) {
            Some(i) => i,
            None => {
                v.push(JobSummary {
                    job,
                    outcome: "queued".into(),
                    ..JobSummary::default()
                });
                v.len() - 1
            }
        }
    };
    for r in records {
        match &r.event {
            Event::JobAccepted { job, object, .. } => {
                let i = at(*job, &mut v);
                v[i].object = object.clone();
            }
            Event::JobStarted { job } => {
                let i = at(*job, &mut v);
                v[i].outcome = "running".into();
            }
            Event::PlanMade { job, .. } => {
                let i = at(*job, &mut v);
                v[i].plans += 1;
            }
            Event::InstructionStarted { job, .. } => {
                let i = at(*job, &mut v);
                v[i].started += 1;
            }
            Event::InstructionDone { job, .. } => {
                let i = at(*job, &mut v);
                v[i].done += 1;
            }
            Event::InstructionReconciled { job, .. } => {
                let i = at(*job, &mut v);
                v[i].reconciled += 1;
            }
            Event::JobDone { job } => {
                let i = at(*job, &mut v);
                v[i].outcome = "done".into();
            }
            Event::JobFailed { job, reason } => {
                let i = at(*job, &mut v);
                v[i].outcome = format!("failed: {reason}");
            }
            _ => {}
        }
    }
    v
}

fn summary(journal: &JournalStore, exits: &[(String, supervisor::Exit)]) -> Result<()> {
    let s = journal.state();
    let records: Vec<_> = (1..=s.last_seq).filter_map(|k| journal.get(k).ok().flatten()).collect();
    println!(
        "\n{:>4}  {:<22} {:>6} {:>8} {:>6} {:>11}  outcome",
        "job", "object", "plans", "started", "done", "reconciled"
    );
    for j in job_summaries(&records) {
        println!(
            "{:>4}  {:<22} {:>6} {:>8} {:>6} {:>11}  {}",
            j.job, j.object, j.plans, j.started, j.done, j.reconciled, j.outcome
        );
    }
    println!(
        "journal: {} records, {} fault(s); hand {}; actors stopped: {}",
        s.last_seq,
        s.faults,
        s.hand.config.as_ref().map_or("unknown".into(), super::format_config),
        exits
            .iter()
            .map(|(a, e)| format!("{a} {e:?}"))
            .collect::<Vec<_>>()
            .join(", ")
    );
    Ok(())
}
