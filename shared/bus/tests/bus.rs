//! The messages through real iceoryx2 services in one process: typed round trips under
//! the cell's name, a zero-copy frame, two cells that never cross, and the catalogue.

use cell_bus::messages::*;
use cell_bus::{BusError, Endpoint};
use iceoryx2::prelude::ZeroCopySend;
use shared::cell_graph::{CellGraph, MessageType};
use shared::{HandConfig, Instruction};
use std::sync::atomic::{AtomicU32, Ordering};

fn unique(prefix: &str) -> String {
    static N: AtomicU32 = AtomicU32::new(0);
    format!("{prefix}-{}-{}", std::process::id(), N.fetch_add(1, Ordering::Relaxed))
}

/// A checked graph of the sequencer and one actor of `kind` (named and run as
/// `KIND-actor` by its kind): the sequencer asks on `KIND/ASK` and the actor answers on
/// `KIND/ANSWER`, each `(name, message type)`.
fn actor_graph(cell: &str, kind: &str, ask: (&str, &str), answer: (&str, &str)) -> CellGraph {
    let ((ask, ask_ty), (answer, answer_ty)) = (ask, answer);
    let text = format!(
        r#"
name = "{cell}"
[[actors]]
name = "{kind}"
kind = "{kind}"
program = "{kind}-actor"
[[services]]
name = "{kind}/{ask}"
type = "{ask_ty}"
[[services]]
name = "{kind}/{answer}"
type = "{answer_ty}"
[[connections]]
from = "sequencer"
to = "{kind}"
service = "{kind}/{ask}"
[[connections]]
from = "{kind}"
to = "sequencer"
service = "{kind}/{answer}"
"#
    );
    let g: CellGraph = toml::from_str(&text).unwrap();
    g.check().unwrap();
    g
}

fn planner_graph(cell: &str) -> CellGraph {
    actor_graph(cell, "planner", ("request", "plan_request"), ("procedure", "procedure"))
}

fn q(d: f64) -> HandConfig {
    HandConfig::new(vec![0.0, 120.0, 240.0], vec![d, d + 1.0, d + 2.0])
}

#[test]
fn a_request_and_a_procedure_round_trip_under_the_cell_name() {
    let g = planner_graph(&unique("bus-rt"));
    let seq = Endpoint::new(&g, "sequencer").unwrap();
    let planner = Endpoint::new(&g, "planner").unwrap();
    let req_out = seq.output::<PlanRequest>().unwrap();
    assert_eq!(req_out.service(), format!("{}/planner/request", g.name));
    let req_in = planner.input::<PlanRequest>().unwrap();
    let proc_out = planner.output::<Procedure>().unwrap();
    let proc_in = seq.input::<Procedure>().unwrap();

    let sent = PlanRequest {
        request_id: 7,
        job: 3,
        method: method::EXACT,
        pressed: 0,
        start: ConfigMsg::try_from(&q(50.0)).unwrap(),
        target: ConfigMsg::try_from(&q(60.0)).unwrap(),
    };
    req_out.send(sent).unwrap();
    let got = req_in.take().unwrap().expect("a request");
    assert_eq!(got, sent);
    assert_eq!(got.start.to_config(), q(50.0));
    assert!(!req_in.drain_events().unwrap(), "a live publisher is not dead");

    let steps = [
        Instruction::Press { finger: 2 },
        Instruction::Rotate {
            finger: 2,
            to_deg: 200.0,
        },
        Instruction::Turn { delta_mm: -12.5 },
        Instruction::Release { finger: 2 },
    ];
    let mut p = Procedure {
        request_id: 7,
        job: 3,
        method: method::EXACT,
        moves: 1,
        presses: 1,
        proven_minimal: true,
        time_s: 12.0,
        ..Procedure::default()
    };
    p.set_instructions(&steps).unwrap();
    proc_out.send(p.clone()).unwrap();
    let back = proc_in.take().unwrap().expect("a procedure");
    assert_eq!(back, p);
    assert_eq!(back.to_instructions().unwrap(), steps);
    assert!(proc_in.take().unwrap().is_none());
}

#[test]
fn two_cells_on_one_host_never_cross() {
    let (a, b) = (planner_graph(&unique("bus-a")), planner_graph(&unique("bus-b")));
    let out_a = Endpoint::new(&a, "sequencer").unwrap().output::<PlanRequest>().unwrap();
    let pb = Endpoint::new(&b, "planner").unwrap();
    let in_b = pb.input::<PlanRequest>().unwrap();
    out_a.send(PlanRequest::default()).unwrap();
    assert!(in_b.take().unwrap().is_none());
}

#[test]
fn a_frame_travels_as_a_zero_copy_slice_with_its_header() {
    let g = planner_graph(&unique("bus-frame"));
    let cam = Endpoint::new(&g, "sequencer").unwrap();
    let poly = Endpoint::new(&g, "planner").unwrap();
    let service = format!("{}/camera/frame", g.name);
    let out = cam.frame_output_on(&service).unwrap();
    let input = poly.frame_input_on(&service).unwrap();
    let pixels: Vec<u8> = (0..MAX_FRAME_BYTES).map(|i| (i % 251) as u8).collect();
    let header = FrameHeader {
        frame_id: 5,
        width_px: 640,
        height_px: 480,
        channels: 3,
        source: text("003_cracker_box.png"),
        ..FrameHeader::default()
    };
    out.send(header, &pixels).unwrap();
    let (h, sum) = input
        .with_next(|h, px| (*h, px.iter().map(|&b| u64::from(b)).sum::<u64>()))
        .unwrap()
        .expect("a frame");
    assert_eq!(h, header);
    assert_eq!(sum, pixels.iter().map(|&b| u64::from(b)).sum::<u64>());
}

#[test]
fn a_port_the_graph_does_not_give_is_refused_by_name() {
    let g = planner_graph(&unique("bus-noport"));
    let planner = Endpoint::new(&g, "planner").unwrap();
    let e = planner.output::<PlanRequest>().err().unwrap();
    assert!(
        matches!(
            e,
            BusError::NoPort {
                ty: MessageType::PlanRequest,
                ..
            }
        ),
        "{e}"
    );
    assert!(
        e.to_string().contains("\"planner\" has no output of type plan_request"),
        "{e}"
    );
}

#[test]
fn conversions_refuse_what_does_not_fit() {
    let nine = HandConfig::new(vec![0.0; 9], vec![1.0; 9]);
    assert!(matches!(
        ConfigMsg::try_from(&nine),
        Err(MessageError::TooMany { capacity: 8, .. })
    ));
    let uneven = HandConfig::new(vec![0.0; 2], vec![1.0; 3]);
    assert!(matches!(
        ConfigMsg::try_from(&uneven),
        Err(MessageError::Lengths { .. })
    ));
    let mut p = Procedure::default();
    let long = vec![Instruction::Turn { delta_mm: 1.0 }; MAX_STEPS + 1];
    assert!(p.set_instructions(&long).is_err());
    assert_eq!(
        Instruction::try_from(InstructionMsg::default()),
        Err(MessageError::BadOp(0)),
        "a zeroed instruction is not one"
    );
    let s: Text = text(&"é".repeat(TEXT_LEN));
    assert!(s.len() <= TEXT_LEN && std::str::from_utf8(&s).is_ok());
}

#[test]
fn message_text_spells_out_symbols_and_marks_a_cut() {
    fn read<const N: usize>(t: &iceoryx2_bb_container::string::StaticString<N>) -> String {
        std::str::from_utf8(t).unwrap().to_owned()
    }
    // The symbols of the cell's errors, readable in ASCII.
    let t: Text = text("yaw 12.0° outside ±90, area 3.5 mm² ≤ 5 mm², θ → 0, −1…");
    assert_eq!(
        read(&t),
        "yaw 12.0 deg outside +/-90, area 3.5 mm^2 <= 5 mm^2, theta -> 0, -1..."
    );
    assert_eq!(read(&text::<TEXT_LEN>("€")), "?");
    // A text that fits is kept whole, to the last byte of the capacity.
    let full = "x".repeat(TEXT_LEN);
    assert_eq!(read(&text::<TEXT_LEN>(&full)), full);
    // One byte more and it is cut, ending in "..." within the capacity.
    let cut = read(&text::<TEXT_LEN>(&format!("{full}y")));
    assert_eq!(cut.len(), TEXT_LEN);
    assert!(cut.ends_with("...") && cut.starts_with("xxx"), "{cut}");
    // Spelling a symbol out may be what overflows it.
    let cut = read(&text::<8>("abcdef°"));
    assert_eq!(cut, "abcde...");
    assert_eq!(read(&text::<2>("abc")), "..");
}

#[test]
#[allow(unsafe_code)]
fn every_message_carries_its_catalogue_type_name() {
    // SAFETY: `type_name` only returns the name the derive was given.
    fn name<T: ZeroCopySend + CellMessage>() -> (MessageType, &'static str) {
        (T::TYPE, unsafe { <T as ZeroCopySend>::type_name() })
    }
    let all = [
        name::<ObserveRequest>(),
        name::<FrameHeader>(),
        name::<PolygonMsg>(),
        name::<GraspChoice>(),
        name::<PlanRequest>(),
        name::<Procedure>(),
        name::<ExecuteRequest>(),
        name::<ExecuteAck>(),
        name::<MeasuredConfig>(),
    ];
    assert_eq!(all.len(), MessageType::ALL.len());
    for (ty, n) in all {
        assert_eq!(n, format!("cell::{}", ty.name()));
    }
}

/// A request sent while its receiver is down (an actor being restarted) reaches the new
/// receiver only once the sender updates its connections: iceoryx2 hands the history
/// to a new subscriber inside a send or `update_connections`, never by itself.
#[test]
fn a_request_sent_while_the_receiver_restarts_arrives_once_the_sender_updates() {
    let g = planner_graph(&unique("bus-late"));
    let seq = Endpoint::new(&g, "sequencer").unwrap();
    let req_out = seq.output::<PlanRequest>().unwrap();
    let sent = PlanRequest {
        request_id: 77,
        ..PlanRequest::default()
    };
    req_out.send(sent).unwrap();
    // the receiver comes up after the send
    let planner = Endpoint::new(&g, "planner").unwrap();
    let req_in = planner.input::<PlanRequest>().unwrap();
    assert_eq!(
        req_in.take().unwrap().map(|r| r.request_id),
        None,
        "not delivered by itself"
    );
    req_out.update_connections().unwrap();
    assert_eq!(req_in.take().unwrap().map(|r| r.request_id), Some(77));
    // nothing changed since: an update delivers nothing again
    req_out.update_connections().unwrap();
    assert_eq!(req_in.take().unwrap().map(|r| r.request_id), None);
}

#[test]
fn a_motion_is_a_redelivery_at_or_below_the_record_a_resume_or_a_measurement_never_is() {
    use cell_bus::messages::{ExecuteRequest, exec_command};
    let r = |command, seq| ExecuteRequest {
        seq,
        command,
        ..ExecuteRequest::default()
    };
    for c in [exec_command::INSTRUCTION, exec_command::GRASP, exec_command::HOME] {
        assert!(r(c, 7).is_redelivery(7) && r(c, 6).is_redelivery(7) && !r(c, 8).is_redelivery(7));
    }
    assert!(!r(exec_command::GRASP_RESUME, 7).is_redelivery(7) && r(exec_command::GRASP_RESUME, 6).is_redelivery(7));
    assert!(!r(exec_command::MEASURE, 1).is_redelivery(7));
}

/// Every execute_request published is stamped with its send time by the port itself
/// (`CellMessage::sending`), whatever the sender set: the e-stop latch's comparison needs
/// every one stamped, and no sender can forget.
#[test]
fn an_execute_request_is_stamped_with_its_send_time_by_the_port() {
    let cell = unique("bus-stamp");
    let g = actor_graph(&cell, "arm", ("execute", "execute_request"), ("ack", "execute_ack"));
    let seq = Endpoint::new(&g, "sequencer").unwrap();
    let arm = Endpoint::new(&g, "arm").unwrap();
    let out = seq.output::<ExecuteRequest>().unwrap();
    let input = arm.input::<ExecuteRequest>().unwrap();
    let before = cell_bus::actor::monotonic_ns();
    out.send(ExecuteRequest {
        seq: 3,
        sent_ns: 0,
        ..ExecuteRequest::default()
    })
    .unwrap();
    let after = cell_bus::actor::monotonic_ns();
    let got = input.take().unwrap().expect("delivered");
    assert_eq!(got.seq, 3);
    assert!(
        (before..=after).contains(&got.sent_ns),
        "{} not in {before}..={after}",
        got.sent_ns
    );
}
