//! Which part of a job one process renders, and how a scheduler's array task says
//! which it is: Slurm's `SLURM_ARRAY_TASK_*` variables or Kubernetes' indexed-Job
//! `JOB_COMPLETION_INDEX`. Kept apart from the plan: the plan lists a job's images,
//! a shard only picks indices out of it, whatever the images are.

use super::spec::MAX_SHARDS;

/// Which part of a job one process renders: the images whose index is `index`
/// modulo `count` (a partition: every image is in exactly one shard, and the shards'
/// sizes differ by at most one).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Shard {
    /// Which shard this is, `0..count`.
    pub index: u64,
    /// How many shards the job is split into (at least 1).
    pub count: u64,
}

/// The environment variables a scheduler's array task is told its index by.
pub const SLURM_TASK_ID: &str = "SLURM_ARRAY_TASK_ID";
/// How many tasks the Slurm array has (with [`SLURM_TASK_ID`]).
pub const SLURM_TASK_COUNT: &str = "SLURM_ARRAY_TASK_COUNT";
/// The Slurm array's first task id.
pub const SLURM_TASK_MIN: &str = "SLURM_ARRAY_TASK_MIN";
/// The step between the Slurm array's task ids (1 when unset).
pub const SLURM_TASK_STEP: &str = "SLURM_ARRAY_TASK_STEP";
/// The index of a Kubernetes indexed Job's pod, `0..completions`.
pub const K8S_COMPLETION_INDEX: &str = "JOB_COMPLETION_INDEX";
/// The shard count, where the scheduler does not say it (Kubernetes).
pub const SHARDS_ENV: &str = "BUMPMAP_SHARDS";

impl Shard {
    /// The whole job.
    pub const WHOLE: Shard = Shard { index: 0, count: 1 };

    /// `I/N`, with `0 <= I < N`.
    pub fn parse(text: &str) -> Result<Shard, String> {
        let bad = || format!("--shard {text}: expected I/N with 0 <= I < N, e.g. --shard 0/4 (the first of 4)");
        let (i, n) = text.split_once('/').ok_or_else(bad)?;
        let (index, count) = (i.trim().parse::<u64>().map_err(|_| bad())?, n.trim().parse::<u64>().map_err(|_| bad())?);
        if count == 0 || index >= count || count > MAX_SHARDS as u64 {
            return Err(bad());
        }
        Ok(Shard { index, count })
    }

    /// The shard a scheduler's array task is: Slurm's `SLURM_ARRAY_TASK_ID`
    /// (minus `SLURM_ARRAY_TASK_MIN`, over `SLURM_ARRAY_TASK_STEP`) of
    /// `SLURM_ARRAY_TASK_COUNT`, or Kubernetes' `JOB_COMPLETION_INDEX` of the job
    /// file's `shards` or `BUMPMAP_SHARDS`. `None` when no index is set. An index
    /// without a count, or counts that disagree, is an error, never a guess.
    pub fn from_env(
        var: &dyn Fn(&str) -> Option<String>,
        job_shards: Option<u32>,
    ) -> Result<Option<(Shard, String)>, String> {
        let number = |name: &str| -> Result<Option<u64>, String> {
            match var(name) {
                None => Ok(None),
                Some(v) => v.trim().parse::<u64>().map(Some).map_err(|_| format!("{name}={v}: not a whole number")),
            }
        };
        let env_count = number(SHARDS_ENV)?;
        if let (Some(a), Some(b)) = (env_count, job_shards) {
            if a != b as u64 {
                return Err(format!("{SHARDS_ENV}={a} but the job file says shards = {b}"));
            }
        }
        let configured = env_count.or(job_shards.map(u64::from));
        let (index, count, source) = if let Some(id) = number(SLURM_TASK_ID)? {
            let min = number(SLURM_TASK_MIN)?
                .ok_or_else(|| format!("{SLURM_TASK_ID}={id} is set but {SLURM_TASK_MIN} is not"))?;
            let step = number(SLURM_TASK_STEP)?.unwrap_or(1).max(1);
            let count = match (number(SLURM_TASK_COUNT)?, configured) {
                (Some(a), Some(b)) if a != b => {
                    return Err(format!(
                        "the Slurm array has {SLURM_TASK_COUNT}={a} tasks but the job asks for {b} shards"
                    ));
                }
                (Some(a), _) | (None, Some(a)) => a,
                (None, None) => {
                    return Err(format!(
                        "{SLURM_TASK_ID}={id} is set but the shard count is not: Slurm sets {SLURM_TASK_COUNT}; \
                         or set shards in the job file, or {SHARDS_ENV}"
                    ));
                }
            };
            if id < min || (id - min) % step != 0 {
                return Err(format!(
                    "{SLURM_TASK_ID}={id} is not in the array starting at {SLURM_TASK_MIN}={min} by {step}"
                ));
            }
            ((id - min) / step, count, format!("{SLURM_TASK_ID}={id}"))
        } else if let Some(index) = number(K8S_COMPLETION_INDEX)? {
            let count = configured.ok_or_else(|| {
                format!(
                    "{K8S_COMPLETION_INDEX}={index} is set but the shard count is not: set shards in the job file, \
                     or {SHARDS_ENV} (the Job's completions)"
                )
            })?;
            (index, count, format!("{K8S_COMPLETION_INDEX}={index}"))
        } else {
            return Ok(None);
        };
        if count == 0 || index >= count {
            return Err(format!("{source}: shard {index} of {count} does not exist (an array's indices must be a range 0..N-1 or a:b with step 1)"));
        }
        Ok(Some((Shard { index, count }, source)))
    }

    /// Whether image `index` is in this shard.
    pub fn contains(&self, index: u64) -> bool {
        index % self.count == self.index
    }

    /// The indices of this shard's images among `total`, in order.
    pub fn indices(&self, total: u64) -> impl Iterator<Item = u64> + Clone {
        (self.index..total).step_by(self.count as usize)
    }

    /// How many of `total` images are in this shard.
    pub fn len(&self, total: u64) -> u64 {
        if self.index >= total {
            0
        } else {
            (total - self.index).div_ceil(self.count)
        }
    }

    /// Whether this shard has no image of `total`.
    pub fn is_empty(&self, total: u64) -> bool {
        self.len(total) == 0
    }
}

impl std::fmt::Display for Shard {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}/{}", self.index, self.count)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::collections::HashMap;

    #[test]
    fn shards_partition_every_job_into_near_equal_parts() {
        for total in [0u64, 1, 2, 7, 24, 101] {
            for count in [1u64, 2, 3, 4, 5, 7, 24, 25, 100, 150] {
                let mut owner = vec![None; total as usize];
                for index in 0..count {
                    let shard = Shard { index, count };
                    let mine: Vec<u64> = shard.indices(total).collect();
                    assert_eq!(mine.len() as u64, shard.len(total), "{index}/{count} of {total}");
                    for &i in &mine {
                        assert!(shard.contains(i));
                        assert_eq!(
                            owner[i as usize].replace(index),
                            None,
                            "image {i} of {total} in two shards of {count}"
                        );
                    }
                    let (lo, hi) = (total / count, total.div_ceil(count));
                    assert!((lo..=hi).contains(&shard.len(total)), "{index}/{count} of {total}: {}", shard.len(total));
                }
                assert!(owner.iter().all(Option::is_some), "every image of {total} has a shard of {count}");
            }
        }
        assert_eq!(Shard::parse("2/4"), Ok(Shard { index: 2, count: 4 }));
        for bad in ["4/4", "1/0", "-1/3", "a/b", "3"] {
            assert!(Shard::parse(bad).unwrap_err().contains("expected I/N with 0 <= I < N"), "{bad}");
        }
    }

    fn from_env(vars: &[(&str, &str)], job: Option<u32>) -> Result<Option<(Shard, String)>, String> {
        let vars: HashMap<String, String> = vars.iter().map(|(k, v)| (k.to_string(), v.to_string())).collect();
        Shard::from_env(&|name| vars.get(name).cloned(), job)
    }

    #[test]
    fn the_shard_comes_from_slurm_or_kubernetes_and_a_missing_count_is_an_error() {
        let slurm = [("SLURM_ARRAY_TASK_ID", "5"), ("SLURM_ARRAY_TASK_MIN", "4"), ("SLURM_ARRAY_TASK_COUNT", "4")];
        assert_eq!(from_env(&slurm, None).unwrap().unwrap().0, Shard { index: 1, count: 4 });
        assert_eq!(from_env(&slurm, Some(4)).unwrap().unwrap().0, Shard { index: 1, count: 4 });
        assert!(from_env(&slurm, Some(3))
            .unwrap_err()
            .contains("SLURM_ARRAY_TASK_COUNT=4 tasks but the job asks for 3"));
        let stepped = [
            ("SLURM_ARRAY_TASK_ID", "6"),
            ("SLURM_ARRAY_TASK_MIN", "0"),
            ("SLURM_ARRAY_TASK_STEP", "3"),
            ("SLURM_ARRAY_TASK_COUNT", "3"),
        ];
        assert_eq!(from_env(&stepped, None).unwrap().unwrap().0, Shard { index: 2, count: 3 });
        let no_count = [("SLURM_ARRAY_TASK_ID", "1"), ("SLURM_ARRAY_TASK_MIN", "0")];
        assert!(from_env(&no_count, None)
            .unwrap_err()
            .contains("SLURM_ARRAY_TASK_ID=1 is set but the shard count is not"));
        assert_eq!(from_env(&no_count, Some(2)).unwrap().unwrap().0, Shard { index: 1, count: 2 });
        let no_min = [("SLURM_ARRAY_TASK_ID", "1"), ("SLURM_ARRAY_TASK_COUNT", "2")];
        assert!(from_env(&no_min, None).unwrap_err().contains("SLURM_ARRAY_TASK_MIN is not"));
        let listed = [("SLURM_ARRAY_TASK_ID", "9"), ("SLURM_ARRAY_TASK_MIN", "1"), ("SLURM_ARRAY_TASK_COUNT", "3")];
        assert!(from_env(&listed, None).unwrap_err().contains("shard 8 of 3 does not exist"));

        let k8s = [("JOB_COMPLETION_INDEX", "3")];
        assert!(from_env(&k8s, None).unwrap_err().contains("JOB_COMPLETION_INDEX=3 is set but the shard count is not"));
        assert_eq!(from_env(&k8s, Some(8)).unwrap().unwrap().0, Shard { index: 3, count: 8 });
        let k8s_env = [("JOB_COMPLETION_INDEX", "3"), ("BUMPMAP_SHARDS", "4")];
        assert_eq!(
            from_env(&k8s_env, None).unwrap().unwrap(),
            (Shard { index: 3, count: 4 }, "JOB_COMPLETION_INDEX=3".to_string())
        );
        assert!(from_env(&k8s_env, Some(5)).unwrap_err().contains("BUMPMAP_SHARDS=4 but the job file says shards = 5"));
        assert!(from_env(&[("JOB_COMPLETION_INDEX", "4"), ("BUMPMAP_SHARDS", "4")], None)
            .unwrap_err()
            .contains("does not exist"));
        assert!(from_env(&[("JOB_COMPLETION_INDEX", "x")], Some(2)).unwrap_err().contains("not a whole number"));
        assert_eq!(from_env(&[], Some(4)), Ok(None));
    }
}
