//! The arm controller's line protocol (JSON lines over TCP), described in full in
//! `actors/arm/PROTOCOL.md`. Poses on the wire are in the robot **base frame**.

use crate::motion::Speed;
use serde::{Deserialize, Serialize};
use shared::PoseMm;

/// A command.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "cmd", rename_all = "snake_case", deny_unknown_fields)]
pub enum Command {
    /// Ask for the controller's last executed sequence number (never executed twice).
    Hello {},
    /// Move the hand to `pose` (base frame) in a straight line at `speed`; the reply
    /// comes when the move has ended.
    Move {
        /// Target pose, base frame.
        pose: PoseMm,
        /// Speed class.
        speed: Speed,
    },
    /// Read the pose.
    Pose {},
    /// Stop the running move (if any) where it is.
    Stop {},
}

/// A request line: `{"seq": n, "cmd": ...}`. Unknown fields are refused (serde's
/// `flatten` cannot do that, so `seq` is taken out by hand before the command is read).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Request {
    /// Strictly increasing across the client's restarts (persisted by the client).
    pub seq: u64,
    /// The command.
    #[serde(flatten)]
    pub cmd: Command,
}

impl<'de> Deserialize<'de> for Request {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        use serde::de::Error;
        let mut v = serde_json::Map::<String, serde_json::Value>::deserialize(d)?;
        let seq = v
            .remove("seq")
            .ok_or_else(|| D::Error::missing_field("seq"))?
            .as_u64()
            .ok_or_else(|| D::Error::custom("seq must be a non-negative integer"))?;
        let cmd = Command::deserialize(serde_json::Value::Object(v)).map_err(D::Error::custom)?;
        Ok(Self { seq, cmd })
    }
}

/// A reply line, one per request, with the request's `seq`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
pub struct Reply {
    /// The request's sequence number.
    pub seq: u64,
    /// Whether the command was carried out.
    pub ok: bool,
    /// The pose after the command (base frame).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub pose: Option<PoseMm>,
    /// Duration of the move, seconds (controller time).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub duration_s: Option<f64>,
    /// The move was cut short by a stop.
    #[serde(default, skip_serializing_if = "std::ops::Not::not")]
    pub stopped: bool,
    /// A move is running (`pose` replies).
    #[serde(default, skip_serializing_if = "std::ops::Not::not")]
    pub moving: bool,
    /// The controller's last executed sequence number.
    pub last_seq: u64,
    /// Why the command was refused (`ok = false`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub error: Option<String>,
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn lines_round_trip_in_the_documented_form() {
        let r = Request {
            seq: 7,
            cmd: Command::Move {
                pose: PoseMm {
                    x_mm: 1.0,
                    y_mm: 2.0,
                    z_mm: 3.0,
                    yaw_deg: 4.5,
                },
                speed: Speed::Press,
            },
        };
        let line = serde_json::to_string(&r).unwrap();
        assert_eq!(
            line,
            r#"{"seq":7,"cmd":"move","pose":{"x_mm":1.0,"y_mm":2.0,"z_mm":3.0,"yaw_deg":4.5},"speed":"press"}"#
        );
        assert_eq!(serde_json::from_str::<Request>(&line).unwrap(), r);
        let stop: Request = serde_json::from_str(r#"{"seq":8,"cmd":"stop"}"#).unwrap();
        assert_eq!(stop.cmd, Command::Stop {});
        assert!(serde_json::from_str::<Request>(r#"{"seq":8,"cmd":"jump"}"#).is_err());
        assert!(serde_json::from_str::<Request>(r#"{"seq":8,"cmd":"stop","speed":"travel"}"#).is_err());
        assert!(serde_json::from_str::<Request>(r#"{"cmd":"stop"}"#).is_err());
        let reply = Reply {
            seq: 8,
            ok: false,
            last_seq: 7,
            error: Some("stale".into()),
            ..Reply::default()
        };
        let line = serde_json::to_string(&reply).unwrap();
        assert_eq!(line, r#"{"seq":8,"ok":false,"last_seq":7,"error":"stale"}"#);
        assert_eq!(serde_json::from_str::<Reply>(&line).unwrap(), reply);
    }
}
