//! LoDiff-Visual's denoiser: a 3-D UNet over video latents [B, C, T, H, W] (DynamiCrafter's
//! layout): spatial residual blocks with the diffusion-time embedding, an optional temporal
//! convolution after each, and at the configured resolutions a spatial transformer (self-attention,
//! cross-attention to the instruction tokens, MLP) followed by temporal self-attention over the
//! frames. The input is the noisy latent concatenated with the first frame's latent repeated over
//! time ("hybrid" conditioning, 2C channels); the output is the v-prediction (C channels).

use burn::module::Module;
use burn::nn::conv::{Conv2d, Conv3d, Conv3dConfig};
use burn::nn::{GroupNorm, Initializer, LayerNorm, PaddingConfig3d};
use burn::tensor::activation::silu;
use burn::tensor::{Device, Tensor};

use super::autoencoder::upsample;
use super::config::UnetConfig;
use super::layers::{conv3x3, group_norm, layer_norm, Attention, Mlp, ResBlock, TimestepEmbedder};

/// Self-attention over each frame's pixels, cross-attention to the context, MLP; pre-norm, with a
/// residual around the whole (Stable Diffusion's `SpatialTransformer`, depth 1, linear in/out).
#[derive(Module, Debug)]
pub struct SpatialTransformer {
    pub norm: GroupNorm,
    pub norm1: LayerNorm,
    pub self_attention: Attention,
    pub norm2: LayerNorm,
    pub cross_attention: Attention,
    pub norm3: LayerNorm,
    pub mlp: Mlp,
}

impl SpatialTransformer {
    fn new(channels: usize, heads: usize, context_dim: usize, device: &Device) -> Self {
        SpatialTransformer {
            norm: group_norm(channels, device),
            norm1: layer_norm(channels, device),
            self_attention: Attention::new(channels, channels, heads, device),
            norm2: layer_norm(channels, device),
            cross_attention: Attention::new(channels, context_dim, heads, device),
            norm3: layer_norm(channels, device),
            mlp: Mlp::new(channels, 4 * channels, device),
        }
    }

    /// `x`: [N, C, H, W] (N = B T); `context`: [N, L, context_dim].
    fn forward(&self, x: Tensor<4>, context: Tensor<3>) -> Tensor<4> {
        let [n, c, h, w] = x.dims();
        let tokens = self
            .norm
            .forward(x.clone())
            .reshape([n, c, h * w])
            .swap_dims(1, 2);
        let normed = self.norm1.forward(tokens.clone());
        let t = tokens + self.self_attention.forward(normed.clone(), normed, None);
        let t = t.clone()
            + self
                .cross_attention
                .forward(self.norm2.forward(t), context, None);
        let t = t.clone() + self.mlp.forward(self.norm3.forward(t));
        x + t.swap_dims(1, 2).reshape([n, c, h, w])
    }
}

/// Self-attention across the frames at every pixel (DynamiCrafter's temporal transformer, without
/// cross-attention).
#[derive(Module, Debug)]
pub struct TemporalAttention {
    pub norm: LayerNorm,
    pub attention: Attention,
}

impl TemporalAttention {
    fn new(channels: usize, heads: usize, device: &Device) -> Self {
        TemporalAttention {
            norm: layer_norm(channels, device),
            attention: Attention::new(channels, channels, heads, device),
        }
    }

    /// `x`: [B T, C, H, W] -> the same.
    fn forward(&self, x: Tensor<4>, frames: usize) -> Tensor<4> {
        let [n, c, h, w] = x.dims();
        let b = n / frames;
        let seq = x
            .clone()
            .reshape([b, frames, c, h * w])
            .permute([0, 3, 1, 2])
            .reshape([b * h * w, frames, c]);
        let normed = self.norm.forward(seq);
        let out = self.attention.forward(normed.clone(), normed, None);
        let out = out
            .reshape([b, h * w, frames, c])
            .permute([0, 2, 3, 1])
            .reshape([n, c, h, w]);
        x + out
    }
}

/// A residual block, then the temporal convolution, the spatial transformer and the temporal
/// attention where configured.
#[derive(Module, Debug)]
pub struct UnetBlock {
    pub res: ResBlock,
    pub temporal_conv: Option<Conv3d>,
    pub spatial: Option<SpatialTransformer>,
    pub temporal: Option<TemporalAttention>,
}

impl UnetBlock {
    fn new(
        config: &UnetConfig,
        c_in: usize,
        c_out: usize,
        time_dim: usize,
        attention: bool,
        context_dim: usize,
        device: &Device,
    ) -> Self {
        let heads = (c_out / config.head_channels).max(1);
        UnetBlock {
            res: ResBlock::new(c_in, c_out, Some(time_dim), device),
            // Starts as the identity's residual: zero weights add nothing until trained.
            temporal_conv: config.temporal_conv.then(|| {
                Conv3dConfig::new([c_out, c_out], [3, 1, 1])
                    .with_padding(PaddingConfig3d::Explicit(1, 0, 0))
                    .with_initializer(Initializer::Zeros)
                    .init(device)
            }),
            spatial: attention.then(|| SpatialTransformer::new(c_out, heads, context_dim, device)),
            temporal: (attention && config.temporal_attention)
                .then(|| TemporalAttention::new(c_out, heads, device)),
        }
    }

    fn forward(
        &self,
        x: Tensor<4>,
        time: Tensor<2>,
        context: Tensor<3>,
        frames: usize,
    ) -> Tensor<4> {
        let mut x = self.res.forward(x, Some(time));
        if let Some(conv) = &self.temporal_conv {
            let [n, c, h, w] = x.dims();
            let video = x
                .clone()
                .reshape([n / frames, frames, c, h, w])
                .swap_dims(1, 2);
            let mixed = conv.forward(video).swap_dims(1, 2).reshape([n, c, h, w]);
            x = x + mixed;
        }
        if let Some(spatial) = &self.spatial {
            x = spatial.forward(x, context);
        }
        if let Some(temporal) = &self.temporal {
            x = temporal.forward(x, frames);
        }
        x
    }
}

#[derive(Module, Debug)]
pub struct Unet {
    pub time: TimestepEmbedder,
    pub conv_in: Conv2d,
    /// Down path: blocks, each level but the last ending in a stride-2 convolution.
    pub down: Vec<UnetBlock>,
    pub downsamples: Vec<Conv2d>,
    pub middle: Vec<UnetBlock>,
    /// Up path: `res_blocks + 1` blocks per level, each taking a skip connection.
    pub up: Vec<UnetBlock>,
    pub upsamples: Vec<Conv2d>,
    pub norm_out: GroupNorm,
    pub conv_out: Conv2d,
    pub res_blocks: usize,
    pub levels: usize,
}

impl Unet {
    pub fn new(
        config: &UnetConfig,
        latent_channels: usize,
        context_dim: usize,
        device: &Device,
    ) -> Unet {
        let mc = config.model_channels;
        let time_dim = 4 * mc;
        let levels = config.channel_mult.len();
        let attends = |level: usize| config.attention_resolutions.contains(&(1 << level));
        let block = |c_in, c_out, level| {
            UnetBlock::new(
                config,
                c_in,
                c_out,
                time_dim,
                attends(level),
                context_dim,
                device,
            )
        };
        let mut down = Vec::new();
        let mut downsamples = Vec::new();
        let mut skips = vec![mc];
        let mut c = mc;
        for (level, mult) in config.channel_mult.iter().enumerate() {
            let w = mc * mult;
            for _ in 0..config.res_blocks {
                down.push(block(c, w, level));
                c = w;
                skips.push(c);
            }
            if level + 1 < levels {
                downsamples.push(conv3x3(c, c, 2, device));
                skips.push(c);
            }
        }
        let middle = vec![block(c, c, levels - 1), {
            UnetBlock::new(config, c, c, time_dim, false, context_dim, device)
        }];
        let mut up = Vec::new();
        let mut upsamples = Vec::new();
        for (level, mult) in config.channel_mult.iter().enumerate().rev() {
            let w = mc * mult;
            for _ in 0..config.res_blocks + 1 {
                let skip = skips.pop().expect("one skip per up block");
                up.push(block(c + skip, w, level));
                c = w;
            }
            if level > 0 {
                upsamples.push(conv3x3(c, c, 1, device));
            }
        }
        Unet {
            time: TimestepEmbedder::new(mc, time_dim, device),
            conv_in: conv3x3(2 * latent_channels, mc, 1, device),
            down,
            downsamples,
            middle,
            up,
            upsamples,
            norm_out: group_norm(c, device),
            conv_out: conv3x3(c, latent_channels, 1, device),
            res_blocks: config.res_blocks,
            levels,
        }
    }

    /// `x`: [B, 2C, T, H, W] (noisy latent and the first frame's latent); `timesteps`: [B];
    /// `context`: [B, L, context_dim]. Returns the v-prediction [B, C, T, H, W].
    pub fn forward(&self, x: Tensor<5>, timesteps: &[f32], context: Tensor<3>) -> Tensor<5> {
        let [b, c2, frames, h, w] = x.dims();
        let device = x.device();
        let n = b * frames;
        // Every frame of a clip shares its clip's time embedding and context.
        let per_frame = |t: Tensor<2>| {
            let d = t.dims()[1];
            t.unsqueeze_dim::<3>(1)
                .repeat_dim(1, frames)
                .reshape([n, d])
        };
        let time = per_frame(self.time.forward(timesteps, &device));
        let [_, l, dc] = context.dims();
        let context = context
            .unsqueeze_dim::<4>(1)
            .repeat_dim(1, frames)
            .reshape([n, l, dc]);
        let x = x.swap_dims(1, 2).reshape([n, c2, h, w]);

        let mut h_ = self.conv_in.forward(x);
        let mut skips = vec![h_.clone()];
        let mut blocks = self.down.iter();
        for level in 0..self.levels {
            for _ in 0..self.res_blocks {
                let block = blocks.next().expect("down block");
                h_ = block.forward(h_, time.clone(), context.clone(), frames);
                skips.push(h_.clone());
            }
            if level + 1 < self.levels {
                h_ = self.downsamples[level].forward(h_);
                skips.push(h_.clone());
            }
        }
        for block in &self.middle {
            h_ = block.forward(h_, time.clone(), context.clone(), frames);
        }
        let mut blocks = self.up.iter();
        let mut upsamples = self.upsamples.iter();
        for level in (0..self.levels).rev() {
            for _ in 0..self.res_blocks + 1 {
                let skip = skips.pop().expect("skip");
                let block = blocks.next().expect("up block");
                h_ = block.forward(
                    Tensor::cat(vec![h_, skip], 1),
                    time.clone(),
                    context.clone(),
                    frames,
                );
            }
            if level > 0 {
                h_ = upsamples.next().expect("upsample").forward(upsample(h_));
            }
        }
        let out = self.conv_out.forward(silu(self.norm_out.forward(h_)));
        let c = out.dims()[1];
        out.reshape([b, frames, c, h, w]).swap_dims(1, 2)
    }
}
