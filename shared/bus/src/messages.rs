//! The cell's messages: `#[repr(C)]`, [`ZeroCopySend`], fixed capacity (iceoryx2's
//! [`StaticVec`] and [`StaticString`]), so that they live in shared memory as they are.
//! One type per [`MessageType`], its iceoryx2 type name `cell::<name>`.
//!
//! Units are in the field names. A finger index `0` in `pressed` means "none" (the
//! thumb, digit 0, is never pressed). Conversions to and from the domain types of
//! `shared` are checked: a configuration with more than [`MAX_DIGITS`] digits or a
//! procedure longer than [`MAX_STEPS`] is an error, never truncated.

use iceoryx2::prelude::ZeroCopySend;
use iceoryx2_bb_container::string::StaticString;
use iceoryx2_bb_container::vector::{StaticVec, Vector};
use shared::cell_graph::MessageType;
use shared::{HandConfig, Instruction};

/// Most digits a hand has (report §II: 1 to 8).
pub const MAX_DIGITS: usize = 8;
/// Most instructions in one procedure.
pub const MAX_STEPS: usize = 256;
/// Most vertices of a polygon.
pub const MAX_VERTICES: usize = 256;
/// Capacity of a message's text (error or fault detail), bytes: room for the longest error the
/// actors send (the grasp search's, which counts every reason a placement was rejected: about
/// 330 bytes).
pub const TEXT_LEN: usize = 1024;
/// Capacity of an object or frame name, bytes.
pub const NAME_LEN: usize = 64;
/// Largest camera frame, bytes (640 × 480 × 3).
pub const MAX_FRAME_BYTES: usize = 640 * 480 * 3;

/// A message type of the cell: its catalogue entry.
pub trait CellMessage: ZeroCopySend + core::fmt::Debug + Default + 'static {
    /// Which [`MessageType`] it is.
    const TYPE: MessageType;

    /// Called by [`crate::Output::send`] on every message just before it is published:
    /// what carries its send time stamps it here, so no sender can forget (an
    /// [`ExecuteRequest`]'s `sent_ns`).
    fn sending(&mut self) {}
}

/// Text for a message (truncated at a character boundary to [`TEXT_LEN`] bytes).
pub type Text = StaticString<TEXT_LEN>;
/// A short name for a message.
pub type Name = StaticString<NAME_LEN>;

/// Text from `s` for a message of capacity `N`. iceoryx2's static strings hold ASCII: the
/// symbols the cell's messages use are spelled out (`°` as ` deg`, `²` as `^2`, `±` as `+/-`,
/// `→` as `->`, `−` `–` as `-`, `…` as `...`, `θ` `σ` `µ` by name), anything else becomes `?`.
/// A text longer than `N` is cut and ends in `...`, so that a reader knows something is missing.
pub fn text<const N: usize>(s: &str) -> StaticString<N> {
    const MORE: &str = "...";
    let mut ascii = String::with_capacity(s.len());
    for c in s.chars() {
        match c {
            c if c.is_ascii() => ascii.push(c),
            '°' => ascii.push_str(" deg"),
            '²' => ascii.push_str("^2"),
            '±' => ascii.push_str("+/-"),
            '→' => ascii.push_str("->"),
            '−' | '–' => ascii.push('-'),
            '—' => ascii.push_str("--"),
            '…' => ascii.push_str(MORE),
            '·' => ascii.push('.'),
            '×' => ascii.push('x'),
            '≤' => ascii.push_str("<="),
            '≥' => ascii.push_str(">="),
            'θ' => ascii.push_str("theta"),
            'σ' => ascii.push_str("sigma"),
            'μ' | 'µ' => ascii.push('u'),
            _ => ascii.push('?'),
        }
    }
    if ascii.len() > N {
        ascii.truncate(N.saturating_sub(MORE.len()));
        ascii.push_str(&MORE[..MORE.len().min(N)]);
    }
    StaticString::from_bytes(ascii.as_bytes()).unwrap_or_default()
}

/// Why a domain value does not fit a message, or a message is not a valid value.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum MessageError {
    /// More entries than the message's capacity.
    #[error("{what}: {len} entries, the message holds at most {capacity}")]
    TooMany {
        /// What overflowed.
        what: &'static str,
        /// Entries given.
        len: usize,
        /// Capacity.
        capacity: usize,
    },
    /// `theta_deg` and `d_mm` differ in length.
    #[error("configuration has {theta} angles and {d} extensions")]
    Lengths {
        /// Angles.
        theta: usize,
        /// Extensions.
        d: usize,
    },
    /// An instruction op code outside the vocabulary.
    #[error("instruction op code {0} is not press (1), release (2), turn (3) or rotate (4)")]
    BadOp(u32),
}

/// A hand configuration: `digits` entries of `theta_deg` and `d_mm` are used.
#[derive(Debug, Clone, Copy, PartialEq, Default, ZeroCopySend)]
#[repr(C)]
pub struct ConfigMsg {
    /// Number of digits, `1..=MAX_DIGITS`.
    pub digits: u32,
    /// Angles, degrees (`theta_deg[0] = 0`, the thumb).
    pub theta_deg: [f64; MAX_DIGITS],
    /// Extensions, millimetres.
    pub d_mm: [f64; MAX_DIGITS],
}

impl TryFrom<&HandConfig> for ConfigMsg {
    type Error = MessageError;
    fn try_from(c: &HandConfig) -> Result<Self, MessageError> {
        if c.theta_deg.len() != c.d_mm.len() {
            return Err(MessageError::Lengths {
                theta: c.theta_deg.len(),
                d: c.d_mm.len(),
            });
        }
        let n = c.d_mm.len();
        if n > MAX_DIGITS {
            return Err(MessageError::TooMany {
                what: "digits",
                len: n,
                capacity: MAX_DIGITS,
            });
        }
        let mut m = ConfigMsg {
            digits: n as u32,
            ..ConfigMsg::default()
        };
        m.theta_deg[..n].copy_from_slice(&c.theta_deg);
        m.d_mm[..n].copy_from_slice(&c.d_mm);
        Ok(m)
    }
}

impl ConfigMsg {
    /// The domain configuration (a `digits` above [`MAX_DIGITS`] is clamped to it).
    pub fn to_config(&self) -> HandConfig {
        let n = (self.digits as usize).min(MAX_DIGITS);
        HandConfig::new(self.theta_deg[..n].to_vec(), self.d_mm[..n].to_vec())
    }
}

/// One instruction: `op` 1 press, 2 release, 3 turn (`value` = `delta_mm`), 4 rotate
/// (`value` = `to_deg`); `finger` for press, release and rotate.
#[derive(Debug, Clone, Copy, PartialEq, Default, ZeroCopySend)]
#[repr(C)]
pub struct InstructionMsg {
    /// Op code (0 is invalid, so a zeroed message is not an instruction).
    pub op: u32,
    /// Finger, `1..n-1` (0 for a turn).
    pub finger: u32,
    /// `delta_mm` of a turn, `to_deg` of a rotate, 0 otherwise.
    pub value: f64,
}

impl From<Instruction> for InstructionMsg {
    fn from(i: Instruction) -> Self {
        let (op, finger, value) = match i {
            Instruction::Press { finger } => (1, finger, 0.0),
            Instruction::Release { finger } => (2, finger, 0.0),
            Instruction::Turn { delta_mm } => (3, 0, delta_mm),
            Instruction::Rotate { finger, to_deg } => (4, finger, to_deg),
        };
        Self {
            op,
            finger: finger as u32,
            value,
        }
    }
}

impl TryFrom<InstructionMsg> for Instruction {
    type Error = MessageError;
    fn try_from(m: InstructionMsg) -> Result<Self, MessageError> {
        let finger = m.finger as usize;
        Ok(match m.op {
            1 => Instruction::Press { finger },
            2 => Instruction::Release { finger },
            3 => Instruction::Turn { delta_mm: m.value },
            4 => Instruction::Rotate {
                finger,
                to_deg: m.value,
            },
            op => return Err(MessageError::BadOp(op)),
        })
    }
}

/// The sequencer asks the camera for a frame for job `job`.
#[derive(Debug, Clone, Copy, PartialEq, Default, ZeroCopySend)]
#[repr(C)]
#[type_name("cell::observe_request")]
pub struct ObserveRequest {
    /// Correlates the answer.
    pub request_id: u64,
    /// The job.
    pub job: u64,
    /// The object the job is about (an image name for the simulated camera).
    pub object: Name,
}

/// The user header of a camera frame; the payload is the `[u8]` slice of
/// `width_px × height_px × channels` bytes, row-major, travelling zero-copy
/// (`publish_subscribe::<[u8]>().user_header::<FrameHeader>()`).
#[derive(Debug, Clone, Copy, PartialEq, Default, ZeroCopySend)]
#[repr(C)]
#[type_name("cell::frame")]
pub struct FrameHeader {
    /// The request answered.
    pub request_id: u64,
    /// The job.
    pub job: u64,
    /// Frame id (monotonic per camera).
    pub frame_id: u64,
    /// Width, pixels.
    pub width_px: u32,
    /// Height, pixels.
    pub height_px: u32,
    /// Bytes per pixel (3: BGR).
    pub channels: u32,
    /// Capture time, nanoseconds since the Unix epoch.
    pub t_unix_ns: u64,
    /// Where the frame came from (file name or camera id).
    pub source: Name,
}

/// The object's polygon in the hand's plane (`status` 0 ok; otherwise `error` says why).
#[derive(Debug, Clone, PartialEq, Default, ZeroCopySend)]
#[repr(C)]
#[type_name("cell::polygon")]
pub struct PolygonMsg {
    /// The request answered.
    pub request_id: u64,
    /// The job.
    pub job: u64,
    /// The frame it was made from.
    pub frame_id: u64,
    /// That frame's width, pixels (0 when the camera sent none).
    pub frame_width_px: u32,
    /// That frame's height, pixels.
    pub frame_height_px: u32,
    /// 0: ok, 1: no object found, 2: failed (see `error`).
    pub status: u32,
    /// Vertices `[x_mm, y_mm]`, counter-clockwise.
    pub vertices_mm: StaticVec<[f64; 2], MAX_VERTICES>,
    /// What went wrong when `status` is not 0.
    pub error: Text,
    /// The hand's measured configuration to reconfigure from (set by the sequencer
    /// when it asks the grasp search; `digits` 0 from the polygon actor).
    pub current: ConfigMsg,
}

/// The grasp search's choice: the target configuration (`status` 0 ok).
#[derive(Debug, Clone, PartialEq, Default, ZeroCopySend)]
#[repr(C)]
#[type_name("cell::grasp_choice")]
pub struct GraspChoice {
    /// The request answered.
    pub request_id: u64,
    /// The job.
    pub job: u64,
    /// 0: ok, 1: no feasible grasp, 2: failed.
    pub status: u32,
    /// The grasp's quality measure (larger is better).
    pub quality: f64,
    /// The fingertip set the grasp assumes.
    pub fingertip_set: Name,
    /// The hand configuration the grasp needs.
    pub target: ConfigMsg,
    /// What went wrong when `status` is not 0.
    pub error: Text,
    /// The hand centre of the grasp, object frame `[x_mm, y_mm]`.
    pub centre_mm: [f64; 2],
    /// The hand's yaw at the grasp (the thumb's direction), degrees.
    pub yaw_deg: f64,
}

/// Planning methods on the wire.
pub mod method {
    /// The report's Algorithm 1.
    pub const PAPER: u32 = 1;
    /// Proven minimum number of moves.
    pub const EXACT: u32 = 2;
    /// Least modelled time.
    pub const TIME: u32 = 3;
}

/// A planning request: plan from the measured `start` to `target`.
#[derive(Debug, Clone, Copy, PartialEq, Default, ZeroCopySend)]
#[repr(C)]
#[type_name("cell::plan_request")]
pub struct PlanRequest {
    /// Correlates the answer.
    pub request_id: u64,
    /// The job.
    pub job: u64,
    /// [`method`]: 1 paper, 2 exact, 3 time.
    pub method: u32,
    /// The finger pressed at `start` (0: none); the procedure then begins by releasing it.
    pub pressed: u32,
    /// The measured configuration to plan from.
    pub start: ConfigMsg,
    /// The target.
    pub target: ConfigMsg,
}

/// Status of a [`Procedure`].
pub mod plan_status {
    /// Planned.
    pub const OK: u32 = 0;
    /// No plan exists (the planner's error says why).
    pub const NO_PLAN: u32 = 1;
    /// The request is not valid (bad method, configuration, digits).
    pub const BAD_REQUEST: u32 = 2;
    /// The procedure does not fit [`super::MAX_STEPS`].
    pub const TOO_LONG: u32 = 3;
}

/// The procedure planned for a [`PlanRequest`], or why none.
#[derive(Debug, Clone, PartialEq, Default, ZeroCopySend)]
#[repr(C)]
#[type_name("cell::procedure")]
pub struct Procedure {
    /// The request answered.
    pub request_id: u64,
    /// The job.
    pub job: u64,
    /// [`plan_status`].
    pub status: u32,
    /// The method used.
    pub method: u32,
    /// Distance moves.
    pub moves: u32,
    /// Presses.
    pub presses: u32,
    /// Whether the number of moves is proven minimal.
    pub proven_minimal: bool,
    /// Modelled time, seconds.
    pub time_s: f64,
    /// The instructions.
    pub instructions: StaticVec<InstructionMsg, MAX_STEPS>,
    /// What went wrong when `status` is not OK.
    pub error: Text,
}

impl Procedure {
    /// The instructions as domain values.
    pub fn to_instructions(&self) -> Result<Vec<Instruction>, MessageError> {
        self.instructions.iter().map(|m| Instruction::try_from(*m)).collect()
    }

    /// Fill `instructions` from domain values (refused above [`MAX_STEPS`]).
    pub fn set_instructions(&mut self, steps: &[Instruction]) -> Result<(), MessageError> {
        if steps.len() > MAX_STEPS {
            return Err(MessageError::TooMany {
                what: "instructions",
                len: steps.len(),
                capacity: MAX_STEPS,
            });
        }
        self.instructions.clear();
        for s in steps {
            // Cannot fail: the length was checked.
            let _ = self.instructions.push((*s).into());
        }
        Ok(())
    }
}

/// Execute one instruction (arm: press, rotate, release; hand: turn), or a phase of
/// the grasp motion. Its `started` event is durable in the journal before this is sent
/// (write-ahead).
#[derive(Debug, Clone, PartialEq, Default, ZeroCopySend)]
#[repr(C)]
#[type_name("cell::execute_request")]
pub struct ExecuteRequest {
    /// The device command sequence number reserved in the journal (never reused).
    pub seq: u64,
    /// The job.
    pub job: u64,
    /// Step in the current plan, 1-based.
    pub step: u32,
    /// The instruction.
    pub instruction: InstructionMsg,
    /// [`exec_command`]: the instruction, a homing or a measurement.
    pub command: u32,
    /// The configuration the journal believes before the instruction (the actors keep
    /// no belief of their own: a restarted actor takes it from here).
    pub believed: ConfigMsg,
    /// The finger the journal believes pressed before it (0: none).
    pub pressed: u32,
    /// The grasp motion's phase ([`exec_command::GRASP`], [`grasp_phase::CLOSE`]).
    pub grasp: GraspMsg,
    /// When it was sent, `CLOCK_MONOTONIC` ns ([`crate::actor::monotonic_ns`], stamped by
    /// [`crate::Output::send`]; 0: not stamped): a motion sent before an e-stop is never
    /// carried out ([`crate::actor::EstopLatch`]).
    pub sent_ns: u64,
}

impl ExecuteRequest {
    /// This request stamped with the time now, as [`crate::Output::send`] stamps every
    /// request it publishes ([`ExecuteRequest::sent_ns`]): for a request handed to an
    /// actor without the bus.
    pub fn stamped(mut self) -> Self {
        self.sending();
        self
    }

    /// Whether it asks a device to move (an instruction, a homing, a grasp phase), as
    /// opposed to a measurement.
    pub fn is_motion(&self) -> bool {
        matches!(
            self.command,
            exec_command::INSTRUCTION | exec_command::HOME | exec_command::GRASP | exec_command::GRASP_RESUME
        )
    }

    /// Whether this request was already taken by a device actor whose record of the last
    /// motion it began carries number `last`: the history an iceoryx2 service hands a
    /// restarted receiver again. A motion (an instruction, a grasp phase, a homing) runs
    /// once, so its number must be above the record's; a phase sent again to resume
    /// ([`exec_command::GRASP_RESUME`]) keeps its own number; a measurement moves nothing
    /// and is always answered.
    pub fn is_redelivery(&self, last: u64) -> bool {
        match self.command {
            exec_command::INSTRUCTION | exec_command::GRASP | exec_command::HOME => self.seq <= last,
            exec_command::GRASP_RESUME => self.seq < last,
            _ => false,
        }
    }
}

/// A phase of the grasp motion (report §V) and what it needs. The arm plans the whole
/// grasp (`arm::grasp`) from these and carries out the phase's moves; the hand closes by
/// `close_mm` (stopping at contact) or opens back to `believed`'s target.
#[derive(Debug, Clone, PartialEq, Default, ZeroCopySend)]
#[repr(C)]
pub struct GraspMsg {
    /// [`grasp_phase`].
    pub phase: u32,
    /// The hand's centre over the object, table frame, mm.
    pub centre_mm: [f64; 2],
    /// The hand's yaw, table frame, degrees.
    pub yaw_deg: f64,
    /// The object's height above the table, mm.
    pub object_height_mm: f64,
    /// How far the motor closes the fingertips from the target (pre-grasp)
    /// configuration, mm.
    pub close_mm: f64,
    /// The grasp's target (pre-grasp) configuration: the hand's configuration at the
    /// approach, and where the opening returns to.
    pub target: ConfigMsg,
    /// The object's outline on the table, table frame, mm.
    pub outline_mm: StaticVec<[f64; 2], MAX_VERTICES>,
}

/// [`GraspMsg::phase`], in the order of the motion.
pub mod grasp_phase {
    /// Arm: above the object, down to the grasp height.
    pub const APPROACH: u32 = 1;
    /// Hand: close onto the object.
    pub const CLOSE: u32 = 2;
    /// Arm: lift, to the drop-off pose.
    pub const CARRY: u32 = 3;
    /// Hand: open back to the target configuration.
    pub const OPEN: u32 = 4;
    /// Arm: up, away.
    pub const RETREAT: u32 = 5;
}

/// What an [`ExecuteRequest`] asks for.
pub mod exec_command {
    /// Execute `instruction`.
    pub const INSTRUCTION: u32 = 0;
    /// Home the hand (its configuration is unknown); the ack carries the measured one.
    pub const HOME: u32 = 1;
    /// Measure and report, moving nothing (reconciliation after a crash).
    pub const MEASURE: u32 = 2;
    /// A phase of the grasp motion ([`super::ExecuteRequest::grasp`]): the arm's phases go to
    /// the arm, the hand's to the hand.
    pub const GRASP: u32 = 3;
    /// A phase of the grasp motion interrupted (a crash, an e-stop) and sent again under
    /// its own request number: carried out from where the device is (a history sample
    /// of an older request is still ignored).
    pub const GRASP_RESUME: u32 = 4;
}

/// Status of an [`ExecuteAck`].
pub mod exec_status {
    /// Executed; `measured` is the configuration afterwards.
    pub const DONE: u32 = 0;
    /// Refused before any motion (guard, bad request); nothing moved.
    pub const REFUSED: u32 = 1;
    /// A fault during the motion (slip, stall, disconnect); `measured` when known.
    pub const FAULT: u32 = 2;
    /// Halted by an e-stop.
    pub const HALTED: u32 = 3;
}

/// The acknowledgement of an [`ExecuteRequest`], with what was measured afterwards.
#[derive(Debug, Clone, Copy, PartialEq, Default, ZeroCopySend)]
#[repr(C)]
#[type_name("cell::execute_ack")]
pub struct ExecuteAck {
    /// The request's sequence number.
    pub seq: u64,
    /// The job.
    pub job: u64,
    /// The step.
    pub step: u32,
    /// The request's [`exec_command`]: the answer to a measurement is never mistaken for
    /// the late answer to the instruction of the same number.
    pub command: u32,
    /// [`exec_status`].
    pub status: u32,
    /// Whether `measured` holds a measurement.
    pub has_measured: bool,
    /// The configuration measured after the instruction.
    pub measured: ConfigMsg,
    /// The finger pressed afterwards (0: none).
    pub pressed: u32,
    /// Detail of a refusal or a fault.
    pub detail: Text,
}

impl ExecuteAck {
    /// The answer to `req` (its number, job, step and command), `done` until said
    /// otherwise.
    pub fn for_request(req: &ExecuteRequest) -> Self {
        Self {
            seq: req.seq,
            job: req.job,
            step: req.step,
            command: req.command,
            ..Self::default()
        }
    }

    /// Whether this answers request `seq` of command `command`.
    pub fn answers(&self, seq: u64, command: u32) -> bool {
        self.seq == seq && self.command == command
    }
}

/// The hand's measured configuration, published by the hand driver on request, on
/// reconnect and after every motion.
#[derive(Debug, Clone, Copy, PartialEq, Default, ZeroCopySend)]
#[repr(C)]
#[type_name("cell::measured_config")]
pub struct MeasuredConfig {
    /// The request answered (0: unsolicited).
    pub request_id: u64,
    /// The hand firmware's boot id (a new one means the hand was reset).
    pub boot_id: u64,
    /// Measurement time, nanoseconds since the Unix epoch.
    pub t_unix_ns: u64,
    /// Whether the configuration is known (false after a reset, before homing).
    pub known: bool,
    /// The configuration (thumb encoder, limit buttons).
    pub measured: ConfigMsg,
    /// The finger pressed (0: none).
    pub pressed: u32,
    /// Thumb encoder count, raw.
    pub encoder_count: i64,
}

macro_rules! catalogue {
    ($($t:ty => $m:ident),* $(,)?) => {
        $(impl CellMessage for $t {
            const TYPE: MessageType = MessageType::$m;
        })*
    };
}

impl CellMessage for ExecuteRequest {
    const TYPE: MessageType = MessageType::ExecuteRequest;

    fn sending(&mut self) {
        self.sent_ns = crate::actor::monotonic_ns();
    }
}

catalogue! {
    ObserveRequest => ObserveRequest,
    FrameHeader => Frame,
    PolygonMsg => Polygon,
    GraspChoice => GraspChoice,
    PlanRequest => PlanRequest,
    Procedure => Procedure,
    ExecuteAck => ExecuteAck,
    MeasuredConfig => MeasuredConfig,
}
