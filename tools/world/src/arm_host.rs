//! The simulated arm (`arm::sim::SimArm`) hosted next to the world's hand: the arm's
//! presses, releases and wrist turns act on this world's fingers, and every pose it
//! reaches is reported to the world (the object follows a grasp, or slips).

use crate::World;
use arm::sim::{HandContact, SimArm, SimArmOptions, SimError};
use shared::{HandConfig, PoseMm};
use std::sync::{Arc, Mutex};

/// The world's hand as the simulated arm touches it.
pub struct WorldHand(pub Arc<World>);

impl HandContact for WorldHand {
    fn truth(&self) -> (HandConfig, Option<usize>) {
        let t = self.0.truth();
        (t.to_config(), t.pressed)
    }
    fn press(&mut self, j: usize) -> Result<(), String> {
        self.0.press(j).map_err(|e| e.to_string())
    }
    fn release(&mut self) -> Option<usize> {
        self.0.release()
    }
    fn turn_body(&mut self, body_deg: f64) -> Result<f64, String> {
        self.0.turn_body(body_deg).map_err(|e| e.to_string())
    }
    fn arm_moved(&mut self, pose: &PoseMm) {
        self.0.arm_moved(pose);
    }
}

/// Serve the arm controller protocol at `opts.bind` on `world`'s hand.
pub fn start_arm(world: Arc<World>, opts: SimArmOptions) -> Result<SimArm, SimError> {
    SimArm::start(opts, Arc::new(Mutex::new(WorldHand(world))))
}
