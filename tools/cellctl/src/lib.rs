//! `cellctl`'s library: what the operator's command line writes, as functions the cell
//! can call too, and what the command line and the integration tests share (the
//! subcommands themselves live in the binary's `cmd/` modules).
//!
//! * [`export_mcap`]: a journal as an MCAP file Foxglove opens.
//! * [`report`]: the per-job HTML report page ([`report::write_job_report`]).
//! * [`journal_text`]: a journal record as one line of text.
//! * [`soak`]: fault injection (`cellctl soak` and the crash tests): the hosted
//!   hardware, the cell process, the kills, the end checks.

pub mod export_mcap;
pub mod journal_text;
pub mod report;
pub mod soak;
