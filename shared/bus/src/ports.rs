//! An actor's end of the bus: its iceoryx2 node and the ports the checked cell graph
//! gives it.
//!
//! Every publish-subscribe service is paired with an event service of the same name:
//! [`Output::send`] publishes and then notifies, so a receiver sleeps in a WaitSet on
//! the [`Input::listener`] instead of busy-polling (about 7.5 µs per round trip
//! against 1.4 µs polling on these 2-core machines, with far better tails). The event
//! service announces a dead notifier with [`DEAD_NOTIFIER`], so a waiting actor wakes
//! when its peer dies. iceoryx2 has no async API and these ports are not `Send`: an
//! actor that uses tokio runs its WaitSet on a thread of its own.

use crate::messages::{CellMessage, FrameHeader, MAX_FRAME_BYTES};
use iceoryx2::node::Node;
use iceoryx2::port::listener::Listener;
use iceoryx2::port::notifier::Notifier;
use iceoryx2::port::publisher::Publisher;
use iceoryx2::port::subscriber::Subscriber;
use iceoryx2::prelude::*;
use shared::cell_graph::{CellGraph, MessageType, Port};

/// The event id a dying notifier's node leaves on its event service.
pub const DEAD_NOTIFIER: EventId = EventId::new(99);

/// Samples a subscriber buffers; with safe overflow the oldest is dropped beyond it.
pub const BUFFER: usize = 16;
/// Samples a late subscriber receives on connecting.
pub const HISTORY: usize = 4;

/// iceoryx2's global configuration, its defaults (the cell ships no `iceoryx2.toml`). Its
/// first load warns on standard error, in every process, that no config file was found: that
/// load runs here with iceoryx2's log level at `Error`, which is then set back to iceoryx2's
/// default (`Info`) or `IOX2_LOG_LEVEL`'s. Every process of the cell takes the configuration
/// through this function before it makes a node.
pub fn iceoryx2_config() -> &'static iceoryx2::config::Config {
    static LOADED: std::sync::OnceLock<&'static iceoryx2::config::Config> = std::sync::OnceLock::new();
    LOADED.get_or_init(|| {
        set_log_level(LogLevel::Error);
        let config = iceoryx2::config::Config::global_config();
        set_log_level_from_env_or(LogLevel::Info);
        config
    })
}

/// A bus operation that failed; names the actor and the service.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum BusError {
    /// The graph gives the actor no port of that type and direction.
    #[error("actor {actor:?} has no {direction} of type {ty} in the cell graph")]
    NoPort {
        /// The actor.
        actor: String,
        /// `input` or `output`.
        direction: &'static str,
        /// The type.
        ty: MessageType,
    },
    /// iceoryx2 refused (node, service, port, send or receive).
    #[error("actor {actor:?}, {what} {name:?}: {message}")]
    Iceoryx {
        /// The actor.
        actor: String,
        /// What was being done.
        what: &'static str,
        /// The node or service name.
        name: String,
        /// iceoryx2's error.
        message: String,
    },
}

/// An actor's node on the bus, with the cell graph that gives it its ports.
pub struct Endpoint {
    actor: String,
    graph: CellGraph,
    node: Node<ipc::Service>,
}

/// A typed output port: publisher plus notifier of one service.
pub struct Output<M: CellMessage> {
    service: String,
    actor: String,
    publisher: Publisher<ipc::Service, M, ()>,
    notifier: Notifier<ipc::Service>,
}

/// A typed input port: subscriber plus listener of one service.
pub struct Input<M: CellMessage> {
    service: String,
    actor: String,
    subscriber: Subscriber<ipc::Service, M, ()>,
    listener: Listener<ipc::Service>,
}

/// A frame output: zero-copy `[u8]` slices with a [`FrameHeader`].
pub struct FrameOutput {
    service: String,
    actor: String,
    publisher: Publisher<ipc::Service, [u8], FrameHeader>,
    notifier: Notifier<ipc::Service>,
}

/// A frame input.
pub struct FrameInput {
    service: String,
    actor: String,
    subscriber: Subscriber<ipc::Service, [u8], FrameHeader>,
    listener: Listener<ipc::Service>,
}

impl Endpoint {
    /// Create the node `<cell>.<actor>` for `actor` of a checked `graph`.
    pub fn new(graph: &CellGraph, actor: &str) -> Result<Self, BusError> {
        let name = graph.node_name(actor);
        let err = |message: String| BusError::Iceoryx {
            actor: actor.to_string(),
            what: "node",
            name: name.clone(),
            message,
        };
        let node_name = NodeName::new(&name).map_err(|e| err(format!("{e:?}")))?;
        let node = NodeBuilder::new()
            .config(iceoryx2_config())
            .name(&node_name)
            .signal_handling_mode(SignalHandlingMode::Disabled)
            .create::<ipc::Service>()
            .map_err(|e| err(e.to_string()))?;
        Ok(Self {
            actor: actor.to_string(),
            graph: graph.clone(),
            node,
        })
    }

    /// The actor's name.
    pub fn actor(&self) -> &str {
        &self.actor
    }

    /// The iceoryx2 node.
    pub fn node(&self) -> &Node<ipc::Service> {
        &self.node
    }

    fn err(&self, what: &'static str, name: &str, e: impl std::fmt::Display) -> BusError {
        BusError::Iceoryx {
            actor: self.actor.clone(),
            what,
            name: name.to_string(),
            message: e.to_string(),
        }
    }

    fn port(&self, ty: MessageType, input: bool) -> Result<Vec<Port>, BusError> {
        let ports = if input {
            self.graph.inputs_of(&self.actor)
        } else {
            self.graph.outputs_of(&self.actor)
        };
        let found: Vec<Port> = ports.into_iter().filter(|p| p.ty == ty).collect();
        if found.is_empty() {
            return Err(BusError::NoPort {
                actor: self.actor.clone(),
                direction: if input { "input" } else { "output" },
                ty,
            });
        }
        Ok(found)
    }

    fn service_name(&self, service: &str) -> Result<ServiceName, BusError> {
        ServiceName::new(service).map_err(|e| self.err("service name", service, format!("{e:?}")))
    }

    fn event(
        &self,
        service: &str,
    ) -> Result<iceoryx2::service::port_factory::event::PortFactory<ipc::Service>, BusError> {
        self.node
            .service_builder(&self.service_name(service)?)
            .event()
            .notifier_dead_event(DEAD_NOTIFIER)
            .open_or_create()
            .map_err(|e| self.err("event service", service, e))
    }

    /// The publish-subscribe service named `service` (full name), opened or created with
    /// the cell's buffer, history and safe overflow.
    fn publish_subscribe<M: CellMessage>(
        &self,
        service: &str,
    ) -> Result<iceoryx2::service::port_factory::publish_subscribe::PortFactory<ipc::Service, M, ()>, BusError> {
        self.node
            .service_builder(&self.service_name(service)?)
            .publish_subscribe::<M>()
            .history_size(HISTORY)
            .subscriber_max_buffer_size(BUFFER)
            .enable_safe_overflow(true)
            .open_or_create()
            .map_err(|e| self.err("publish-subscribe service", service, e))
    }

    /// Open the publisher of every output service of type `M` (usually one).
    pub fn outputs<M: CellMessage>(&self) -> Result<Vec<Output<M>>, BusError> {
        self.port(M::TYPE, false)?
            .into_iter()
            .map(|p| self.output_on(&p.service))
            .collect()
    }

    /// The actor's single output of type `M` (the first, when several).
    pub fn output<M: CellMessage>(&self) -> Result<Output<M>, BusError> {
        Ok(self.outputs::<M>()?.remove(0))
    }

    /// A publisher on the service named `service` (full name, `<cell>/…`).
    pub fn output_on<M: CellMessage>(&self, service: &str) -> Result<Output<M>, BusError> {
        let svc = self.publish_subscribe::<M>(service)?;
        let publisher = svc
            .publisher_builder()
            .create()
            .map_err(|e| self.err("publisher", service, e))?;
        let notifier = self
            .event(service)?
            .notifier_builder()
            .create()
            .map_err(|e| self.err("notifier", service, e))?;
        Ok(Output {
            service: service.to_string(),
            actor: self.actor.clone(),
            publisher,
            notifier,
        })
    }

    /// The actor's single input of type `M`.
    pub fn input<M: CellMessage>(&self) -> Result<Input<M>, BusError> {
        let p = self.port(M::TYPE, true)?.remove(0);
        self.input_on(&p.service)
    }

    /// A subscriber on the service named `service` (full name).
    pub fn input_on<M: CellMessage>(&self, service: &str) -> Result<Input<M>, BusError> {
        let svc = self.publish_subscribe::<M>(service)?;
        let subscriber = svc
            .subscriber_builder()
            .create()
            .map_err(|e| self.err("subscriber", service, e))?;
        let listener = self
            .event(service)?
            .listener_builder()
            .create()
            .map_err(|e| self.err("listener", service, e))?;
        Ok(Input {
            service: service.to_string(),
            actor: self.actor.clone(),
            subscriber,
            listener,
        })
    }

    fn frame_service(
        &self,
        service: &str,
    ) -> Result<
        iceoryx2::service::port_factory::publish_subscribe::PortFactory<ipc::Service, [u8], FrameHeader>,
        BusError,
    > {
        self.node
            .service_builder(&self.service_name(service)?)
            .publish_subscribe::<[u8]>()
            .user_header::<FrameHeader>()
            .history_size(1)
            .subscriber_max_buffer_size(2)
            .enable_safe_overflow(true)
            .open_or_create()
            .map_err(|e| self.err("frame service", service, e))
    }

    /// The frame publisher on `service` (full name), with a static allocation of
    /// [`MAX_FRAME_BYTES`] per sample.
    pub fn frame_output_on(&self, service: &str) -> Result<FrameOutput, BusError> {
        let publisher = self
            .frame_service(service)?
            .publisher_builder()
            .initial_max_slice_len(MAX_FRAME_BYTES)
            .allocation_strategy(AllocationStrategy::Static)
            .create()
            .map_err(|e| self.err("frame publisher", service, e))?;
        let notifier = self
            .event(service)?
            .notifier_builder()
            .create()
            .map_err(|e| self.err("notifier", service, e))?;
        Ok(FrameOutput {
            service: service.to_string(),
            actor: self.actor.clone(),
            publisher,
            notifier,
        })
    }

    /// The frame subscriber on `service` (full name).
    pub fn frame_input_on(&self, service: &str) -> Result<FrameInput, BusError> {
        let subscriber = self
            .frame_service(service)?
            .subscriber_builder()
            .create()
            .map_err(|e| self.err("frame subscriber", service, e))?;
        let listener = self
            .event(service)?
            .listener_builder()
            .create()
            .map_err(|e| self.err("listener", service, e))?;
        Ok(FrameInput {
            service: service.to_string(),
            actor: self.actor.clone(),
            subscriber,
            listener,
        })
    }

    /// The actor's frame output (from the graph).
    pub fn frame_output(&self) -> Result<FrameOutput, BusError> {
        let p = self.port(MessageType::Frame, false)?.remove(0);
        self.frame_output_on(&p.service)
    }

    /// The actor's frame input (from the graph).
    pub fn frame_input(&self) -> Result<FrameInput, BusError> {
        let p = self.port(MessageType::Frame, true)?.remove(0);
        self.frame_input_on(&p.service)
    }
}

fn bus_err(actor: &str, what: &'static str, service: &str, e: impl std::fmt::Display) -> BusError {
    BusError::Iceoryx {
        actor: actor.to_string(),
        what,
        name: service.to_string(),
        message: e.to_string(),
    }
}

impl<M: CellMessage> Output<M> {
    /// Publish `m` (stamped by [`CellMessage::sending`]), then wake the listeners.
    pub fn send(&self, mut m: M) -> Result<(), BusError> {
        m.sending();
        let sample = self
            .publisher
            .loan_uninit()
            .map_err(|e| bus_err(&self.actor, "loan", &self.service, e))?;
        sample
            .write_payload(m)
            .send()
            .map_err(|e| bus_err(&self.actor, "send", &self.service, e))?;
        self.notifier
            .notify()
            .map_err(|e| bus_err(&self.actor, "notify", &self.service, e))?;
        Ok(())
    }

    /// Connect the receivers that appeared since the last send and hand them the
    /// service's history: a restarted actor's new subscriber gets the request sent while
    /// it was down. iceoryx2 does this only inside a send, so a request sent to an actor
    /// that is restarting waits for the next send unless the sender calls this while it
    /// waits for the answer. Cheap when nothing changed (one comparison of the service's
    /// subscriber list state). No one is woken: an actor's loop ([`crate::actor::serve`])
    /// looks at its inputs every tick anyway.
    pub fn update_connections(&self) -> Result<(), BusError> {
        use iceoryx2::port::update_connections::UpdateConnections;
        self.publisher
            .update_connections()
            .map_err(|e| bus_err(&self.actor, "update connections", &self.service, e))
    }

    /// The full service name.
    pub fn service(&self) -> &str {
        &self.service
    }
}

impl<M: CellMessage + Clone> Input<M> {
    /// The next message, if one is waiting (a copy out of shared memory).
    pub fn take(&self) -> Result<Option<M>, BusError> {
        Ok(self
            .subscriber
            .receive()
            .map_err(|e| bus_err(&self.actor, "receive", &self.service, e))?
            .map(|s| s.payload().clone()))
    }
}

impl<M: CellMessage> Input<M> {
    /// The listener to attach to a WaitSet (it wakes on every send and on a dead
    /// publisher's node, [`DEAD_NOTIFIER`]).
    pub fn listener(&self) -> &Listener<ipc::Service> {
        &self.listener
    }

    /// Consume the pending wake-ups; returns whether one was [`DEAD_NOTIFIER`].
    pub fn drain_events(&self) -> Result<bool, BusError> {
        drain(&self.listener, &self.actor, &self.service)
    }

    /// The full service name.
    pub fn service(&self) -> &str {
        &self.service
    }
}

fn drain(listener: &Listener<ipc::Service>, actor: &str, service: &str) -> Result<bool, BusError> {
    let mut dead = false;
    listener
        .try_wait(|a| dead |= a.id == DEAD_NOTIFIER)
        .map_err(|e| bus_err(actor, "wait", service, e))?;
    Ok(dead)
}

impl FrameOutput {
    /// Publish one frame: `pixels` is copied once into a loaned shared-memory slice,
    /// which then travels without any further copy.
    pub fn send(&self, header: FrameHeader, pixels: &[u8]) -> Result<(), BusError> {
        let mut sample = self
            .publisher
            .loan_slice_uninit(pixels.len())
            .map_err(|e| bus_err(&self.actor, "loan", &self.service, e))?;
        *sample.user_header_mut() = header;
        sample
            .write_from_slice(pixels)
            .send()
            .map_err(|e| bus_err(&self.actor, "send", &self.service, e))?;
        self.notifier
            .notify()
            .map_err(|e| bus_err(&self.actor, "notify", &self.service, e))?;
        Ok(())
    }
}

impl FrameInput {
    /// Hand the next frame, if any, to `f` without copying it out of shared memory.
    pub fn with_next<R>(&self, f: impl FnOnce(&FrameHeader, &[u8]) -> R) -> Result<Option<R>, BusError> {
        let sample = self
            .subscriber
            .receive()
            .map_err(|e| bus_err(&self.actor, "receive", &self.service, e))?;
        Ok(sample.map(|s| f(s.user_header(), s.payload())))
    }

    /// The listener to attach to a WaitSet.
    pub fn listener(&self) -> &Listener<ipc::Service> {
        &self.listener
    }

    /// Consume the pending wake-ups; returns whether one was [`DEAD_NOTIFIER`].
    pub fn drain_events(&self) -> Result<bool, BusError> {
        drain(&self.listener, &self.actor, &self.service)
    }
}

/// Notifiers the heartbeat service admits: every actor's, with room for a restarted
/// actor's while its dead predecessor's is not yet cleaned up.
pub const HEARTBEAT_NOTIFIERS: usize = 64;

/// An actor's heartbeat: a notifier on the cell's heartbeat event service
/// ([`shared::cell_graph::CellGraph::heartbeat_service`]), its event id the actor's index in
/// the graph. [`crate::actor::serve`] beats at every wake of the actor's loop.
pub struct Heartbeat {
    notifier: Notifier<ipc::Service>,
    id: EventId,
    actor: String,
    service: String,
}

/// The other end: which actors beat since the last look.
pub struct Heartbeats {
    listener: Listener<ipc::Service>,
    actors: Vec<String>,
    /// The listening actor (the sequencer).
    actor: String,
    service: String,
}

impl Endpoint {
    fn heartbeat_events(&self) -> Result<iceoryx2::service::port_factory::event::PortFactory<ipc::Service>, BusError> {
        let name = self.graph.heartbeat_service();
        self.node
            .service_builder(&self.service_name(&name)?)
            .event()
            .max_notifiers(HEARTBEAT_NOTIFIERS)
            .notifier_dead_event(DEAD_NOTIFIER)
            .open_or_create()
            .map_err(|e| self.err("event service", &name, e))
    }

    /// This actor's heartbeat.
    pub fn heartbeat(&self) -> Result<Heartbeat, BusError> {
        let index = self
            .graph
            .actors
            .iter()
            .position(|a| a.name == self.actor)
            .ok_or_else(|| {
                self.err(
                    "heartbeat",
                    &self.graph.heartbeat_service(),
                    "the actor is not in the graph",
                )
            })?;
        let notifier = self
            .heartbeat_events()?
            .notifier_builder()
            .create()
            .map_err(|e| self.err("notifier", &self.graph.heartbeat_service(), e))?;
        Ok(Heartbeat {
            notifier,
            id: EventId::new(index),
            actor: self.actor.clone(),
            service: self.graph.heartbeat_service(),
        })
    }

    /// The heartbeats of every actor of the graph (the sequencer's end).
    pub fn heartbeats(&self) -> Result<Heartbeats, BusError> {
        let listener = self
            .heartbeat_events()?
            .listener_builder()
            .create()
            .map_err(|e| self.err("listener", &self.graph.heartbeat_service(), e))?;
        Ok(Heartbeats {
            listener,
            actors: self.graph.actors.iter().map(|a| a.name.clone()).collect(),
            actor: self.actor.clone(),
            service: self.graph.heartbeat_service(),
        })
    }
}

impl Heartbeat {
    /// Say the actor's loop is alive.
    pub fn beat(&self) -> Result<(), BusError> {
        self.notifier
            .notify_with_custom_event_id(self.id)
            .map(|_| ())
            .map_err(|e| bus_err(&self.actor, "notify", &self.service, e))
    }
}

impl Heartbeats {
    /// The actors that beat since the last call (each once), without waiting.
    pub fn drain(&self) -> Result<Vec<String>, BusError> {
        let mut beat = std::collections::BTreeSet::new();
        self.listener
            .try_wait(|a| {
                if let Some(name) = self.actors.get(a.id.as_value()) {
                    beat.insert(name.clone());
                }
            })
            .map_err(|e| bus_err(&self.actor, "wait", &self.service, e))?;
        Ok(beat.into_iter().collect())
    }
}
