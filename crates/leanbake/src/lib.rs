//! # leanbake
//!
//! The offline LEAN baker: the bake pipeline ([`bake`]; the other layouts' export and
//! writing in `roughness` and `clean`), crash-safe output ([`atomic`]),
//! output identity and locking ([`identity`], [`lock`]), map analysis ([`analyze`]), file
//! descriptions ([`info`]) and watch
//! mode ([`watch`], its saves settled by [`settle`]) behind the `leanbake` command line; the files it writes are
//! [`lean_format`]'s. The binary (`src/main.rs`, `src/cli.rs`) only parses and dispatches.

pub mod analyze;
pub mod atomic;
pub mod bake;
mod clean;
pub mod identity;
pub mod info;
pub mod lock;
pub mod recommend;
pub mod report;
mod roughness;
pub mod settle;
pub mod watch;
pub mod write;
