//! The `bumpmap` binary as a user, a CI job or a scheduler meets it: exit codes,
//! files written, messages, signals, the HTML pages in headless Chromium, render
//! jobs and their shards on a real one-node Slurm, and the documents' links.

#[path = "../common/mod.rs"]
mod common;

mod assets;
mod bake;
mod commands;
mod compare;
mod diff;
mod docs;
mod faults;
mod floor;
mod generated;
mod jobs;
mod new_user;
mod regress;
mod serve;
mod signals;
mod slurm;
mod soak;
mod viewer;
