//! The one integration-test binary (one link step on a 2-core CI).
//!
//! - `corpus`: topology and cleanup on the shared corpus (`../shared/meshes`, or `UNFOLD_MESHES`)
//! - `roundtrip`: writers reproduce what loaders read, OBJ and glTF
//! - `bad_input`: every malformed input is one clear error line and exit code 1, never a panic
//! - `fuzz`: random bytes and random index buffers never panic; cleanup always yields a manifold
//! - `samples`: committed samples match their generator and have the topology they promise
//! - `charts`: segmentation and cutting: disks everywhere, limits, constraints, vs xatlas
//! - `cli`: command-line behaviour (JSON stability, config errors)
//! - `run`: the batch pipeline (samples end to end, failure isolation, incremental, jobs, shards)

mod bad_input;
mod charts;
mod cli;
mod common;
mod corpus;
mod flatten;
mod fuzz;
mod roundtrip;
mod run;
mod samples;
