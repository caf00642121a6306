//! What a batch run consists of: the episode identity (the key a rerun skips by), the product
//! tasks × instances × agents × models × repeats in a fixed order, and its shards.

use crate::agent::{AgentConfig, AgentKind};
use crate::env::{INSTANCES, TaskId};
use serde::Serialize;
use sha2::{Digest, Sha256};
use std::fmt;
use std::str::FromStr;

/// The model column of episodes whose agent calls no model.
pub const NO_MODEL: &str = "none";

/// A short hash of every prompt template of a set (part of the episode key).
pub fn prompts_hash(prompts: &crate::prompt::PromptSet) -> String {
    let joined: String = prompts
        .hashes()
        .iter()
        .map(|(name, hash)| format!("{name}={hash}\n"))
        .collect();
    hex::encode(Sha256::digest(joined.as_bytes()))[..16].to_string()
}

/// Generation options that change what a model answers.
#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct GenerationKey {
    pub temperature: Option<f32>,
    pub max_tokens: Option<u32>,
    pub structured: bool,
}

/// Everything that defines one episode. Two episodes with equal keys are the same episode.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct EpisodeKey {
    pub suite: String,
    pub task: TaskId,
    pub instance: usize,
    pub agent: AgentKind,
    pub config: AgentConfig,
    /// The `--model` spec, or [`NO_MODEL`].
    pub model: String,
    /// 0-based repeat; repeats differ in their seed.
    pub repeat: u32,
    pub seed: Option<u64>,
    pub max_steps: u32,
    pub max_attempts: u32,
    pub wall_clock_ms: Option<u64>,
    pub generation: GenerationKey,
    /// Hash of the prompt set (overrides change the episode).
    pub prompts: String,
}

impl EpisodeKey {
    /// The key's identity: SHA-256 of its canonical JSON, in hex.
    pub fn id(&self) -> String {
        // Serialising plain data with derived impls cannot fail; an empty string would only
        // make every key collide, so fall back to the Debug text, which is also canonical.
        let json = serde_json::to_string(self).unwrap_or_else(|_| format!("{self:?}"));
        hex::encode(Sha256::digest(json.as_bytes()))
    }

    /// A file name for the episode's trace, readable and unique.
    pub fn trace_name(&self) -> String {
        let slug = |s: &str| -> String {
            s.chars()
                .map(|c| {
                    if c.is_ascii_alphanumeric() || c == '.' || c == '-' {
                        c
                    } else {
                        '_'
                    }
                })
                .collect()
        };
        format!(
            "{}/{}-{}/i{:02}-r{}-{}.jsonl",
            slug(self.task.as_str()),
            slug(self.agent.as_str()),
            slug(&self.model),
            self.instance,
            self.repeat,
            &self.id()[..10]
        )
    }
}

/// The axes of a batch run.
#[derive(Clone, Debug)]
pub struct Matrix {
    pub suite: String,
    pub tasks: Vec<TaskId>,
    pub instances: Vec<usize>,
    pub agents: Vec<(AgentKind, AgentConfig)>,
    /// Model specs; agents that call no model run once, under [`NO_MODEL`].
    pub models: Vec<String>,
    pub repeats: u32,
    /// Repeat r uses seed `base_seed + r` (with one repeat and no base seed: no seed).
    pub base_seed: Option<u64>,
    pub max_steps: u32,
    pub max_attempts: u32,
    pub wall_clock_ms: Option<u64>,
    pub generation: GenerationKey,
    pub prompts: String,
}

impl Matrix {
    /// Every episode, in a fixed order: agent, model, task, instance, repeat.
    pub fn episodes(&self) -> Vec<EpisodeKey> {
        let mut out = Vec::new();
        let no_model = [NO_MODEL.to_string()];
        for (agent, config) in &self.agents {
            let models: &[String] = if agent.needs_model() {
                &self.models
            } else {
                &no_model
            };
            for model in models {
                for &task in &self.tasks {
                    for &instance in &self.instances {
                        for repeat in 0..self.repeats.max(1) {
                            let seed = match (self.base_seed, self.repeats > 1) {
                                (Some(s), _) => Some(s.wrapping_add(u64::from(repeat))),
                                (None, true) => Some(u64::from(repeat)),
                                (None, false) => None,
                            };
                            out.push(EpisodeKey {
                                suite: self.suite.clone(),
                                task,
                                instance,
                                agent: *agent,
                                config: config.clone(),
                                model: model.clone(),
                                repeat,
                                seed,
                                max_steps: self.max_steps,
                                max_attempts: self.max_attempts,
                                wall_clock_ms: self.wall_clock_ms,
                                generation: self.generation.clone(),
                                prompts: self.prompts.clone(),
                            });
                        }
                    }
                }
            }
        }
        out
    }
}

/// Shard `index` of `count` (0-based: `--shard 0/4` … `--shard 3/4`).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Shard {
    pub index: u32,
    pub count: u32,
}

impl Shard {
    /// Whether the episode belongs to this shard. Decided by the hash of the episode's key, so
    /// an episode stays on its shard when the run is later extended with more agents or tasks.
    pub fn contains(&self, key: &EpisodeKey) -> bool {
        let id = key.id();
        let bucket = u64::from_str_radix(&id[..16], 16).unwrap_or(0);
        bucket % u64::from(self.count) == u64::from(self.index)
    }
}

impl fmt::Display for Shard {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}/{}", self.index, self.count)
    }
}

#[derive(Debug, thiserror::Error, PartialEq, Eq)]
pub enum PlanError {
    #[error("--shard takes i/n with 0 <= i < n (for example 0/4), not '{0}'")]
    Shard(String),
    #[error("instances are given as 0-49 or 0,3,7-9 (each below {INSTANCES}), not '{0}'")]
    Instances(String),
    #[error("{0}")]
    Task(String),
}

impl FromStr for Shard {
    type Err = PlanError;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        let bad = || PlanError::Shard(s.to_string());
        let (i, n) = s.split_once('/').ok_or_else(bad)?;
        let index: u32 = i.trim().parse().map_err(|_| bad())?;
        let count: u32 = n.trim().parse().map_err(|_| bad())?;
        if count == 0 || index >= count {
            return Err(bad());
        }
        Ok(Shard { index, count })
    }
}

/// Parses `0-49`, `7` or `0,3,10-12` into sorted, distinct instance indices.
pub fn parse_instances(s: &str) -> Result<Vec<usize>, PlanError> {
    let bad = || PlanError::Instances(s.to_string());
    let mut out = Vec::new();
    for part in s.split(',').map(str::trim).filter(|p| !p.is_empty()) {
        let (a, b) = match part.split_once('-') {
            Some((a, b)) => (a.trim(), b.trim()),
            None => (part, part),
        };
        let a: usize = a.parse().map_err(|_| bad())?;
        let b: usize = b.parse().map_err(|_| bad())?;
        if a > b || b >= INSTANCES {
            return Err(bad());
        }
        out.extend(a..=b);
    }
    out.sort_unstable();
    out.dedup();
    if out.is_empty() {
        return Err(bad());
    }
    Ok(out)
}

/// Parses `all`, a family (`arm`, `stack-single`) or a list of configurations, in the order
/// of [`TaskId::ALL`] without repeats.
pub fn parse_tasks(s: &str) -> Result<Vec<TaskId>, PlanError> {
    let mut wanted = Vec::new();
    for part in s.split(',').map(str::trim).filter(|p| !p.is_empty()) {
        let p = part.to_ascii_lowercase();
        if p == "all" {
            wanted.extend(TaskId::ALL);
            continue;
        }
        let family: Vec<TaskId> = TaskId::ALL
            .into_iter()
            .filter(|t| t.family().as_str() == p.trim_end_matches("/*"))
            .collect();
        if !family.is_empty() {
            wanted.extend(family);
            continue;
        }
        if let Some(bridge) = p.strip_suffix("/*")
            && let Some(tasks) = crate::env::bridge::registry::tasks_of(bridge)
        {
            let tasks = tasks.map_err(|e| PlanError::Task(e.to_string()))?;
            wanted.extend(tasks.into_iter().map(TaskId::Bridged));
            continue;
        }
        wanted.push(part.parse().map_err(|e: crate::env::EnvError| {
            PlanError::Task(format!("{e} (or 'all', or a family such as 'arm')"))
        })?);
    }
    if wanted.is_empty() {
        return Err(PlanError::Task("no tasks given".to_string()));
    }
    // Built-in configurations in their table order, then bridged tasks as given.
    let mut tasks: Vec<TaskId> = TaskId::ALL
        .into_iter()
        .filter(|t| wanted.contains(t))
        .collect();
    for t in wanted {
        if t.bridged().is_some() && !tasks.contains(&t) {
            tasks.push(t);
        }
    }
    Ok(tasks)
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::collections::HashSet;

    fn matrix() -> Matrix {
        Matrix {
            suite: "v1".into(),
            tasks: TaskId::ALL.to_vec(),
            instances: (0..10).collect(),
            agents: vec![
                (AgentKind::Bayes, AgentConfig::default()),
                (AgentKind::Infoseeker, AgentConfig::default()),
                (
                    AgentKind::Infoseeker,
                    AgentConfig {
                        no_seek: true,
                        ..AgentConfig::default()
                    },
                ),
            ],
            models: vec!["openai:a".into(), "openai:b".into()],
            repeats: 2,
            base_seed: None,
            max_steps: 100,
            max_attempts: 20,
            wall_clock_ms: None,
            generation: GenerationKey::default(),
            prompts: "h".into(),
        }
    }

    #[test]
    fn the_list_is_the_product_with_model_free_agents_once() {
        let eps = matrix().episodes();
        // bayes: 11 × 10 × 2; each infoseeker variant: × 2 models.
        assert_eq!(eps.len(), 220 + 2 * 440);
        let ids: HashSet<String> = eps.iter().map(EpisodeKey::id).collect();
        assert_eq!(ids.len(), eps.len(), "every episode has its own key");
        assert!(
            eps.iter()
                .filter(|e| e.agent == AgentKind::Bayes)
                .all(|e| e.model == NO_MODEL)
        );
        assert_eq!(eps, matrix().episodes(), "the order is fixed");
        let seeds: HashSet<Option<u64>> = eps.iter().map(|e| e.seed).collect();
        assert_eq!(seeds, HashSet::from([Some(0), Some(1)]));
    }

    #[test]
    fn shards_partition_the_list_exactly() {
        let eps = matrix().episodes();
        for n in [1u32, 2, 3, 7] {
            let mut seen = HashSet::new();
            let mut total = 0;
            for i in 0..n {
                let shard = Shard { index: i, count: n };
                for e in eps.iter().filter(|e| shard.contains(e)) {
                    assert!(seen.insert(e.id()), "shard {shard} repeats an episode");
                    total += 1;
                }
            }
            assert_eq!(
                total,
                eps.len(),
                "the union of {n} shards is the whole list"
            );
        }
        // And no shard is empty or hugely uneven at this size.
        for i in 0..3 {
            let k = eps
                .iter()
                .filter(|e| Shard { index: i, count: 3 }.contains(e))
                .count();
            assert!(k > eps.len() / 4, "shard {i}/3 holds {k} of {}", eps.len());
        }
    }

    #[test]
    fn a_key_changes_with_anything_that_changes_the_episode() {
        let base = matrix().episodes()[0].clone();
        let mut other = base.clone();
        other.max_steps = 50;
        assert_ne!(base.id(), other.id());
        let mut other = base.clone();
        other.wall_clock_ms = Some(60_000);
        assert_ne!(base.id(), other.id());
        let mut other = base.clone();
        other.prompts = "edited".into();
        assert_ne!(base.id(), other.id());
        assert_eq!(base.id(), base.clone().id());
    }

    #[test]
    fn shard_instance_and_task_arguments_parse_or_explain() {
        assert_eq!("1/4".parse::<Shard>(), Ok(Shard { index: 1, count: 4 }));
        assert!("4/4".parse::<Shard>().is_err());
        assert!("0/0".parse::<Shard>().is_err());
        assert!("x".parse::<Shard>().is_err());
        assert_eq!(parse_instances("0-2,5,1").unwrap(), vec![0, 1, 2, 5]);
        assert_eq!(parse_instances("0-49").unwrap().len(), 50);
        assert!(parse_instances("0-50").is_err());
        assert!(parse_instances("3-1").is_err());
        assert_eq!(parse_tasks("all").unwrap(), TaskId::ALL.to_vec());
        assert_eq!(
            parse_tasks("nav/perturbed,arm").unwrap(),
            vec![TaskId::ArmBasic, TaskId::ArmPerturbed, TaskId::NavPerturbed]
        );
        assert!(parse_tasks("arm/unknown").is_err());
    }
}
