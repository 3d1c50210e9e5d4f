//! HiDiff-Policy: CogACT's diffusion transformer over an action chunk, with MinD's tanh-gated
//! cross-attention to the DiffMatcher tokens in every block. The sequence is the condition token
//! (timestep embedding + projected condition features) followed by the embedded noisy actions, with
//! a learned position embedding; blocks are pre-norm (non-affine LN, eps 1e-6) self-attention,
//! x + tanh(gate) CrossAttn(LN(x), z_t) with the gate starting at 1.0, and a tanh-GELU MLP. The
//! output heads (one for the arm, one for the gripper, as the paper) start at zero. A learned null
//! condition replaces the condition features on classifier-free guidance's unconditional path.

use burn::module::{Module, Param};
use burn::nn::Linear;
use burn::tensor::activation::tanh;
use burn::tensor::{Device, Tensor};

use super::config::DitConfig;
use super::layers::{
    constant, learned, linear, plain_layer_norm, zero_linear, Attention, Mlp, TimestepEmbedder,
};

#[derive(Module, Debug)]
pub struct DitBlock {
    pub attention: Attention,
    pub cross_attention: Attention,
    pub gate: Param<Tensor<1>>,
    pub mlp: Mlp,
}

impl DitBlock {
    fn new(config: &DitConfig, device: &Device) -> DitBlock {
        let h = config.hidden;
        DitBlock {
            attention: Attention::new(h, h, config.heads, device),
            cross_attention: Attention::new(h, h, config.heads, device),
            gate: constant([1], 1.0, device),
            mlp: Mlp::new(h, config.mlp_ratio * h, device),
        }
    }

    fn forward(&self, x: Tensor<3>, video: Tensor<3>) -> Tensor<3> {
        let normed = plain_layer_norm(x.clone());
        let x = x + self.attention.forward(normed.clone(), normed, None);
        let gate = tanh(self.gate.val()).unsqueeze::<3>();
        let x = x.clone()
            + self
                .cross_attention
                .forward(plain_layer_norm(x), video, None)
                * gate;
        x.clone() + self.mlp.forward(plain_layer_norm(x))
    }
}

#[derive(Module, Debug)]
pub struct Dit {
    pub action_embedder: Linear,
    pub time_embedder: TimestepEmbedder,
    pub condition_embedder: Linear,
    /// The unconditional path's condition features.
    pub null_condition: Param<Tensor<2>>,
    pub position: Param<Tensor<3>>,
    pub blocks: Vec<DitBlock>,
    pub action_head: Linear,
    pub gripper_head: Option<Linear>,
}

impl Dit {
    pub fn new(
        config: &DitConfig,
        action_dim: usize,
        condition_dim: usize,
        device: &Device,
    ) -> Dit {
        let h = config.hidden;
        let (arm, gripper) = if config.separate_gripper_head {
            (action_dim - 1, Some(zero_linear(h, 1, device)))
        } else {
            (action_dim, None)
        };
        Dit {
            action_embedder: linear(action_dim, h, device),
            time_embedder: TimestepEmbedder::new(256, h, device),
            condition_embedder: linear(condition_dim, h, device),
            null_condition: learned([1, condition_dim], device),
            position: learned([1, config.chunk + 1, h], device),
            blocks: (0..config.depth)
                .map(|_| DitBlock::new(config, device))
                .collect(),
            action_head: zero_linear(h, arm, device),
            gripper_head: gripper,
        }
    }

    /// `actions`: noisy chunk [B, chunk, A]; `timesteps`: [B]; `condition`: [B, condition_dim];
    /// `video`: z_t [B, tokens, hidden]. Returns the predicted noise [B, chunk, A].
    pub fn forward(
        &self,
        actions: Tensor<3>,
        timesteps: &[f32],
        condition: Tensor<2>,
        video: Tensor<3>,
    ) -> Tensor<3> {
        let device = actions.device();
        let token = self.time_embedder.forward(timesteps, &device)
            + self.condition_embedder.forward(condition);
        let x = Tensor::cat(
            vec![
                token.unsqueeze_dim::<3>(1),
                self.action_embedder.forward(actions),
            ],
            1,
        ) + self.position.val();
        let mut x = x;
        for block in &self.blocks {
            x = block.forward(x, video.clone());
        }
        let [b, l, h] = x.dims();
        let x = plain_layer_norm(x.slice([0..b, 1..l, 0..h]));
        match &self.gripper_head {
            Some(gripper) => Tensor::cat(
                vec![self.action_head.forward(x.clone()), gripper.forward(x)],
                2,
            ),
            None => self.action_head.forward(x),
        }
    }

    /// The learned null condition for `batch` rows.
    pub fn null_condition(&self, batch: usize) -> Tensor<2> {
        self.null_condition.val().repeat_dim(0, batch)
    }
}
