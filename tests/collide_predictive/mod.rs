//! The predictive modes: Table 1, accuracy against analytic reflections, invariants over
//! random trajectories, and pass behaviour.

mod accuracy;
mod behaviour;
mod common;
mod invariants;
mod moving;
mod table1;
