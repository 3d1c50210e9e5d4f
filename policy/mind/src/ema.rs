//! The exponential moving average of the co-trained weights that each checkpoint holds for
//! evaluation (Diffusion Policy's recipe, warmed up as timm does).

use burn::module::{Module, ModuleMapper, ModuleVisitor, Param};
use burn::tensor::Tensor;

use crate::model::MindNet;

/// The exponential moving average of the co-trained weights.
pub(crate) struct Ema {
    pub decay: f64,
    pub net: MindNet,
}

impl Ema {
    /// Folds in the weights after co-training step `step` (0-based); early steps use a lower
    /// decay, (1 + step) / (10 + step), so that the random initialisation fades fast.
    pub fn update(&mut self, net: &MindNet, step: usize) {
        let decay = self.decay.min((1 + step) as f64 / (10 + step) as f64);
        let mut current = Collect(Vec::new());
        net.valid().visit(&mut current);
        let mut blend = Blend {
            decay,
            current: current.0.into_iter(),
        };
        self.net = self.net.clone().map(&mut blend);
        assert!(
            blend.current.next().is_none(),
            "the average has fewer parameters"
        );
    }
}

/// Every parameter, flattened, in the order a visitor meets them.
struct Collect(Vec<Tensor<1>>);

impl ModuleVisitor for Collect {
    fn visit_float<const D: usize>(&mut self, param: &Param<Tensor<D>>) {
        let value = param.val();
        let n = value.shape().num_elements();
        self.0.push(value.reshape([n]));
    }
}

/// The average and the current weights paired by their place in the module, not by parameter id:
/// an average loaded from a checkpoint (`--resume`) has ids of its own, and matched by id it was
/// never updated again (every resumed training before this kept the average of its first run).
struct Blend {
    decay: f64,
    current: std::vec::IntoIter<Tensor<1>>,
}

impl ModuleMapper for Blend {
    fn map_float<const D: usize>(&mut self, param: Param<Tensor<D>>) -> Param<Tensor<D>> {
        let current = self
            .current
            .next()
            .expect("the average and the weights have the same parameters");
        let decay = self.decay;
        param.map(|average| {
            let dims = average.dims();
            assert_eq!(
                current.dims()[0],
                dims.iter().product::<usize>(),
                "the average and the weights have the same shapes"
            );
            average * decay + current.reshape(dims) * (1.0 - decay)
        })
    }
}
