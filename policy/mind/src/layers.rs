//! The building blocks MinD's three networks share: multi-head attention written from matmuls and a
//! softmax (so it trains under autodiff), pre-norm transformer layers, the timestep embedders, and
//! convolutional residual blocks.

use burn::module::{Module, Param};
use burn::nn::conv::{Conv2d, Conv2dConfig};
use burn::nn::{
    GroupNorm, GroupNormConfig, Initializer, LayerNorm, LayerNormConfig, Linear, LinearConfig,
    PaddingConfig2d,
};
use burn::tensor::activation::{gelu_approximate, silu, softmax};
use burn::tensor::{Device, Tensor, TensorData};

pub fn linear(d_input: usize, d_output: usize, device: &Device) -> Linear {
    LinearConfig::new(d_input, d_output).init(device)
}

/// A linear layer that starts at zero: output heads, so an untrained model predicts exactly zero
/// noise (DiT's and CogACT's `FinalLayer`).
pub fn zero_linear(d_input: usize, d_output: usize, device: &Device) -> Linear {
    LinearConfig::new(d_input, d_output)
        .with_initializer(Initializer::Zeros)
        .init(device)
}

pub fn layer_norm(d_model: usize, device: &Device) -> LayerNorm {
    LayerNormConfig::new(d_model).init(device)
}

/// Layer normalisation over the last axis without learned scale or shift (DiT's `elementwise_affine
/// = False`, eps 1e-6).
pub fn plain_layer_norm<const D: usize>(x: Tensor<D>) -> Tensor<D> {
    let (var, mean) = x.clone().var_mean_bias(D - 1);
    (x - mean) / (var + 1e-6).sqrt()
}

/// Groups for a group norm over `channels`: 32 as in Stable Diffusion where they divide, fewer for
/// the narrow CPU configurations.
pub fn norm_groups(channels: usize) -> usize {
    [32, 16, 8, 4, 2, 1]
        .into_iter()
        .find(|g| channels.is_multiple_of(*g))
        .unwrap_or(1)
}

pub fn group_norm(channels: usize, device: &Device) -> GroupNorm {
    GroupNormConfig::new(norm_groups(channels), channels).init(device)
}

pub fn conv3x3(c_in: usize, c_out: usize, stride: usize, device: &Device) -> Conv2d {
    Conv2dConfig::new([c_in, c_out], [3, 3])
        .with_stride([stride, stride])
        .with_padding(PaddingConfig2d::Explicit(1, 1, 1, 1))
        .init(device)
}

pub fn conv1x1(c_in: usize, c_out: usize, device: &Device) -> Conv2d {
    Conv2dConfig::new([c_in, c_out], [1, 1]).init(device)
}

/// A learned tensor initialised from N(0, 0.02^2) (position embeddings, query tokens).
pub fn learned<const D: usize>(shape: [usize; D], device: &Device) -> Param<Tensor<D>> {
    Initializer::Normal {
        mean: 0.0,
        std: 0.02,
    }
    .init(shape, device)
}

pub fn constant<const D: usize>(
    shape: [usize; D],
    value: f64,
    device: &Device,
) -> Param<Tensor<D>> {
    Initializer::Constant { value }.init(shape, device)
}

/// Multi-head attention from `x` (queries) to `context` (keys and values); self-attention when
/// they are the same tensor.
#[derive(Module, Debug)]
pub struct Attention {
    pub query: Linear,
    pub key: Linear,
    pub value: Linear,
    pub output: Linear,
    pub heads: usize,
}

impl Attention {
    pub fn new(dim: usize, context_dim: usize, heads: usize, device: &Device) -> Attention {
        assert!(
            dim.is_multiple_of(heads),
            "attention width {dim} is not divisible by {heads} heads"
        );
        Attention {
            query: linear(dim, dim, device),
            key: linear(context_dim, dim, device),
            value: linear(context_dim, dim, device),
            output: linear(dim, dim, device),
            heads,
        }
    }

    /// `x`: [B, Lq, dim], `context`: [B, Lk, context_dim], `bias`: added to the [Lq, Lk] scores
    /// (a causal mask). Returns [B, Lq, dim].
    pub fn forward(&self, x: Tensor<3>, context: Tensor<3>, bias: Option<Tensor<2>>) -> Tensor<3> {
        let [b, lq, dim] = x.dims();
        let lk = context.dims()[1];
        let (h, dh) = (self.heads, dim / self.heads);
        let split = |t: Tensor<3>, l: usize| t.reshape([b, l, h, dh]).swap_dims(1, 2);
        let q = split(self.query.forward(x), lq);
        let k = split(self.key.forward(context.clone()), lk);
        let v = split(self.value.forward(context), lk);
        let mut scores = q.matmul(k.swap_dims(2, 3)) * (1.0 / (dh as f64).sqrt());
        if let Some(bias) = bias {
            scores = scores + bias.unsqueeze::<4>();
        }
        let attended = softmax(scores, 3).matmul(v);
        self.output
            .forward(attended.swap_dims(1, 2).reshape([b, lq, dim]))
    }
}

/// The additive mask that keeps token i from attending to tokens after it.
pub fn causal_bias(length: usize, device: &Device) -> Tensor<2> {
    let values: Vec<f32> = (0..length * length)
        .map(|i| if i % length > i / length { -1e9 } else { 0.0 })
        .collect();
    Tensor::from_data(TensorData::new(values, [length, length]), device)
}

/// Linear, tanh-approximated GELU, linear (DiT's `Mlp`).
#[derive(Module, Debug)]
pub struct Mlp {
    pub fc1: Linear,
    pub fc2: Linear,
}

impl Mlp {
    pub fn new(dim: usize, hidden: usize, device: &Device) -> Mlp {
        Mlp {
            fc1: linear(dim, hidden, device),
            fc2: linear(hidden, dim, device),
        }
    }

    pub fn forward<const D: usize>(&self, x: Tensor<D>) -> Tensor<D> {
        self.fc2.forward(gelu_approximate(self.fc1.forward(x)))
    }
}

/// A pre-norm transformer layer: x + SelfAttn(LN(x)), then x + MLP(LN(x)).
#[derive(Module, Debug)]
pub struct TransformerLayer {
    pub norm1: LayerNorm,
    pub attention: Attention,
    pub norm2: LayerNorm,
    pub mlp: Mlp,
}

impl TransformerLayer {
    pub fn new(dim: usize, heads: usize, device: &Device) -> TransformerLayer {
        TransformerLayer {
            norm1: layer_norm(dim, device),
            attention: Attention::new(dim, dim, heads, device),
            norm2: layer_norm(dim, device),
            mlp: Mlp::new(dim, 4 * dim, device),
        }
    }

    pub fn forward(&self, x: Tensor<3>, bias: Option<Tensor<2>>) -> Tensor<3> {
        let normed = self.norm1.forward(x.clone());
        let x = x + self.attention.forward(normed.clone(), normed, bias);
        x.clone() + self.mlp.forward(self.norm2.forward(x))
    }
}

/// Sinusoidal features of a (possibly fractional) timestep, `[cos(t f_i), sin(t f_i)]` with
/// frequencies 10000^(-i / (dim/2)) (DiT's and Stable Diffusion's `timestep_embedding`).
pub fn sinusoidal(timesteps: &[f32], dim: usize, device: &Device) -> Tensor<2> {
    let half = dim / 2;
    let mut values = Vec::with_capacity(timesteps.len() * dim);
    for &t in timesteps {
        let freqs = (0..half).map(|i| (-(10000f32.ln()) * i as f32 / half as f32).exp());
        let angles: Vec<f32> = freqs.map(|f| t * f).collect();
        values.extend(angles.iter().map(|a| a.cos()));
        values.extend(angles.iter().map(|a| a.sin()));
        values.extend(std::iter::repeat_n(0.0, dim - 2 * half));
    }
    Tensor::from_data(TensorData::new(values, [timesteps.len(), dim]), device)
}

/// Sinusoidal features, then linear, SiLU, linear (DiT's `TimestepEmbedder`).
#[derive(Module, Debug)]
pub struct TimestepEmbedder {
    pub fc1: Linear,
    pub fc2: Linear,
    pub frequencies: usize,
}

impl TimestepEmbedder {
    pub fn new(frequencies: usize, dim: usize, device: &Device) -> TimestepEmbedder {
        TimestepEmbedder {
            fc1: linear(frequencies, dim, device),
            fc2: linear(dim, dim, device),
            frequencies,
        }
    }

    /// [B] timesteps -> [B, dim].
    pub fn forward(&self, timesteps: &[f32], device: &Device) -> Tensor<2> {
        let features = sinusoidal(timesteps, self.frequencies, device);
        self.fc2.forward(silu(self.fc1.forward(features)))
    }
}

/// GroupNorm, SiLU, 3x3 conv, (plus a projected time embedding), GroupNorm, SiLU, 3x3 conv, with a
/// residual path (1x1 conv where the width changes): the ResNet block of Stable Diffusion's VAE and
/// UNet.
#[derive(Module, Debug)]
pub struct ResBlock {
    pub norm1: GroupNorm,
    pub conv1: Conv2d,
    pub time: Option<Linear>,
    pub norm2: GroupNorm,
    pub conv2: Conv2d,
    pub skip: Option<Conv2d>,
}

impl ResBlock {
    pub fn new(c_in: usize, c_out: usize, time_dim: Option<usize>, device: &Device) -> ResBlock {
        ResBlock {
            norm1: group_norm(c_in, device),
            conv1: conv3x3(c_in, c_out, 1, device),
            time: time_dim.map(|d| linear(d, c_out, device)),
            norm2: group_norm(c_out, device),
            conv2: conv3x3(c_out, c_out, 1, device),
            skip: (c_in != c_out).then(|| conv1x1(c_in, c_out, device)),
        }
    }

    /// `x`: [N, C, H, W]; `time`: [N, time_dim] when the block was built with one.
    pub fn forward(&self, x: Tensor<4>, time: Option<Tensor<2>>) -> Tensor<4> {
        let mut h = self.conv1.forward(silu(self.norm1.forward(x.clone())));
        if let (Some(projection), Some(time)) = (&self.time, time) {
            h = h + projection.forward(silu(time)).unsqueeze_dims::<4>(&[2, 3]);
        }
        let h = self.conv2.forward(silu(self.norm2.forward(h)));
        let residual = match &self.skip {
            Some(skip) => skip.forward(x),
            None => x,
        };
        residual + h
    }
}

/// Plain f32 values of a tensor (the policy's outputs leave the framework here).
pub fn to_vec<const D: usize>(x: Tensor<D>) -> Vec<f32> {
    x.into_data()
        .convert::<f32>()
        .try_to_vec::<f32>()
        .expect("f32 tensor data")
}

pub fn from_vec<const D: usize>(values: Vec<f32>, shape: [usize; D], device: &Device) -> Tensor<D> {
    Tensor::from_data(TensorData::new(values, shape), device)
}
