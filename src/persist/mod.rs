//! Every file a run writes, and nothing else: the run directory and its lock ([`dir`]),
//! the names and formats of its files ([`files`]: `history.csv` and the rest), the files
//! appended as generations complete ([`ledger`]: `history.csv`, `timings.csv`), the
//! checkpoint ([`checkpoint`]), the observers that write them as generations complete and
//! the background writer thread they hand the work to ([`observe`], `writer`), the end files
//! ([`ending`]), and opening a directory to run in or resume from ([`setup`]).
//!
//! It sits above [`crate::run`] (the driver never calls it; the session's observers do)
//! and below [`crate::session`].

pub mod checkpoint;
pub mod dir;
pub mod ending;
pub mod files;
pub mod ledger;
pub mod observe;
pub mod setup;
pub(crate) mod writer;
