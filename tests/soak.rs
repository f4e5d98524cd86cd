//! Fault injection (issue 7): SIGKILL of the whole cell and of an actor at
//! seeded instants of its reconfigurations, through `cellctl::soak` (the code of `cellctl
//! soak`): one hosted world per test, reused across every crash; `cellctl run` restarted
//! after a whole-cell kill, a killed actor left to the supervisor. Every soak ends with
//! the end checks: each job's hand at its target within the encoder resolution, the
//! journal verifies, every instruction started is done or reconciled exactly once, every
//! turn number reached the motor once, every job completed.
//!
//! `CELL_CRASH_SEEDS=1,2,3` chooses the seeds, `CELL_CRASHES=N` the crash points per
//! seed and test (default in CI: 4 seeds x 30 whole-cell kills, 2 seeds x 30 kills of
//! every actor in turn, 30 hand-actor kills = 210 crash points).

use cell_tests as common;
use cellctl::soak::{KillMode, SoakOptions, Tally, soak};

fn seeds(default: &[u64]) -> Vec<u64> {
    std::env::var("CELL_CRASH_SEEDS")
        .map(|s| s.split(',').map(|x| x.trim().parse().unwrap()).collect())
        .unwrap_or_else(|_| default.to_vec())
}

fn crashes(default: usize) -> usize {
    std::env::var("CELL_CRASHES").map_or(default, |s| s.parse().unwrap())
}

/// The actors to kill (empty: every one), instructions spared at a procedure's end,
/// answers waited for, s.
struct Targets<'a>(&'a [&'a str], usize, f64);

/// One soak per seed on a fresh rig.
fn run(
    kill: KillMode,
    Targets(actors, spare_tail, answer_s): Targets<'_>,
    seed: u64,
    crashes: usize,
    per_job: usize,
) -> Tally {
    // one banana job per state directory (the bundled object whose grasp motion
    // delivers it), up to `per_job` crashes each, then a fresh rig and state directory
    let t = soak(
        &common::rig_options(&["011_banana"], 100.0, answer_s),
        &SoakOptions {
            crashes,
            seed,
            kill,
            per_job,
            max_delay_ms: 300,
            silence_s: 60.0,
            actors: actors.iter().map(|a| a.to_string()).collect(),
            spare_tail,
        },
    )
    .unwrap();
    println!(
        "seed {seed} {kill}: {} crashes, {} resumed, {} failures; {} jobs, {} started, {} reconciled, {} half-created service(s) removed; {:.1} s ({:.2} s per crash)",
        t.crashes,
        t.resumed,
        t.failures,
        t.jobs,
        t.started,
        t.reconciled,
        t.abandoned_services,
        t.seconds,
        t.seconds / t.crashes.max(1) as f64
    );
    assert!(t.failed.is_empty(), "{:#?}", t.failed);
    assert_eq!(t.crashes, crashes, "crash points injected: {:#?}", t.points);
    assert_eq!(t.resumed, t.crashes, "{:#?}", t.points);
    assert!(t.reconciled > 0, "no crash interrupted an instruction");
    t
}

/// SIGKILL of `cellctl run` and every actor (its process group) mid-reconfiguration,
/// then a restart: the job resumes (the interrupted instruction reconciled with the
/// measured state, the rest replanned).
#[test]
fn the_whole_cell_killed_at_seeded_instants_resumes_every_job() {
    for seed in seeds(&[1, 2, 3, 4]) {
        run(KillMode::Cell, Targets(&[], 0, 5.0), seed, crashes(30), 8);
    }
}

/// SIGKILL of the hand actor mid-reconfiguration; the supervisor restarts it and the
/// cell goes on: the sequencer's wait for the acknowledgement ends with the death, the
/// instruction under way is reconciled with the measurement (the hand's step record in
/// the state directory and its encoder, or the arm's pose) and the rest replanned.
/// (It used to fail about once in 50 kills: a restarted hand actor handed the service's
/// history ran the job's homing again; homing now carries its journal record number, and
/// the actor ignores it as it ignores an instruction it has taken.)
#[test]
fn the_hand_actor_killed_mid_reconfiguration_is_restarted_and_the_jobs_complete() {
    for seed in seeds(&[1]) {
        run(KillMode::Actors, Targets(&["hand"], 0, 3.0), seed, crashes(30), 6);
    }
}

/// Every actor killed in turn at any instruction: the supervisor restarts it; the
/// sequencer's outputs reconnect while it waits (a request sent to a restarting actor
/// reaches it from the service's history), a request whose answer died with its actor
/// is asked again, and a measurement is never mistaken for the late acknowledgement of
/// the instruction of the same number (acks name their command).
#[test]
fn every_actor_killed_at_any_instruction_is_restarted_and_the_jobs_complete() {
    for seed in seeds(&[1, 2]) {
        run(KillMode::Actors, Targets(&[], 0, 3.0), seed, crashes(30), 6);
    }
}
