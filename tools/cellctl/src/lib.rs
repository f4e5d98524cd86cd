//! `cellctl`'s library: what the operator's command line writes, as functions the cell
//! can call too (the subcommands themselves live in the binary's `cmd/` modules).
//!
//! * [`export_mcap`]: a journal as an MCAP file Foxglove opens.

pub mod export_mcap;
