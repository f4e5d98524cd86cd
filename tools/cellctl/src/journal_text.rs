//! One journal record as text: the line `cellctl journal DIR list` prints and the UTC
//! time format, shared by the command line and the job report.

use shared::journal::Record;

/// `seq  time  kind  details` on one line.
pub fn line(r: &Record) -> String {
    let mut v = r.to_json()["event"].take();
    if let Some(o) = v.as_object_mut() {
        o.remove("version");
        o.remove("kind");
    }
    format!("{:>8}  {}  {:<22} {}", r.seq, utc(r.t_unix_ms), r.event.kind(), v)
}

/// `YYYY-MM-DDTHH:MM:SS.mmmZ` from milliseconds since the Unix epoch (proleptic
/// Gregorian calendar; Howard Hinnant's days-to-civil algorithm).
pub fn utc(t_unix_ms: u64) -> String {
    let secs = t_unix_ms / 1000;
    let (days, rem) = ((secs / 86_400) as i64, secs % 86_400);
    let z = days + 719_468;
    let era = z.div_euclid(146_097);
    let doe = z - era * 146_097;
    let yoe = (doe - doe / 1460 + doe / 36_524 - doe / 146_096) / 365;
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    let mp = (5 * doy + 2) / 153;
    let d = doy - (153 * mp + 2) / 5 + 1;
    let m = if mp < 10 { mp + 3 } else { mp - 9 };
    let y = yoe + era * 400 + i64::from(m <= 2);
    format!(
        "{y:04}-{m:02}-{d:02}T{:02}:{:02}:{:02}.{:03}Z",
        rem / 3600,
        rem / 60 % 60,
        rem % 60,
        t_unix_ms % 1000
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn utc_formats_known_instants() {
        assert_eq!(utc(0), "1970-01-01T00:00:00.000Z");
        assert_eq!(utc(951_782_400_000), "2000-02-29T00:00:00.000Z");
        assert_eq!(utc(1_765_543_095_123), "2025-12-12T12:38:15.123Z");
    }

    #[test]
    fn list_line_has_seq_kind_and_fields_without_the_envelope() {
        let r = Record::new(12, 0, shared::journal::Event::JobStarted { job: 3 });
        let l = line(&r);
        assert!(l.starts_with("      12  1970-01-01T00:00:00.000Z  job_started"), "{l}");
        assert!(l.ends_with(r#"{"job":3}"#), "{l}");
    }
}
