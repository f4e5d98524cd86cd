//! The sequencer's ports: one request output and one answer input per actor, found in
//! the checked cell graph by the actor's kind and the message type (the graph names
//! the services; nothing here is hard-wired).

use anyhow::{Context, Result};
use cell_bus::messages::{ExecuteAck, ExecuteRequest, GraspChoice, ObserveRequest, PlanRequest, PolygonMsg, Procedure};
use cell_bus::{Endpoint, Input, Output};
use shared::cell_graph::{ActorKind, CellGraph, MessageType, SEQUENCER};

/// The sequencer's ports, from the graph.
pub struct Ports {
    /// To the camera: take a frame of the job's object.
    pub observe: Output<ObserveRequest>,
    /// From the polygon actor: the object's outline.
    pub polygon: Input<PolygonMsg>,
    /// To the grasp search: the outline and the measured configuration.
    pub grasp_req: Output<PolygonMsg>,
    /// From the grasp search: the target configuration.
    pub grasp: Input<GraspChoice>,
    /// To the planner.
    pub plan_req: Output<PlanRequest>,
    /// From the planner: the adjustment procedure.
    pub plan: Input<Procedure>,
    /// To the arm: press, rotate, release, grasp motions, measure.
    pub arm_req: Output<ExecuteRequest>,
    /// From the arm.
    pub arm_ack: Input<ExecuteAck>,
    /// To the hand: turns, home, measure.
    pub hand_req: Output<ExecuteRequest>,
    /// From the hand.
    pub hand_ack: Input<ExecuteAck>,
    /// Per service the sequencer receives on (full name), the actors that must work for
    /// a message to come ([`CellGraph::answerers_of`]): the ones killed when none comes.
    answerers: std::collections::HashMap<String, Vec<String>>,
    /// Every actor's heartbeat.
    pub heartbeats: cell_bus::Heartbeats,
    /// How long an actor not waited on may be silent (`[cell] heartbeat_timeout_s`).
    pub heartbeat_timeout: std::time::Duration,
}

/// The full name of the service between the sequencer and the actor of `kind`, of type
/// `ty`: sequencer → actor when `to_actor`, actor → sequencer otherwise.
pub fn service(graph: &CellGraph, kind: ActorKind, ty: MessageType, to_actor: bool) -> Result<String> {
    let actor = graph
        .actors
        .iter()
        .find(|a| a.kind == kind)
        .with_context(|| format!("the cell graph has no {kind:?} actor"))?;
    graph
        .connections
        .iter()
        .filter(|c| {
            if to_actor {
                c.from == SEQUENCER && c.to == actor.name
            } else {
                c.from == actor.name && c.to == SEQUENCER
            }
        })
        .find(|c| graph.services.iter().any(|s| s.name == c.service && s.ty == ty))
        .map(|c| graph.service_name(&c.service))
        .with_context(|| format!("no {ty} service between the sequencer and actor {:?}", actor.name))
}

impl Ports {
    /// Connect every output to receivers that appeared since the last send (a restarted
    /// actor): iceoryx2 does this only inside a send, so the sequencer calls it while it
    /// waits for an answer.
    pub fn update_connections(&self) -> Result<()> {
        self.observe.update_connections()?;
        self.grasp_req.update_connections()?;
        self.plan_req.update_connections()?;
        self.arm_req.update_connections()?;
        self.hand_req.update_connections()?;
        Ok(())
    }

    /// The actors that answer on `input` (see [`CellGraph::answerers_of`]).
    pub fn answerers<M: cell_bus::CellMessage>(&self, input: &Input<M>) -> &[String] {
        self.answerers.get(input.service()).map_or(&[], Vec::as_slice)
    }

    /// Open every port on the sequencer's node `bus`.
    pub fn open(bus: &Endpoint, g: &CellGraph) -> Result<Self> {
        use ActorKind as K;
        use MessageType as M;
        Ok(Self {
            observe: bus.output_on(&service(g, K::Camera, M::ObserveRequest, true)?)?,
            polygon: bus.input_on(&service(g, K::Polygon, M::Polygon, false)?)?,
            grasp_req: bus.output_on(&service(g, K::Grasp, M::Polygon, true)?)?,
            grasp: bus.input_on(&service(g, K::Grasp, M::GraspChoice, false)?)?,
            plan_req: bus.output_on(&service(g, K::Planner, M::PlanRequest, true)?)?,
            plan: bus.input_on(&service(g, K::Planner, M::Procedure, false)?)?,
            arm_req: bus.output_on(&service(g, K::Arm, M::ExecuteRequest, true)?)?,
            arm_ack: bus.input_on(&service(g, K::Arm, M::ExecuteAck, false)?)?,
            hand_req: bus.output_on(&service(g, K::Hand, M::ExecuteRequest, true)?)?,
            hand_ack: bus.input_on(&service(g, K::Hand, M::ExecuteAck, false)?)?,
            answerers: g
                .connections
                .iter()
                .filter(|c| c.to == SEQUENCER)
                .map(|c| (g.service_name(&c.service), g.answerers_of(&c.service)))
                .collect(),
            heartbeats: bus.heartbeats()?,
            heartbeat_timeout: std::time::Duration::from_secs_f64(g.heartbeat_timeout_s),
        })
    }
}
