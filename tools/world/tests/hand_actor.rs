//! The hand actor's request → reply logic (`hand::actor::HandActor`) against the
//! simulated hand on a pseudo-terminal: a turn from the journal's belief, a redelivered
//! instruction ignored, a turn interrupted by a killed host reconciled from the thumb
//! encoder, homing through the arm's operations.

mod common;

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
    }
}

#[test]
fn turns_measure_and_home_through_the_actor() {
    let q = HandConfig::new(vec![0.0, 120.0, 240.0], vec![80.0, 70.0, 90.0]);
    let r = rig(spec(), q.clone(), "", 1, 20.0);
    let mut actor = HandActor {
        drv: r.volatile(),
        log: MemStepLog::default(),
        arm: Some(WorldArm(&r.world)),
    };
    // a turn from the believed configuration: every digit moves, measured afterwards
    let a = actor
        .execute(&req(
            10,
            exec_command::INSTRUCTION,
            Instruction::Turn { delta_mm: -5.0 },
            &q,
        ))
        .unwrap();
    assert_eq!(a.status, exec_status::DONE, "{}", a.detail);
    let m = a.measured.to_config();
    assert!(
        (m.d_mm[0] - 75.0).abs() < 0.021 && (m.d_mm[2] - 85.0).abs() < 0.021,
        "{m:?}"
    );
    let truth = r.world.truth().to_config();
    assert!((truth.d_mm[1] - 65.0).abs() < 0.021, "{truth:?}");
    // handed again (history after a restart): ignored, nothing moves
    assert!(
        actor
            .execute(&req(
                10,
                exec_command::INSTRUCTION,
                Instruction::Turn { delta_mm: -5.0 },
                &q
            ))
            .is_none()
    );
    assert!((r.world.truth().to_config().d_mm[1] - 65.0).abs() < 0.021);
    // reconciliation of request 10: the encoder says it was executed
    let c = actor
        .execute(&req(
            10,
            exec_command::MEASURE,
            Instruction::Turn { delta_mm: -5.0 },
            &q,
        ))
        .unwrap();
    assert_eq!(
        (c.status, c.detail.to_string().as_str()),
        (exec_status::DONE, "executed")
    );
    assert!((c.measured.to_config().d_mm[0] - 75.0).abs() < 0.021);
    // a request the actor never took: not executed, the belief stands
    let c = actor
        .execute(&req(11, exec_command::MEASURE, Instruction::Turn { delta_mm: 3.0 }, &m))
        .unwrap();
    assert_eq!(c.detail.to_string(), "not executed");
    // the arm's instructions are refused
    let p = actor
        .execute(&req(
            12,
            exec_command::INSTRUCTION,
            Instruction::Press { finger: 1 },
            &m,
        ))
        .unwrap();
    assert_eq!(p.status, exec_status::REFUSED);
    // homing establishes the world's configuration
    let h = actor
        .execute(&req(13, exec_command::HOME, Instruction::Turn { delta_mm: 0.0 }, &m))
        .unwrap();
    assert_eq!(h.status, exec_status::DONE, "{}", h.detail);
    let truth = r.world.truth().to_config();
    let homed = h.measured.to_config();
    for k in 0..3 {
        assert!((homed.d_mm[k] - truth.d_mm[k]).abs() < 0.021, "{homed:?} {truth:?}");
        assert!(
            (homed.theta_deg[k] - truth.theta_deg[k]).abs() < 1e-6,
            "{homed:?} {truth:?}"
        );
    }
}

#[test]
fn a_turn_cut_by_the_watchdog_is_reconciled_from_the_encoder() {
    let q = HandConfig::new(vec![0.0, 120.0, 240.0], vec![80.0, 70.0, 90.0]);
    let r = rig(spec(), q.clone(), "", 1, 1.0);
    // the step record of a turn whose host died after sending it: written, then the
    // motor moved part of the way (the world's own turn stands for it)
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
        drv,
        log,
        arm: None::<WorldArm>,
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
    let m = c.measured.to_config();
    // measured, not believed: 2 mm of the 10 mm
    assert!(
        (m.d_mm[0] - 78.0).abs() < 0.021 && (m.d_mm[1] - 68.0).abs() < 0.021,
        "{m:?}"
    );
}
