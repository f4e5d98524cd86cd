//! The cell's bus: the iceoryx2 messages every actor exchanges, defined once
//! ([`messages`]), and the ports an actor opens from the checked cell graph
//! ([`ports`]): services named `<cell>/<service>`, nodes `<cell>.<actor>`, so two cells
//! on one host never cross.
//!
//! ```
//! use cell_bus::messages::{ConfigMsg, Procedure};
//! use shared::{HandConfig, Instruction};
//! let q = HandConfig::new(vec![0.0, 180.0], vec![50.0, 150.0]);
//! assert_eq!(ConfigMsg::try_from(&q).unwrap().to_config(), q);
//! let mut p = Procedure::default();
//! p.set_instructions(&[Instruction::Press { finger: 1 }]).unwrap();
//! assert_eq!(p.to_instructions().unwrap(), vec![Instruction::Press { finger: 1 }]);
//! ```
#![deny(missing_docs)]

pub mod actor;
pub mod messages;
pub mod ports;
pub mod sim;

pub use messages::{CellMessage, MessageError};
pub use ports::{BusError, Endpoint, FrameInput, FrameOutput, Heartbeat, Heartbeats, Input, Output};
