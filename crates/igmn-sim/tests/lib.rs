//! Integration tests of igmn-sim (one test binary).

mod physics;
mod robot;
mod sensing;
mod sonar_cones;
