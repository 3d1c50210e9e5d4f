//! MinD checkpoints as `--checkpoint` loads them: `config.json`, then `model.safetensors` into
//! the network the config describes. A micro model (a few thousand weights) keeps a case short.

use mind::config::MindConfig;
use mind::model::{Mind, WeightsDtype, CONFIG_FILE, WEIGHTS_FILE};
use policy::ActionMode;

use super::{mentions, Scratch, Target};

/// The tiny preset shrunk to a few channels: every part is there, each as small as it goes.
fn micro() -> MindConfig {
    let mut c = MindConfig::preset("tiny", ActionMode::EeDelta).expect("the tiny preset");
    c.name = "micro".into();
    c.image_size = 16;
    c.frames = 2;
    c.autoencoder.base_channels = 4;
    c.autoencoder.channel_mult = vec![1, 2];
    c.unet.model_channels = 8;
    c.unet.channel_mult = vec![1, 2];
    c.unet.attention_resolutions = vec![2];
    c.unet.head_channels = 8;
    c.text.width = 8;
    c.text.heads = 1;
    c.text.context_dim = 8;
    c.matcher.embed_dim = 8;
    c.matcher.hidden_dim = 8;
    c.matcher.heads = 1;
    c.matcher.tokens = 1;
    c.dit.depth = 1;
    c.dit.hidden = 8;
    c.dit.heads = 1;
    c.dit.mlp_ratio = 1;
    c.dit.chunk = 2;
    c.hidiff.execute_steps = 1;
    c.hidiff.ddim_steps = 2;
    c
}

/// The micro checkpoint's two files, saved as `dtype`.
fn checkpoint(dtype: WeightsDtype) -> (Vec<u8>, Vec<u8>) {
    let scratch = Scratch::new();
    let dir = scratch.path("ckpt");
    Mind::random_init(micro(), 0)
        .expect("the micro config is valid")
        .save_as(&dir, dtype)
        .expect("saved");
    let read = |name: &str| std::fs::read(dir.join(name)).expect("a checkpoint file");
    (read(CONFIG_FILE), read(WEIGHTS_FILE))
}

fn load(scratch: &Scratch, config: &[u8], weights: &[u8]) -> Result<(), String> {
    scratch.write(&format!("ckpt/{CONFIG_FILE}"), config);
    scratch.write(&format!("ckpt/{WEIGHTS_FILE}"), weights);
    Mind::load(&scratch.path("ckpt"))
        .map(|_| ())
        .map_err(|e| e.to_string())
}

fn config_target() -> Target {
    let scratch = Scratch::new();
    let (config, weights) = checkpoint(WeightsDtype::F32);
    let (config16, _) = checkpoint(WeightsDtype::F16);
    let dir = scratch.path("ckpt");
    Target {
        name: &"checkpoint_config",
        reads: "a MinD checkpoint's `config.json` (`--checkpoint`)",
        seeds: vec![config, config16],
        decode: Box::new(move |bytes| load(&scratch, bytes, &weights)),
        names_input: Box::new(move |m| mentions(m, &dir)),
    }
}

/// A safetensors file split into its header (the 8-byte length and the JSON that names, types,
/// shapes and places every tensor: what a decoder can be fooled by) and the tensor bytes.
fn split_header(file: &[u8]) -> (Vec<u8>, Vec<u8>) {
    let len = u64::from_le_bytes(file[..8].try_into().expect("8 bytes")) as usize;
    (file[..8 + len].to_vec(), file[8 + len..].to_vec())
}

fn weights_target() -> Target {
    let scratch = Scratch::new();
    let (config, weights) = checkpoint(WeightsDtype::F32);
    let (_, weights16) = checkpoint(WeightsDtype::F16);
    let (header32, data32) = split_header(&weights);
    let (header16, data16) = split_header(&weights16);
    let dir = scratch.path("ckpt");
    let mut file = Vec::new();
    Target {
        name: &"checkpoint_weights",
        reads: "a MinD checkpoint's `model.safetensors` header (f32 and f16; the tensor bytes follow it unchanged)",
        seeds: vec![header32[8..].to_vec(), header16[8..].to_vec()],
        decode: Box::new(move |bytes| {
            // The tensor bytes of the seed the mutation most likely came from (f16 headers say F16).
            let f16 = bytes.windows(5).any(|w| w == b"\"F16\"");
            file.clear();
            // A JSON header gets its true length in front, so that mutations reach the JSON's
            // names, dtypes, shapes and offsets; anything else is written as it is (length too).
            if bytes.first() == Some(&b'{') {
                file.extend_from_slice(&(bytes.len() as u64).to_le_bytes());
            }
            file.extend_from_slice(bytes);
            file.extend_from_slice(if f16 { &data16 } else { &data32 });
            load(&scratch, &config, &file)
        }),
        names_input: Box::new(move |m| mentions(m, &dir)),
    }
}

pub(super) fn targets() -> Vec<Target> {
    vec![config_target(), weights_target()]
}
