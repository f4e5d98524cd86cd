//! The cell's supervisor library (issue 7): it runs the actor processes of a checked
//! cell graph.
//!
//! * [`Supervisor::new`] checks the graph and finds every actor's program before
//!   anything is spawned (an error names the actor and the program).
//! * [`Supervisor::start`] spawns every actor with `--config CELL.toml --actor NAME`;
//!   an actor is ready once it prints `ready NAME` on stdout ([`Supervisor::wait_ready`]).
//! * [`Supervisor::poll`] reaps dead processes (an unreaped zombie would keep its
//!   iceoryx2 resources alive), removes the stale iceoryx2 resources of the cell's dead
//!   nodes and the services a killed actor left half created ([`stale`]) before a
//!   restart, and restarts by the actor's
//!   [`RestartPolicy`](shared::cell_graph::RestartPolicy) (never / on-failure /
//!   always, at most `max_restarts` within `window_s`, exponential backoff:
//!   [`policy`]).
//! * [`Supervisor::stop`] sends SIGTERM, waits a grace period, then SIGKILLs; dropping
//!   the supervisor kills and reaps whatever still runs.
#![deny(missing_docs)]

pub mod policy;
pub mod stale;
mod supervisor;

pub use policy::{Decision, Exit, Tracker};
pub use stale::{ABANDONED_MARK, Cleaned, clean_stale_resources};
pub use supervisor::{ActorState, HALT_TIMEOUT, Notice, Options, Supervisor, SupervisorError};
