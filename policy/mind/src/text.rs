//! The instruction encoder: OpenAI CLIP's byte-pair tokenizer (its vocabulary ships inside the
//! `instant-clip-tokenizer` crate, so nothing is downloaded) into a small learned transformer with
//! a causal mask, as CLIP's text tower. It gives the tokens the UNet cross-attends to and a pooled
//! feature (the end-of-text token's, as CLIP) for HiDiff's condition token.

use std::sync::OnceLock;

use burn::module::{Module, Param};
use burn::nn::{Embedding, EmbeddingConfig, LayerNorm, Linear};
use burn::tensor::{Device, Int, Tensor, TensorData};
use instant_clip_tokenizer::{Token, Tokenizer};

use super::config::TextConfig;
use super::layers::{causal_bias, layer_norm, learned, linear, TransformerLayer};

/// CLIP's vocabulary size (49,152 merges + 256 bytes, and the two special tokens).
pub const VOCABULARY: usize = 49408;

fn tokenizer() -> &'static Tokenizer {
    static TOKENIZER: OnceLock<Tokenizer> = OnceLock::new();
    TOKENIZER.get_or_init(Tokenizer::new)
}

/// Token ids of `text` as CLIP writes them: start, the text (cut to fit), end, zero padding.
/// Returns the ids and the end token's position.
pub fn tokenize(text: &str, context_length: usize) -> (Vec<u16>, usize) {
    let tokenizer = tokenizer();
    let mut tokens: Vec<Token> = vec![tokenizer.start_of_text()];
    tokenizer.encode(text, &mut tokens);
    tokens.truncate(context_length - 1);
    tokens.push(tokenizer.end_of_text());
    let end = tokens.len() - 1;
    let mut ids: Vec<u16> = tokens.into_iter().map(Token::to_u16).collect();
    ids.resize(context_length, 0);
    (ids, end)
}

#[derive(Module, Debug)]
pub struct TextEncoder {
    pub token_embedding: Embedding,
    pub position: Param<Tensor<2>>,
    pub layers: Vec<TransformerLayer>,
    pub final_norm: LayerNorm,
    pub projection: Linear,
    pub context_length: usize,
}

/// An encoded instruction.
#[derive(Debug, Clone)]
pub struct TextFeatures {
    /// [B, L, context_dim]: what the UNet cross-attends to.
    pub tokens: Tensor<3>,
    /// [B, width]: the end-of-text token's feature.
    pub pooled: Tensor<2>,
}

impl TextEncoder {
    pub fn new(config: &TextConfig, device: &Device) -> TextEncoder {
        TextEncoder {
            token_embedding: EmbeddingConfig::new(VOCABULARY, config.width).init(device),
            position: learned([config.context_length, config.width], device),
            layers: (0..config.layers)
                .map(|_| TransformerLayer::new(config.width, config.heads, device))
                .collect(),
            final_norm: layer_norm(config.width, device),
            projection: linear(config.width, config.context_dim, device),
            context_length: config.context_length,
        }
    }

    pub fn forward(&self, texts: &[&str], device: &Device) -> TextFeatures {
        let l = self.context_length;
        let (mut ids, mut ends) = (Vec::new(), Vec::new());
        for text in texts {
            let (tokens, end) = tokenize(text, l);
            ids.extend(tokens.into_iter().map(i64::from));
            ends.push(end);
        }
        let b = texts.len();
        let ids = Tensor::<2, Int>::from_data(TensorData::new(ids, [b, l]), device);
        let mut x = self.token_embedding.forward(ids) + self.position.val().unsqueeze::<3>();
        let mask = causal_bias(l, device);
        for layer in &self.layers {
            x = layer.forward(x, Some(mask.clone()));
        }
        let x = self.final_norm.forward(x);
        let width = x.dims()[2];
        let pooled = Tensor::cat(
            ends.iter()
                .enumerate()
                .map(|(i, &e)| {
                    x.clone()
                        .slice([i..i + 1, e..e + 1, 0..width])
                        .reshape([1, width])
                })
                .collect(),
            0,
        );
        TextFeatures {
            tokens: self.projection.forward(x),
            pooled,
        }
    }
}
