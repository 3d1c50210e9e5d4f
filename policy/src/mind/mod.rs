//! MinD (issue #9).

pub mod autoencoder;
pub mod config;
pub mod dit;
pub mod layers;
pub mod matcher;
pub mod model;
pub mod policy;
pub mod schedule;
pub mod text;
pub mod unet;
