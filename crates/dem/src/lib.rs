//! rubble-dem: a soft-sphere discrete-element engine for the simulations of Sánchez & Scheeres
//! (2014) §4 — granular bridges between boulders, a boulder pulled out of a regolith pond, and a
//! spun-up cohesive rubble pile.
//!
//! * [`bodies`]: structure-of-arrays spheres with constraints.
//! * [`contact`]: contact law as compile-time slots (normal / tangential / cohesion) matching
//!   LAMMPS `pair gran/hooke/history`.
//! * [`neighbor`]: spatial-hash + Verlet half list (O(N) memory), periodic minimum image.
//! * [`walls`], [`terms`], [`gravity`]: contact partners and body forces.
//! * [`sim`]: velocity-Verlet stepper (LAMMPS `fix nve/sphere`), deterministic for any thread count.
//! * [`scene`]: TOML scenes, generators, protocols and outputs; [`io`]: CSV, VTK, LAMMPS data.

// `!(x > 0.0)` is used on purpose: it also rejects NaN.
#![allow(clippy::neg_cmp_op_on_partial_ord)]

pub mod bodies;
pub mod contact;
pub mod error;
pub mod gravity;
pub mod kernels;
pub mod lanes;
pub mod neighbor;
pub mod pool;
pub mod rng;
pub mod sim;
pub mod terms;
pub mod walls;

pub use bodies::{Bodies, BodyKinematics, Constraint};
pub use contact::{
    Adhesion, CohesionModel, ConstantCohesion, ContactKind, ContactLaw, ContactState, FrictionCap,
    LinearHistory, NoCohesion, NoTangential, NormalSpringDashpot, RangedVanDerWaals,
    TangentialModel, VanDerWaals,
};
pub use error::{DemError, Result};
pub use gravity::{GravityMode, GravityTerm};
pub use kernels::Kernels;
pub use neighbor::{NeighborList, PeriodicBox};
pub use pool::{on_pool_worker, with_step_team};
pub use sim::{
    spin_kick, step, time_step_info, time_step_info_with_walls, BodyTerms, ContactCounts,
    OverlapPolicy, PairShear, PairView, SimState, Simulation, TimeStepInfo, Workspace, World,
};
pub use terms::{CentralHarmonic, ExternalLoad, LocalDamping, Schedule, SpinUp, ViscousDamping};
pub use walls::{Wall, WallMaterial, WallShape};
pub mod io;
pub mod scene;
pub use scene::{run_scene, Progress, RunSummary, Scene};
