//! # leanbake
//!
//! The offline LEAN baker: the file formats ([`formats`]), the metadata sidecar ([`sidecar`]),
//! crash-safe output ([`atomic`]) and the bake pipeline ([`bake`]) behind the `leanbake`
//! command line. The binary (`src/main.rs`, `src/cli.rs`) only parses and dispatches.

pub mod analyze;
pub mod atomic;
pub mod bake;
pub mod bake_id;
pub mod digest;
pub mod formats;
pub mod identity;
pub mod lock;
pub mod pair;
pub mod sidecar;
pub mod watch;
