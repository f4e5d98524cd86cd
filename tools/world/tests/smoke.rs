mod common;
use common::*;
use hand::{Belief, TurnOutcome};
use shared::HandConfig;

#[test]
fn identify_turn_and_encoder_agree_with_the_world() {
    let q = HandConfig::new(vec![0.0, 120.0, 240.0], vec![80.0, 70.0, 90.0]);
    let r = rig(spec(), q.clone(), "", 1, 20.0);
    let mut d = r.volatile();
    assert_eq!(d.identity().unwrap().boot_id, r.world.boot_id());
    d.assume(Belief::known(&q, None)).unwrap();
    let rep = d.turn_mm(12.5, false).unwrap();
    assert_eq!(rep.outcome, TurnOutcome::Complete);
    let t = r.world.truth();
    assert!((t.d_mm[0] - 92.5).abs() < 1e-9, "{t:?}");
    assert!(close(&t.d_mm, &d.belief().d_mm, 0.02), "{t:?} {:?}", d.belief());
    // the guard refuses what would leave the limits
    assert!(d.turn_mm(40.0, false).is_err());
    assert_eq!(r.world.truth().d_mm, t.d_mm);
}
