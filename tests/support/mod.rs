//! Fixtures the integration tests share (not part of the shipped library).

// each test crate uses its own part of the corpus
#[allow(dead_code)]
pub mod corpus;

// the onboard formats' cases
#[allow(dead_code)]
pub mod onboard_corpus;

// the shared real flight logs
#[allow(dead_code)]
pub mod real_flights;

// the thrust channel's simulated vehicle
#[allow(dead_code)]
pub mod thrust_sim;
