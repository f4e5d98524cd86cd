//! The journal's events: every state change of the cell, typed and versioned.
//!
//! JSON form (the encoding stored in the journal and printed by `cellctl journal`):
//! `{"version":1,"kind":"instruction_done","job":3,"step":2,"measured":{"theta_deg":[…],"d_mm":[…]}}`.
//! `version` is the schema version of the event ([`EVENT_VERSION`]); `kind` names the
//! variant in snake case. Units are in the field names (`d_mm`, `theta_deg`, `_px`).

use crate::{HandConfig, Instruction};
use serde::{Deserialize, Serialize};

/// Schema version written with every event. A reader refuses events of a newer version
/// (see [`RecordError::UnsupportedVersion`](crate::journal::RecordError::UnsupportedVersion)).
pub const EVENT_VERSION: u32 = 1;

/// Identifier of a job (one object to grasp), unique within a journal.
pub type JobId = u64;

/// What went wrong, for a [`Event::Fault`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum FaultKind {
    /// The thumb's encoder disagrees with the commanded turn beyond the tolerance.
    Slip,
    /// The motor stalled (the encoder stopped while steps were sent).
    Stall,
    /// The serial line or the arm's connection was lost.
    Disconnect,
    /// The hand's firmware was reset (a new boot id): the encoder count is lost.
    HandReset,
    /// A finger did not re-engage after a release.
    Reengage,
    /// The safety guard refused a command (it would leave the limits).
    Guard,
    /// An actor process died.
    ActorDead,
    /// An actor gave no answer within the answer timeout: it was killed, to be restarted.
    ActorHung,
    /// The arm reported an error.
    Arm,
    /// Anything else (the message says what).
    Other,
}

/// A phase of the grasp motion (report §V), in order. The arm's phases are absolute
/// (poses of the grasp's motion plan), the hand's are to absolute extensions (closed by
/// the grasp's closing travel, opened back to the target): a phase interrupted by a
/// crash is carried out again from where the devices are.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum GraspPhase {
    /// Arm: above the object at the grasp's centre and yaw, then down to the grasp height.
    Approach,
    /// Hand: the motor closes the fingertips onto the object (it stops at contact).
    Close,
    /// Arm: up with the object, then to the drop-off pose.
    Carry,
    /// Hand: the motor opens the fingertips back to the target configuration.
    Open,
    /// Arm: up, away from the object.
    Retreat,
}

impl GraspPhase {
    /// Every phase, in order.
    pub const ALL: [GraspPhase; 5] = [
        GraspPhase::Approach,
        GraspPhase::Close,
        GraspPhase::Carry,
        GraspPhase::Open,
        GraspPhase::Retreat,
    ];

    /// Whether the hand (the motor) carries it out; otherwise the arm.
    pub fn is_hand(self) -> bool {
        matches!(self, GraspPhase::Close | GraspPhase::Open)
    }

    /// The phase after this one.
    pub fn next(self) -> Option<GraspPhase> {
        let i = Self::ALL.iter().position(|p| *p == self)?;
        Self::ALL.get(i + 1).copied()
    }
}

/// An operator's command, for [`Event::Operator`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum OperatorCommand {
    /// `cellctl run`: the cell starts (or restarts) working; clears a stop, not an e-stop.
    Run,
    /// `cellctl stop`: finish the instruction in flight, start no new motion.
    Stop,
    /// `cellctl estop`: halt motion at once; nothing moves until `resume`.
    Estop,
    /// `cellctl resume`: the only way out of an e-stop (also clears a stop).
    Resume,
}

/// One state change of the cell. See the module documentation for the JSON form.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
#[non_exhaustive]
pub enum Event {
    /// A job joined the queue.
    JobAccepted {
        /// New, unique job id.
        job: JobId,
        /// Which object (e.g. the image's name, `003_cracker_box`).
        object: String,
        /// Which fingertip set the hand wears for it.
        fingertip_set: String,
        /// The object's height above the table, mm (the grasp motion's heights); from the
        /// job's object description (`objects.json`), `null` when unknown.
        #[serde(default, skip_serializing_if = "Option::is_none")]
        object_height_mm: Option<f64>,
    },
    /// The job at the front of the queue became the current job (stage `observe`).
    JobStarted {
        /// The job.
        job: JobId,
    },
    /// The camera frame the job uses (stage `polygon` next).
    FrameUsed {
        /// The job.
        job: JobId,
        /// Where the frame came from (file or camera frame id).
        frame: String,
        /// Frame width, pixels.
        width_px: u32,
        /// Frame height, pixels.
        height_px: u32,
    },
    /// The object's polygon in the hand's plane (stage `grasp` next).
    PolygonFound {
        /// The job.
        job: JobId,
        /// Vertices `[x_mm, y_mm]`, counter-clockwise.
        vertices_mm: Vec<[f64; 2]>,
    },
    /// The grasp search chose a target configuration (stage `plan` next).
    GraspChosen {
        /// The job.
        job: JobId,
        /// The hand configuration the grasp needs.
        target: HandConfig,
        /// The grasp's quality measure (larger is better).
        quality: f64,
        /// Where the hand's centre goes over the object, table frame `[x, y]`, mm.
        #[serde(default, skip_serializing_if = "Option::is_none")]
        centre_mm: Option<[f64; 2]>,
        /// The hand's yaw (the thumb's direction), table frame, degrees.
        #[serde(default, skip_serializing_if = "Option::is_none")]
        yaw_deg: Option<f64>,
        /// The fingertip set the grasp was chosen for (`[[grasp.fingertip_sets]]` name);
        /// `null` in journals written before it was recorded.
        #[serde(default, skip_serializing_if = "Option::is_none")]
        fingertip_set: Option<String>,
    },
    /// An adjustment procedure from `start` to the job's target (stage `adjust`).
    /// A later `plan_made` in the same job replaces the rest of the procedure (a replan).
    PlanMade {
        /// The job.
        job: JobId,
        /// The planner's method (`paper`, `exact`, `time`).
        method: String,
        /// The configuration planned from (the measured one).
        start: HandConfig,
        /// The procedure; step `k` (1-based) is `instructions[k-1]`.
        instructions: Vec<Instruction>,
    },
    /// Write-ahead: step `step` is about to be sent to the arm or the hand.
    InstructionStarted {
        /// The job.
        job: JobId,
        /// Step number in the current plan, 1-based.
        step: usize,
        /// The instruction (must be the plan's step).
        instruction: Instruction,
    },
    /// Step `step` finished; `measured` is the configuration measured afterwards.
    InstructionDone {
        /// The job.
        job: JobId,
        /// Step number, 1-based.
        step: usize,
        /// Configuration measured after the instruction.
        measured: HandConfig,
    },
    /// After a crash: a started instruction whose `done` was never written, reconciled
    /// with the measured state. The rest of the job must be replanned.
    InstructionReconciled {
        /// The job.
        job: JobId,
        /// Step number, 1-based.
        step: usize,
        /// Whether the measurement shows the instruction took effect.
        executed: bool,
        /// The configuration measured (encoder, limit buttons, arm pose).
        measured: HandConfig,
        /// The finger the arm holds pressed, measured, or `null`.
        pressed: Option<usize>,
    },
    /// A fault; `measured`, when known, replaces the believed configuration.
    Fault {
        /// What kind of fault.
        fault: FaultKind,
        /// Human-readable detail.
        message: String,
        /// Configuration measured when the fault was seen, if any.
        measured: Option<HandConfig>,
    },
    /// The hand's configuration measured outside a procedure step (before a procedure
    /// is dispatched, after the grasp motion, after a reconnect). It replaces the
    /// believed configuration; a job in `adjust` must then replan from it.
    HandMeasured {
        /// The configuration measured (thumb encoder, limit buttons).
        measured: HandConfig,
        /// The finger the arm holds pressed, measured, or `null`.
        pressed: Option<usize>,
    },
    /// Homing began: the believed configuration is unknown until `homing_done`.
    HomingStarted {
        /// Why (fresh state, reset, disagreement…).
        reason: String,
    },
    /// Homing established the configuration (nothing pressed afterwards).
    HomingDone {
        /// The configuration found.
        measured: HandConfig,
    },
    /// The hand's firmware identified itself. A boot id other than the last one means
    /// the hand was reset: the believed configuration becomes unknown.
    HandIdentified {
        /// The firmware's boot id (changes on every reset).
        boot_id: u64,
        /// Firmware version string.
        firmware: String,
    },
    /// The hand driver reserved command sequence number `seq` (persisted before sending).
    HandSeqReserved {
        /// The boot id the command is for (must be the last identified one).
        boot_id: u64,
        /// The sequence number; numbers are gapless and never reused.
        seq: u64,
    },
    /// The arm controller identified itself.
    ArmIdentified {
        /// The controller's boot (session) id.
        boot_id: u64,
        /// Controller description.
        controller: String,
    },
    /// The arm driver reserved command sequence number `seq`.
    ArmSeqReserved {
        /// The boot id the command is for (must be the last identified one).
        boot_id: u64,
        /// The sequence number; numbers are gapless and never reused.
        seq: u64,
    },
    /// An operator's command.
    Operator {
        /// Which command.
        command: OperatorCommand,
    },
    /// Write-ahead: a phase of the grasp motion is about to be sent to the arm or the
    /// hand (stage `grasp-motion`).
    GraspStarted {
        /// The job.
        job: JobId,
        /// The phase.
        phase: GraspPhase,
    },
    /// A phase of the grasp motion finished.
    GraspDone {
        /// The job.
        job: JobId,
        /// The phase.
        phase: GraspPhase,
        /// The hand's configuration measured after it (the hand's phases), or `null`.
        #[serde(default, skip_serializing_if = "Option::is_none")]
        measured: Option<HandConfig>,
        /// What the device said (a contact's shortfall, the arm's pose).
        #[serde(default)]
        detail: String,
    },
    /// The current job completed (after the grasp motion).
    JobDone {
        /// The job.
        job: JobId,
    },
    /// A job (current or queued) failed and leaves the queue.
    JobFailed {
        /// The job.
        job: JobId,
        /// Why.
        reason: String,
    },
    /// Marker: the journal was explicitly truncated at its last good record on open.
    /// The dropped records are kept in the store's quarantine, never silently lost.
    JournalTruncated {
        /// Sequence number of the last good record kept (0: none).
        last_good_seq: u64,
        /// Where the first bad record was found.
        first_bad_seq: u64,
        /// How many stored entries were moved out of the journal.
        dropped: u64,
        /// The verifier's finding.
        reason: String,
    },
}

impl Event {
    /// The `kind` tag of the event, as written in JSON.
    pub fn kind(&self) -> &'static str {
        match self {
            Event::JobAccepted { .. } => "job_accepted",
            Event::JobStarted { .. } => "job_started",
            Event::FrameUsed { .. } => "frame_used",
            Event::PolygonFound { .. } => "polygon_found",
            Event::GraspChosen { .. } => "grasp_chosen",
            Event::PlanMade { .. } => "plan_made",
            Event::InstructionStarted { .. } => "instruction_started",
            Event::InstructionDone { .. } => "instruction_done",
            Event::InstructionReconciled { .. } => "instruction_reconciled",
            Event::Fault { .. } => "fault",
            Event::HandMeasured { .. } => "hand_measured",
            Event::HomingStarted { .. } => "homing_started",
            Event::HomingDone { .. } => "homing_done",
            Event::HandIdentified { .. } => "hand_identified",
            Event::HandSeqReserved { .. } => "hand_seq_reserved",
            Event::ArmIdentified { .. } => "arm_identified",
            Event::ArmSeqReserved { .. } => "arm_seq_reserved",
            Event::Operator { .. } => "operator",
            Event::GraspStarted { .. } => "grasp_started",
            Event::GraspDone { .. } => "grasp_done",
            Event::JobDone { .. } => "job_done",
            Event::JobFailed { .. } => "job_failed",
            Event::JournalTruncated { .. } => "journal_truncated",
        }
    }
}

/// An event with its schema version, as encoded: `{"version":1,"kind":…,…}`.
#[derive(Serialize)]
pub(crate) struct VersionedRef<'a> {
    pub(crate) version: u32,
    #[serde(flatten)]
    pub(crate) event: &'a Event,
}

/// Decoding side of [`VersionedRef`] (the version is checked before, by a probe).
#[derive(Deserialize)]
pub(crate) struct Versioned {
    #[serde(flatten)]
    pub(crate) event: Event,
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn json_carries_version_and_kind() {
        let e = Event::InstructionDone {
            job: 3,
            step: 2,
            measured: HandConfig::new(vec![0.0, 180.0], vec![50.0, 150.0]),
        };
        let text = serde_json::to_string(&VersionedRef {
            version: EVENT_VERSION,
            event: &e,
        })
        .unwrap();
        assert_eq!(
            text,
            r#"{"version":1,"kind":"instruction_done","job":3,"step":2,"measured":{"theta_deg":[0.0,180.0],"d_mm":[50.0,150.0]}}"#
        );
        let back: Versioned = serde_json::from_str(&text).unwrap();
        assert_eq!(back.event, e);
        assert_eq!(back.event.kind(), "instruction_done");
    }

    #[test]
    fn kind_matches_the_serde_tag_for_every_variant() {
        let c = HandConfig::new(vec![0.0], vec![10.0]);
        let all = [
            Event::JobAccepted {
                job: 1,
                object: "o".into(),
                fingertip_set: "f".into(),
                object_height_mm: None,
            },
            Event::JobStarted { job: 1 },
            Event::FrameUsed {
                job: 1,
                frame: "x".into(),
                width_px: 1,
                height_px: 1,
            },
            Event::PolygonFound {
                job: 1,
                vertices_mm: vec![[0.0, 1.0]],
            },
            Event::GraspChosen {
                job: 1,
                target: c.clone(),
                quality: 1.0,
                centre_mm: None,
                yaw_deg: None,
                fingertip_set: None,
            },
            Event::PlanMade {
                job: 1,
                method: "exact".into(),
                start: c.clone(),
                instructions: vec![],
            },
            Event::InstructionStarted {
                job: 1,
                step: 1,
                instruction: Instruction::Turn { delta_mm: 1.0 },
            },
            Event::InstructionDone {
                job: 1,
                step: 1,
                measured: c.clone(),
            },
            Event::InstructionReconciled {
                job: 1,
                step: 1,
                executed: true,
                measured: c.clone(),
                pressed: None,
            },
            Event::Fault {
                fault: FaultKind::Slip,
                message: "m".into(),
                measured: None,
            },
            Event::HandMeasured {
                measured: c.clone(),
                pressed: Some(1),
            },
            Event::HomingStarted { reason: "r".into() },
            Event::HomingDone { measured: c },
            Event::HandIdentified {
                boot_id: 1,
                firmware: "f".into(),
            },
            Event::HandSeqReserved { boot_id: 1, seq: 1 },
            Event::ArmIdentified {
                boot_id: 1,
                controller: "c".into(),
            },
            Event::ArmSeqReserved { boot_id: 1, seq: 1 },
            Event::Operator {
                command: OperatorCommand::Estop,
            },
            Event::JobDone { job: 1 },
            Event::JobFailed {
                job: 1,
                reason: "r".into(),
            },
            Event::JournalTruncated {
                last_good_seq: 1,
                first_bad_seq: 2,
                dropped: 1,
                reason: "r".into(),
            },
        ];
        for e in all {
            let v = serde_json::to_value(&e).unwrap();
            assert_eq!(v["kind"], e.kind(), "{e:?}");
        }
    }
}
