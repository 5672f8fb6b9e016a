//! The `shadelab` command line: argument types and subcommands.

pub mod args;
pub mod commands;
pub mod explore;
