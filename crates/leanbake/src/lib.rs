//! # leanbake
//!
//! The offline LEAN baker behind the `leanbake` command line. A bake ([`bake`]) runs its
//! options' checks ([`options`]), its outputs' ([`outputs`]) and the memory estimate
//! ([`estimate`]), takes the outputs' lock ([`lock`]), prepares the input ([`prepare`]) and
//! hands over to its layout (`layout`: the pair, the roughness layout and CLEAN, peers behind
//! one interface), whose staged files one shared tail commits (`commit`, through [`atomic`]);
//! [`report`] holds what it says. Beside it: output identity ([`identity`]), map analysis
//! ([`analyze`], [`recommend`]), file descriptions ([`info`]), whole glTF assets ([`gltf`])
//! and watch mode ([`watch`], its saves settled by [`settle`]). The files it writes are
//! [`lean_format`]'s. The binary (`src/main.rs`, `src/cli.rs`, `src/run.rs`) only parses and
//! dispatches.

pub mod analyze;
pub mod atomic;
pub mod bake;
mod commit;
pub mod estimate;
pub mod gltf;
pub mod identity;
pub mod info;
mod layout;
pub mod lock;
pub mod options;
pub mod outputs;
pub mod prepare;
pub mod recommend;
pub mod report;
pub mod settle;
pub mod watch;
