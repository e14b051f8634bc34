//! The `brooks` command, as a library: each module is one subcommand (thin: parse, call the
//! libraries, print), and [`bat`] assembles the reference bat for all of them.

pub mod bat;
pub mod bench;
pub mod compare;
pub mod demo;
pub mod echo;
pub mod figures;
pub mod paper;
pub mod policy;
pub mod replay;
pub mod reproduce;
pub mod run;
pub mod train;
