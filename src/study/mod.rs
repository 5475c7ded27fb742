//! Studies over many runs: the paper's tables ([`paper`]) and their reproduction over
//! seeds ([`reproduce`], [`results`], [`conclusions`]), `compare` ([`contenders`], [`compare`],
//! [`compare_report`], [`plot_compare`]), the statistics and estimates they report
//! ([`stats`], [`estimate`], [`by_seed`]), and the main job ([`main_job`]). Above
//! [`crate::session`]: a study runs many runs, each through the run API or the driver's
//! lanes.

pub mod by_seed;
pub mod compare;
pub mod compare_report;
pub mod conclusions;
pub mod contenders;
pub mod estimate;
pub mod main_job;
pub mod paper;
pub mod plot_compare;
pub mod reproduce;
pub mod results;
pub mod stats;
