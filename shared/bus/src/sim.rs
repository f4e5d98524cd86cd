//! The simulated world's control socket (`cellctl world`, `[world] control_socket`):
//! one JSON request per line, one JSON reply per line. Simulation only: a real cell has
//! no such socket. The actors use it where the simulation needs the world and the cell
//! to agree (the hand's homing moves until the arm protocol offers felt stops; the
//! camera's image and the object on the simulated table).

use std::io::{BufRead, BufReader, Write};
use std::os::unix::net::UnixStream;
use std::path::Path;
use std::time::Duration;

/// Send `req` to the world listening at `socket`; its reply, or the error it names
/// (a reply with an `"error"` field, an unreachable socket, a reply that is not JSON).
pub fn ask(socket: &Path, req: &serde_json::Value) -> Result<serde_json::Value, String> {
    let io = |e: std::io::Error| format!("world control socket {}: {e}", socket.display());
    let mut s = UnixStream::connect(socket).map_err(io)?;
    s.set_read_timeout(Some(Duration::from_secs(30))).map_err(io)?;
    writeln!(s, "{req}").map_err(io)?;
    let mut line = String::new();
    BufReader::new(s).read_line(&mut line).map_err(io)?;
    let v: serde_json::Value = serde_json::from_str(&line).map_err(|e| format!("world reply {line:?}: {e}"))?;
    match v.get("error") {
        Some(e) => Err(format!("world: {e}")),
        None => Ok(v),
    }
}
