//! Seeded fault injection, from a spec string such as
//! `miss=0.01,garble=0.002,drop=0.002,disconnect=0.02:300,reset=0.01,noengage=0.2,stall=0.05`.
//!
//! | key | value | effect |
//! |---|---|---|
//! | `miss` | probability per step | the step is issued but the train does not move |
//! | `garble` | probability per byte | one bit of the byte is flipped (either direction) |
//! | `drop` | probability per byte | the byte is lost (either direction) |
//! | `disconnect` | `P:MS` or `P:MS:reset` | per command line received, with probability `P` the cable is unplugged for `MS` ms (the pseudo-terminal disappears and comes back as a new one); with `:reset` the Arduino comes back reset, as a real Nano does when the first open after a plug-in raises DTR |
//! | `reset` | probability per command line | the Arduino resets within the next 30 ms of world time (new boot id, encoder count lost, motor stopped, memory lost) |
//! | `noengage` | probability per release | the finger stays out of mesh |
//! | `stall` | probability per turn | from a random point of the turn on, the motor stalls |

use serde::{Deserialize, Serialize};

/// Parsed fault rates (all zero: no faults).
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct FaultSpec {
    /// Probability per step of a missed step.
    pub miss: f64,
    /// Probability per byte of a flipped bit.
    pub garble: f64,
    /// Probability per byte of a lost byte.
    pub drop: f64,
    /// Probability per command line of an unplug.
    pub disconnect: f64,
    /// Duration of an unplug, ms.
    pub disconnect_ms: u64,
    /// Whether the Arduino is reset when the cable comes back (the first open's DTR edge).
    #[serde(default)]
    pub disconnect_resets: bool,
    /// Probability per command line of a reset.
    pub reset: f64,
    /// Probability per release of a finger staying loose.
    pub noengage: f64,
    /// Probability per turn of a stall.
    pub stall: f64,
}

/// A fault spec that does not parse; names the item.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("fault spec item {item:?}: {why}")]
pub struct FaultSpecError {
    /// The offending `key=value`.
    pub item: String,
    /// What is wrong.
    pub why: String,
}

impl FaultSpec {
    /// Parse `key=value,...` (an empty string means no faults).
    pub fn parse(spec: &str) -> Result<Self, FaultSpecError> {
        let mut f = FaultSpec::default();
        for item in spec.split(',').map(str::trim).filter(|s| !s.is_empty()) {
            let bad = |why: &str| FaultSpecError {
                item: item.to_string(),
                why: why.to_string(),
            };
            let (k, v) = item.split_once('=').ok_or_else(|| bad("expected key=value"))?;
            let p = |s: &str| -> Result<f64, FaultSpecError> {
                let x: f64 = s.parse().map_err(|_| bad("not a number"))?;
                if (0.0..=1.0).contains(&x) {
                    Ok(x)
                } else {
                    Err(bad("a probability must be in [0, 1]"))
                }
            };
            match k {
                "miss" => f.miss = p(v)?,
                "garble" => f.garble = p(v)?,
                "drop" => f.drop = p(v)?,
                "reset" => f.reset = p(v)?,
                "noengage" => f.noengage = p(v)?,
                "stall" => f.stall = p(v)?,
                "disconnect" => {
                    let (a, b) = v
                        .split_once(':')
                        .ok_or_else(|| bad("expected disconnect=P:MS[:reset]"))?;
                    let (b, reset) = match b.split_once(':') {
                        Some((b, "reset")) => (b, true),
                        Some(_) => return Err(bad("expected disconnect=P:MS[:reset]")),
                        None => (b, false),
                    };
                    f.disconnect = p(a)?;
                    f.disconnect_ms = b.parse().map_err(|_| bad("MS must be an integer"))?;
                    f.disconnect_resets = reset;
                }
                _ => {
                    return Err(bad(
                        "unknown fault (miss, garble, drop, disconnect, reset, noengage, stall)",
                    ));
                }
            }
        }
        Ok(f)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parses_every_key_and_names_bad_items() {
        let f = FaultSpec::parse(
            "miss=0.01, garble=0.002,drop=0.003,disconnect=0.02:300,reset=0.1,noengage=0.2,stall=0.05",
        )
        .unwrap();
        assert_eq!(f.disconnect_ms, 300);
        assert_eq!(f.stall, 0.05);
        assert_eq!(FaultSpec::parse("").unwrap(), FaultSpec::default());
        let e = FaultSpec::parse("miss=2").unwrap_err().to_string();
        assert!(e.contains("miss=2"), "{e}");
        assert!(FaultSpec::parse("smoke=0.1").unwrap_err().to_string().contains("smoke"));
        assert!(FaultSpec::parse("disconnect=0.1").is_err());
        assert!(!f.disconnect_resets);
        assert!(FaultSpec::parse("disconnect=0.1:50:reset").unwrap().disconnect_resets);
        assert!(FaultSpec::parse("disconnect=0.1:50:boom").is_err());
    }
}
