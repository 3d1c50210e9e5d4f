//! What defines a training: the options a resumed run must share with the run that started it,
//! recorded in `train_state.json`. `--steps` may grow (a longer training), and the options that
//! say where and how often to write (`--out`, `--checkpoint-every`, `--keep-every`) or where to
//! compute (`--device`) may change; `--data` may move. Anything else changed on `--resume` would
//! silently continue a different training than the one the checkpoint started.

use std::collections::BTreeMap;

use serde_json::{json, Value};

use crate::training::{TrainArgs, TrainError};

/// Flag name to value, for every option that defines the training.
pub type Recipe = BTreeMap<String, Value>;

pub fn recipe(args: &TrainArgs) -> Recipe {
    let options = [
        ("--config", json!(args.config)),
        ("--batch", json!(args.batch)),
        ("--lr", json!(args.lr)),
        ("--warmup", json!(args.warmup)),
        ("--weight-decay", json!(args.weight_decay)),
        ("--clip", json!(args.clip)),
        ("--lambda-video", json!(args.lambda_video)),
        ("--lambda-action", json!(args.lambda_action)),
        ("--lambda-align", json!(args.lambda_align)),
        ("--ablation", json!(args.ablation)),
        ("--frame-stride", json!(args.frame_stride)),
        ("--autoencoder-steps", json!(args.autoencoder_steps)),
        ("--autoencoder-warmup", json!(args.autoencoder_warmup)),
        ("--seed", json!(args.seed)),
        ("--rotation", json!(args.rotation)),
        ("--keyframes-only", json!(args.keyframes_only)),
        ("--micro-batches", json!(args.micro_batches)),
        ("--shift", json!(args.shift)),
        ("--latent-variants", json!(args.latent_variants)),
        ("--ema-decay", json!(args.ema_decay)),
        ("--video-every", json!(args.video_every)),
        ("--previous-action", json!(args.previous_action)),
    ];
    options
        .into_iter()
        .map(|(flag, value)| (flag.to_string(), value))
        .collect()
}

/// Refuses a resumed run whose options differ from those the training recorded. An option the
/// record lacks (a training from before it existed, or before recipes were recorded) is not
/// checked.
pub fn check_resume(recorded: &Recipe, now: &Recipe) -> Result<(), TrainError> {
    let changed: Vec<String> = now
        .iter()
        .filter_map(|(flag, value)| match recorded.get(flag) {
            Some(was) if was != value => {
                Some(format!("{flag} {} (now {})", show(was), show(value)))
            }
            _ => None,
        })
        .collect();
    match changed.is_empty() {
        true => Ok(()),
        false => Err(TrainError::Input(format!(
            "--resume: the training was started with {}; give its own options to continue it \
             (train_state.json records them), or train into a new --out",
            changed.join(", ")
        ))),
    }
}

fn show(value: &Value) -> String {
    match value {
        Value::String(s) => s.clone(),
        Value::Null => "(unset)".into(),
        other => other.to_string(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_changed_option_is_named_with_both_values_and_a_missing_one_passes() {
        let mut recorded: Recipe = [("--lr", json!(3e-4)), ("--ablation", json!("action-only"))]
            .into_iter()
            .map(|(k, v)| (k.to_string(), v))
            .collect();
        let mut now = recorded.clone();
        now.insert("--video-every".into(), json!(4));
        assert!(check_resume(&recorded, &now).is_ok());
        now.insert("--lr".into(), json!(1e-3));
        let message = check_resume(&recorded, &now).unwrap_err().to_string();
        assert!(message.contains("--lr 0.0003 (now 0.001)"), "{message}");
        assert!(!message.contains("--ablation"), "{message}");
        recorded.insert("--video-every".into(), json!(1));
        let message = check_resume(&recorded, &now).unwrap_err().to_string();
        assert!(message.contains("--video-every 1 (now 4)"), "{message}");
    }
}
