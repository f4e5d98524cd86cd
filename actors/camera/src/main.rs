//! `camera-actor --config config/cell.toml --actor camera`: the camera as a cell actor.
//! It subscribes to its `observe_request` service and answers each request with one
//! frame on its `frame` service, published zero-copy (a `[u8]` slice of shared memory
//! with a [`FrameHeader`](cell_bus::messages::FrameHeader) user header). Prints
//! `ready <actor>` once its ports are open; exits 0 on SIGTERM or SIGINT. The logic is
//! [`camera::actor::Observer`].

use anyhow::{Context, Result, anyhow};
use camera::actor::{HandledRecord, OBJECTS_ENV, Observer};
use cell_bus::Endpoint;
use cell_bus::actor::{ActorArgs, serve};
use cell_bus::messages::ObserveRequest;
use shared::CellConfig;
use std::time::Duration;

fn run() -> Result<()> {
    let Some(args) = ActorArgs::parse("camera-actor", "camera", std::env::args().skip(1)).map_err(|e| anyhow!(e))?
    else {
        return Ok(());
    };
    let cell = CellConfig::load(&args.config)?;
    let mut observer = Observer::new(cell.camera.clone(), std::env::var_os(OBJECTS_ENV).map(Into::into));
    let world = &cell.world.control_socket;
    let mut handled = HandledRecord::load(cell_bus::actor::record_path(
        "camera-actor",
        "camera.handled",
        std::env::temp_dir().join(format!("{}.camera.handled", cell.cell.name)),
    ));
    let bus = Endpoint::new(&cell.cell, &args.actor)?;
    let input = bus.input::<ObserveRequest>()?;
    let output = bus.frame_output().context("the frame output")?;
    serve(&bus, &[input.listener()], Duration::from_secs(1), || -> Result<()> {
        input.drain_events()?;
        while let Some(req) = input.take()? {
            // a request of the history handed to a restarted camera, handled before
            if !handled.is_new(req.request_id) {
                continue;
            }
            let (header, pixels) = observer.observe(&req);
            if header.width_px > 0 && world.exists() {
                place_in_world(world, &observer, &cell, &req.object.to_string());
            }
            output.send(header, &pixels)?;
            handled
                .mark(req.request_id)
                .map_err(|e| anyhow!("the camera's record of handled requests: {e}"))?;
        }
        Ok(())
    })?;
    Ok(())
}

/// Simulation only (the world's control socket exists): the image stands for the
/// scene, so the simulated world gets the object it shows, where it shows it (its true
/// footprint from the folder's `objects.json`, moved from the camera's frame into the
/// table's by `[cell_geometry] photo_pose`). A real camera photographs what is there.
fn place_in_world(socket: &std::path::Path, observer: &Observer, cell: &CellConfig, object: &str) {
    let objects = std::fs::canonicalize(observer.objects()).unwrap_or_else(|_| observer.objects().to_path_buf());
    let req = serde_json::json!({
        "op": "place_object",
        "objects": objects,
        "image": format!("{object}.png"),
        "at": cell.cell_geometry.camera_frame(),
    });
    if let Err(e) = cell_bus::sim::ask(socket, &req) {
        eprintln!("camera-actor: the simulated world could not place {object}: {e}");
    }
}

fn main() -> std::process::ExitCode {
    cell_bus::actor::exit_code("camera-actor", run())
}
