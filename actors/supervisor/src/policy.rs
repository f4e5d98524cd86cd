//! The restart policy as a pure decision: given how an actor ended and when it was
//! restarted before, restart it after a delay, or give it up.
//!
//! Within a sliding window of `window_s` seconds at most `max_restarts` restarts are
//! allowed; the delay before the `k`-th restart in the window (k = 0, 1, …) is
//! `min(backoff_initial_ms · 2^k, backoff_max_ms)` (exponential backoff).

use shared::cell_graph::{Restart, RestartPolicy};
use std::collections::VecDeque;
use std::time::{Duration, Instant};

/// How an actor process ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Exit {
    /// Exit status 0.
    Success,
    /// A non-zero exit status.
    Code(i32),
    /// Killed by a signal.
    Signal(i32),
}

impl Exit {
    /// From the OS's exit status.
    pub fn from_status(s: std::process::ExitStatus) -> Self {
        use std::os::unix::process::ExitStatusExt;
        match (s.code(), s.signal()) {
            (Some(0), _) => Exit::Success,
            (Some(c), _) => Exit::Code(c),
            (None, Some(sig)) => Exit::Signal(sig),
            (None, None) => Exit::Code(-1),
        }
    }

    /// Whether it is a failure (anything but status 0).
    pub fn is_failure(self) -> bool {
        self != Exit::Success
    }
}

impl std::fmt::Display for Exit {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Exit::Success => f.write_str("exited with status 0"),
            Exit::Code(c) => write!(f, "exited with status {c}"),
            Exit::Signal(s) => write!(f, "was killed by signal {s}"),
        }
    }
}

/// What to do about an actor that ended.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Decision {
    /// Restart it after this delay.
    Restart(Duration),
    /// Leave it down: the policy does not restart this kind of exit.
    Leave,
    /// Give it up: too many restarts within the window.
    GiveUp {
        /// Restarts in the window.
        restarts: u32,
    },
}

/// One actor's restart history under its policy.
#[derive(Debug, Clone)]
pub struct Tracker {
    policy: RestartPolicy,
    restarts: VecDeque<Instant>,
}

impl Tracker {
    /// A fresh history.
    pub fn new(policy: RestartPolicy) -> Self {
        Self {
            policy,
            restarts: VecDeque::new(),
        }
    }

    /// Decide about an exit at `now`; a `Restart` is counted in the window.
    pub fn on_exit(&mut self, exit: Exit, now: Instant) -> Decision {
        let wanted = match self.policy.policy {
            Restart::Never => false,
            Restart::OnFailure => exit.is_failure(),
            Restart::Always => true,
        };
        if !wanted {
            return Decision::Leave;
        }
        let window = Duration::from_secs_f64(self.policy.window_s);
        while self.restarts.front().is_some_and(|t| now.duration_since(*t) > window) {
            self.restarts.pop_front();
        }
        let k = self.restarts.len() as u32;
        if k >= self.policy.max_restarts {
            return Decision::GiveUp { restarts: k };
        }
        self.restarts.push_back(now);
        let ms = self
            .policy
            .backoff_initial_ms
            .saturating_mul(1u64 << k.min(32))
            .min(self.policy.backoff_max_ms);
        Decision::Restart(Duration::from_millis(ms))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn policy(p: Restart) -> RestartPolicy {
        RestartPolicy {
            policy: p,
            max_restarts: 3,
            window_s: 10.0,
            backoff_initial_ms: 100,
            backoff_max_ms: 250,
        }
    }

    #[test]
    fn on_failure_backs_off_exponentially_and_gives_up_within_the_window() {
        let mut t = Tracker::new(policy(Restart::OnFailure));
        let t0 = Instant::now();
        assert_eq!(t.on_exit(Exit::Success, t0), Decision::Leave);
        assert_eq!(
            t.on_exit(Exit::Signal(9), t0),
            Decision::Restart(Duration::from_millis(100))
        );
        assert_eq!(
            t.on_exit(Exit::Code(1), t0),
            Decision::Restart(Duration::from_millis(200))
        );
        assert_eq!(
            t.on_exit(Exit::Code(1), t0),
            Decision::Restart(Duration::from_millis(250)),
            "capped"
        );
        assert_eq!(t.on_exit(Exit::Code(1), t0), Decision::GiveUp { restarts: 3 });
        // Once the window has slid past the old restarts, the actor may restart again.
        let later = t0 + Duration::from_secs(11);
        assert_eq!(
            t.on_exit(Exit::Code(1), later),
            Decision::Restart(Duration::from_millis(100))
        );
    }

    #[test]
    fn never_and_always() {
        let now = Instant::now();
        assert_eq!(
            Tracker::new(policy(Restart::Never)).on_exit(Exit::Signal(9), now),
            Decision::Leave
        );
        assert!(matches!(
            Tracker::new(policy(Restart::Always)).on_exit(Exit::Success, now),
            Decision::Restart(_)
        ));
    }
}
