//! # unfold
//!
//! A texture-atlas batch pipeline for game assets: triangle meshes in (OBJ, glTF/GLB), meshes
//! with a new UV set, a square atlas, baked maps and a report out.
//!
//! Data flows one way through the stages, each a function from typed input to typed output:
//!
//! ```text
//! file --mesh::load--> Asset(Mesh) --mesh::clean--> Surface --topology--> Topology
//!      --segment--> charts --cut--> disks --param (+validate, repair)--> flat charts
//!      --pack--> Atlas --pipeline::unwrap--> OutputMesh   (bake: a later stage)
//!                          ... --mesh::write--> file
//! ```
//!
//! Stages do no I/O; only [`mesh`] (reading/writing meshes), [`config`], [`preview`]'s PNG
//! writer and the binary touch the file system. See `ARCHITECTURE.md` for the invariants.

pub mod config;
pub mod cut;
pub mod fsutil;
pub mod geom;
pub mod hash;
pub mod mesh;
pub mod metrics;
pub mod pack;
pub mod param;
pub mod pipeline;
pub mod preview;
pub mod report;
pub mod segment;
pub mod validate;
