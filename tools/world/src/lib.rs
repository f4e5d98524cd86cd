//! The simulated physical cell, served by `cellctl world`: the hand's mechanics and its
//! Arduino firmware emulated behind a pseudo-terminal that the hand driver opens through
//! `serialport` exactly as it would open `/dev/ttyUSB0`, with the line throttled to the
//! baud rate, a time scale for motion, and seeded fault injection.
//!
//! * [`Mechanics`]: digits' extensions and angles, the pressed finger, jamming at the
//!   limits, the buttons, the thumb's lead screw (encoder).
//! * [`firmware::Firmware`]: the device end of the protocol (idempotent by sequence number,
//!   watchdog, limit and stall stops, resets).
//! * [`World`]: the running world and its operations (press, release, nudge, turn the
//!   body), the object on the table and the arm's pose, for tests and the hosted arm.
//! * [`control`]: the Unix-socket control channel (ground truth for tests).
//! * [`FaultSpec`]: the fault spec string.
//! * [`object`]: the object on the table: footprint, pushing, squeezing, friction.
//! * [`arm_host`]: the simulated arm (`arm::sim`) acting on this world's hand.
//!
//! ```no_run
//! # fn main() -> Result<(), Box<dyn std::error::Error>> {
//! use world::{FaultSpec, World, WorldOptions};
//! let spec = shared::HandSpec::uniform(3, [40.0, 120.0], [35.0, 125.0], 45.0)?;
//! let world = World::start(WorldOptions {
//!     spec,
//!     hand: shared::HandSection::default(),
//!     start: shared::HandConfig::new(vec![0.0, 120.0, 240.0], vec![80.0, 70.0, 90.0]),
//!     time_scale: 50.0,
//!     faults: FaultSpec::parse("garble=0.001")?,
//!     seed: 7,
//!     motor_mm_s: 10.0,
//!     physics: world::object::Physics::default(),
//! })?;
//! world.press(1)?;
//! println!("{:?}", world.truth());
//! # Ok(()) }
//! ```
#![deny(missing_docs)]

pub mod arm_host;
pub mod control;
mod faults;
pub mod firmware;
mod mechanics;
pub mod object;
mod world;

pub use faults::{FaultSpec, FaultSpecError};
pub use mechanics::{HandTruth, Mechanics, OpError};
pub use world::{Stats, World, WorldError, WorldOptions};
