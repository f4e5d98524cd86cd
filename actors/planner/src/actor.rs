//! The planner as a cell actor, as plain data: a `plan_request` in, a `procedure` out
//! ([`answer`]). The process (`planner-actor`, `src/main.rs`) is the WaitSet loop around it.

use crate::{Method, PlanOptions, Problem};
use cell_bus::messages::{PlanRequest, Procedure, method, plan_status, text};
use shared::{HandSpec, Instruction};

/// The answer to one request: a procedure, or a status and the error saying why none.
/// A request's pressed finger is released first (releasing moves nothing).
pub fn answer(hand: &HandSpec, options: &PlanOptions, req: &PlanRequest) -> Procedure {
    let mut out = Procedure {
        request_id: req.request_id,
        job: req.job,
        method: req.method,
        ..Procedure::default()
    };
    let refuse = |mut out: Procedure, status: u32, why: String| {
        out.status = status;
        out.error = text(&why);
        out
    };
    let m = match req.method {
        method::PAPER => Method::Paper,
        method::EXACT => Method::Exact,
        method::TIME => Method::Time,
        other => {
            return refuse(
                out,
                plan_status::BAD_REQUEST,
                format!("method {other} is not 1, 2 or 3"),
            );
        }
    };
    if req.start.digits as usize != hand.digits() || req.target.digits as usize != hand.digits() {
        let why = format!(
            "start has {} digits, target {}, the hand {}",
            req.start.digits,
            req.target.digits,
            hand.digits()
        );
        return refuse(out, plan_status::BAD_REQUEST, why);
    }
    let problem = Problem {
        hand: hand.clone(),
        start: req.start.to_config(),
        target: req.target.to_config(),
    };
    let plan = match crate::plan(&problem, m, options) {
        Ok(p) => p,
        Err(e) => return refuse(out, plan_status::NO_PLAN, e.to_string()),
    };
    // A finger still pressed (after a crash) is released first; releasing moves nothing.
    let mut steps = Vec::with_capacity(plan.instructions.len() + 1);
    if req.pressed != 0 {
        steps.push(Instruction::Release {
            finger: req.pressed as usize,
        });
    }
    steps.extend(plan.instructions.iter().copied());
    if let Err(e) = out.set_instructions(&steps) {
        return refuse(out, plan_status::TOO_LONG, e.to_string());
    }
    out.status = plan_status::OK;
    out.moves = plan.moves as u32;
    out.presses = plan.presses as u32;
    out.time_s = plan.time_s;
    out.proven_minimal = plan.proven_minimal;
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use cell_bus::messages::ConfigMsg;
    use shared::{HandConfig, simulate};

    fn hand() -> HandSpec {
        HandSpec::uniform(2, [0.0, 200.0], [20.0, 180.0], 45.0).unwrap()
    }

    fn request(start: &HandConfig, target: &HandConfig, m: u32, pressed: u32) -> PlanRequest {
        PlanRequest {
            request_id: 11,
            job: 2,
            method: m,
            pressed,
            start: ConfigMsg::try_from(start).unwrap(),
            target: ConfigMsg::try_from(target).unwrap(),
        }
    }

    #[test]
    fn a_request_is_answered_with_a_procedure_that_validates() {
        let start = HandConfig::new(vec![0.0, 180.0], vec![50.0, 150.0]);
        let target = HandConfig::new(vec![0.0, 180.0], vec![80.0, 60.0]);
        let p = answer(
            &hand(),
            &PlanOptions::default(),
            &request(&start, &target, method::EXACT, 0),
        );
        assert_eq!((p.status, p.request_id, p.job, p.moves), (plan_status::OK, 11, 2, 2));
        let steps = p.to_instructions().unwrap();
        simulate(&hand(), &start, &steps, Some(&target)).unwrap();
    }

    #[test]
    fn a_pressed_finger_is_released_first() {
        let start = HandConfig::new(vec![0.0, 180.0], vec![50.0, 150.0]);
        let target = HandConfig::new(vec![0.0, 180.0], vec![80.0, 60.0]);
        let p = answer(
            &hand(),
            &PlanOptions::default(),
            &request(&start, &target, method::PAPER, 1),
        );
        assert_eq!(p.to_instructions().unwrap()[0], Instruction::Release { finger: 1 });
    }

    #[test]
    fn bad_requests_and_impossible_targets_say_why() {
        let start = HandConfig::new(vec![0.0, 180.0], vec![50.0, 150.0]);
        let outside = HandConfig::new(vec![0.0, 180.0], vec![250.0, 60.0]);
        let p = answer(
            &hand(),
            &PlanOptions::default(),
            &request(&start, &outside, method::EXACT, 0),
        );
        assert_eq!(p.status, plan_status::NO_PLAN);
        assert!(p.error.to_string().contains("target"), "{}", p.error);
        let p = answer(&hand(), &PlanOptions::default(), &request(&start, &start, 9, 0));
        assert_eq!(p.status, plan_status::BAD_REQUEST);
        let three = HandConfig::new(vec![0.0, 120.0, 240.0], vec![50.0; 3]);
        let p = answer(
            &hand(),
            &PlanOptions::default(),
            &request(&three, &three, method::EXACT, 0),
        );
        assert_eq!(p.status, plan_status::BAD_REQUEST);
        assert!(p.error.to_string().contains("3 digits"), "{}", p.error);
    }
}
