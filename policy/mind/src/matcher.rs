//! DiffMatcher (the paper's Appendix B table): a noisy latent clip v_t [B, C, T, H, W] and its
//! diffusion step t to the tokens z_t [B, tokens, d_p] that condition HiDiff. Each frame is
//! flattened and embedded by a two-layer MLP, a learnable position encoding and the embedded
//! diffusion step are added, a temporal transformer mixes the frames, and learnable projection
//! tokens cross-attend to the result. With `query_tokens = false` each frame is projected instead
//! (MinD's code).

use burn::module::{Module, Param};
use burn::nn::{Embedding, EmbeddingConfig, Linear};
use burn::tensor::activation::relu;
use burn::tensor::{Device, Int, Tensor, TensorData};

use super::config::MatcherConfig;
use super::layers::{learned, linear, Attention, TransformerLayer};

#[derive(Module, Debug)]
pub struct DiffMatcher {
    pub frame_fc1: Linear,
    pub frame_fc2: Linear,
    pub position: Param<Tensor<3>>,
    pub time_embedding: Embedding,
    pub time_fc: Linear,
    pub layers: Vec<TransformerLayer>,
    /// Learnable query tokens and their projection (`query_tokens`).
    pub queries: Option<Param<Tensor<3>>>,
    pub query_projection: Option<Linear>,
    pub cross_attention: Option<Attention>,
    /// One projection per frame (MinD's code).
    pub frame_projection: Option<Linear>,
}

impl DiffMatcher {
    /// `frame_features`: C H W of one latent frame; `frames`: T; `out_dim`: d_p (HiDiff's width);
    /// `train_steps`: LoDiff's steps, the time embedding's table size.
    pub fn new(
        config: &MatcherConfig,
        frame_features: usize,
        frames: usize,
        out_dim: usize,
        train_steps: usize,
        device: &Device,
    ) -> DiffMatcher {
        let h = config.hidden_dim;
        let heads = (out_dim / 64).max(1);
        let heads = if out_dim.is_multiple_of(heads) {
            heads
        } else {
            1
        };
        DiffMatcher {
            frame_fc1: linear(frame_features, config.embed_dim, device),
            frame_fc2: linear(config.embed_dim, h, device),
            position: learned([1, frames, h], device),
            time_embedding: EmbeddingConfig::new(train_steps, h).init(device),
            time_fc: linear(h, h, device),
            layers: (0..config.layers)
                .map(|_| TransformerLayer::new(h, config.heads, device))
                .collect(),
            queries: config
                .query_tokens
                .then(|| learned([1, config.tokens, out_dim], device)),
            query_projection: config
                .query_tokens
                .then(|| linear(out_dim, out_dim, device)),
            cross_attention: config
                .query_tokens
                .then(|| Attention::new(out_dim, h, heads, device)),
            frame_projection: (!config.query_tokens).then(|| linear(h, out_dim, device)),
        }
    }

    /// `latents`: [B, C, T, H, W]; `timesteps`: [B] (integers in 0..train_steps).
    pub fn forward(&self, latents: Tensor<5>, timesteps: &[usize]) -> Tensor<3> {
        let [b, c, t, h, w] = latents.dims();
        let device = latents.device();
        let frames = latents.swap_dims(1, 2).reshape([b, t, c * h * w]);
        let x = self.frame_fc2.forward(relu(self.frame_fc1.forward(frames)));
        let steps: Vec<i64> = timesteps.iter().map(|&s| s as i64).collect();
        let steps = Tensor::<2, Int>::from_data(TensorData::new(steps, [b, 1]), &device);
        let time = self
            .time_fc
            .forward(relu(self.time_embedding.forward(steps)));
        let mut x = x + self.position.val() + time;
        for layer in &self.layers {
            x = layer.forward(x, None);
        }
        let tokens = match (
            &self.queries,
            &self.query_projection,
            &self.cross_attention,
            &self.frame_projection,
        ) {
            (Some(queries), Some(projection), Some(attention), _) => {
                let q = projection.forward(queries.val()).repeat_dim(0, b);
                attention.forward(q, x, None)
            }
            (_, _, _, Some(projection)) => projection.forward(x),
            _ => unreachable!("a matcher has query tokens or a frame projection"),
        };
        unit_scale(tokens)
    }
}

/// Each token standardised over its features (a layer norm without parameters). The alignment
/// loss pulls phi(v_t, t) towards a stop-gradient copy of the same network's phi(v_0, 0); with
/// unbounded outputs the two chase each other's scale upwards (in training the loss went from 0.02
/// to 1e8 within 400 steps and took the action loss with it). Standardised tokens keep z_t at unit
/// scale for HiDiff as well.
fn unit_scale(tokens: Tensor<3>) -> Tensor<3> {
    let centred = tokens.clone() - tokens.mean_dim(2);
    let variance = centred.clone().powf_scalar(2.0).mean_dim(2);
    centred / (variance + 1e-5).sqrt()
}
