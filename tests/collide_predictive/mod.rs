//! The predictive modes: Table 1, accuracy against analytic reflections (still and moving
//! bodies), invariants over random trajectories, and pass behaviour.

mod accuracy;
mod behaviour;
mod common;
mod invariants;
mod moving;
mod moving_accuracy;
mod reaction;
mod table1;
