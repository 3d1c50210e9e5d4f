//! Data parallelism inside one machine: a training batch split into micro-batches whose gradients
//! are computed on parallel threads and summed, each weighted by its share of the batch.
//!
//! Why: burn's flex backend splits an operation across threads only above a size threshold, and
//! most of `tiny`'s operations are below it, so one step at a time keeps about 1.1 of 2 cores
//! busy. Two half-batches at once fill both.
//!
//! Each micro-batch runs on a copy of the parameters made fresh autodiff leaves (same ids, same
//! values, shared storage): burn's autodiff merges graphs that share a node and locks a graph for
//! its backward pass, so shared leaves would put both threads on one lock. The gradients then meet
//! by parameter id. The micro-batches are tasks on rayon's pool, the one flex computes on. The
//! split is a training option (`--micro-batches`), not the machine's core count, so a training is
//! the same on every machine; only its speed differs.

use burn::module::{Module, ModuleMapper, ModuleVisitor, Param};
use burn::optim::GradientsParams;
use burn::tensor::Tensor;
use rayon::prelude::*;
use robots::random::{child_seed, ChaCha8Rng, SeedableRng};

use crate::model::Mind;
use crate::train::{Batch, LossValues};

/// `size` split into `parts` contiguous ranges as even as they can be (the first ones one longer).
pub fn ranges(size: usize, parts: usize) -> Vec<std::ops::Range<usize>> {
    let parts = parts.clamp(1, size.max(1));
    let (base, extra) = (size / parts, size % parts);
    let mut start = 0;
    (0..parts)
        .map(|i| {
            let len = base + usize::from(i < extra);
            start += len;
            start - len..start
        })
        .collect()
}

impl Batch {
    /// The samples in `range`, in order.
    pub fn slice(&self, range: std::ops::Range<usize>) -> Batch {
        let along = |t: &Tensor<5>| t.clone().narrow(0, range.start, range.len());
        Batch {
            frames: self.frames.as_ref().map(along),
            latents: self.latents.as_ref().map(along),
            instructions: self.instructions[range.clone()].to_vec(),
            states: self.states.clone().narrow(0, range.start, range.len()),
            actions: self.actions.clone().narrow(0, range.start, range.len()),
        }
    }
}

/// The gradients of a loss over `size` samples split into `parts` micro-batches, and the loss
/// terms' values (weighted means over the micro-batches). `loss(mind, range, rng)` computes the
/// mean loss over the samples in `range`.
///
/// With one part this is exactly the plain step: `loss` on `mind` itself with `rng`. With more,
/// each part gets its own generator, drawn from `rng` in order, and its own thread.
pub fn gradients<F>(
    mind: &Mind,
    size: usize,
    parts: usize,
    rng: &mut ChaCha8Rng,
    loss: F,
) -> (GradientsParams, LossValues)
where
    F: Fn(&Mind, std::ops::Range<usize>, &mut ChaCha8Rng) -> (Tensor<1>, LossValues) + Sync,
{
    let ranges = ranges(size, parts);
    if ranges.len() == 1 {
        let (total, values) = loss(mind, 0..size, rng);
        return (
            GradientsParams::from_grads(total.backward(), &mind.net),
            values,
        );
    }
    let seeds: Vec<u64> = ranges.iter().map(|_| child_seed(rng)).collect();
    // On rayon's pool, not threads of our own: flex's parallel operations run on that pool, and a
    // thread outside it waits in line for the pool on each of them (measured: two such threads
    // kept 1.27 of 2 cores busy). Inside it, they share the pool's work-stealing instead.
    let results: Vec<(GradientsParams, LossValues, f64)> = ranges
        .into_par_iter()
        .zip(seeds)
        .map(|(range, seed)| {
            let share = range.len() as f64 / size as f64;
            let local = with_fresh_leaves(mind);
            let mut rng = ChaCha8Rng::seed_from_u64(seed);
            let (total, values) = loss(&local, range, &mut rng);
            let grads = GradientsParams::from_grads((total * share).backward(), &local.net);
            (grads, values, share)
        })
        .collect();
    let mut values = LossValues::default();
    let mut parts = Vec::with_capacity(results.len());
    for (grads, part, share) in results {
        values = values.add_scaled(&part, share);
        parts.push(grads);
    }
    let mut sum = Sum {
        parts,
        out: GradientsParams::new(),
    };
    mind.net.visit(&mut sum);
    (sum.out, values)
}

/// `mind` with every parameter a new autodiff leaf of the same id and value.
fn with_fresh_leaves(mind: &Mind) -> Mind {
    Mind {
        net: mind.net.clone().map(&mut FreshLeaves),
        config: mind.config.clone(),
        provenance: String::new(),
        random_init: mind.random_init,
        device: mind.device.clone(),
        lodiff_schedule: mind.lodiff_schedule.clone(),
        hidiff_schedule: mind.hidiff_schedule.clone(),
    }
}

struct FreshLeaves;

impl ModuleMapper for FreshLeaves {
    fn map_float<const D: usize>(&mut self, param: Param<Tensor<D>>) -> Param<Tensor<D>> {
        let trains = param.val().is_require_grad();
        param.map(|value| value.detach().set_require_grad(trains))
    }
}

/// Adds the parts' gradients parameter by parameter, in the parts' order (so the sum is the same
/// on every run).
struct Sum {
    parts: Vec<GradientsParams>,
    out: GradientsParams,
}

impl ModuleVisitor for Sum {
    fn visit_float<const D: usize>(&mut self, param: &Param<Tensor<D>>) {
        let mut total: Option<Tensor<D>> = None;
        for part in &mut self.parts {
            if let Some(grad) = part.remove::<D>(param.id) {
                total = Some(match total.take() {
                    Some(t) => t + grad,
                    None => grad,
                });
            }
        }
        if let Some(total) = total {
            self.out.register(param.id, total);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::{gradients, ranges};
    use crate::config::MindConfig;
    use crate::device::MindDevice;
    use crate::layers::to_vec;
    use crate::model::Mind;
    use crate::train::LossValues;
    use burn::module::{Module, ModuleVisitor, Param};
    use burn::optim::GradientsParams;
    use burn::tensor::Tensor;
    use policy::ActionMode;
    use robots::random::{ChaCha8Rng, SeedableRng};

    #[test]
    fn ranges_cover_the_batch_in_order_and_as_evenly_as_they_can() {
        assert_eq!(ranges(16, 2), vec![0..8, 8..16]);
        assert_eq!(ranges(5, 2), vec![0..3, 3..5]);
        assert_eq!(ranges(3, 8), vec![0..1, 1..2, 2..3]);
        assert_eq!(ranges(7, 1), vec![0..7]);
        assert_eq!(ranges(0, 2), vec![0..0]);
    }

    /// How many parameters have a gradient in both sets, and the largest difference between them
    /// relative to each gradient's largest value.
    fn compare(mind: &Mind, a: &GradientsParams, b: &GradientsParams) -> (usize, f32) {
        let mut compare = Compare {
            a,
            b,
            compared: 0,
            worst: 0.0,
        };
        mind.net.visit(&mut compare);
        (compare.compared, compare.worst)
    }

    struct Compare<'a> {
        a: &'a GradientsParams,
        b: &'a GradientsParams,
        compared: usize,
        worst: f32,
    }

    impl ModuleVisitor for Compare<'_> {
        fn visit_float<const D: usize>(&mut self, param: &Param<Tensor<D>>) {
            let (a, b) = (self.a.get::<D>(param.id), self.b.get::<D>(param.id));
            assert_eq!(a.is_some(), b.is_some(), "a gradient on one side only");
            if let (Some(a), Some(b)) = (a, b) {
                let (a, b) = (to_vec(a), to_vec(b));
                let scale = a.iter().fold(1e-6f32, |m, v| m.max(v.abs()));
                for (x, y) in a.iter().zip(&b) {
                    self.worst = self.worst.max((x - y).abs() / scale);
                }
                self.compared += 1;
            }
        }
    }

    #[test]
    fn micro_batches_give_the_whole_batch_gradient_and_loss() {
        let config = MindConfig::preset("tiny", ActionMode::EeDelta).unwrap();
        let device = MindDevice::Cpu.open().unwrap().autodiff();
        let mind = Mind::random_init_on(config, 5, device).unwrap();
        let texts = [
            "close the box",
            "put the rubbish in the bin",
            "sweep dirt to dustpan",
            "unplug the charger",
            "close the laptop lid",
        ];
        // A loss without randomness, a mean over the samples like every training loss.
        let loss = |mind: &Mind, range: std::ops::Range<usize>, _: &mut ChaCha8Rng| {
            let features = mind.net.text.forward(&texts[range], &mind.device);
            let total = features.pooled.powi_scalar(2).mean() + features.tokens.mean();
            let value = total.clone().into_scalar::<f32>() as f64;
            (
                total,
                LossValues {
                    total: value,
                    ..LossValues::default()
                },
            )
        };
        let mut rng = ChaCha8Rng::seed_from_u64(0);
        let (whole, whole_values) = gradients(&mind, texts.len(), 1, &mut rng, loss);
        for parts in [2, 3, 5] {
            let (split, values) = gradients(&mind, texts.len(), parts, &mut rng, loss);
            let (compared, worst) = compare(&mind, &whole, &split);
            assert!(compared > 10, "{compared} gradients");
            assert!(
                worst < 1e-4,
                "{parts} parts: worst relative difference {worst}"
            );
            let difference = (values.total - whole_values.total).abs();
            assert!(difference < 1e-5 * whole_values.total.abs().max(1.0));
        }
        // And the split is a pure function of its inputs.
        let again = |rng: &mut ChaCha8Rng| gradients(&mind, texts.len(), 2, rng, loss).0;
        let (a, b) = (
            again(&mut ChaCha8Rng::seed_from_u64(1)),
            again(&mut ChaCha8Rng::seed_from_u64(1)),
        );
        assert_eq!(
            compare(&mind, &a, &b).1,
            0.0,
            "two runs of one split differ"
        );
    }
}
