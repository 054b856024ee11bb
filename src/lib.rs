//! sable: a discrete element method (DEM) simulator for granular materials.
//!
//! The physics follows Radjai's lecture "Constitutive behavior and numerical methods" (the seed):
//! smooth DEM ("molecular dynamics") with a linear spring-dashpot normal law, regularized Coulomb
//! friction with a tangential spring, and leap-frog integration, for 2D disks and 3D spheres from
//! one code generic over [`math::Dim`]. The CPU reference path ([`cpu`]) is written kernel by
//! kernel, as the GPU path will be.

pub mod bench;
pub mod boundary;
pub mod breakdown;
pub mod cd;
pub mod cli;
pub mod contact;
pub mod contacts;
pub mod cpu;
pub mod engine;
pub mod gpu;
pub mod history;
pub mod hybrid;
pub mod limits;
pub mod material;
pub mod math;
pub mod measure;
pub mod model;
pub mod neighbor;
pub mod observation;
pub mod order;
pub mod output;
pub mod run;
pub mod scene;
pub mod state;
