//! `--shard auto`: the shard index and count from the environment a scheduler gives each task of a
//! job array (Slurm, a Kubernetes Indexed Job, or `RANK`/`WORLD_SIZE` as torchrun sets them).

use super::config::Shard;
use crate::failure::Failure;

/// A shard resolved from the environment, and the variables it came from (for the log and errors).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Resolved {
    pub shard: Shard,
    pub source: String,
}

/// Resolves `--shard auto` (with `--shard-count` where the scheduler does not export the count).
/// The first scheduler whose index variable is set wins, in this order: Slurm's
/// `SLURM_ARRAY_TASK_ID`, Kubernetes' `JOB_COMPLETION_INDEX`, then `RANK`.
pub fn resolve_auto(
    count: Option<usize>,
    env: &dyn Fn(&str) -> Option<String>,
) -> Result<Resolved, Failure> {
    let resolved = if env("SLURM_ARRAY_TASK_ID").is_some() {
        slurm(env)?
    } else if let Some(index) = env("JOB_COMPLETION_INDEX") {
        let index = number("JOB_COMPLETION_INDEX", &index)?;
        let Some(count) = count else {
            return Err(Failure::Input(format!(
                "--shard auto: JOB_COMPLETION_INDEX={index} is set (a Kubernetes Indexed Job), \
                 but Kubernetes does not export the number of completions: add \
                 --shard-count N with N the Job's spec.completions"
            )));
        };
        Resolved {
            shard: Shard { index, count },
            source: format!("JOB_COMPLETION_INDEX={index}, --shard-count {count}"),
        }
    } else if let Some(rank) = env("RANK") {
        let index = number("RANK", &rank)?;
        let Some(size) = env("WORLD_SIZE") else {
            return Err(Failure::Input(format!(
                "--shard auto: RANK={index} is set but WORLD_SIZE is not: set both (torchrun sets both, \
                 as does examples/ray/ray_eval.py) or give --shard {index}/N"
            )));
        };
        let size = number("WORLD_SIZE", &size)?;
        Resolved {
            shard: Shard { index, count: size },
            source: format!("RANK={index}, WORLD_SIZE={size}"),
        }
    } else {
        return Err(Failure::Input(
            "--shard auto: none of SLURM_ARRAY_TASK_ID (a Slurm job array), \
             JOB_COMPLETION_INDEX (a Kubernetes Indexed Job) or RANK (with WORLD_SIZE) is set: \
             run it as a task of a job array, or give the shard as --shard i/N"
                .to_string(),
        ));
    };
    let Resolved { shard, source } = resolved;
    if let Some(given) = count {
        if given != shard.count {
            return Err(Failure::Input(format!(
                "--shard-count {given} disagrees with the scheduler's {} shards ({source})",
                shard.count
            )));
        }
    }
    if shard.count == 0 || shard.index >= shard.count {
        return Err(Failure::Input(format!(
            "--shard auto: {source} is not a shard i of N with 0 <= i < N"
        )));
    }
    Ok(Resolved { shard, source })
}

/// A Slurm array task's place in its array. Slurm numbers tasks by the `--array` spec
/// (`--array=1-9:2` gives IDs 1, 3, ..., 9), so the shard is the task's position between the
/// array's min and max in steps of its step; a sparse array (`--array=0,4,7`) has no such
/// position and is refused.
fn slurm(env: &dyn Fn(&str) -> Option<String>) -> Result<Resolved, Failure> {
    let get = |name: &str| -> Result<Option<usize>, Failure> {
        env(name).map(|v| number(name, &v)).transpose()
    };
    let id = get("SLURM_ARRAY_TASK_ID")?.expect("checked by the caller");
    let min = get("SLURM_ARRAY_TASK_MIN")?;
    let max = get("SLURM_ARRAY_TASK_MAX")?;
    let step = get("SLURM_ARRAY_TASK_STEP")?.unwrap_or(1).max(1);
    let reported = get("SLURM_ARRAY_TASK_COUNT")?;
    let (index, count, source) = match (min, max) {
        (Some(min), Some(max)) if min <= id && id <= max => {
            let count = (max - min) / step + 1;
            if (id - min) % step != 0 || reported.is_some_and(|r| r != count) {
                return Err(Failure::Input(format!(
                    "--shard auto: the Slurm array is not a range (SLURM_ARRAY_TASK_MIN={min}, \
                     MAX={max}, STEP={step}, COUNT={}, this task {id}): submit it as \
                     --array=0-{} or give --shard i/N",
                    reported.map_or("unset".to_string(), |r| r.to_string()),
                    reported.unwrap_or(count).saturating_sub(1)
                )));
            }
            let source = format!(
                "SLURM_ARRAY_TASK_ID={id} of {min}-{max}{}",
                if step > 1 {
                    format!(":{step}")
                } else {
                    String::new()
                }
            );
            ((id - min) / step, count, source)
        }
        (Some(min), Some(max)) => {
            return Err(Failure::Input(format!(
                "--shard auto: SLURM_ARRAY_TASK_ID={id} is outside SLURM_ARRAY_TASK_MIN={min} \
                 to SLURM_ARRAY_TASK_MAX={max}"
            )))
        }
        _ => match reported {
            Some(count) => (
                id,
                count,
                format!("SLURM_ARRAY_TASK_ID={id}, COUNT={count}"),
            ),
            None => {
                return Err(Failure::Input(format!(
                    "--shard auto: SLURM_ARRAY_TASK_ID={id} is set but neither \
                     SLURM_ARRAY_TASK_COUNT nor SLURM_ARRAY_TASK_MIN/MAX: give --shard {id}/N"
                )))
            }
        },
    };
    Ok(Resolved {
        shard: Shard { index, count },
        source,
    })
}

fn number(name: &str, value: &str) -> Result<usize, Failure> {
    value.trim().parse().map_err(|_| {
        Failure::Input(format!(
            "--shard auto: {name}='{value}' is not a non-negative whole number"
        ))
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn resolve(vars: &[(&str, &str)], count: Option<usize>) -> Result<Resolved, String> {
        let env = |name: &str| {
            vars.iter()
                .find(|(k, _)| *k == name)
                .map(|(_, v)| v.to_string())
        };
        resolve_auto(count, &env).map_err(|e| e.to_string())
    }

    fn shard(index: usize, count: usize) -> Shard {
        Shard { index, count }
    }

    #[test]
    fn slurm_arrays_give_the_position_in_the_range() {
        let plain = [
            ("SLURM_ARRAY_TASK_ID", "2"),
            ("SLURM_ARRAY_TASK_MIN", "0"),
            ("SLURM_ARRAY_TASK_MAX", "2"),
            ("SLURM_ARRAY_TASK_COUNT", "3"),
        ];
        assert_eq!(resolve(&plain, None).unwrap().shard, shard(2, 3));
        let stepped = [
            ("SLURM_ARRAY_TASK_ID", "7"),
            ("SLURM_ARRAY_TASK_MIN", "1"),
            ("SLURM_ARRAY_TASK_MAX", "9"),
            ("SLURM_ARRAY_TASK_STEP", "2"),
            ("SLURM_ARRAY_TASK_COUNT", "5"),
        ];
        assert_eq!(resolve(&stepped, None).unwrap().shard, shard(3, 5));
        let count_only = [
            ("SLURM_ARRAY_TASK_ID", "1"),
            ("SLURM_ARRAY_TASK_COUNT", "4"),
        ];
        assert_eq!(resolve(&count_only, None).unwrap().shard, shard(1, 4));
    }

    #[test]
    fn a_sparse_slurm_array_is_refused() {
        let sparse = [
            ("SLURM_ARRAY_TASK_ID", "4"),
            ("SLURM_ARRAY_TASK_MIN", "0"),
            ("SLURM_ARRAY_TASK_MAX", "7"),
            ("SLURM_ARRAY_TASK_COUNT", "3"),
        ];
        let e = resolve(&sparse, None).unwrap_err();
        assert!(
            e.contains("not a range") && e.contains("--array=0-2"),
            "{e}"
        );
    }

    #[test]
    fn kubernetes_needs_the_count() {
        let k8s = [("JOB_COMPLETION_INDEX", "4")];
        let e = resolve(&k8s, None).unwrap_err();
        assert!(
            e.contains("JOB_COMPLETION_INDEX=4") && e.contains("--shard-count"),
            "{e}"
        );
        assert_eq!(resolve(&k8s, Some(5)).unwrap().shard, shard(4, 5));
        let e = resolve(&k8s, Some(4)).unwrap_err();
        assert!(e.contains("JOB_COMPLETION_INDEX=4"), "{e}");
    }

    #[test]
    fn rank_and_world_size() {
        let ranks = [("RANK", "1"), ("WORLD_SIZE", "2")];
        assert_eq!(resolve(&ranks, None).unwrap().shard, shard(1, 2));
        let e = resolve(&[("RANK", "1")], None).unwrap_err();
        assert!(e.contains("WORLD_SIZE"), "{e}");
        let e = resolve(&ranks, Some(3)).unwrap_err();
        assert!(
            e.contains("--shard-count 3") && e.contains("WORLD_SIZE=2"),
            "{e}"
        );
    }

    #[test]
    fn slurm_wins_over_rank_and_nothing_set_names_every_variable() {
        let both = [
            ("SLURM_ARRAY_TASK_ID", "0"),
            ("SLURM_ARRAY_TASK_COUNT", "2"),
            ("RANK", "5"),
            ("WORLD_SIZE", "8"),
        ];
        assert_eq!(resolve(&both, None).unwrap().shard, shard(0, 2));
        let e = resolve(&[], None).unwrap_err();
        for name in ["SLURM_ARRAY_TASK_ID", "JOB_COMPLETION_INDEX", "RANK"] {
            assert!(e.contains(name), "{e}");
        }
        let e = resolve(&[("RANK", "x"), ("WORLD_SIZE", "2")], None).unwrap_err();
        assert!(e.contains("RANK='x'"), "{e}");
    }
}
