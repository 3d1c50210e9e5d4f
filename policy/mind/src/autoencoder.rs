//! LoDiff-Visual's first stage: a per-frame convolutional autoencoder (ResNet blocks, no attention,
//! a symmetric decoder), 128x128x3 images to 16x16x4 latents as in the paper's Appendix B. The
//! encoder outputs a Gaussian's mean and log-variance (a KL autoencoder, as DynamiCrafter's);
//! inference uses the mean.

use burn::module::Module;
use burn::nn::conv::Conv2d;
use burn::nn::GroupNorm;
use burn::tensor::activation::silu;
use burn::tensor::module::interpolate;
use burn::tensor::ops::{InterpolateMode, InterpolateOptions};
use burn::tensor::{Device, Tensor};

use super::config::AutoencoderConfig;
use super::layers::{conv3x3, group_norm, ResBlock};

#[derive(Module, Debug)]
pub struct Level {
    pub blocks: Vec<ResBlock>,
    /// A stride-2 convolution (encoder) or nearest upsampling then a convolution (decoder).
    pub resample: Option<Conv2d>,
}

#[derive(Module, Debug)]
pub struct Encoder {
    pub conv_in: Conv2d,
    pub levels: Vec<Level>,
    pub middle: ResBlock,
    pub norm_out: GroupNorm,
    pub conv_out: Conv2d,
}

#[derive(Module, Debug)]
pub struct Decoder {
    pub conv_in: Conv2d,
    pub middle: ResBlock,
    /// From the coarsest level to the finest.
    pub levels: Vec<Level>,
    pub norm_out: GroupNorm,
    pub conv_out: Conv2d,
}

#[derive(Module, Debug)]
pub struct Autoencoder {
    pub encoder: Encoder,
    pub decoder: Decoder,
    pub scale_factor: f64,
}

impl Autoencoder {
    pub fn new(config: &AutoencoderConfig, device: &Device) -> Autoencoder {
        let widths: Vec<usize> = config
            .channel_mult
            .iter()
            .map(|m| m * config.base_channels)
            .collect();
        let last = widths.len() - 1;
        let mut levels = Vec::new();
        let mut c = config.base_channels;
        for (l, &w) in widths.iter().enumerate() {
            let blocks = (0..config.res_blocks)
                .map(|i| ResBlock::new(if i == 0 { c } else { w }, w, None, device))
                .collect();
            c = w;
            levels.push(Level {
                blocks,
                resample: (l != last).then(|| conv3x3(w, w, 2, device)),
            });
        }
        let top = widths[last];
        let encoder = Encoder {
            conv_in: conv3x3(3, config.base_channels, 1, device),
            levels,
            middle: ResBlock::new(top, top, None, device),
            norm_out: group_norm(top, device),
            conv_out: conv3x3(top, 2 * config.latent_channels, 1, device),
        };
        let mut levels = Vec::new();
        let mut c = top;
        for (l, &w) in widths.iter().enumerate().rev() {
            let blocks = (0..config.res_blocks + 1)
                .map(|i| ResBlock::new(if i == 0 { c } else { w }, w, None, device))
                .collect();
            c = w;
            levels.push(Level {
                blocks,
                resample: (l != 0).then(|| conv3x3(w, w, 1, device)),
            });
        }
        let decoder = Decoder {
            conv_in: conv3x3(config.latent_channels, top, 1, device),
            middle: ResBlock::new(top, top, None, device),
            levels,
            norm_out: group_norm(widths[0], device),
            conv_out: conv3x3(widths[0], 3, 1, device),
        };
        Autoencoder {
            encoder,
            decoder,
            scale_factor: config.scale_factor,
        }
    }

    /// Images [N, 3, H, W] in [-1, 1] -> (mean, log-variance), each [N, C, H/8, W/8], unscaled.
    pub fn encode_distribution(&self, images: Tensor<4>) -> (Tensor<4>, Tensor<4>) {
        let e = &self.encoder;
        let mut x = e.conv_in.forward(images);
        for level in &e.levels {
            for block in &level.blocks {
                x = block.forward(x, None);
            }
            if let Some(down) = &level.resample {
                x = down.forward(x);
            }
        }
        let x = e.middle.forward(x, None);
        let moments = e.conv_out.forward(silu(e.norm_out.forward(x)));
        let c = moments.dims()[1] / 2;
        let mut halves = moments.split(c, 1).into_iter();
        let mean = halves.next().expect("mean half");
        let logvar = halves.next().expect("log-variance half").clamp(-30.0, 20.0);
        (mean, logvar)
    }

    /// Images [N, 3, H, W] in [-1, 1] -> diffusion latents (the mean, times the scale factor).
    pub fn encode(&self, images: Tensor<4>) -> Tensor<4> {
        self.encode_distribution(images).0 * self.scale_factor
    }

    /// Diffusion latents -> images [N, 3, H, W] in about [-1, 1].
    pub fn decode(&self, latents: Tensor<4>) -> Tensor<4> {
        let d = &self.decoder;
        let x = d.conv_in.forward(latents / self.scale_factor);
        let mut x = d.middle.forward(x, None);
        for level in &d.levels {
            for block in &level.blocks {
                x = block.forward(x, None);
            }
            if let Some(conv) = &level.resample {
                x = conv.forward(upsample(x));
            }
        }
        d.conv_out.forward(silu(d.norm_out.forward(x)))
    }
}

pub fn upsample(x: Tensor<4>) -> Tensor<4> {
    interpolate(
        x,
        InterpolateOptions::new(InterpolateMode::Nearest).with_scale_factor([2.0, 2.0]),
    )
}
