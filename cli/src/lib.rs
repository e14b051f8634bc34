//! The `brooks` command, as a library: [`App`] holds the tasks it serves (a user's crate adds
//! its own), each other module is one subcommand (thin: parse, resolve the experiment's task,
//! call it, print), with the figures in [`figures`].

mod app;
pub mod bench;
pub mod compare;
pub mod demo;
pub mod echo;
pub mod figures;
pub mod policy;
pub mod replay;
pub mod reproduce;
pub mod run;
pub mod train;
pub mod view;

pub use app::{App, AppError};
