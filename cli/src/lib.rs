//! The `brooks` command, as a library: each module is one subcommand (thin: parse, call the
//! libraries, print), with the figures of `brooks reproduce` in [`figures`]. The bat itself
//! is `brooks-bat`.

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
