//! `cellctl`'s library: what the command line and the integration tests share. The
//! subcommands themselves are the binary's (`src/cmd/`).

pub mod soak;
