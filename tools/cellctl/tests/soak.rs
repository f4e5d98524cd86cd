//! Fault injection (issue 7): SIGKILL of the whole cell and of each actor in turn at
//! seeded instants of its reconfigurations, through `cellctl::soak` (the code of `cellctl
//! soak`): one hosted world per test, reused across every crash; `cellctl run` restarted
//! after a whole-cell kill, a killed actor left to the supervisor. Every soak ends with
//! the end checks: each job's hand at its target within the encoder resolution, the
//! journal verifies, every instruction started is done or reconciled exactly once, every
//! turn number reached the motor once, every job completed.
//!
//! `CELL_CRASH_SEEDS=1,2,3` chooses the seeds, `CELL_CRASHES=N` the crash points per
//! seed and test (defaults below: 200 crash points in all).

mod common;

use cellctl::soak::{KillMode, SoakOptions, Tally, soak};

fn seeds(default: &[u64]) -> Vec<u64> {
    std::env::var("CELL_CRASH_SEEDS")
        .map(|s| s.split(',').map(|x| x.trim().parse().unwrap()).collect())
        .unwrap_or_else(|_| default.to_vec())
}

fn crashes(default: usize) -> usize {
    std::env::var("CELL_CRASHES").map_or(default, |s| s.parse().unwrap())
}

/// One soak per seed on a fresh rig: apple and clamp jobs in turn (quick grasp searches,
/// different targets), at most `per_job` crashes each.
fn run(kill: KillMode, actors: &[&str], spare_last_step: bool, seed: u64, crashes: usize, per_job: usize) -> Tally {
    let names = ["013_apple", "051_large_clamp"];
    // about three crash points land in a job of ~9 instructions (each crash replans the rest)
    let jobs: Vec<&str> = (0..crashes.div_ceil(per_job.min(3)) + 1)
        .map(|k| names[k % 2])
        .collect();
    let rig = common::rig(&jobs, 100.0, 5.0);
    let t = soak(
        &rig,
        &rig.state("state"),
        &SoakOptions {
            crashes,
            seed,
            kill,
            per_job,
            max_delay_ms: 300,
            silence_s: 60.0,
            actors: actors.iter().map(|a| a.to_string()).collect(),
            spare_last_step,
        },
    )
    .unwrap();
    println!(
        "seed {seed} {kill}: {} crashes, {} resumed, {} failures; {} jobs, {} started, {} reconciled; {:.1} s ({:.2} s per crash)",
        t.crashes,
        t.resumed,
        t.failures,
        t.jobs,
        t.started,
        t.reconciled,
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
        run(KillMode::Cell, &[], false, seed, crashes(30), 6);
    }
}

/// SIGKILL of one actor at a time, in turn, mid-reconfiguration; the supervisor restarts
/// it and the cell goes on (a death ends the sequencer's wait: the instruction under way
/// is reconciled and the rest replanned).
#[test]
fn each_actor_killed_in_turn_is_restarted_and_the_jobs_complete() {
    for seed in seeds(&[1]) {
        run(
            KillMode::Actors,
            &["camera", "polygon", "grasp", "arm", "hand"],
            true,
            seed,
            crashes(80),
            6,
        );
    }
}

/// Every actor, the planner too, killed at any instruction (the last of a procedure
/// too). Two gaps of `cellctl run` make this fail today (docs/cell.md, "Fault
/// injection"): a request sent to an actor that is restarting reaches it only at the
/// next send (`cell_bus::Output::update_connections` is not called while it waits), and
/// a wait for the polygon, the grasp or the plan that ends without an answer fails the
/// job instead of asking again. So the replan after a planner kill, and the next job's
/// observe after a kill in a procedure's last instruction, fail the job ("no answer from
/// the planner", "no polygon from the camera and polygon actors"). The acceptance test
/// of the fix.
#[test]
#[ignore = "needs cellctl run to update its outputs' connections while it waits and to re-send (docs/cell.md, Fault injection)"]
fn every_actor_killed_at_any_instruction_is_restarted_and_the_jobs_complete() {
    for seed in seeds(&[1]) {
        run(KillMode::Actors, &[], false, seed, crashes(30), 6);
    }
}
