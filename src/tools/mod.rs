//! The work of every command but `run` and the studies, as library calls: each module
//! takes a request (a config, controllers, a run directory, flags' values) and returns
//! what the command prints or writes, so that the command line only parses and prints,
//! and a script can do what the binary does without it.

pub mod bench;
pub mod fly;
pub mod gpu;
pub mod verify;
