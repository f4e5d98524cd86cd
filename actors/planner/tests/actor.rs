//! Two processes over iceoryx2: the supervisor library spawns `planner-actor` from a
//! cell graph, this test is the sequencer. A plan request is answered with a procedure
//! that validates; the actor is SIGKILLed, reaped, its stale iceoryx2 node cleaned and
//! restarted by the policy, and answers again; SIGTERM stops it cleanly.

use cell_bus::Endpoint;
use cell_bus::messages::{ConfigMsg, PlanRequest, Procedure, method, plan_status};
use shared::cell_graph::CellGraph;
use shared::{CellConfig, HandConfig, HandFile, simulate};
use std::time::{Duration, Instant};
use supervisor::{Exit, Notice, Options, Supervisor};

const HAND: &str =
    "digits = 2\nthumb_mm = [0.0, 200.0]\nfinger_mm = [20.0, 180.0]\ngamma_deg = 45.0\nfingertip_radius_mm = 8.0\n";

fn cell_toml(cell: &str, program: &str) -> String {
    format!(
        r#"
[planner]
exact_budget_ms = 200

[cell]
name = "{cell}"
hand = "hand.toml"

[cell.restart]
policy = "on-failure"
max_restarts = 2
window_s = 60.0
backoff_initial_ms = 50
backoff_max_ms = 200

[[cell.actors]]
name = "planner"
kind = "planner"
program = "{program}"

[[cell.services]]
name = "planner/request"
type = "plan_request"

[[cell.services]]
name = "planner/procedure"
type = "procedure"

[[cell.connections]]
from = "sequencer"
to = "planner"
service = "planner/request"

[[cell.connections]]
from = "planner"
to = "sequencer"
service = "planner/procedure"
"#
    )
}

fn setup() -> (tempfile::TempDir, CellConfig, Options) {
    let dir = tempfile::tempdir().unwrap();
    // One cell per test: tests run in parallel and must never cross.
    static N: std::sync::atomic::AtomicU32 = std::sync::atomic::AtomicU32::new(0);
    let n = N.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
    let cell = format!("planner-it-{}-{n}", std::process::id());
    let text = cell_toml(&cell, env!("CARGO_BIN_EXE_planner-actor"));
    let path = dir.path().join("cell.toml");
    std::fs::write(&path, &text).unwrap();
    std::fs::write(dir.path().join("hand.toml"), HAND).unwrap();
    let config = CellConfig::load(&path).unwrap();
    let options = Options {
        config_path: path,
        program_dir: None,
        env: vec![("IOX2_LOG_LEVEL".into(), "Error".into())],
        halt_restart_after: Duration::ZERO,
    };
    (dir, config, options)
}

fn request(id: u64) -> PlanRequest {
    PlanRequest {
        request_id: id,
        job: 1,
        method: method::EXACT,
        pressed: 0,
        start: ConfigMsg::try_from(&start()).unwrap(),
        target: ConfigMsg::try_from(&target()).unwrap(),
    }
}

fn start() -> HandConfig {
    HandConfig::new(vec![0.0, 180.0], vec![50.0, 150.0])
}

fn target() -> HandConfig {
    HandConfig::new(vec![0.0, 180.0], vec![190.0, 40.0])
}

/// The answer to request `id` (answers to other requests, e.g. the history replayed to
/// a restarted actor, are skipped as a sequencer would).
fn answer(input: &cell_bus::Input<Procedure>, id: u64) -> Procedure {
    let deadline = Instant::now() + Duration::from_secs(20);
    while Instant::now() < deadline {
        while let Some(p) = input.take().unwrap() {
            if p.request_id == id {
                return p;
            }
        }
        let _ = input.listener().timed_wait(|_| {}, Duration::from_millis(50));
    }
    panic!("no answer to request {id}");
}

fn until(sup: &mut Supervisor, what: &str, done: impl Fn(&Notice) -> bool) -> Vec<Notice> {
    let deadline = Instant::now() + Duration::from_secs(20);
    let mut seen = Vec::new();
    while Instant::now() < deadline {
        for n in sup.poll() {
            let hit = done(&n);
            seen.push(n);
            if hit {
                return seen;
            }
        }
        std::thread::sleep(Duration::from_millis(10));
    }
    panic!("no {what} within 20 s; notices {seen:?}");
}

#[test]
fn the_planner_actor_answers_survives_a_sigkill_and_stops_cleanly() {
    let (_dir, config, options) = setup();
    let hand = HandFile::load(&options.config_path.with_file_name("hand.toml"))
        .unwrap()
        .to_spec()
        .unwrap();
    let mut sup = Supervisor::new(&config.cell, options).unwrap();
    sup.start().unwrap();
    sup.wait_ready(Duration::from_secs(20)).unwrap();

    let seq = Endpoint::new(&config.cell, "sequencer").unwrap();
    let out = seq.output::<PlanRequest>().unwrap();
    let input = seq.input::<Procedure>().unwrap();
    out.send(request(1)).unwrap();
    let p = answer(&input, 1);
    assert_eq!(p.status, plan_status::OK, "{}", p.error);
    // The same procedure as the library's, in-process.
    let problem = planner::Problem {
        hand: hand.clone(),
        start: start(),
        target: target(),
    };
    let direct = planner::plan(&problem, planner::Method::Exact, &planner::PlanOptions::default()).unwrap();
    assert_eq!(p.to_instructions().unwrap(), direct.instructions);
    assert_eq!(
        (p.moves as usize, p.proven_minimal),
        (direct.moves, direct.proven_minimal)
    );
    simulate(&hand, &start(), &p.to_instructions().unwrap(), Some(&target())).unwrap();

    // SIGKILL: reaped, its node cleaned, restarted by the policy, ready again.
    let pid = sup.pid("planner").unwrap();
    nix::sys::signal::kill(
        nix::unistd::Pid::from_raw(pid as i32),
        nix::sys::signal::Signal::SIGKILL,
    )
    .unwrap();
    let seen = until(&mut sup, "restart", |n| matches!(n, Notice::Ready { .. }));
    assert!(
        seen.iter()
            .any(|n| matches!(n, Notice::Died { exit: Exit::Signal(9), cleaned, .. } if cleaned.nodes >= 1)),
        "{seen:?}"
    );
    assert!(seen.iter().any(|n| matches!(n, Notice::Restarted { .. })), "{seen:?}");
    assert_ne!(sup.pid("planner"), Some(pid));
    out.send(request(2)).unwrap();
    assert_eq!(answer(&input, 2).status, plan_status::OK);

    // SIGTERM: the WaitSet returns, the actor exits 0.
    let exits = sup.stop(Duration::from_secs(10));
    assert_eq!(exits, vec![("planner".to_string(), Exit::Success)]);
}

#[test]
fn a_missing_program_is_named_before_anything_spawns() {
    let (_dir, mut config, options) = setup();
    config.cell.actors[0].program = "/nonexistent/planner-actor".into();
    let e = Supervisor::new(&config.cell, options).err().unwrap().to_string();
    assert!(
        e.contains("actor \"planner\"") && e.contains("/nonexistent/planner-actor"),
        "{e}"
    );
}

#[test]
fn the_shipped_cell_graph_checks() {
    let c = CellConfig::from_toml(include_str!("../../../config/cell.toml"), "config/cell.toml").unwrap();
    let g: &CellGraph = &c.cell;
    assert_eq!(g.inputs_of("planner")[0].service, "cell/planner/request");
}
