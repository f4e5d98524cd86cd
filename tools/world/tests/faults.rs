//! Protocol tests through a real pseudo-terminal pair: every fault type is survived
//! without a double motion (the firmware's command log holds each sequence number once,
//! and the hand ends where the driver believes it is) and without a wrong believed
//! configuration (every known digit matches the world's ground truth).
mod common;
use common::*;
use hand::homing::{HomingError, HomingOptions, home};
use hand::{Driver, DriverError, HandMemory, VolatileMemory};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use shared::HandConfig;
use std::collections::HashSet;

#[derive(Debug, Default)]
struct Tally {
    turns: usize,
    slips: usize,
    resets: usize,
    homings: usize,
}

fn start() -> HandConfig {
    HandConfig::new(vec![0.0, 120.0, 240.0], vec![80.0, 70.0, 90.0])
}

fn assert_belief_true(r: &Rig, d: &Driver<impl HandMemory>, tol: f64, what: &str) {
    let t = r.world.truth();
    for (k, b) in d.belief().d_mm.iter().enumerate() {
        if let Some(b) = b {
            assert!(
                (t.d_mm[k] - b).abs() <= tol,
                "{what}: digit {k} believed {b}, truly {} ({t:?})",
                t.d_mm[k]
            );
        }
    }
    for (k, b) in d.belief().theta_deg.iter().enumerate() {
        if let Some(b) = b {
            assert!(
                (t.theta_deg[k] - b).abs() <= 1e-6,
                "{what}: angle {k} believed {b}, truly {}",
                t.theta_deg[k]
            );
        }
    }
}

fn rehome(r: &Rig, d: &mut Driver<impl HandMemory>, tally: &mut Tally) {
    for _ in 0..20 {
        tally.homings += 1;
        match home(d, &mut WorldArm(&r.world), &HomingOptions::default()) {
            Ok(_) => return,
            Err(HomingError::Driver(DriverError::Reset { .. })) => tally.resets += 1,
            Err(HomingError::Driver(DriverError::Slip { .. })) => tally.slips += 1,
            Err(e) => panic!("homing failed: {e}"),
        }
    }
    panic!("homing never completed");
}

/// Random presses, releases (verified by nudges) and guarded turns.
fn exercise(r: &Rig, d: &mut Driver<impl HandMemory>, seed: u64, turns: usize, tol: f64) -> Tally {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut tally = Tally::default();
    let spec = r.world_spec();
    let n = spec.digits();
    for i in 0..turns {
        if d.belief().d_mm.iter().any(Option::is_none) {
            rehome(r, d, &mut tally);
            assert_belief_true(r, d, tol, "after homing");
        }
        if rng.gen_bool(0.4) {
            match d.belief().pressed {
                Some(_) => {
                    let j = r.world.release().unwrap();
                    assert_eq!(d.belief_mut().released(), Some(j));
                    // unverified: the guard refuses to turn
                    assert!(matches!(
                        d.turn_mm(0.1, false),
                        Err(DriverError::Guard(hand::GuardError::Unverified { .. }))
                    ));
                    // verify re-engagement before the next turn
                    for _ in 0..10 {
                        if r.world.nudge(j).unwrap() {
                            d.belief_mut().verified(j);
                            break;
                        }
                        r.world.press(j).unwrap();
                        r.world.release();
                    }
                    assert!(d.belief().unverified.is_empty(), "finger {j} never re-engaged");
                }
                None => {
                    let j = rng.gen_range(1..n);
                    r.world.press(j).unwrap();
                    d.belief_mut().pressed = Some(j);
                }
            }
        }
        let b = d.belief().clone();
        let (mut lo, mut hi) = (f64::NEG_INFINITY, f64::INFINITY);
        for k in (0..n).filter(|&k| b.engaged(k)) {
            let l = spec.limits(k);
            let dk = b.d_mm[k].unwrap();
            lo = lo.max(l.lo_mm - dk);
            hi = hi.min(l.hi_mm - dk);
        }
        let delta = rng.gen_range(lo * 0.9..=hi * 0.9).clamp(-25.0, 25.0);
        tally.turns += 1;
        match d.turn_mm(delta, false) {
            Ok(_) => {}
            Err(DriverError::Slip { .. }) => tally.slips += 1,
            Err(DriverError::Reset { .. }) => {
                tally.resets += 1;
                assert!(
                    d.belief().d_mm.iter().all(Option::is_none),
                    "a reset must forget the extensions"
                );
            }
            Err(e) => panic!("turn {i} ({delta:+.2} mm): {e}"),
        }
        assert_belief_true(r, d, tol, &format!("after turn {i}"));
    }
    if d.belief().d_mm.iter().any(Option::is_none) {
        rehome(r, d, &mut tally);
    }
    assert_belief_true(r, d, tol, "at the end");
    tally
}

fn executed_once(r: &Rig) {
    let log = r.world.command_log();
    let mut seen = HashSet::new();
    for e in &log {
        assert!(seen.insert(e.seq), "sequence number {} executed twice: {log:?}", e.seq);
    }
    assert!(!log.is_empty());
}

fn run(faults: &str, seed: u64, turns: usize, tol: f64) -> (Tally, world::Stats) {
    let r = rig(spec(), start(), faults, seed, 40.0);
    let mut d = r.volatile();
    d.assume(hand::Belief::known(&start(), None)).unwrap();
    let tally = exercise(&r, &mut d, seed, turns, tol);
    executed_once(&r);
    (tally, r.world.stats())
}

const RES: f64 = 0.02 + 1e-9;

#[test]
fn garbled_bytes_both_ways() {
    let (t, s) = run("garble=0.01", 11, 25, RES);
    assert!(s.garbled > 5, "{s:?} {t:?}");
}

#[test]
fn dropped_bytes_both_ways() {
    let (t, s) = run("drop=0.01", 12, 25, RES);
    assert!(s.dropped > 5, "{s:?} {t:?}");
}

#[test]
fn unplug_longer_than_the_watchdog() {
    let (t, s) = run("disconnect=0.04:400", 13, 25, RES);
    assert!(s.disconnects >= 1, "{s:?} {t:?}");
}

#[test]
fn a_re_plug_that_resets_the_arduino_is_detected_by_the_boot_id() {
    let (t, s) = run("disconnect=0.04:200:reset", 21, 25, RES);
    assert!(s.disconnects >= 1 && s.resets >= 1, "{s:?} {t:?}");
    assert!(t.resets >= 1 && t.homings >= 1, "{t:?}");
}

#[test]
fn arduino_resets_forget_the_configuration_and_homing_recovers_it() {
    let (t, s) = run("reset=0.03", 14, 40, RES);
    assert!(s.resets >= 1 && t.resets >= 1 && t.homings >= 1, "{s:?} {t:?}");
}

#[test]
fn fingers_that_fail_to_re_engage_are_caught_by_the_nudge() {
    let (t, s) = run("noengage=0.4", 15, 25, RES);
    assert!(s.loose >= 1, "{s:?} {t:?}");
}

#[test]
fn stalls_are_slip_faults_with_the_measured_configuration() {
    let (t, s) = run("stall=0.25", 16, 25, RES);
    assert!(s.stalls >= 1 && t.slips >= 1, "{s:?} {t:?}");
}

/// With missed steps every turn's travel is the encoder's, so a finger's belief drifts
/// by up to one count per turn it takes part in: checked against the slip tolerance.
const DRIFT: f64 = 0.3;

#[test]
fn missed_steps_are_measured_by_the_encoder() {
    let (t, _) = run("miss=0.02", 17, 25, DRIFT);
    assert!(t.slips >= 1, "{t:?}");
}

#[test]
fn everything_at_once() {
    run(
        "garble=0.003,drop=0.003,disconnect=0.01:350,reset=0.01,noengage=0.2,stall=0.05,miss=0.002",
        18,
        30,
        DRIFT,
    );
}

#[test]
fn a_reset_in_the_middle_of_a_turn_is_detected_and_the_turn_is_not_repeated() {
    let r = rig(spec(), start(), "", 20, 2.0);
    let mut d = r.volatile();
    d.assume(hand::Belief::known(&start(), None)).unwrap();
    std::thread::scope(|s| {
        s.spawn(|| {
            std::thread::sleep(std::time::Duration::from_millis(150));
            r.world.reset_arduino();
        });
        match d.turn_mm(30.0, false) {
            Err(DriverError::Reset { .. }) => {}
            other => panic!("expected a reset, got {other:?}"),
        }
    });
    assert!(d.belief().d_mm.iter().all(Option::is_none));
    let moved = r.world.truth().d_mm[0] - 80.0;
    assert!(
        moved > 0.5 && moved < 29.0,
        "the reset should have cut the turn: {moved}"
    );
    assert_eq!(r.world.command_log().len(), 1);
    let mut tally = Tally::default();
    rehome(&r, &mut d, &mut tally);
    assert_eq!((tally.homings, tally.resets), (1, 0), "the reset is reported once");
    assert_belief_true(&r, &d, RES, "after homing");
    executed_once(&r);
}

#[test]
fn a_restarted_host_never_reuses_a_sequence_number() {
    let r = rig(spec(), start(), "", 19, 40.0);
    let path = r.dir.path().join("mem.json");
    let mut d = r.driver(hand::FileMemory::new(&path));
    d.assume(hand::Belief::known(&start(), None)).unwrap();
    d.turn_mm(5.0, false).unwrap();
    drop(d);
    let mut d = r.driver(hand::FileMemory::new(&path));
    assert!(d.boot_matched());
    d.assume(hand::Belief::known(&r.world.truth().to_config(), None))
        .unwrap();
    d.turn_mm(5.0, false).unwrap();
    executed_once(&r);
    assert_eq!(r.world.command_log().len(), 2);
    assert!((r.world.truth().d_mm[0] - 90.0).abs() < 1e-9);
    // a host restarted with a fresh memory after a reset learns that nothing is known
    drop(d);
    r.world.reset_arduino();
    std::thread::sleep(std::time::Duration::from_millis(100));
    let d = r.driver(hand::FileMemory::new(&path));
    assert!(!d.boot_matched());
    let _ = VolatileMemory::default();
}
