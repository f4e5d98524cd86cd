//! The cell graph, `[cell]` of `config/cell.toml`: the actors, the services they talk
//! over and the connections between them, declared once and checked before anything
//! is spawned (the copper-rs habit).
//!
//! ```toml
//! [cell]
//! name = "cell"                       # every service is named "<name>/<service>"
//!
//! [[cell.actors]]
//! name = "planner"
//! kind = "planner"                    # camera | polygon | grasp | planner | arm | hand
//! program = "planner-actor"           # the binary (a bare name is looked up beside cellctl)
//!
//! [[cell.services]]
//! name = "plan/request"
//! type = "plan_request"               # a message type of the catalogue (MessageType)
//!
//! [[cell.connections]]
//! from = "sequencer"                  # the supervisor's own node, never spawned
//! to = "planner"
//! service = "plan/request"
//! ```
//!
//! [`CellGraph::check`] refuses, naming the culprit: a bad cell or service name, a
//! duplicate actor or service, a connection naming an actor or a service that is not
//! declared, a type mismatch (a service whose type the sending actor does not publish or
//! the receiving one does not take), a dangling service (declared, connected to
//! nothing), and an actor input that nothing feeds. Each actor kind's interface (what it
//! takes and what it gives) is fixed in code: [`ActorKind::inputs`], [`ActorKind::outputs`].

use serde::{Deserialize, Serialize};
use std::collections::{BTreeMap, BTreeSet};

/// The name of the supervisor's own node (`cellctl run`), which sequences jobs and
/// writes the journal. It may appear in connections; it is never declared or spawned.
pub const SEQUENCER: &str = "sequencer";

/// The message types of the cell's services (their `#[repr(C)]` layouts are in the
/// `cell-bus` crate, one per variant, with the same name as iceoryx2 type name).
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum MessageType {
    /// The sequencer asks the camera for a frame for a job.
    ObserveRequest,
    /// A camera frame: a zero-copy byte slice with a frame header.
    Frame,
    /// The object's polygon in the hand's plane.
    Polygon,
    /// The grasp search's choice: the target configuration.
    GraspChoice,
    /// A planning request: start (measured), target, method.
    PlanRequest,
    /// The adjustment procedure planned (or why none).
    Procedure,
    /// Execute one instruction of a procedure (arm: press/rotate/release; hand: turn).
    ExecuteRequest,
    /// An instruction's acknowledgement with the configuration measured afterwards.
    ExecuteAck,
    /// The hand's measured configuration (encoder, limit buttons): the answer to a
    /// measure request, and published after every motion.
    MeasuredConfig,
}

impl MessageType {
    /// Every type, for listings and tests.
    pub const ALL: [MessageType; 9] = [
        MessageType::ObserveRequest,
        MessageType::Frame,
        MessageType::Polygon,
        MessageType::GraspChoice,
        MessageType::PlanRequest,
        MessageType::Procedure,
        MessageType::ExecuteRequest,
        MessageType::ExecuteAck,
        MessageType::MeasuredConfig,
    ];

    /// The name in the config (`snake_case`), also the iceoryx2 type name `cell::<name>`.
    pub fn name(self) -> &'static str {
        match self {
            MessageType::ObserveRequest => "observe_request",
            MessageType::Frame => "frame",
            MessageType::Polygon => "polygon",
            MessageType::GraspChoice => "grasp_choice",
            MessageType::PlanRequest => "plan_request",
            MessageType::Procedure => "procedure",
            MessageType::ExecuteRequest => "execute_request",
            MessageType::ExecuteAck => "execute_ack",
            MessageType::MeasuredConfig => "measured_config",
        }
    }
}

impl std::fmt::Display for MessageType {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

/// What an actor is: fixes its interface.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ActorKind {
    /// Camera: takes observe requests, gives frames.
    Camera,
    /// Polygonization: takes frames, gives polygons.
    Polygon,
    /// Grasp search: takes polygons, gives grasp choices.
    Grasp,
    /// Adjustment planner: takes plan requests, gives procedures.
    Planner,
    /// Arm against the wall: executes press/rotate/release, reports what it holds.
    Arm,
    /// Hand driver: executes turns, reports measured configurations.
    Hand,
    /// The supervisor's own node ([`SEQUENCER`]); not declarable.
    Sequencer,
}

impl ActorKind {
    /// Message types the kind subscribes to; every one must be fed by a connection.
    pub fn inputs(self) -> &'static [MessageType] {
        use MessageType as M;
        match self {
            ActorKind::Camera => &[M::ObserveRequest],
            ActorKind::Polygon => &[M::Frame],
            ActorKind::Grasp => &[M::Polygon],
            ActorKind::Planner => &[M::PlanRequest],
            ActorKind::Arm => &[M::ExecuteRequest],
            ActorKind::Hand => &[M::ExecuteRequest],
            ActorKind::Sequencer => &[],
        }
    }

    /// Message types the kind may take without requiring them (the sequencer listens
    /// to whatever actors are present).
    pub fn optional_inputs(self) -> &'static [MessageType] {
        use MessageType as M;
        match self {
            ActorKind::Sequencer => &[
                M::Polygon,
                M::GraspChoice,
                M::Procedure,
                M::ExecuteAck,
                M::MeasuredConfig,
            ],
            _ => &[],
        }
    }

    /// Message types the kind publishes.
    pub fn outputs(self) -> &'static [MessageType] {
        use MessageType as M;
        match self {
            ActorKind::Camera => &[M::Frame],
            ActorKind::Polygon => &[M::Polygon],
            ActorKind::Grasp => &[M::GraspChoice],
            ActorKind::Planner => &[M::Procedure],
            ActorKind::Arm => &[M::ExecuteAck],
            ActorKind::Hand => &[M::ExecuteAck, M::MeasuredConfig],
            // the polygon goes to the grasp search through the sequencer, with the
            // measured configuration (a resumed job asks again without a new frame)
            ActorKind::Sequencer => &[M::ObserveRequest, M::Polygon, M::PlanRequest, M::ExecuteRequest],
        }
    }

    /// Every type the kind may receive.
    pub fn accepts(self, t: MessageType) -> bool {
        self.inputs().contains(&t) || self.optional_inputs().contains(&t)
    }
}

/// When the supervisor restarts a dead actor.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "kebab-case")]
pub enum Restart {
    /// Never: a dead actor stays dead (the cell fails).
    Never,
    /// When it exits unsuccessfully or is killed by a signal.
    #[default]
    OnFailure,
    /// Whenever it exits.
    Always,
}

/// `[cell.restart]` (or an actor's `restart`): the restart policy.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct RestartPolicy {
    /// `never`, `on-failure` (default) or `always`.
    pub policy: Restart,
    /// At most this many restarts within `window_s`; one more and the actor is given up.
    pub max_restarts: u32,
    /// The window of `max_restarts`, seconds.
    pub window_s: f64,
    /// Delay before the first restart, milliseconds; doubled for each restart in the window.
    pub backoff_initial_ms: u64,
    /// Upper bound of the delay, milliseconds.
    pub backoff_max_ms: u64,
}

impl Default for RestartPolicy {
    fn default() -> Self {
        Self {
            policy: Restart::OnFailure,
            max_restarts: 5,
            window_s: 60.0,
            backoff_initial_ms: 100,
            backoff_max_ms: 5_000,
        }
    }
}

/// `[[cell.actors]]`: one actor process.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ActorDecl {
    /// Unique name (also its iceoryx2 node name).
    pub name: String,
    /// What it is (its interface).
    pub kind: ActorKind,
    /// The program to run: a path, or a bare name looked up beside `cellctl`.
    pub program: String,
    /// Extra arguments, before the supervisor's own (`--config`, `--actor`).
    #[serde(default)]
    pub args: Vec<String>,
    /// This actor's restart policy (default: `[cell.restart]`).
    #[serde(default)]
    pub restart: Option<RestartPolicy>,
}

/// `[[cell.services]]`: one iceoryx2 publish-subscribe service.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ServiceDecl {
    /// Name under the cell's (`<cell>/<name>`).
    pub name: String,
    /// Its message type.
    #[serde(rename = "type")]
    pub ty: MessageType,
}

/// `[[cell.connections]]`: `from` publishes on `service`, `to` subscribes to it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Connection {
    /// Publishing actor (or [`SEQUENCER`]).
    pub from: String,
    /// Subscribing actor (or [`SEQUENCER`]).
    pub to: String,
    /// The service.
    pub service: String,
}

/// `[cell]`: the cell graph.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct CellGraph {
    /// The cell's name: every service is `<name>/<service>`, every node `<name>.<actor>`,
    /// so two cells on one host never cross.
    pub name: String,
    /// The hand file for the actors that need the hand model, relative to the cell
    /// config's directory.
    pub hand: std::path::PathBuf,
    /// Default restart policy.
    pub restart: RestartPolicy,
    /// The actors.
    pub actors: Vec<ActorDecl>,
    /// The services.
    pub services: Vec<ServiceDecl>,
    /// The connections.
    pub connections: Vec<Connection>,
    /// Every actor's loop sends a heartbeat at each wake, at least once a second
    /// ([`CellGraph::heartbeat_service`]); an actor the cell is not waiting on that sends
    /// none for this long is hung, and is killed and restarted, seconds.
    pub heartbeat_timeout_s: f64,
    /// An adjustment step (press, rotate, turn, release) whose answer has not come within
    /// `step_timeout_factor` times its modelled duration (`[time_model]`) plus
    /// [`CellGraph::step_timeout_margin_s`] is taken for hung: its actor is killed and
    /// restarted and the step reconciled (at most the answer timeout; at least 1).
    pub step_timeout_factor: f64,
    /// The margin of the step deadline, seconds (at least 2): it must cover what the
    /// driver does on its own before it reports a fault (the hand driver's resends and
    /// reconnection, `[hand_driver]`). A measurement (reconciliation) gets the margin alone.
    pub step_timeout_margin_s: f64,
    /// The longest wait for the answer of a computation — the photograph with its polygon,
    /// the grasp search, the plan — before its actors are taken for hung, seconds (at least
    /// 2; at most the answer timeout). They take milliseconds to a second or two; a search
    /// made much larger in `[grasp]` may need more.
    pub compute_timeout_s: f64,
}

/// The heartbeat service's name within a cell (`<cell>/<name>`): with a `.`, which no
/// declared service may have, so it never meets one.
pub const HEARTBEAT_SERVICE: &str = "cell.heartbeat";

impl Default for CellGraph {
    fn default() -> Self {
        Self {
            name: "cell".into(),
            hand: "hand.toml".into(),
            restart: RestartPolicy::default(),
            actors: Vec::new(),
            services: Vec::new(),
            connections: Vec::new(),
            heartbeat_timeout_s: 5.0,
            step_timeout_factor: 3.0,
            step_timeout_margin_s: 30.0,
            compute_timeout_s: 30.0,
        }
    }
}

/// Longest timeout, restart window or deadline margin the config accepts, seconds (a day): a
/// wait longer than that is no deadline for a cell, and every such value becomes a
/// `Duration`, which a larger one (1e300) would overflow with a panic mid-job.
pub const MAX_TIMEOUT_S: f64 = 86_400.0;

/// Whether `t` is a positive number of seconds, at most [`MAX_TIMEOUT_S`] (NaN is not): the
/// rule of a wait with no lower bound of its own (`[cell.restart] window_s`, and cellctl's
/// `--*-timeout-s` flags); [`positive_timeout_rule`] says it in words.
pub fn is_positive_timeout_s(t: f64) -> bool {
    t > 0.0 && t <= MAX_TIMEOUT_S
}

/// [`is_positive_timeout_s`] in words, for error messages.
pub fn positive_timeout_rule() -> String {
    format!("a positive number of seconds, at most {MAX_TIMEOUT_S}")
}

/// Largest `step_timeout_factor`: the deadline of a step is the factor times its modelled time
/// (finite, from the validated `[time_model]`) plus the margin, so that it too stays a
/// `Duration`.
pub const MAX_STEP_TIMEOUT_FACTOR: f64 = 1000.0;

/// A cell graph that must not start; each variant names the culprit.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum GraphError {
    /// The cell's, an actor's or a service's name has characters outside `[A-Za-z0-9_-]`
    /// (services may also use `/`), or is empty.
    #[error("{what} name {name:?} is not valid ({rule})")]
    BadName {
        /// `cell`, `actor` or `service`.
        what: &'static str,
        /// The name.
        name: String,
        /// The rule.
        rule: &'static str,
    },
    /// Two actors or two services with one name, or an actor named like the sequencer.
    #[error("{what} {name:?} is declared twice")]
    Duplicate {
        /// `actor` or `service`.
        what: &'static str,
        /// The name.
        name: String,
    },
    /// An actor declared with kind `sequencer` or the name `sequencer`.
    #[error("actor {0:?}: the sequencer is the supervisor's own node and cannot be declared")]
    SequencerDeclared(String),
    /// A connection names an actor that is not declared.
    #[error("connection {index} ({from} -> {to} over {service}): actor {missing:?} is not declared")]
    MissingActor {
        /// Index of the connection in `[[cell.connections]]`, 0-based.
        index: usize,
        /// From.
        from: String,
        /// To.
        to: String,
        /// Service.
        service: String,
        /// The missing actor.
        missing: String,
    },
    /// A connection names a service that is not declared.
    #[error("connection {index} ({from} -> {to}): service {service:?} is not declared")]
    UnknownService {
        /// Index of the connection, 0-based.
        index: usize,
        /// From.
        from: String,
        /// To.
        to: String,
        /// The service.
        service: String,
    },
    /// A service's type is not one the actor publishes (`publish`) or takes (`subscribe`).
    #[error(
        "type mismatch: actor {actor:?} ({kind:?}) cannot {role} service {service:?} of type {ty}; it can {role} only {accepts:?}"
    )]
    TypeMismatch {
        /// The actor.
        actor: String,
        /// Its kind.
        kind: ActorKind,
        /// `publish` or `subscribe`.
        role: &'static str,
        /// The service.
        service: String,
        /// The service's type.
        ty: MessageType,
        /// The types the actor can use in that role.
        accepts: Vec<MessageType>,
    },
    /// A declared service that no connection uses.
    #[error("service {0:?} is dangling: no connection uses it")]
    DanglingService(String),
    /// An actor input that no connection feeds (the actor would wait forever).
    #[error("actor {actor:?} ({kind:?}) needs an input of type {ty}, but no connection feeds it")]
    UnfedInput {
        /// The actor.
        actor: String,
        /// Its kind.
        kind: ActorKind,
        /// The type missing.
        ty: MessageType,
    },
    /// The heartbeat timeout is too short for actors that beat once a second.
    #[error(
        "heartbeat_timeout_s = {0}: must be a number of seconds, at least 2 (actors beat once a second) and at most {max}",
        max = MAX_TIMEOUT_S
    )]
    BadHeartbeat(f64),
    /// A deadline (`step_timeout_factor`, `step_timeout_margin_s`, `compute_timeout_s`) out
    /// of range.
    #[error("{field} = {value}: must be a finite number from {least} to {most}{unit}")]
    BadTimeout {
        /// The key.
        field: &'static str,
        /// The value.
        value: f64,
        /// The smallest value accepted.
        least: f64,
        /// The largest.
        most: f64,
        /// `" (seconds)"`, or empty for a factor.
        unit: &'static str,
    },
    /// A restart policy with a value out of range.
    #[error("restart policy of {owner}: {field} = {value} ({rule})")]
    BadRestart {
        /// `[cell.restart]` or the actor's name.
        owner: String,
        /// The key.
        field: &'static str,
        /// The value.
        value: String,
        /// The rule.
        rule: String,
    },
}

/// One port of an actor, resolved: the full service name and its type.
#[derive(Debug, Clone, PartialEq, Eq, PartialOrd, Ord)]
pub struct Port {
    /// `<cell>/<service>`.
    pub service: String,
    /// The message type.
    pub ty: MessageType,
}

fn valid(name: &str, extra: &[char]) -> bool {
    !name.is_empty()
        && name.len() <= 64
        && name
            .chars()
            .all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '-' || extra.contains(&c))
        && !name.starts_with('/')
        && !name.ends_with('/')
        && !name.contains("//")
}

impl CellGraph {
    /// The kind of actor `name` (the sequencer included), if declared.
    pub fn kind_of(&self, name: &str) -> Option<ActorKind> {
        if name == SEQUENCER {
            return Some(ActorKind::Sequencer);
        }
        self.actors.iter().find(|a| a.name == name).map(|a| a.kind)
    }

    /// The full iceoryx2 service name of `service`: `<cell>/<service>`.
    pub fn service_name(&self, service: &str) -> String {
        format!("{}/{service}", self.name)
    }

    /// The full name of the cell's heartbeat event service ([`HEARTBEAT_SERVICE`]).
    pub fn heartbeat_service(&self) -> String {
        self.service_name(HEARTBEAT_SERVICE)
    }

    /// The iceoryx2 node name of `actor`: `<cell>.<actor>`.
    pub fn node_name(&self, actor: &str) -> String {
        format!("{}.{actor}", self.name)
    }

    /// The restart policy of `actor`.
    pub fn restart_of(&self, actor: &ActorDecl) -> RestartPolicy {
        actor.restart.unwrap_or(self.restart)
    }

    fn ports(&self, actor: &str, subscribe: bool) -> Vec<Port> {
        let mut out: BTreeSet<Port> = BTreeSet::new();
        for c in &self.connections {
            let end = if subscribe { &c.to } else { &c.from };
            if end == actor
                && let Some(s) = self.services.iter().find(|s| s.name == c.service)
            {
                out.insert(Port {
                    service: self.service_name(&s.name),
                    ty: s.ty,
                });
            }
        }
        out.into_iter().collect()
    }

    /// The services `actor` subscribes to (from the connections).
    pub fn inputs_of(&self, actor: &str) -> Vec<Port> {
        self.ports(actor, true)
    }

    /// The services `actor` publishes on (from the connections).
    pub fn outputs_of(&self, actor: &str) -> Vec<Port> {
        self.ports(actor, false)
    }

    /// The actors that must work for the sequencer to get a message on `service` (its
    /// short name): its publishers, and upstream of them every actor feeding one of them,
    /// up to the sequencer's own requests. For the polygon the sequencer waits for these
    /// are the polygon actor and the camera whose frame it needs; for an acknowledgement,
    /// the one device actor. In the graph's order of actors, each once.
    pub fn answerers_of(&self, service: &str) -> Vec<String> {
        let mut found: Vec<&str> = Vec::new();
        let mut todo: Vec<&str> = self
            .connections
            .iter()
            .filter(|c| c.service == service && c.to == SEQUENCER && c.from != SEQUENCER)
            .map(|c| c.from.as_str())
            .collect();
        while let Some(a) = todo.pop() {
            if found.contains(&a) {
                continue;
            }
            found.push(a);
            todo.extend(
                self.connections
                    .iter()
                    .filter(|c| c.to == a && c.from != SEQUENCER)
                    .map(|c| c.from.as_str()),
            );
        }
        self.actors
            .iter()
            .filter(|d| found.contains(&d.name.as_str()))
            .map(|d| d.name.clone())
            .collect()
    }

    /// Check the whole graph (see the module documentation); the first problem found
    /// is returned.
    pub fn check(&self) -> Result<(), GraphError> {
        let bad = |what, name: &str, rule| GraphError::BadName {
            what,
            name: name.to_string(),
            rule,
        };
        if !valid(&self.name, &[]) {
            return Err(bad("cell", &self.name, "1 to 64 of A-Z a-z 0-9 _ -"));
        }
        self.check_restart("[cell.restart]", &self.restart)?;
        if !(2.0..=MAX_TIMEOUT_S).contains(&self.heartbeat_timeout_s) {
            return Err(GraphError::BadHeartbeat(self.heartbeat_timeout_s));
        }
        for (field, value, least, most, unit) in [
            (
                "step_timeout_factor",
                self.step_timeout_factor,
                1.0,
                MAX_STEP_TIMEOUT_FACTOR,
                "",
            ),
            (
                "step_timeout_margin_s",
                self.step_timeout_margin_s,
                2.0,
                MAX_TIMEOUT_S,
                " (seconds)",
            ),
            (
                "compute_timeout_s",
                self.compute_timeout_s,
                2.0,
                MAX_TIMEOUT_S,
                " (seconds)",
            ),
        ] {
            if !(least..=most).contains(&value) {
                return Err(GraphError::BadTimeout {
                    field,
                    value,
                    least,
                    most,
                    unit,
                });
            }
        }
        let mut actors = BTreeSet::new();
        for a in &self.actors {
            if a.name == SEQUENCER || a.kind == ActorKind::Sequencer {
                return Err(GraphError::SequencerDeclared(a.name.clone()));
            }
            if !valid(&a.name, &[]) {
                return Err(bad("actor", &a.name, "1 to 64 of A-Z a-z 0-9 _ -"));
            }
            if !actors.insert(a.name.as_str()) {
                return Err(GraphError::Duplicate {
                    what: "actor",
                    name: a.name.clone(),
                });
            }
            if let Some(r) = &a.restart {
                self.check_restart(&format!("actor {:?}", a.name), r)?;
            }
        }
        let mut services: BTreeMap<&str, MessageType> = BTreeMap::new();
        for s in &self.services {
            if !valid(&s.name, &['/']) {
                return Err(bad("service", &s.name, "1 to 64 of A-Z a-z 0-9 _ - and inner /"));
            }
            if services.insert(s.name.as_str(), s.ty).is_some() {
                return Err(GraphError::Duplicate {
                    what: "service",
                    name: s.name.clone(),
                });
            }
        }
        let mut used = BTreeSet::new();
        let mut fed: BTreeSet<(&str, MessageType)> = BTreeSet::new();
        for (index, c) in self.connections.iter().enumerate() {
            for end in [&c.from, &c.to] {
                if self.kind_of(end).is_none() {
                    return Err(GraphError::MissingActor {
                        index,
                        from: c.from.clone(),
                        to: c.to.clone(),
                        service: c.service.clone(),
                        missing: end.clone(),
                    });
                }
            }
            let Some(&ty) = services.get(c.service.as_str()) else {
                return Err(GraphError::UnknownService {
                    index,
                    from: c.from.clone(),
                    to: c.to.clone(),
                    service: c.service.clone(),
                });
            };
            let (from, to) = (
                self.kind_of(&c.from).expect("checked"),
                self.kind_of(&c.to).expect("checked"),
            );
            if !from.outputs().contains(&ty) {
                return Err(GraphError::TypeMismatch {
                    actor: c.from.clone(),
                    kind: from,
                    role: "publish",
                    service: c.service.clone(),
                    ty,
                    accepts: from.outputs().to_vec(),
                });
            }
            if !to.accepts(ty) {
                return Err(GraphError::TypeMismatch {
                    actor: c.to.clone(),
                    kind: to,
                    role: "subscribe",
                    service: c.service.clone(),
                    ty,
                    accepts: [to.inputs(), to.optional_inputs()].concat(),
                });
            }
            used.insert(c.service.as_str());
            fed.insert((c.to.as_str(), ty));
        }
        if let Some(s) = self.services.iter().find(|s| !used.contains(s.name.as_str())) {
            return Err(GraphError::DanglingService(s.name.clone()));
        }
        for a in &self.actors {
            if let Some(&ty) = a.kind.inputs().iter().find(|t| !fed.contains(&(a.name.as_str(), **t))) {
                return Err(GraphError::UnfedInput {
                    actor: a.name.clone(),
                    kind: a.kind,
                    ty,
                });
            }
        }
        Ok(())
    }

    fn check_restart(&self, owner: &str, r: &RestartPolicy) -> Result<(), GraphError> {
        let err = |field, value: String, rule: String| GraphError::BadRestart {
            owner: owner.to_string(),
            field,
            value,
            rule,
        };
        if !is_positive_timeout_s(r.window_s) {
            return Err(err("window_s", r.window_s.to_string(), positive_timeout_rule()));
        }
        if r.backoff_max_ms < r.backoff_initial_ms {
            return Err(err(
                "backoff_max_ms",
                r.backoff_max_ms.to_string(),
                "at least backoff_initial_ms".into(),
            ));
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const PLANNER_ONLY: &str = r#"
name = "t1"
[[actors]]
name = "planner"
kind = "planner"
program = "planner-actor"
[[services]]
name = "plan/request"
type = "plan_request"
[[services]]
name = "plan/procedure"
type = "procedure"
[[connections]]
from = "sequencer"
to = "planner"
service = "plan/request"
[[connections]]
from = "planner"
to = "sequencer"
service = "plan/procedure"
"#;

    fn graph(text: &str) -> CellGraph {
        toml::from_str(text).unwrap()
    }

    fn rejected(edit: impl FnOnce(&mut CellGraph)) -> GraphError {
        let mut g = graph(PLANNER_ONLY);
        edit(&mut g);
        g.check().unwrap_err()
    }

    #[test]
    fn a_heartbeat_timeout_shorter_than_two_beats_is_refused() {
        let mut g = CellGraph::default();
        assert_eq!(g.heartbeat_service(), "cell/cell.heartbeat");
        for bad in [1.5, 0.0, -3.0, f64::NAN, f64::INFINITY, 86_401.0, 1e300] {
            g.heartbeat_timeout_s = bad;
            let e = g.check().unwrap_err();
            assert!(matches!(e, GraphError::BadHeartbeat(_)), "{bad}: {e}");
            assert!(e.to_string().contains("heartbeat_timeout_s"), "{e}");
        }
    }

    #[test]
    fn a_deadlines_out_of_range_is_refused_with_its_key() {
        for (factor, margin, compute, key) in [
            (0.5, 30.0, 30.0, "step_timeout_factor"),
            (f64::NAN, 30.0, 30.0, "step_timeout_factor"),
            (3.0, 1.0, 30.0, "step_timeout_margin_s"),
            (3.0, f64::INFINITY, 30.0, "step_timeout_margin_s"),
            (3.0, 30.0, 1.0, "compute_timeout_s"),
            (1e300, 30.0, 30.0, "step_timeout_factor"),
            (3.0, 1e300, 30.0, "step_timeout_margin_s"),
            (3.0, 30.0, 86_401.0, "compute_timeout_s"),
        ] {
            let g = CellGraph {
                step_timeout_factor: factor,
                step_timeout_margin_s: margin,
                compute_timeout_s: compute,
                ..CellGraph::default()
            };
            let e = g.check().unwrap_err();
            assert!(matches!(e, GraphError::BadTimeout { field, .. } if field == key), "{e}");
            assert!(e.to_string().contains(key), "{e}");
        }
    }

    #[test]
    fn the_answerers_of_a_service_are_its_publishers_and_what_feeds_them() {
        let cell = crate::CellConfig::from_toml(include_str!("../../config/cell.toml"), "config/cell.toml")
            .unwrap()
            .cell;
        assert_eq!(cell.answerers_of("polygon/polygon"), ["camera", "polygon"]);
        assert_eq!(cell.answerers_of("grasp/choice"), ["grasp"]);
        assert_eq!(cell.answerers_of("hand/ack"), ["hand"]);
        assert_eq!(cell.answerers_of("arm/ack"), ["arm"]);
        assert!(
            cell.answerers_of("camera/observe").is_empty(),
            "the sequencer's own request"
        );
        assert!(graph(PLANNER_ONLY).answerers_of("nothing").is_empty());
    }

    #[test]
    fn a_good_graph_resolves_ports_under_the_cell_name() {
        let g = graph(PLANNER_ONLY);
        g.check().unwrap();
        assert_eq!(
            g.inputs_of("planner"),
            vec![Port {
                service: "t1/plan/request".into(),
                ty: MessageType::PlanRequest
            }]
        );
        assert_eq!(g.outputs_of("planner")[0].service, "t1/plan/procedure");
        assert_eq!(g.node_name("planner"), "t1.planner");
    }

    #[test]
    fn a_missing_actor_is_named() {
        let e = rejected(|g| g.connections[0].to = "planer".into());
        assert!(
            matches!(&e, GraphError::MissingActor { missing, index: 0, .. } if missing == "planer"),
            "{e}"
        );
        assert!(e.to_string().contains("\"planer\" is not declared"), "{e}");
    }

    #[test]
    fn an_unknown_and_a_dangling_service_are_named() {
        let e = rejected(|g| g.connections[1].service = "plan/proc".into());
        assert!(e.to_string().contains("service \"plan/proc\" is not declared"), "{e}");
        let e = rejected(|g| {
            g.services.push(ServiceDecl {
                name: "spare".into(),
                ty: MessageType::Frame,
            })
        });
        assert_eq!(e, GraphError::DanglingService("spare".into()));
    }

    #[test]
    fn a_type_mismatch_names_actor_service_and_types() {
        // The sequencer does not publish frames.
        let e = rejected(|g| g.services[0].ty = MessageType::Frame);
        assert!(
            matches!(&e, GraphError::TypeMismatch { actor, role: "publish", ty: MessageType::Frame, .. } if actor == SEQUENCER),
            "{e}"
        );
        let text = e.to_string();
        assert!(
            text.contains("\"plan/request\"") && text.contains("frame") && text.contains("PlanRequest"),
            "{text}"
        );
        // The planner does not take procedures.
        let e = rejected(|g| g.connections[1].to = "planner".into());
        assert!(
            matches!(&e, GraphError::TypeMismatch { actor, role: "subscribe", ty: MessageType::Procedure, .. } if actor == "planner"),
            "{e}"
        );
        // The planner does not publish plan requests.
        let e = rejected(|g| g.connections[0].from = "planner".into());
        assert!(matches!(&e, GraphError::TypeMismatch { role: "publish", .. }), "{e}");
    }

    #[test]
    fn an_unfed_input_duplicates_bad_names_and_the_sequencer_are_refused() {
        let e = rejected(|g| {
            g.connections.remove(0);
            g.services.remove(0);
        });
        assert!(
            matches!(&e, GraphError::UnfedInput { actor, ty: MessageType::PlanRequest, .. } if actor == "planner"),
            "{e}"
        );
        let e = rejected(|g| g.actors.push(g.actors[0].clone()));
        assert!(matches!(e, GraphError::Duplicate { what: "actor", .. }), "{e}");
        let e = rejected(|g| g.services.push(g.services[0].clone()));
        assert!(matches!(e, GraphError::Duplicate { what: "service", .. }), "{e}");
        let e = rejected(|g| g.name = "my cell".into());
        assert!(e.to_string().contains("\"my cell\""), "{e}");
        let e = rejected(|g| g.services[0].name = "/abs".into());
        assert!(matches!(e, GraphError::BadName { what: "service", .. }), "{e}");
        let e = rejected(|g| g.actors[0].name = SEQUENCER.into());
        assert!(matches!(e, GraphError::SequencerDeclared(_)), "{e}");
        let e = rejected(|g| g.restart.window_s = 0.0);
        assert!(e.to_string().contains("window_s = 0"), "{e}");
        let e = rejected(|g| g.restart.window_s = 1e300);
        assert!(e.to_string().contains("window_s = 1"), "{e}");
        assert!(e.to_string().contains("at most 86400"), "{e}");
        let g = CellGraph {
            compute_timeout_s: 86_401.0,
            ..CellGraph::default()
        };
        assert_eq!(
            g.check().unwrap_err().to_string(),
            "compute_timeout_s = 86401: must be a finite number from 2 to 86400 (seconds)"
        );
    }

    #[test]
    fn unknown_keys_kinds_and_types_fail_to_parse_with_their_name() {
        let e = toml::from_str::<CellGraph>(&PLANNER_ONLY.replace("type = \"procedure\"", "type = \"procedur\""))
            .unwrap_err()
            .to_string();
        assert!(e.contains("procedur"), "{e}");
        let e = toml::from_str::<CellGraph>(&PLANNER_ONLY.replace("kind = \"planner\"", "kind = \"plnr\""))
            .unwrap_err()
            .to_string();
        assert!(e.contains("plnr"), "{e}");
        let e = toml::from_str::<CellGraph>(&PLANNER_ONLY.replace("program =", "progam ="))
            .unwrap_err()
            .to_string();
        assert!(e.contains("progam"), "{e}");
    }
}
