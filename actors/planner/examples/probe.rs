//! Timing probe over the seeded suite: `cargo run --release -p planner --example probe`.
use planner::{Method, PlanOptions, plan, suite};
use std::time::{Duration, Instant};

fn main() {
    for n in 1..=8 {
        for (i, p) in suite::problems(1, n, 6).iter().enumerate() {
            let mut line = format!("n={n} #{i}");
            for m in [Method::Paper, Method::Exact, Method::Time] {
                let t0 = Instant::now();
                let r = plan(
                    p,
                    m,
                    &PlanOptions {
                        budget: Duration::from_millis(200),
                        ..Default::default()
                    },
                );
                let dt = t0.elapsed().as_secs_f64() * 1e3;
                match r {
                    Ok(pl) => {
                        line += &format!(
                            "  {m}: {}mv {}pr {:.1}s {:.2}ms{}",
                            pl.moves,
                            pl.presses,
                            pl.time_s,
                            dt,
                            if pl.proven_minimal { "*" } else { "" }
                        )
                    }
                    Err(e) => line += &format!("  {m}: ERR {e} {dt:.1}ms"),
                }
            }
            println!("{line}");
        }
    }
}
