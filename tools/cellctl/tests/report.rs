//! `cellctl report`: a journal made here the way the cell writes it, on the bundled banana
//! image: homing, the real polygon (the polygon pipeline on the image), the real grasp
//! (the grasp actor's chooser from the homed configuration), the real procedure (the
//! planner), each instruction started and done with the simulated configuration, a crash
//! reconciled in the middle and the rest replanned. The page must hold the image with the
//! outline, the recomputed grasp equal to the journaled one, both plans' instructions with
//! their modelled durations and times, and the job's journal excerpt, with no external
//! asset.

use journal_store::{Durability, JournalStore, OpenOptions, Recovery};
use planner::{Method, PlanOptions, Problem};
use shared::journal::Event;
use shared::{CellConfig, HandConfig, HandFile, Instruction, simulate};
use std::path::{Path, PathBuf};
use std::process::Command;

fn repo() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../..")
        .canonicalize()
        .unwrap()
}

/// Pressed finger after each step of `steps`.
fn pressed_after(steps: &[Instruction]) -> Vec<Option<usize>> {
    let mut p = None;
    steps
        .iter()
        .map(|i| {
            match *i {
                Instruction::Press { finger } => p = Some(finger),
                Instruction::Release { .. } => p = None,
                _ => {}
            }
            p
        })
        .collect()
}

#[test]
fn report_page_of_a_job_with_a_crash_and_a_replan() {
    let repo = repo();
    let config = repo.join("config/cell.toml");
    let objects = repo.join("config/objects");
    let cell = CellConfig::load(&config).unwrap();
    let hand = HandFile::load(&cell.cell.hand).unwrap().to_spec().unwrap();

    // The polygon, as the polygon actor finds it.
    let cam = polygon::CameraFile::load(&objects.join("011_banana.camera.toml")).unwrap();
    let img = camera::read_image(&objects.join("011_banana.png")).unwrap();
    let outline = polygon::Polygonizer::new(cell.polygon, cam.homography().unwrap())
        .unwrap()
        .polygonize_mat(&img)
        .unwrap()
        .outline_mm
        .into_iter()
        .map(|p| cell.cell_geometry.camera_to_table(p)) // the actor's output frame
        .collect::<Vec<_>>();
    // The grasp, as the grasp actor chooses it from the homed configuration.
    let home = HandConfig::new(cell.world.start_theta_deg.clone(), cell.world.start_d_mm.clone());
    let chooser = grasp::actor::Chooser::from_config(&cell, &cell.cell.hand).unwrap();
    let (_, outcome) = chooser.find(outline.clone(), &home).unwrap();
    let target = outcome.chosen.target.clone();
    let options = PlanOptions::from_config(&cell);
    let plan = |from: &HandConfig| {
        planner::plan(
            &Problem {
                hand: hand.clone(),
                start: from.clone(),
                target: target.clone(),
            },
            Method::Exact,
            &options,
        )
        .unwrap()
        .instructions
    };
    let first = plan(&home);
    let configs = simulate(&hand, &home, &first, Some(&target)).unwrap();
    // Crash during the first step after which nothing is pressed (not the last one).
    let pressed = pressed_after(&first);
    let crash = (1..first.len() - 1)
        .find(|&k| pressed[k].is_none())
        .expect("a step with nothing pressed after it");

    let mut events = vec![
        Event::JobAccepted {
            job: 1,
            object: "011_banana".into(),
            fingertip_set: "chosen by the grasp search".into(),
            object_height_mm: None,
        },
        Event::HomingStarted { reason: "fresh".into() },
        Event::HomingDone { measured: home.clone() },
        Event::JobStarted { job: 1 },
        Event::FrameUsed {
            job: 1,
            frame: "011_banana.png (frame 1)".into(),
            width_px: 0,
            height_px: 0,
        },
        Event::PolygonFound {
            job: 1,
            vertices_mm: outline.clone(),
        },
        Event::GraspChosen {
            job: 1,
            target: target.clone(),
            quality: outcome.chosen.quality,
            centre_mm: None,
            yaw_deg: None,
            fingertip_set: None,
        },
        Event::PlanMade {
            job: 1,
            method: "exact".into(),
            start: home.clone(),
            instructions: first.clone(),
        },
    ];
    for (k, ins) in first.iter().enumerate().take(crash + 1) {
        events.push(Event::InstructionStarted {
            job: 1,
            step: k + 1,
            instruction: *ins,
        });
        if k < crash {
            events.push(Event::InstructionDone {
                job: 1,
                step: k + 1,
                measured: configs[k].clone(),
            });
        }
    }
    let measured = configs[crash].clone();
    events.push(Event::InstructionReconciled {
        job: 1,
        step: crash + 1,
        executed: true,
        measured: measured.clone(),
        pressed: None,
    });
    let rest = plan(&measured);
    let rest_configs = simulate(&hand, &measured, &rest, Some(&target)).unwrap();
    events.push(Event::PlanMade {
        job: 1,
        method: "exact".into(),
        start: measured.clone(),
        instructions: rest.clone(),
    });
    for (k, ins) in rest.iter().enumerate() {
        events.push(Event::InstructionStarted {
            job: 1,
            step: k + 1,
            instruction: *ins,
        });
        events.push(Event::InstructionDone {
            job: 1,
            step: k + 1,
            measured: rest_configs[k].clone(),
        });
    }
    events.push(Event::JobDone { job: 1 });
    // A second job accepted and never started: not reported.
    events.push(Event::JobAccepted {
        job: 2,
        object: "013_apple".into(),
        fingertip_set: "chosen by the grasp search".into(),
        object_height_mm: None,
    });

    let dir = tempfile::tempdir().unwrap();
    let state = dir.path().join("state");
    {
        let opts = OpenOptions {
            recovery: Recovery::Refuse,
            durability: Durability::ProcessCrash,
        };
        let mut j = JournalStore::open(&state, opts).unwrap().0;
        for e in &events {
            j.append(e.clone()).unwrap();
        }
    }
    let out = dir.path().join("reports");
    // `cellctl report` on the journal, with `extra` flags
    let report = |extra: &[&str]| {
        Command::new(env!("CARGO_BIN_EXE_cellctl"))
            .current_dir(&repo)
            .args(["report", "--config"])
            .arg(&config)
            .arg("--state")
            .arg(&state)
            .arg("--objects")
            .arg(&objects)
            .arg("--out")
            .arg(&out)
            .args(extra)
            .output()
            .unwrap()
    };
    let o = report(&[]);
    assert!(o.status.success(), "{o:?}");
    let stdout = String::from_utf8_lossy(&o.stdout);
    let printed: Vec<&str> = stdout.lines().collect();
    let page = out.join("job-001-011_banana.html");
    assert_eq!(
        printed,
        [page.display().to_string()],
        "one page, for the started job only"
    );
    let html = std::fs::read_to_string(&page).unwrap();

    // Self-contained: inline SVG, the image as a data URI, nothing fetched.
    assert!(html.starts_with("<!DOCTYPE html>"));
    assert!(html.contains("href=\"data:image/png;base64,"), "the image is embedded");
    for external in ["src=\"http", "href=\"http", "<link", "<script", "url("] {
        assert!(!html.contains(external), "external asset {external:?}");
    }
    assert!(html.matches("<svg").count() >= 4, "image, grasp, hand, timeline");
    // The recomputed grasp is the journaled one.
    assert!(
        html.contains("chose the journaled target"),
        "{}",
        &html[..html.len().min(4000)]
    );
    // Both plans, every instruction with its modelled duration.
    assert!(html.contains("plan 1 (record 8, exact) from"));
    assert!(html.contains(", a replan of the rest) from"));
    let tm = cell.time_model;
    let rows = html.matches("<tr><td>").count();
    assert_eq!(
        rows,
        first.len() + rest.len(),
        "one table row per instruction of each plan"
    );
    assert!(html.contains("(executed)"), "the reconciliation is shown");
    assert!(html.contains(&format!(
        "{} instructions, {} presses, {:.2} s modelled",
        first.len(),
        first.iter().filter(|i| matches!(i, Instruction::Press { .. })).count(),
        tm.duration(&home.theta_deg, &first)
    )));
    assert!(html.contains(&format!(
        "{} instructions, {} presses, {:.2} s modelled</h3>",
        rest.len(),
        rest.iter().filter(|i| matches!(i, Instruction::Press { .. })).count(),
        tm.duration(&measured.theta_deg, &rest)
    )));
    // The excerpt: job_accepted, then job_started .. job_done (homing came before the job).
    let excerpt = events.len() - 1 - 2; // minus job 2's acceptance and the two homing records
    assert!(
        html.contains(&format!("Journal excerpt ({excerpt} records)")),
        "excerpt size"
    );
    assert!(html.contains("job_done"));

    // The running cell's writer: the finished job once, the queued one never.
    let view = journal_store::ReadView::open(&state).unwrap();
    let mut reports =
        cellctl::report::JobReports::new(&config, &state, &objects, &shared::journal::CellState::default());
    let written = reports.write_finished(&view.state);
    assert_eq!(written.len(), 1, "{written:?}");
    assert_eq!(written[0].0, 1);
    assert_eq!(
        written[0].1.as_ref().unwrap(),
        &state.join("reports/job-001-011_banana.html")
    );
    assert!(reports.write_finished(&view.state).is_empty(), "written once");
    let mut resumed = cellctl::report::JobReports::new(&config, &state, &objects, &view.state);
    assert!(
        resumed.write_finished(&view.state).is_empty(),
        "a resumed cell's earlier jobs get none"
    );

    // A job the journal does not have: an error naming it.
    let o = report(&["--job", "9"]);
    assert!(!o.status.success());
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("no job 9"), "{err}");

    // A journal that does not verify (its tip file lost): the page of its good records says
    // so first, and the command fails naming the problem.
    std::fs::remove_file(state.join(journal_store::TIP_FILE)).unwrap();
    let o = report(&[]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        !o.status.success(),
        "a journal that does not verify was reported as good"
    );
    assert!(
        err.contains("the tip file is missing") && err.contains("good records only"),
        "{err}"
    );
    let html = std::fs::read_to_string(&page).unwrap();
    assert!(html.contains("JOURNAL DOES NOT VERIFY: "), "the page does not say so");
}
