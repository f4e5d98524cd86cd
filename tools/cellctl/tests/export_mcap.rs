//! `cellctl journal DIR export --mcap OUT.mcap`: a journal made here (one job on a bundled
//! image, then a long synthetic tail) written as MCAP by the command line, read back with
//! the `mcap` crate's reader: channels, schemas, message counts, log times, and every
//! record rebuilt from its `/journal` message with the same checksum.

use journal_store::{Durability, JournalStore, OpenOptions, ReadView, Recovery};
use shared::journal::{Event, Record, synth};
use shared::{HandConfig, Instruction};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::Command;

fn objects() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../config/objects")
}

fn q(d: f64) -> HandConfig {
    HandConfig::new(vec![0.0, 120.0, 240.0], vec![d, d + 10.0, d + 20.0])
}

/// One job as the cell journals it, on the bundled banana image.
fn job() -> Vec<Event> {
    vec![
        Event::JobAccepted {
            job: 1,
            object: "011_banana".into(),
            fingertip_set: "standard".into(),
            object_height_mm: None,
        },
        Event::HomingStarted { reason: "fresh".into() },
        Event::HomingDone { measured: q(60.0) },
        Event::JobStarted { job: 1 },
        Event::FrameUsed {
            job: 1,
            frame: "011_banana.png (frame 1)".into(),
            width_px: 320,
            height_px: 240,
        },
        Event::PolygonFound {
            job: 1,
            vertices_mm: vec![[0.0, 0.0], [40.0, 0.0], [40.0, 30.0], [0.0, 30.0]],
        },
        Event::GraspChosen {
            job: 1,
            target: q(65.0),
            quality: 0.2,
            centre_mm: None,
            yaw_deg: None,
            fingertip_set: None,
        },
        Event::PlanMade {
            job: 1,
            method: "exact".into(),
            start: q(60.0),
            instructions: vec![Instruction::Press { finger: 1 }, Instruction::Release { finger: 1 }],
        },
        Event::InstructionStarted {
            job: 1,
            step: 1,
            instruction: Instruction::Press { finger: 1 },
        },
        Event::InstructionDone {
            job: 1,
            step: 1,
            measured: q(60.0),
        },
        Event::InstructionStarted {
            job: 1,
            step: 2,
            instruction: Instruction::Release { finger: 1 },
        },
        Event::InstructionDone {
            job: 1,
            step: 2,
            measured: q(60.0),
        },
        Event::JobDone { job: 1 },
        // A frame that names no image on disk: reported, not exported.
        Event::JobAccepted {
            job: 2,
            object: "missing".into(),
            fingertip_set: "standard".into(),
            object_height_mm: None,
        },
        Event::JobStarted { job: 2 },
        Event::FrameUsed {
            job: 2,
            frame: "no_such_object.png (frame 2)".into(),
            width_px: 320,
            height_px: 240,
        },
        Event::JobFailed {
            job: 2,
            reason: "test".into(),
        },
    ]
}

#[test]
fn export_mcap_round_trips_the_journal() {
    let dir = tempfile::tempdir().unwrap();
    let state = dir.path().join("state");
    {
        let opts = OpenOptions {
            recovery: Recovery::Refuse,
            durability: Durability::ProcessCrash,
        };
        let mut j = JournalStore::open(&state, opts).unwrap().0;
        for e in job() {
            j.append(e).unwrap();
        }
        // A synthetic tail after the jobs (more jobs, faults, reconciliations, homings).
        // Its jobs are numbered from 1 again, so keep only the events the fold accepts here.
        for e in synth::seeded(300, 11) {
            let _ = j.append(e);
        }
    }
    let records = ReadView::open(&state).unwrap().records;
    assert!(records.len() > 100, "{} records", records.len());

    let out = dir.path().join("run.mcap");
    let o = Command::new(env!("CARGO_BIN_EXE_cellctl"))
        .arg("journal")
        .arg(&state)
        .args(["export", "--mcap"])
        .arg(&out)
        .arg("--objects")
        .arg(objects())
        .arg("--config")
        .arg(objects().join("../cell.toml"))
        .output()
        .unwrap();
    assert!(o.status.success(), "{o:?}");
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert!(stdout.contains("/camera 1"), "{stdout}");
    assert!(
        String::from_utf8_lossy(&o.stderr).contains("no_such_object.png"),
        "{o:?}"
    );

    let bytes = std::fs::read(&out).unwrap();
    let summary = mcap::Summary::read(&bytes).unwrap().expect("a summary section");
    let mut topics: BTreeMap<String, (String, String, String)> = BTreeMap::new();
    for c in summary.channels.values() {
        let s = c.schema.as_ref().expect("every channel has a schema");
        topics.insert(
            c.topic.clone(),
            (c.message_encoding.clone(), s.name.clone(), s.encoding.clone()),
        );
        let schema: serde_json::Value = serde_json::from_slice(&s.data).unwrap();
        assert_eq!(schema["title"], s.name.as_str());
    }
    let j = |n: &str| ("json".to_string(), n.to_string(), "jsonschema".to_string());
    assert_eq!(topics["/journal"], j("handcell.JournalRecord"));
    assert_eq!(topics["/hand"], j("handcell.HandConfiguration"));
    assert_eq!(topics["/polygon"], j("handcell.Polygon"));
    assert_eq!(topics["/camera"], j("foxglove.CompressedImage"));
    assert_eq!(topics["/camera/annotations"], j("foxglove.ImageAnnotations"));

    let mut by_topic: BTreeMap<String, Vec<(u64, serde_json::Value)>> = BTreeMap::new();
    for m in mcap::MessageStream::new(&bytes).unwrap() {
        let m = m.unwrap();
        assert_eq!(m.log_time, m.publish_time);
        let v: serde_json::Value = serde_json::from_slice(&m.data).unwrap();
        by_topic
            .entry(m.channel.topic.clone())
            .or_default()
            .push((m.log_time, v));
    }
    let stats = summary.stats.unwrap();
    assert_eq!(
        stats.message_count,
        by_topic.values().map(Vec::len).sum::<usize>() as u64
    );

    // /journal: every record, in order, at its own time, rebuilt with the same checksum.
    let journal = &by_topic["/journal"];
    assert_eq!(journal.len(), records.len());
    for ((t, v), r) in journal.iter().zip(&records) {
        assert_eq!(*t, r.t_unix_ms * 1_000_000, "record {}", r.seq);
        assert_eq!(*v, r.to_json());
        let event: Event = serde_json::from_value(v["event"].clone()).unwrap();
        let back = Record::new(v["seq"].as_u64().unwrap(), v["t_unix_ms"].as_u64().unwrap(), event);
        assert_eq!(&back, r);
        assert_eq!(back.to_json()["crc32"], v["crc32"]);
    }

    // /hand: one per record carrying a measured configuration, at that record's time.
    let carrying: Vec<&Record> = records
        .iter()
        .filter(|r| {
            matches!(
                r.event,
                Event::HomingDone { .. }
                    | Event::HandMeasured { .. }
                    | Event::InstructionDone { .. }
                    | Event::InstructionReconciled { .. }
                    | Event::Fault { measured: Some(_), .. }
            )
        })
        .collect();
    let hand = &by_topic["/hand"];
    assert_eq!(hand.len(), carrying.len());
    for ((t, v), r) in hand.iter().zip(&carrying) {
        assert_eq!(*t, r.t_unix_ms * 1_000_000);
        assert_eq!(v["seq"], r.seq);
        assert_eq!(v["event"], r.event.kind());
        assert_eq!(v["theta_deg"].as_array().unwrap().len(), 3);
    }
    // After the first job's press the arm holds finger 1; after its release, none.
    assert_eq!(hand[1].1["pressed"], 1);
    assert_eq!(hand[2].1["pressed"], serde_json::Value::Null);
    assert_eq!(hand[1].1["job"], 1);

    // /polygon: one per polygon_found.
    let polygons = records
        .iter()
        .filter(|r| matches!(r.event, Event::PolygonFound { .. }))
        .count();
    assert_eq!(by_topic["/polygon"].len(), polygons);
    assert_eq!(
        by_topic["/polygon"][0].1["vertices_mm"][2],
        serde_json::json!([40.0, 30.0])
    );

    // /camera: the one frame whose image exists, the file's bytes, at the frame_used time.
    let camera = &by_topic["/camera"];
    assert_eq!(camera.len(), 1);
    let frame = records
        .iter()
        .find(|r| matches!(r.event, Event::FrameUsed { .. }))
        .unwrap();
    assert_eq!(camera[0].0, frame.t_unix_ms * 1_000_000);
    let img = &camera[0].1;
    assert_eq!(img["format"], "png");
    assert_eq!(img["timestamp"]["sec"], frame.t_unix_ms / 1000);
    let png = std::fs::read(objects().join("011_banana.png")).unwrap();
    assert_eq!(img["data"], polygon::svg::base64(&png));

    // /camera/annotations: the banana job's outline over its image, in pixels through the
    // image's calibration, stamped with the image's time; the synthetic polygons (frames
    // without an image) are not drawn.
    let ann = &by_topic["/camera/annotations"];
    assert_eq!(ann.len(), 1);
    let polygon_rec = records
        .iter()
        .find(|r| matches!(r.event, Event::PolygonFound { .. }))
        .unwrap();
    assert_eq!(ann[0].0, polygon_rec.t_unix_ms * 1_000_000);
    let p = &ann[0].1["points"][0];
    assert_eq!(p["timestamp"], img["timestamp"]);
    assert_eq!(p["type"], 2, "LINE_LOOP");
    let h = polygon::CameraFile::load(&objects().join("011_banana.camera.toml"))
        .unwrap()
        .homography()
        .unwrap();
    let pts = p["points"].as_array().unwrap();
    assert_eq!(pts.len(), 4);
    // the journal's outline is in the cell's table frame; the calibration in the camera's
    let geom = shared::CellConfig::load(&objects().join("../cell.toml"))
        .unwrap()
        .cell_geometry;
    for (pt, mm) in pts.iter().zip([[0.0, 0.0], [40.0, 0.0], [40.0, 30.0], [0.0, 30.0]]) {
        let back = geom.camera_to_table(h.apply(pt["x"].as_f64().unwrap(), pt["y"].as_f64().unwrap()));
        assert!(
            (back[0] - mm[0]).abs() < 1e-6 && (back[1] - mm[1]).abs() < 1e-6,
            "{back:?} vs {mm:?}"
        );
    }
    assert!(
        String::from_utf8_lossy(&o.stderr).contains("not drawn over an image"),
        "{o:?}"
    );
}

#[test]
fn export_mcap_refuses_a_missing_journal_and_leaves_no_file() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("x.mcap");
    let o = Command::new(env!("CARGO_BIN_EXE_cellctl"))
        .arg("journal")
        .arg(dir.path().join("nothing"))
        .args(["export", "--mcap"])
        .arg(&out)
        .output()
        .unwrap();
    assert!(!o.status.success());
    assert!(String::from_utf8_lossy(&o.stderr).contains("no sled journal"), "{o:?}");
    assert!(!out.exists());
}
