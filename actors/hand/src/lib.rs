//! The hand actor's logic: the serial protocol of the hand's Arduino, the driver that
//! speaks it over a real serial port, the safety guard and the homing procedure.
//!
//! * [`protocol`]: the line codec for both ends (pure; `PROTOCOL.md` describes it).
//! * [`Driver`]: sequence numbers persisted in a [`HandMemory`] before each command,
//!   resend under the same number, reconnect after an unplug, reset detection through
//!   the boot id, mm to steps, the encoder check after every turn (slip or contact).
//! * [`guard::check_turn`]: refuses a turn that would take a digit past its limits under
//!   the believed configuration, independently of the planner.
//! * [`homing::home`]: re-establishes every digit's extension and unknown angles, with
//!   the presses done through an [`homing::ArmOps`].
//!
//! ```
//! use hand::protocol::{Command, HostLine};
//! let line = HostLine::Command { seq: 7, cmd: Command::Turn(-250) }.encode();
//! assert_eq!(line, "N7 TURN -250*B487\n");
//! assert_eq!(HostLine::decode(line.trim_end().as_bytes()).unwrap(),
//!            HostLine::Command { seq: 7, cmd: Command::Turn(-250) });
//! ```
#![deny(missing_docs)]

pub mod actor;
mod belief;
pub mod driver;
pub mod guard;
pub mod homing;
pub mod memory;
pub mod protocol;

pub use belief::Belief;
pub use driver::{Driver, DriverConfig, DriverError, RawTurn, TurnOutcome, TurnReport, open_port};
pub use guard::GuardError;
pub use memory::{FileMemory, HandMemory, MemoryError, MemoryState, VolatileMemory};
