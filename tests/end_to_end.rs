//! The report's experiment (§V) end to end (issue 8): a queue of four jobs over the
//! bundled objects (banana, large clamp, apple, banana again) through the whole cell in the simulated world — `cellctl
//! run` and its six actor processes, the journal, the drivers, the world hosted by this
//! test (`cellctl::soak::Rig`). For each job the camera photographs the object (and the
//! simulated camera puts its true footprint on the table), the polygon, the grasp, the
//! plan from the configuration the last job left, every instruction against the wall,
//! then the grasp motion. The ground truth is checked per job, as the world is when the
//! job reports itself done (`cellctl::soak::check_finished`): the hand at the job's
//! planned configuration within the encoder resolution, the object carried rigidly from
//! where the camera saw it to the drop-off pose and let go on the table, the journal
//! verifies, every instruction started done or reconciled exactly once, every turn
//! number reached the motor once.
//!
//! The same with the whole cell SIGKILLed in the middle of the second object's
//! reconfiguration, then started again: the queue completes, nothing is done twice.

use cell_tests as common;
use cellctl::soak::{Next, Seen, check_finished};
use std::collections::BTreeMap;
use std::time::Duration;

/// The bundled objects the cell grasps (the strawberry, 30 mm across, is smaller than the
/// hand's fingertips can close on with room to squeeze: the grasp search finds none). The
/// apple is pushed by the closing fingertips (its true footprint is smaller than, and off the
/// centre of, the camera's perspective silhouette) before it is held: the delivery check
/// follows it from where it was gripped.
const QUEUE: [&str; 4] = ["011_banana", "051_large_clamp", "013_apple", "011_banana"];

/// Run the queue; with `crash_at`, SIGKILL the whole cell once, when the second job has
/// begun that many instructions (plus 40 ms), and start it again. The jobs' figures.
fn run_queue(crash_at: Option<usize>) -> BTreeMap<u64, cellctl::soak::JobCheck> {
    let rig = common::rig(&QUEUE, 100.0, 30.0);
    let state = rig.state("state");
    let mut seen = BTreeMap::new();
    let mut crashed = false;
    let mut runs = 0;
    loop {
        runs += 1;
        assert!(runs <= 3, "the cell did not finish its queue in 3 runs");
        let mut cell = rig.cell(&state).unwrap();
        let mut begun_in_second = 0;
        let exited = loop {
            match cell.next(Duration::from_secs(300)).unwrap() {
                Next::Line(l) => {
                    let Some((job, what)) = l.progress() else { continue };
                    if what.starts_with("delivered at the drop-off") {
                        seen.insert(job.expect("a job's line"), Seen::now(&rig.world));
                    }
                    if job == Some(2) && what.starts_with("adjust step ") {
                        begun_in_second += 1;
                        if !crashed && crash_at == Some(begun_in_second) {
                            std::thread::sleep(Duration::from_millis(40));
                            cell.kill_all().unwrap();
                            crashed = true;
                            break None;
                        }
                    }
                }
                Next::Silent => panic!("the cell is silent:\n{}", cell.output()),
                Next::Exited(st) => break Some((st, cell.output())),
            }
        };
        if let Some((st, out)) = exited {
            assert!(st.success(), "cellctl run failed:\n{out}");
            break;
        }
    }
    assert_eq!(crashed, crash_at.is_some(), "the crash point was reached");
    let jobs = check_finished(&rig, &state, &seen).unwrap();
    // the rig names the queue's images in order (`001_011_banana`, …)
    assert_eq!(jobs.len(), QUEUE.len(), "{jobs:?}");
    for (j, name) in jobs.values().zip(QUEUE) {
        assert!(j.object.ends_with(name), "job order: {jobs:?}");
    }
    jobs
}

#[test]
fn four_jobs_are_adjusted_for_grasped_and_delivered_at_the_drop_off() {
    let jobs = run_queue(None);
    assert!(jobs.values().all(|j| j.started > 0 && j.reconciled == 0), "{jobs:?}");
}

#[test]
fn a_crash_of_the_whole_cell_in_the_second_objects_reconfiguration_completes_the_queue_once() {
    let jobs = run_queue(Some(3));
    // the second job resumed: its interrupted instruction reconciled (or the kill fell
    // between two: a clean restart), nothing before it done again
    assert_eq!(
        (jobs[&1].reconciled, jobs[&3].reconciled, jobs[&4].reconciled),
        (0, 0, 0),
        "{jobs:?}"
    );
    assert!(jobs[&2].reconciled <= 1, "{jobs:?}");
}
