//! The per-job report page (issue 8): one self-contained HTML file per job, readable
//! offline (inline SVG, the image embedded as a base64 PNG, no external assets).
//!
//! The page shows, for job N of a journal:
//! 1. the object's image with the journaled outline (and the C-space outline) projected
//!    into it through the camera calibration (`NAME.camera.toml` beside the image, else
//!    `[camera] calibration`), drawn by `polygon::svg::overlay`;
//! 2. the grasp (report Fig. 4/5, drawn by `grasp::draw::draw`): the C-space outline, the
//!    contacts with their friction cones, the feasible centre region A and the hand at its
//!    pre-grasp target. The journal keeps the outline, the configuration the search
//!    started from and the target, not the contacts, so the search is run again with the
//!    cell's `[grasp]` settings ([`grasp::actor::Chooser::from_config`], as the grasp actor
//!    does); the page says whether the recomputed target equals the journaled one;
//! 3. the hand at the start of its procedure and at the target (its own frame: thumb along
//!    +x, digits at `theta_deg`, fingertips at `d_mm`, the extension limits as rings);
//! 4. the procedure as a timeline: every plan (a replan after a crash or a fault is a new
//!    plan), each instruction with its modelled duration (`shared::TimeModel`, the
//!    `[time_model]` of the cell) and the journal's started / done / reconciled times;
//! 5. the job's journal excerpt (from `job_started` to its end, and its `job_accepted`).
//!
//! [`job_data`] reads the job off the records and [`render`] turns plain data into the
//! HTML string; [`write_job_report`] does both for a state directory (a snapshot copy, so
//! it works while the cell holds the journal) and writes the file.

use crate::journal_text::utc;
use anyhow::{Context, Result, bail};
use shared::journal::{CellState, Event, Record};
use shared::{CellConfig, HandConfig, HandFile, HandSpec, Instruction, TimeModel};
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// One instruction of a plan, with what the journal says about it.
#[derive(Debug, Clone, PartialEq)]
pub struct StepData {
    /// Step number in its plan, 1-based.
    pub step: usize,
    /// The instruction.
    pub instruction: Instruction,
    /// Modelled duration (time model), seconds.
    pub modelled_s: f64,
    /// `instruction_started` time, ms since the Unix epoch.
    pub started_ms: Option<u64>,
    /// `instruction_done` time.
    pub done_ms: Option<u64>,
    /// `instruction_reconciled` time and whether it had taken effect.
    pub reconciled: Option<(u64, bool)>,
}

/// One `plan_made` of the job.
#[derive(Debug, Clone, PartialEq)]
pub struct PlanData {
    /// Its record's sequence number.
    pub seq: u64,
    /// Its record's time.
    pub t_ms: u64,
    /// Planner method.
    pub method: String,
    /// The measured configuration it was planned from.
    pub start: HandConfig,
    /// Its instructions.
    pub steps: Vec<StepData>,
}

impl PlanData {
    /// Modelled duration of the whole plan, seconds.
    pub fn modelled_s(&self) -> f64 {
        self.steps.iter().map(|s| s.modelled_s).sum()
    }
    /// Presses in the plan.
    pub fn presses(&self) -> usize {
        self.steps
            .iter()
            .filter(|s| matches!(s.instruction, Instruction::Press { .. }))
            .count()
    }
}

/// Everything the journal says about one job.
#[derive(Debug, Clone, PartialEq)]
pub struct JobData {
    /// Job id.
    pub job: u64,
    /// Object name.
    pub object: String,
    /// `done`, `failed: …`, `queued`, or `running (stage …)`.
    pub outcome: String,
    /// `job_started` time (the timeline's origin), if started.
    pub started_ms: Option<u64>,
    /// Time of the job's last record.
    pub ended_ms: Option<u64>,
    /// `frame_used`'s frame.
    pub frame: Option<String>,
    /// `polygon_found`'s outline, table mm.
    pub polygon_mm: Option<Vec<[f64; 2]>>,
    /// The configuration believed when the grasp was chosen (the search started from it).
    pub grasp_from: Option<HandConfig>,
    /// `grasp_chosen`: target configuration and quality.
    pub grasp: Option<(HandConfig, f64)>,
    /// `grasp_chosen`'s fingertip set (journals before it was recorded have none).
    pub fingertip_set: Option<String>,
    /// Every plan, in order.
    pub plans: Vec<PlanData>,
    /// The hand configuration believed after the job's last record.
    pub final_hand: Option<HandConfig>,
    /// The job's records: its `job_accepted`, then everything from `job_started` to its end.
    pub excerpt: Vec<Record>,
    /// Why the journal does not verify, when it does not: the page then shows its good
    /// records only, and says so first.
    pub journal_error: Option<String>,
}

/// Read job `job` off a journal's good `records`; durations from `time_model`.
pub fn job_data(records: &[Record], job: u64, time_model: &TimeModel) -> Result<JobData> {
    let mut d = JobData {
        job,
        object: String::new(),
        outcome: "queued".into(),
        started_ms: None,
        ended_ms: None,
        frame: None,
        polygon_mm: None,
        grasp_from: None,
        grasp: None,
        fingertip_set: None,
        plans: Vec::new(),
        final_hand: None,
        excerpt: Vec::new(),
        journal_error: None,
    };
    let mut state = CellState::default();
    let mut accepted = false;
    let mut within = false;
    for r in records {
        if let Event::GraspChosen { job: j, .. } = &r.event
            && *j == job
        {
            d.grasp_from = state.hand.config.clone();
        }
        state
            .apply(r)
            .map_err(|e| anyhow::anyhow!("record {}: the fold refuses it: {e}", r.seq))?;
        match &r.event {
            Event::JobAccepted { job: j, object, .. } if *j == job => {
                d.object = object.clone();
                accepted = true;
                d.excerpt.push(r.clone());
            }
            Event::JobStarted { job: j } if *j == job => {
                within = true;
                d.started_ms = Some(r.t_unix_ms);
                d.outcome = "running".into();
            }
            _ => {}
        }
        let ends = matches!(&r.event, Event::JobDone { job: j } | Event::JobFailed { job: j, .. } if *j == job);
        if within || ends {
            if d.excerpt.last().map(|x| x.seq) != Some(r.seq) {
                d.excerpt.push(r.clone());
            }
            d.ended_ms = Some(r.t_unix_ms);
            d.final_hand = state.hand.config.clone();
        }
        match &r.event {
            Event::FrameUsed { job: j, frame, .. } if *j == job => d.frame = Some(frame.clone()),
            Event::PolygonFound { job: j, vertices_mm } if *j == job => d.polygon_mm = Some(vertices_mm.clone()),
            Event::GraspChosen {
                job: j,
                target,
                quality,
                fingertip_set,
                ..
            } if *j == job => {
                d.grasp = Some((target.clone(), *quality));
                d.fingertip_set = fingertip_set.clone();
            }
            Event::PlanMade {
                job: j,
                method,
                start,
                instructions,
            } if *j == job => {
                let mut steps = Vec::with_capacity(instructions.len());
                for (k, ins) in instructions.iter().enumerate() {
                    let t = |n: usize| time_model.duration(&start.theta_deg, &instructions[..n]);
                    steps.push(StepData {
                        step: k + 1,
                        instruction: *ins,
                        modelled_s: t(k + 1) - t(k),
                        started_ms: None,
                        done_ms: None,
                        reconciled: None,
                    });
                }
                d.plans.push(PlanData {
                    seq: r.seq,
                    t_ms: r.t_unix_ms,
                    method: method.clone(),
                    start: start.clone(),
                    steps,
                });
            }
            Event::InstructionStarted { job: j, step, .. } if *j == job => {
                if let Some(s) = plan_step(&mut d, *step) {
                    s.started_ms = Some(r.t_unix_ms);
                }
            }
            Event::InstructionDone { job: j, step, .. } if *j == job => {
                if let Some(s) = plan_step(&mut d, *step) {
                    s.done_ms = Some(r.t_unix_ms);
                }
            }
            Event::InstructionReconciled {
                job: j, step, executed, ..
            } if *j == job => {
                if let Some(s) = plan_step(&mut d, *step) {
                    s.reconciled = Some((r.t_unix_ms, *executed));
                }
            }
            Event::JobDone { job: j } if *j == job => {
                d.outcome = "done".into();
                within = false;
            }
            Event::JobFailed { job: j, reason } if *j == job => {
                d.outcome = format!("failed: {reason}");
                within = false;
            }
            _ => {}
        }
    }
    if !accepted {
        bail!(
            "the journal has no job {job} (jobs {})",
            state
                .finished
                .keys()
                .chain(state.job.iter().map(|j| &j.id))
                .chain(state.queue.iter().map(|q| &q.id))
                .map(u64::to_string)
                .collect::<Vec<_>>()
                .join(", ")
        );
    }
    if let Some(j) = state.job.as_ref().filter(|j| j.id == job) {
        d.outcome = format!("running (stage {:?})", j.stage);
    }
    Ok(d)
}

/// The step `step` of the job's latest plan.
fn plan_step(d: &mut JobData, step: usize) -> Option<&mut StepData> {
    d.plans.last_mut()?.steps.get_mut(step.checked_sub(1)?)
}

/// The figures of a page: each an SVG element, or why it is missing.
#[derive(Debug, Clone, PartialEq)]
pub struct Figures {
    /// The image with the outline.
    pub image: Result<String, String>,
    /// The grasp drawing (C-space outline, contacts, region A, hand at the target).
    pub grasp: Result<String, String>,
    /// What to say about the recomputed grasp (matches the journal or not).
    pub grasp_note: String,
    /// The hand at its start and target configurations.
    pub hand: Result<String, String>,
}

/// HTML-escape text.
fn esc(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('"', "&quot;")
}

fn cfg_text(q: &HandConfig) -> String {
    let f = |v: &[f64]| v.iter().map(|x| format!("{x:.2}")).collect::<Vec<_>>().join(", ");
    format!("θ = ({})°, d = ({}) mm", f(&q.theta_deg), f(&q.d_mm))
}

fn instruction_text(i: &Instruction) -> String {
    match *i {
        Instruction::Press { finger } => format!("press finger {finger}"),
        Instruction::Release { finger } => format!("release finger {finger}"),
        Instruction::Turn { delta_mm } => format!("turn {delta_mm:+.2} mm"),
        Instruction::Rotate { finger, to_deg } => format!("rotate finger {finger} to {to_deg:.2}°"),
    }
}

/// Seconds from `t0` to `t`, both ms.
fn rel(t0: u64, t: u64) -> f64 {
    (t as f64 - t0 as f64) / 1000.0
}

/// The hand at `start` (grey, dashed) and `target` (black), in the hand's frame: thumb
/// (red) along +x at θ = 0, digits counter-clockwise, fingertips of radius `radius_mm`
/// at `d_mm`; the rings are each digit kind's extension limits. Table coordinates are
/// drawn y-down by flipping the drawing group.
pub fn hand_svg(hand: &HandSpec, radius_mm: f64, start: &HandConfig, target: &HandConfig) -> String {
    let reach = hand.all_limits().iter().map(|l| l.hi_mm).fold(0.0, f64::max) + radius_mm + 8.0;
    let mut g = String::new();
    let mut rings: Vec<(f64, &str)> = Vec::new();
    for (i, l) in hand.all_limits().iter().enumerate() {
        let colour = if i == 0 { "#e57373" } else { "#90a4ae" };
        for r in [l.lo_mm, l.hi_mm] {
            if !rings.iter().any(|(x, c)| (x - r).abs() < 1e-9 && *c == colour) {
                rings.push((r, colour));
            }
        }
    }
    for (r, colour) in rings {
        let _ = write!(
            g,
            r#"<circle cx="0" cy="0" r="{r:.2}" fill="none" stroke="{colour}" stroke-width="0.4" stroke-dasharray="1.5,1.5"/>"#
        );
    }
    for (q, dashed, opacity) in [(start, true, 0.6), (target, false, 1.0)] {
        for i in 0..q.digits() {
            let a = q.theta_deg[i].to_radians();
            let (x, y) = (q.d_mm[i] * a.cos(), q.d_mm[i] * a.sin());
            let colour = if i == 0 {
                "#b71c1c"
            } else if dashed {
                "#616161"
            } else {
                "black"
            };
            let dash = if dashed { r#" stroke-dasharray="3,2""# } else { "" };
            let _ = write!(
                g,
                r#"<g opacity="{opacity}"><line x1="0" y1="0" x2="{x:.2}" y2="{y:.2}" stroke="{colour}" stroke-width="1.2"{dash}/><circle cx="{x:.2}" cy="{y:.2}" r="{radius_mm:.2}" fill="none" stroke="{colour}" stroke-width="0.8"{dash}/></g>"#
            );
        }
    }
    g.push_str(r#"<circle cx="0" cy="0" r="2" fill="black"/>"#);
    let mut labels = String::new();
    for i in 0..target.digits() {
        let a = target.theta_deg[i].to_radians();
        let d = target.d_mm[i] + radius_mm + 3.0;
        let _ = write!(
            labels,
            r#"<text x="{:.2}" y="{:.2}" font-size="6" font-family="sans-serif" text-anchor="middle">{}</text>"#,
            d * a.cos(),
            -(d * a.sin()),
            if i == 0 { "thumb".to_string() } else { format!("f{i}") }
        );
    }
    format!(
        r#"<svg xmlns="http://www.w3.org/2000/svg" viewBox="{lo} {lo} {w} {w}" width="420" height="420"><g transform="scale(1,-1)">{g}</g>{labels}<text x="{tx}" y="{ty}" font-size="6" font-family="sans-serif">dashed grey: start · black: target · rings: extension limits (thumb red)</text></svg>"#,
        lo = -reach,
        w = 2.0 * reach,
        tx = -reach + 2.0,
        ty = reach - 3.0,
    )
}

/// The timeline: one row per instruction of every plan; the bar from `started` to
/// `done` (blue) or `reconciled` (orange), the modelled duration as an outlined bar from
/// the same start. The axis is seconds since the job started.
pub fn timeline_svg(d: &JobData) -> Option<String> {
    let t0 = d.started_ms?;
    let rows: Vec<(&PlanData, &StepData)> = d
        .plans
        .iter()
        .flat_map(|p| p.steps.iter().map(move |s| (p, s)))
        .collect();
    if rows.is_empty() {
        return None;
    }
    let mut end: f64 = 1.0;
    for (_, s) in &rows {
        for t in [s.done_ms, s.reconciled.map(|r| r.0), s.started_ms]
            .into_iter()
            .flatten()
        {
            end = end.max(rel(t0, t));
        }
        if let Some(t) = s.started_ms {
            end = end.max(rel(t0, t) + s.modelled_s);
        }
    }
    if let Some(t) = d.ended_ms {
        end = end.max(rel(t0, t));
    }
    let (left, width, row_h) = (190.0, 620.0, 14.0);
    let x = |t: f64| left + width * t / end;
    let height = row_h * rows.len() as f64 + 40.0;
    let mut s = format!(
        r#"<svg xmlns="http://www.w3.org/2000/svg" width="{w}" height="{height}" font-family="sans-serif" font-size="10">"#,
        w = left + width + 20.0
    );
    let ticks = 8;
    for k in 0..=ticks {
        let t = end * k as f64 / ticks as f64;
        let _ = write!(
            s,
            r##"<line x1="{xx:.1}" y1="0" x2="{xx:.1}" y2="{yb:.1}" stroke="#eee"/><text x="{xx:.1}" y="{yt:.1}" text-anchor="middle">{t:.1} s</text>"##,
            xx = x(t),
            yb = height - 25.0,
            yt = height - 12.0
        );
    }
    for (k, (p, st)) in rows.iter().enumerate() {
        let y = row_h * k as f64 + 2.0;
        let plan_no = d.plans.iter().position(|q| q.seq == p.seq).unwrap_or(0) + 1;
        let _ = write!(
            s,
            r#"<text x="4" y="{:.1}">plan {plan_no} · {}. {}</text>"#,
            y + 10.0,
            st.step,
            esc(&instruction_text(&st.instruction))
        );
        if let Some(a) = st.started_ms.map(|t| rel(t0, t)) {
            let _ = write!(
                s,
                r##"<rect x="{:.1}" y="{:.1}" width="{:.1}" height="{:.1}" fill="none" stroke="#2e7d32" stroke-width="1"><title>modelled {:.2} s</title></rect>"##,
                x(a),
                y + 1.0,
                (width * st.modelled_s / end).max(0.5),
                row_h - 3.0,
                st.modelled_s
            );
            let (b, colour, what) = match (st.done_ms, st.reconciled) {
                (Some(t), _) => (rel(t0, t), "#1565c0", "done".to_string()),
                (None, Some((t, e))) => (
                    rel(t0, t),
                    "#ef6c00",
                    format!("reconciled ({})", if e { "executed" } else { "not executed" }),
                ),
                (None, None) => (a, "#c62828", "started, not done".to_string()),
            };
            let _ = write!(
                s,
                r#"<rect x="{:.1}" y="{:.1}" width="{:.1}" height="{:.1}" fill="{colour}" opacity="0.75"><title>{what}: {:.2} s to {:.2} s</title></rect>"#,
                x(a),
                y + 3.0,
                (x(b) - x(a)).max(1.0),
                row_h - 7.0,
                a,
                b
            );
        }
    }
    s.push_str("</svg>");
    Some(s)
}

/// The page for `d` with its figures (plain data in, an HTML string out).
pub fn render(d: &JobData, figures: &Figures) -> String {
    let mut h = String::new();
    let title = format!("job {} · {} · {}", d.job, d.object, d.outcome);
    let _ = write!(
        h,
        "<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\"><title>{}</title><style>\
         body{{font-family:sans-serif;margin:1.5em;max-width:1100px}} table{{border-collapse:collapse}} \
         td,th{{border:1px solid #ccc;padding:2px 6px;font-size:13px;text-align:left}} \
         .fig{{display:inline-block;vertical-align:top;margin:0 1em 1em 0}} pre{{font-size:12px}} \
         .note{{color:#555}}</style></head><body>\n<h1>{}</h1>\n",
        esc(&title),
        esc(&title)
    );
    if let Some(e) = &d.journal_error {
        let _ = writeln!(
            h,
            "<p style=\"color:#b00;font-weight:bold\">JOURNAL DOES NOT VERIFY: {}. This page shows its good records \
             only: the outcome and the timeline may end early.</p>",
            esc(e)
        );
    }
    // Summary.
    h.push_str("<table>\n");
    let mut row = |k: &str, v: String| {
        let _ = writeln!(h, "<tr><th>{}</th><td>{}</td></tr>", esc(k), esc(&v));
    };
    row("object", d.object.clone());
    row("outcome", d.outcome.clone());
    if let Some(f) = &d.frame {
        row("frame", f.clone());
    }
    if let Some(p) = &d.polygon_mm {
        row("polygon", format!("{} vertices (table mm)", p.len()));
    }
    if let Some((t, quality)) = &d.grasp {
        row("grasp quality", format!("{quality:.4}"));
        if let Some(set) = &d.fingertip_set {
            row("fingertip set", set.clone());
        }
        row("target", cfg_text(t));
    }
    if let Some(q) = &d.grasp_from {
        row("grasp searched from", cfg_text(q));
    }
    if let Some(p) = d.plans.first() {
        row(
            "procedure",
            format!(
                "{} instructions, {} presses, {:.2} s modelled ({} from the start {})",
                p.steps.len(),
                p.presses(),
                p.modelled_s(),
                p.method,
                cfg_text(&p.start)
            ),
        );
    }
    if d.plans.len() > 1 {
        row("replans", format!("{} (after a crash or a fault)", d.plans.len() - 1));
    }
    let steps: Vec<&StepData> = d.plans.iter().flat_map(|p| &p.steps).collect();
    let first = steps.iter().filter_map(|s| s.started_ms).min();
    let last = steps
        .iter()
        .filter_map(|s| s.done_ms.or(s.reconciled.map(|r| r.0)))
        .max();
    if let (Some(a), Some(b)) = (first, last) {
        row(
            "executed",
            format!(
                "{} started, {} done, {} reconciled, {:.2} s from the first start to the last end",
                steps.iter().filter(|s| s.started_ms.is_some()).count(),
                steps.iter().filter(|s| s.done_ms.is_some()).count(),
                steps.iter().filter(|s| s.reconciled.is_some()).count(),
                rel(a, b)
            ),
        );
    }
    if let Some(q) = &d.final_hand {
        row("hand at the end", cfg_text(q));
    }
    h.push_str("</table>\n");

    let fig = |h: &mut String, caption: &str, f: &Result<String, String>| {
        let _ = write!(h, "<div class=\"fig\"><h3>{}</h3>", esc(caption));
        match f {
            Ok(svg) => h.push_str(svg),
            Err(why) => {
                let _ = write!(h, "<p class=\"note\">not shown: {}</p>", esc(why));
            }
        }
        h.push_str("</div>\n");
    };
    h.push_str("<h2>Object and grasp</h2>\n");
    fig(
        &mut h,
        "Image with the outline (red) and the C-space outline (cyan)",
        &figures.image,
    );
    fig(
        &mut h,
        "C-space outline, contacts, feasible centre region A (green), hand at the target",
        &figures.grasp,
    );
    let _ = writeln!(h, "<p class=\"note\">{}</p>", esc(&figures.grasp_note));
    fig(&mut h, "The hand at its start and target configurations", &figures.hand);

    // Timeline.
    h.push_str("<h2>Procedure</h2>\n");
    if let Some(svg) = timeline_svg(d) {
        h.push_str("<div>");
        h.push_str(&svg);
        h.push_str(
            "</div><p class=\"note\">outlined green: modelled duration from the start; blue: started to done; \
             orange: started to reconciled after a crash; red: started, not done.</p>\n",
        );
    }
    let t0 = d.started_ms.unwrap_or(0);
    let at = |t: Option<u64>| t.map_or(String::from("–"), |t| format!("{:.2}", rel(t0, t)));
    for (k, p) in d.plans.iter().enumerate() {
        let _ = writeln!(
            h,
            "<h3>plan {} (record {}, {}{}) from {}: {} instructions, {} presses, {:.2} s modelled</h3>",
            k + 1,
            p.seq,
            esc(&p.method),
            if k > 0 { ", a replan of the rest" } else { "" },
            esc(&cfg_text(&p.start)),
            p.steps.len(),
            p.presses(),
            p.modelled_s()
        );
        h.push_str(
            "<table><tr><th>step</th><th>instruction</th><th>modelled s</th><th>started s</th>\
             <th>done s</th><th>reconciled s</th><th>executed s</th></tr>\n",
        );
        for s in &p.steps {
            let end = s.done_ms.or(s.reconciled.map(|r| r.0));
            let took = match (s.started_ms, end) {
                (Some(a), Some(b)) => format!("{:.2}", rel(a, b)),
                _ => "–".into(),
            };
            let rec = match s.reconciled {
                Some((t, e)) => format!("{} ({})", at(Some(t)), if e { "executed" } else { "not executed" }),
                None => "–".into(),
            };
            let _ = writeln!(
                h,
                "<tr><td>{}</td><td>{}</td><td>{:.2}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td></tr>",
                s.step,
                esc(&instruction_text(&s.instruction)),
                s.modelled_s,
                at(s.started_ms),
                at(s.done_ms),
                esc(&rec),
                took
            );
        }
        h.push_str("</table>\n");
    }
    if d.plans.is_empty() {
        h.push_str("<p class=\"note\">no procedure was planned for this job.</p>\n");
    }

    // Journal excerpt.
    let _ = writeln!(h, "<h2>Journal excerpt ({} records)</h2>\n<pre>", d.excerpt.len());
    for r in &d.excerpt {
        h.push_str(&esc(&crate::journal_text::line(r)));
        h.push('\n');
    }
    let _ = write!(
        h,
        "</pre>\n<p class=\"note\">times: seconds since job_started ({}); written by cellctl {}.</p>\n</body></html>\n",
        d.started_ms.map_or("not started".into(), utc),
        env!("CARGO_PKG_VERSION")
    );
    h
}

/// The figures of job `d` in a cell configured by `cell` (loaded, so its `[cell] hand` is
/// resolved), with the images in `objects_dir`.
pub fn figures(cell: &CellConfig, d: &JobData, objects_dir: &Path) -> Figures {
    let hand_path = &cell.cell.hand;
    let hand = HandFile::load(hand_path)
        .and_then(|f| Ok((f.to_spec()?, f.fingertip_radius()?)))
        .map_err(|e| format!("the hand file {}: {e}", hand_path.display()));
    // The grasp, searched again as the grasp actor did.
    let recomputed = match (&d.polygon_mm, &d.grasp_from) {
        (Some(p), Some(from)) => grasp::actor::Chooser::from_config(cell, hand_path)
            .map_err(|e| format!("{e:#}"))
            .and_then(|c| {
                let gamma = c.hand.gamma_deg();
                let clearance = c.settings.clearance_mm;
                c.find(p.clone(), from)
                    .map(|(object, outcome)| (object, outcome, gamma, clearance))
                    .map_err(|e| e.to_string())
            }),
        (None, _) => Err("the journal has no polygon for this job".into()),
        (_, None) => Err(format!("no grasp search was journaled for this job ({})", d.outcome)),
    };
    let grasp_note = match (&recomputed, &d.grasp) {
        (Ok((_, o, _, _)), Some((t, _))) => {
            let (dd, dt) = o.chosen.target.max_difference(t);
            if dd <= 1e-6 && dt <= 1e-6 {
                format!(
                    "The grasp search, run again from the journaled outline and configuration, chose the journaled target \
                     (fingertip set '{}', centre ({:.1}, {:.1}) mm, hand yaw {:.1}°).",
                    o.fingertip_set, o.chosen.centre[0], o.chosen.centre[1], o.chosen.yaw_deg
                )
            } else {
                format!(
                    "The grasp search, run again, chose a target that differs from the journaled one by up to {dd:.3} mm / \
                     {dt:.3}° (the configuration or settings changed since, or the planner's time budget cut the search \
                     differently): the drawing shows the recomputed grasp, the tables the journaled one."
                )
            }
        }
        (Ok(_), None) => "The journal has no chosen grasp: the drawing shows the search's choice.".into(),
        (Err(e), _) => format!("No grasp drawing: {e}."),
    };
    let image = image_svg(cell, d, objects_dir, recomputed.as_ref().ok().map(|r| &r.0));
    let grasp =
        recomputed.map(|(object, outcome, gamma, clearance)| grasp::draw::draw(&object, &outcome, gamma, clearance));
    let hand = hand.and_then(|(spec, radius)| {
        let start = d
            .plans
            .first()
            .map(|p| &p.start)
            .or(d.grasp_from.as_ref())
            .ok_or("the journal has no start configuration for this job")?;
        let target = d
            .grasp
            .as_ref()
            .map(|g| &g.0)
            .ok_or("the journal has no target for this job")?;
        Ok(hand_svg(&spec, radius, start, target))
    });
    Figures {
        image,
        grasp,
        grasp_note,
        hand,
    }
}

/// The object's image with the journaled outline (red) and, when known, the C-space
/// outline (cyan), projected into the image through its calibration.
fn image_svg(
    cell: &CellConfig,
    d: &JobData,
    objects_dir: &Path,
    object: Option<&grasp::GraspObject>,
) -> Result<String, String> {
    let frame = d.frame.as_deref().ok_or("the journal names no frame for this job")?;
    let name = crate::export_mcap::frame_image(frame).ok_or_else(|| format!("frame {frame:?} names no NAME.png"))?;
    let path = objects_dir.join(name);
    let img = camera::read_image(&path).map_err(|e| format!("{}: {e}", path.display()))?;
    let outliner = polygon::actor::Outliner {
        cfg: cell.polygon,
        calibration: cell.camera.calibration.clone(),
        objects: objects_dir.to_path_buf(),
        geometry: cell.cell_geometry.clone(),
    };
    let cal = outliner.calibration_for(name);
    let h = polygon::CameraFile::load(&cal)
        .and_then(|f| f.homography())
        .map_err(|e| e.to_string())?
        .inverse();
    // the journal's outlines are in the cell's table frame, the image's calibration in the camera's
    let geom = &cell.cell_geometry;
    let to_px = |p: &[[f64; 2]]| {
        p.iter()
            .map(|v| {
                let c = geom.table_to_camera(*v);
                h.apply(c[0], c[1])
            })
            .collect::<Vec<_>>()
    };
    let outline = to_px(d.polygon_mm.as_deref().unwrap_or_default());
    let cspace = object.map(|o| to_px(o.cspace().vertices())).unwrap_or_default();
    let mut rings: Vec<(&[[f64; 2]], &str)> = Vec::new();
    if !outline.is_empty() {
        rings.push((&outline, "red"));
    }
    if !cspace.is_empty() {
        rings.push((&cspace, "cyan"));
    }
    let caption = format!(
        "{name} (calibration {})",
        cal.file_name()
            .map_or_else(String::new, |f| f.to_string_lossy().into_owned())
    );
    polygon::svg::overlay(&img, &rings, &caption).map_err(|e| e.to_string())
}

/// The report file's name for a job: `job-007-011_banana.html` (object names keep
/// letters, digits, `_`, `-` and `.`).
pub fn file_name(job: u64, object: &str) -> String {
    let safe: String = object
        .chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() || "_-.".contains(c) {
                c
            } else {
                '_'
            }
        })
        .collect();
    format!("job-{job:03}-{safe}.html")
}

/// Write the report page of job `job` of the journal in `state_dir` (a snapshot copy:
/// the cell may hold it) to `out_dir` (created if missing), the cell configured by the
/// file `config`, the images in `objects_dir`. Returns the file's path.
pub fn write_job_report(
    config: &Path,
    state_dir: &Path,
    job: u64,
    objects_dir: &Path,
    out_dir: &Path,
) -> Result<PathBuf> {
    let cell = CellConfig::load(config)?;
    let view = journal_store::ReadView::open(state_dir)
        .with_context(|| format!("reading the journal in {}", state_dir.display()))?;
    let mut d =
        job_data(&view.records, job, &cell.time_model).with_context(|| format!("journal {}", state_dir.display()))?;
    d.journal_error = view.finding.as_ref().map(|f| f.to_string());
    let figures = figures(&cell, &d, objects_dir);
    let html = render(&d, &figures);
    std::fs::create_dir_all(out_dir).with_context(|| format!("creating {}", out_dir.display()))?;
    let path = out_dir.join(file_name(job, &d.object));
    std::fs::write(&path, html).with_context(|| format!("writing {}", path.display()))?;
    Ok(path)
}

/// The report pages of a running cell: each job's page written once, when the fold shows
/// the job finished (done or failed). `cellctl run` calls [`JobReports::write_finished`]
/// from its progress callback and once more after its last step (the progress line of a
/// job's end comes before its `job_done` record).
#[derive(Debug, Clone)]
pub struct JobReports {
    config: PathBuf,
    state_dir: PathBuf,
    objects_dir: PathBuf,
    out_dir: PathBuf,
    written: std::collections::BTreeSet<u64>,
}

impl JobReports {
    /// Pages of the jobs of `state_dir` into `state_dir/reports`; the jobs `state` has
    /// already finished (a resumed cell's earlier jobs) get none.
    pub fn new(config: &Path, state_dir: &Path, objects_dir: &Path, state: &CellState) -> Self {
        Self {
            config: config.to_path_buf(),
            state_dir: state_dir.to_path_buf(),
            objects_dir: objects_dir.to_path_buf(),
            out_dir: state_dir.join("reports"),
            written: state.finished.keys().copied().collect(),
        }
    }

    /// Write the page of every job `state` shows finished that has none yet: per job its
    /// page's path or why it could not be written (the job is not tried again).
    pub fn write_finished(&mut self, state: &CellState) -> Vec<(u64, Result<PathBuf>)> {
        let new: Vec<u64> = state
            .finished
            .keys()
            .copied()
            .filter(|j| !self.written.contains(j))
            .collect();
        new.into_iter()
            .map(|job| {
                self.written.insert(job);
                let r = write_job_report(&self.config, &self.state_dir, job, &self.objects_dir, &self.out_dir);
                (job, r)
            })
            .collect()
    }
}

/// The jobs of a journal that have started, in order (what `cellctl report` writes
/// without `--job`).
pub fn started_jobs(records: &[Record]) -> Vec<u64> {
    records
        .iter()
        .filter_map(|r| match r.event {
            Event::JobStarted { job } => Some(job),
            _ => None,
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn q(d: f64) -> HandConfig {
        HandConfig::new(vec![0.0, 120.0, 240.0], vec![d, d + 10.0, d + 20.0])
    }

    /// Records at 1 s intervals: job 1 with a plan of 3 steps, step 2 reconciled, a replan.
    fn records() -> Vec<Record> {
        let plan = vec![
            Instruction::Press { finger: 1 },
            Instruction::Rotate {
                finger: 1,
                to_deg: 150.0,
            },
            Instruction::Release { finger: 1 },
        ];
        let events = vec![
            Event::JobAccepted {
                job: 1,
                object: "o".into(),
                fingertip_set: "s".into(),
                object_height_mm: None,
            },
            Event::JobAccepted {
                job: 2,
                object: "p".into(),
                fingertip_set: "s".into(),
                object_height_mm: None,
            },
            Event::HomingStarted { reason: "r".into() },
            Event::HomingDone { measured: q(50.0) },
            Event::JobStarted { job: 1 },
            Event::FrameUsed {
                job: 1,
                frame: "o.png (frame 1)".into(),
                width_px: 0,
                height_px: 0,
            },
            Event::PolygonFound {
                job: 1,
                vertices_mm: vec![[0.0, 0.0], [10.0, 0.0], [0.0, 10.0]],
            },
            Event::GraspChosen {
                job: 1,
                target: q(50.0),
                quality: 0.5,
                centre_mm: None,
                yaw_deg: None,
                fingertip_set: None,
            },
            Event::PlanMade {
                job: 1,
                method: "exact".into(),
                start: q(50.0),
                instructions: plan.clone(),
            },
            Event::InstructionStarted {
                job: 1,
                step: 1,
                instruction: plan[0],
            },
            Event::InstructionDone {
                job: 1,
                step: 1,
                measured: q(50.0),
            },
            Event::InstructionStarted {
                job: 1,
                step: 2,
                instruction: plan[1],
            },
            Event::InstructionReconciled {
                job: 1,
                step: 2,
                executed: false,
                measured: q(50.0),
                pressed: Some(1),
            },
            Event::PlanMade {
                job: 1,
                method: "exact".into(),
                start: q(50.0),
                instructions: plan[1..].to_vec(),
            },
            Event::InstructionStarted {
                job: 1,
                step: 1,
                instruction: plan[1],
            },
            Event::InstructionDone {
                job: 1,
                step: 1,
                measured: q(50.0),
            },
            Event::InstructionStarted {
                job: 1,
                step: 2,
                instruction: plan[2],
            },
            Event::InstructionDone {
                job: 1,
                step: 2,
                measured: q(50.0),
            },
            Event::JobDone { job: 1 },
            Event::JobStarted { job: 2 },
        ];
        events
            .into_iter()
            .enumerate()
            .map(|(i, e)| Record::new(i as u64 + 1, 1_000_000 + 1000 * i as u64, e))
            .collect()
    }

    #[test]
    fn job_data_reads_plans_steps_times_and_the_excerpt() {
        let tm = TimeModel::default();
        let d = job_data(&records(), 1, &tm).unwrap();
        assert_eq!(d.object, "o");
        assert_eq!(d.outcome, "done");
        assert_eq!(d.started_ms, Some(1_004_000));
        assert_eq!(d.ended_ms, Some(1_018_000));
        assert_eq!(d.grasp_from, Some(q(50.0)));
        assert_eq!(d.plans.len(), 2);
        let p = &d.plans[0];
        assert!(
            (p.modelled_s()
                - tm.duration(
                    &p.start.theta_deg,
                    &[p.steps[0].instruction, p.steps[1].instruction, p.steps[2].instruction]
                ))
            .abs()
                < 1e-12
        );
        assert!((p.steps[1].modelled_s - 30.0 / tm.rotate_deg_s).abs() < 1e-12);
        assert_eq!(p.steps[0].started_ms, Some(1_009_000));
        assert_eq!(p.steps[0].done_ms, Some(1_010_000));
        assert_eq!(p.steps[1].reconciled, Some((1_012_000, false)));
        assert_eq!(p.steps[2].started_ms, None);
        assert_eq!(d.plans[1].steps[1].done_ms, Some(1_017_000));
        // job_accepted, then job_started (seq 5) .. job_done (seq 19).
        let seqs: Vec<u64> = d.excerpt.iter().map(|r| r.seq).collect();
        assert_eq!(seqs, [1].into_iter().chain(5..=19).collect::<Vec<_>>());

        let d2 = job_data(&records(), 2, &tm).unwrap();
        assert_eq!(d2.outcome, "running (stage Observe)");
        let e = job_data(&records(), 7, &tm).unwrap_err().to_string();
        assert!(e.contains("no job 7"), "{e}");
    }

    #[test]
    fn page_says_why_a_figure_is_missing_and_escapes_text() {
        let d = job_data(&records(), 1, &TimeModel::default()).unwrap();
        let f = Figures {
            image: Err("no <image>".into()),
            grasp: Ok("<svg></svg>".into()),
            grasp_note: "note".into(),
            hand: Err("x".into()),
        };
        let html = render(&d, &f);
        assert!(html.contains("not shown: no &lt;image&gt;"));
        assert!(html.contains("reconciled (not executed)") || html.contains("(not executed)"));
        assert!(timeline_svg(&d).is_some());
        assert_eq!(file_name(3, "a b/c"), "job-003-a_b_c.html");
    }
}
