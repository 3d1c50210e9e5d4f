//! `harness train`: MinD co-trained on demonstrations (the loop is `mind::training`).

use mind::training::{TrainArgs, TrainError};

use crate::failure::Failure;

pub fn train(args: TrainArgs) -> Result<(), Failure> {
    mind::training::train(args).map_err(|e| match e {
        TrainError::Input(m) => Failure::Input(m),
        TrainError::Negative(m) => Failure::Negative(m),
    })
}
