//! Setup shared by the world's integration tests: a world on a temporary port path and
//! a driver opened on it through `serialport`.
#![allow(dead_code)]

use hand::homing::ArmOps;
use hand::{Driver, DriverConfig, HandMemory, VolatileMemory};
use shared::{HandConfig, HandSection, HandSpec};
use world::{FaultSpec, World, WorldOptions};

pub fn spec() -> HandSpec {
    HandSpec::uniform(3, [40.0, 120.0], [35.0, 125.0], 45.0).unwrap()
}

pub struct Rig {
    pub spec: HandSpec,
    pub world: World,
    pub dir: tempfile::TempDir,
    pub section: HandSection,
}

pub fn rig(spec: HandSpec, start: HandConfig, faults: &str, seed: u64, time_scale: f64) -> Rig {
    rig_physics(spec, start, faults, seed, time_scale, world::object::Physics::default())
}

/// The same with the grasp's physical constants given.
pub fn rig_physics(
    spec: HandSpec,
    start: HandConfig,
    faults: &str,
    seed: u64,
    time_scale: f64,
    physics: world::object::Physics,
) -> Rig {
    let dir = tempfile::tempdir().unwrap();
    let section = HandSection {
        port: dir.path().join("ttyHAND").display().to_string(),
        memory_file: dir.path().join("mem.json"),
        reply_timeout_ms: 60,
        retries: 4,
        reconnect_timeout_ms: 5_000,
        keepalive_ms: 40,
        watchdog_ms: 300,
        ..HandSection::default()
    };
    let world = World::start(WorldOptions {
        spec: spec.clone(),
        hand: section.clone(),
        start,
        time_scale,
        faults: FaultSpec::parse(faults).unwrap(),
        seed,
        motor_mm_s: 10.0,
        physics,
    })
    .unwrap();
    Rig {
        spec,
        world,
        dir,
        section,
    }
}

impl Rig {
    pub fn driver<M: HandMemory>(&self, memory: M) -> Driver<M> {
        Driver::open(DriverConfig::from_section(&self.section), self.world_spec(), memory).unwrap()
    }

    pub fn volatile(&self) -> Driver<VolatileMemory> {
        self.driver(VolatileMemory::default())
    }

    pub fn world_spec(&self) -> HandSpec {
        self.spec.clone()
    }
}

/// The arm's operations done directly on the world.
pub struct WorldArm<'a>(pub &'a World);

impl ArmOps for WorldArm<'_> {
    fn press(&mut self, finger: usize) -> Result<(), String> {
        self.0.press(finger).map_err(|e| e.to_string())
    }
    fn release(&mut self) -> Result<(), String> {
        self.0.release();
        Ok(())
    }
    fn nudge(&mut self, finger: usize) -> Result<bool, String> {
        self.0.nudge(finger).map_err(|e| e.to_string())
    }
    fn rotate_pressed(&mut self, delta_deg: f64) -> Result<f64, String> {
        // the finger turns by delta when the body turns by -delta
        self.0.turn_body(-delta_deg).map(|a| -a).map_err(|e| e.to_string())
    }
}

pub fn close(a: &[f64], b: &[Option<f64>], tol: f64) -> bool {
    a.len() == b.len() && a.iter().zip(b).all(|(x, y)| y.is_some_and(|y| (x - y).abs() <= tol))
}
