//! The hand actor's request → reply logic (`hand::actor::HandActor`) against the
//! simulated hand on a pseudo-terminal: a reset hand refuses turns until homed, homing
//! through the arm's operations, a turn from the journal's belief, a redelivered
//! instruction ignored, reconciliation after the fact, a turn cut short reconciled
//! from the thumb encoder.

mod common;

use cell_bus::actor::EstopLatch;
use cell_bus::messages::{ConfigMsg, ExecuteRequest, exec_command, exec_status};
use common::{WorldArm, rig, spec};
use hand::actor::{HandActor, MemStepLog, StepLog, StepRecord};
use shared::{HandConfig, Instruction};

fn req(seq: u64, command: u32, ins: Instruction, q: &HandConfig) -> ExecuteRequest {
    ExecuteRequest {
        seq,
        job: 1,
        step: 1,
        instruction: ins.into(),
        command,
        believed: ConfigMsg::try_from(q).unwrap(),
        pressed: 0,
        ..ExecuteRequest::default()
    }
}

fn near(a: &HandConfig, b: &HandConfig) -> bool {
    (0..a.d_mm.len()).all(|k| (a.d_mm[k] - b.d_mm[k]).abs() < 0.021 && (a.theta_deg[k] - b.theta_deg[k]).abs() < 1e-6)
}

#[test]
fn home_turn_and_measure_through_the_actor() {
    let q = HandConfig::new(vec![0.0, 120.0, 240.0], vec![80.0, 70.0, 90.0]);
    let r = rig(spec(), q.clone(), "", 1, 20.0);
    let drv = r.volatile();
    let mut actor = HandActor {
        trusted: drv.boot_matched(),
        drv,
        log: MemStepLog::default(),
        arm: Some(WorldArm(&r.world)),
        estop: EstopLatch::default(),
    };
    // a fresh memory: the boot id is new, the journal's belief is not trusted
    let turn = Instruction::Turn { delta_mm: -5.0 };
    let a = actor.execute(&req(9, exec_command::INSTRUCTION, turn, &q)).unwrap();
    assert_eq!((a.status, a.has_measured), (exec_status::FAULT, false), "{}", a.detail);
    assert!(a.detail.to_string().contains("home it"), "{}", a.detail);
    // homing establishes the world's configuration
    let h = actor.execute(&req(10, exec_command::HOME, turn, &q)).unwrap();
    assert_eq!(h.status, exec_status::DONE, "{}", h.detail);
    let homed = h.measured.to_config();
    assert!(
        near(&homed, &r.world.truth().to_config()),
        "{homed:?} {:?}",
        r.world.truth()
    );
    // a turn from the believed (homed) configuration: every digit moves, measured afterwards
    let up = Instruction::Turn { delta_mm: 5.0 };
    let a = actor.execute(&req(11, exec_command::INSTRUCTION, up, &homed)).unwrap();
    assert_eq!(a.status, exec_status::DONE, "{}", a.detail);
    let m = a.measured.to_config();
    let mut expected = homed.clone();
    expected.d_mm.iter_mut().for_each(|d| *d += 5.0);
    assert!(
        near(&m, &expected) && near(&m, &r.world.truth().to_config()),
        "{m:?} {expected:?}"
    );
    // handed again (history after a restart): ignored, nothing moves
    assert!(actor.execute(&req(11, exec_command::INSTRUCTION, up, &homed)).is_none());
    assert!(near(&r.world.truth().to_config(), &expected));
    // reconciliation of request 11 after the fact: the encoder says it was executed
    let c = actor.execute(&req(11, exec_command::MEASURE, up, &homed)).unwrap();
    assert_eq!(
        (c.status, c.detail.to_string().as_str()),
        (exec_status::DONE, "executed")
    );
    assert!(near(&c.measured.to_config(), &expected));
    // a request the actor never took: not executed, the belief stands
    let c = actor.execute(&req(12, exec_command::MEASURE, up, &m)).unwrap();
    assert_eq!(c.detail.to_string(), "not executed");
    // the arm's instructions are refused, nothing moves
    let p = actor
        .execute(&req(
            13,
            exec_command::INSTRUCTION,
            Instruction::Press { finger: 1 },
            &m,
        ))
        .unwrap();
    assert_eq!(p.status, exec_status::REFUSED);
    assert!(near(&r.world.truth().to_config(), &expected));
    // a turn sent before an e-stop that the actor (a killed one's successor, told the
    // e-stop's time) takes after it: halted, nothing moves, and not recorded as taken
    let sent = req(14, exec_command::INSTRUCTION, up, &m).stamped();
    actor.estop.trip_at(sent.sent_ns + 1);
    let h = actor.execute(&sent).unwrap();
    assert_eq!(h.status, exec_status::HALTED, "{}", h.detail);
    assert!(near(&r.world.truth().to_config(), &expected));
    let c = actor.execute(&req(14, exec_command::MEASURE, up, &m)).unwrap();
    assert_eq!(c.detail.to_string(), "not executed");
    // one sent after it (after the resume) is carried out
    std::thread::sleep(std::time::Duration::from_millis(1));
    let a = actor
        .execute(&req(15, exec_command::INSTRUCTION, up, &m).stamped())
        .unwrap();
    assert_eq!(a.status, exec_status::DONE, "{}", a.detail);
}

#[test]
fn a_turn_interrupted_part_way_is_reconciled_from_the_encoder() {
    let q = HandConfig::new(vec![0.0, 120.0, 240.0], vec![80.0, 70.0, 90.0]);
    let r = rig(spec(), q.clone(), "", 1, 20.0);
    // the step record of a 10 mm turn, then only 2 mm of motion (a host killed part way)
    let mut drv = r.volatile();
    let before = drv.read_encoder().unwrap();
    let mut log = MemStepLog::default();
    log.write(&StepRecord {
        seq: 20,
        boot_id: drv.identity().unwrap().boot_id,
        encoder_before: before,
        believed: q.clone(),
        pressed: None,
    })
    .unwrap();
    drv.assume(hand::Belief::known(&q, None)).unwrap();
    drv.turn_mm(-2.0, false).unwrap();
    let mut actor = HandActor {
        trusted: true,
        drv,
        log,
        arm: None::<WorldArm<'_>>,
        estop: EstopLatch::default(),
    };
    let c = actor
        .execute(&req(
            20,
            exec_command::MEASURE,
            Instruction::Turn { delta_mm: -10.0 },
            &q,
        ))
        .unwrap();
    assert_eq!(c.detail.to_string(), "executed");
    // measured, not believed: 2 mm of the 10 mm
    let m = c.measured.to_config();
    assert!(
        (m.d_mm[0] - 78.0).abs() < 0.021 && (m.d_mm[1] - 68.0).abs() < 0.021,
        "{m:?}"
    );
}
