//! Many MinAtar environments stepped in one call: actions in, observations, rewards, episode
//! ends and finished episodes' statistics out, auto-reset and a step limit included (what
//! SB3's `DummyVecEnv` over `Monitor(TimeLimit(env))` does, without a Python object per env).

use super::rng::RandomState;
use super::{Environment, GameKind};
use crate::error::{CoreError, Result};

/// The caller's buffers for one vector step of `n` envs with observations of `obs_len` floats.
pub struct StepBuffers<'a> {
    /// `n x obs_len`: the observation after the step (after the reset for an env whose episode ended).
    pub obs: &'a mut [f32],
    /// `n`: the step's reward.
    pub rewards: &'a mut [f32],
    /// `n`: the game ended (MinAtar's terminal).
    pub terminated: &'a mut [bool],
    /// `n`: the step limit cut the episode (and the game did not end on this step).
    pub truncated: &'a mut [bool],
    /// `n x obs_len`: the last observation of an episode that ended (written for those envs only).
    pub final_obs: &'a mut [f32],
    /// `n`: the return of an episode that ended (written for those envs only).
    pub episode_return: &'a mut [f64],
    /// `n`: the length of an episode that ended (written for those envs only).
    pub episode_length: &'a mut [u64],
}

/// `n` independent environments of one game, each with its own generator.
pub struct VecEnvironment {
    kind: GameKind,
    sticky_action_prob: f64,
    difficulty_ramping: bool,
    max_episode_steps: Option<u64>,
    envs: Vec<Environment<RandomState>>,
    returns: Vec<f64>,
    lengths: Vec<u64>,
}

impl VecEnvironment {
    /// `n_envs` environments, env `i` seeded with `seeds[i]` (each `minatar.Environment(...)` then
    /// `.seed(seeds[i])`); `max_episode_steps` cuts an episode after that many steps (None: never).
    pub fn new(kind: GameKind, n_envs: usize, sticky_action_prob: f64, difficulty_ramping: bool, max_episode_steps: Option<u64>, seeds: &[u32]) -> Result<Self> {
        if n_envs < 1 {
            return Err(CoreError::invalid("n_envs", n_envs, "an int >= 1"));
        }
        if seeds.len() != n_envs {
            return Err(CoreError::Shape { what: "seeds", got: seeds.len(), expected: n_envs });
        }
        if max_episode_steps == Some(0) {
            return Err(CoreError::invalid("max_episode_steps", 0, "an int >= 1, or none for no limit"));
        }
        let envs = seeds.iter().map(|&s| Environment::new(kind, sticky_action_prob, difficulty_ramping, s)).collect::<Result<Vec<_>>>()?;
        let mut v = VecEnvironment { kind, sticky_action_prob, difficulty_ramping, max_episode_steps, envs, returns: vec![0.0; n_envs], lengths: vec![0; n_envs] };
        for e in &mut v.envs {
            e.reset();
        }
        Ok(v)
    }

    pub fn kind(&self) -> GameKind {
        self.kind
    }

    pub fn num_envs(&self) -> usize {
        self.envs.len()
    }

    /// Starts a new episode in env `i`: with `Some(seed)` a fresh environment seeded so (as
    /// `MinAtarEnv.reset(seed=...)`), with None the next episode of its own stream.
    pub fn reset_env(&mut self, i: usize, seed: Option<u32>, obs: &mut [f32]) -> Result<()> {
        let n = self.envs.len();
        if i >= n {
            return Err(CoreError::invalid("env index", i, format!("0..{n}")));
        }
        if let Some(s) = seed {
            self.envs[i] = Environment::new(self.kind, self.sticky_action_prob, self.difficulty_ramping, s)?;
        }
        self.envs[i].reset();
        self.returns[i] = 0.0;
        self.lengths[i] = 0;
        self.envs[i].state_into(obs)
    }

    /// The current observation of every env into `obs` (`n x obs_len`).
    pub fn observe(&self, obs: &mut [f32]) -> Result<()> {
        let len = self.kind.obs_len();
        self.check("obs", obs.len(), self.envs.len() * len)?;
        for (e, o) in self.envs.iter().zip(obs.chunks_exact_mut(len)) {
            e.write_state(o);
        }
        Ok(())
    }

    fn check(&self, what: &'static str, got: usize, expected: usize) -> Result<()> {
        if got != expected {
            return Err(CoreError::Shape { what, got, expected });
        }
        Ok(())
    }

    /// One step of every env with `actions[i]`, an index into the game's minimal action set.
    /// Nothing is stepped when an action is out of range.
    pub fn step(&mut self, actions: &[i64], out: StepBuffers<'_>) -> Result<()> {
        let n = self.envs.len();
        let len = self.kind.obs_len();
        let minimal = self.kind.minimal_actions();
        self.check("actions", actions.len(), n)?;
        self.check("obs", out.obs.len(), n * len)?;
        self.check("final_obs", out.final_obs.len(), n * len)?;
        for (what, got) in [("rewards", out.rewards.len()), ("terminated", out.terminated.len()), ("truncated", out.truncated.len()), ("episode_return", out.episode_return.len()), ("episode_length", out.episode_length.len())] {
            self.check(what, got, n)?;
        }
        if let Some(&bad) = actions.iter().find(|&&a| a < 0 || a as usize >= minimal.len()) {
            return Err(CoreError::invalid("actions", bad, format!("an integer in [0, {}] ({}'s {} actions)", minimal.len() - 1, self.kind.name(), minimal.len())));
        }
        let obs = out.obs.chunks_exact_mut(len);
        let finals = out.final_obs.chunks_exact_mut(len);
        for (i, ((env, o), fin)) in self.envs.iter_mut().zip(obs).zip(finals).enumerate() {
            let (r, terminal) = env.act_unchecked(minimal[actions[i] as usize]);
            self.returns[i] += r as f64;
            self.lengths[i] += 1;
            let truncated = !terminal && self.max_episode_steps.is_some_and(|m| self.lengths[i] >= m);
            out.rewards[i] = r as f32;
            out.terminated[i] = terminal;
            out.truncated[i] = truncated;
            if terminal || truncated {
                env.write_state(fin);
                out.episode_return[i] = self.returns[i];
                out.episode_length[i] = self.lengths[i];
                self.returns[i] = 0.0;
                self.lengths[i] = 0;
                env.reset();
            }
            env.write_state(o);
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn buffers(n: usize, len: usize) -> (Vec<f32>, Vec<f32>, Vec<bool>, Vec<bool>, Vec<f32>, Vec<f64>, Vec<u64>) {
        (vec![0.0; n * len], vec![0.0; n], vec![false; n], vec![false; n], vec![0.0; n * len], vec![0.0; n], vec![0; n])
    }

    #[test]
    fn vector_envs_follow_their_single_twins_and_cut_at_the_limit() {
        let kind = GameKind::Breakout;
        let len = kind.obs_len();
        let seeds = [5u32, 6, 7];
        let mut v = VecEnvironment::new(kind, 3, 0.1, true, Some(8), &seeds).unwrap();
        let mut singles: Vec<_> = seeds.iter().map(|&s| Environment::new(kind, 0.1, true, s).unwrap()).collect();
        for e in &mut singles {
            e.reset();
        }
        let (mut obs, mut rew, mut term, mut trunc, mut fin, mut ret, mut lens) = buffers(3, len);
        let mut steps = [0u64; 3];
        let mut expected = vec![0f32; len];
        let mut cuts = 0;
        for t in 0..400 {
            let actions: Vec<i64> = (0..3).map(|i| ((t + i) % 3) as i64).collect();
            v.step(&actions, StepBuffers { obs: &mut obs, rewards: &mut rew, terminated: &mut term, truncated: &mut trunc, final_obs: &mut fin, episode_return: &mut ret, episode_length: &mut lens }).unwrap();
            for i in 0..3 {
                let (r, done) = singles[i].act(kind.minimal_actions()[actions[i] as usize]).unwrap();
                steps[i] += 1;
                assert_eq!(rew[i], r as f32);
                assert_eq!(term[i], done);
                assert_eq!(trunc[i], !done && steps[i] == 8);
                if done || steps[i] == 8 {
                    singles[i].state_into(&mut expected).unwrap();
                    assert_eq!(&fin[i * len..(i + 1) * len], &expected[..]);
                    assert_eq!(lens[i], steps[i]);
                    cuts += trunc[i] as usize;
                    steps[i] = 0;
                    singles[i].reset();
                }
                singles[i].state_into(&mut expected).unwrap();
                assert_eq!(&obs[i * len..(i + 1) * len], &expected[..], "env {i} step {t}");
            }
        }
        assert!(cuts > 0);
    }

    #[test]
    fn bad_actions_and_sizes_are_errors() {
        let mut v = VecEnvironment::new(GameKind::Freeway, 2, 0.1, true, None, &[0, 1]).unwrap();
        let (mut obs, mut rew, mut term, mut trunc, mut fin, mut ret, mut lens) = buffers(2, GameKind::Freeway.obs_len());
        let e = v.step(&[0, 3], StepBuffers { obs: &mut obs, rewards: &mut rew, terminated: &mut term, truncated: &mut trunc, final_obs: &mut fin, episode_return: &mut ret, episode_length: &mut lens }).unwrap_err();
        assert!(e.to_string().contains("actions") && e.to_string().contains("[0, 2]"), "{e}");
        assert!(v.step(&[0], StepBuffers { obs: &mut obs, rewards: &mut rew, terminated: &mut term, truncated: &mut trunc, final_obs: &mut fin, episode_return: &mut ret, episode_length: &mut lens }).is_err());
        assert!(VecEnvironment::new(GameKind::Freeway, 0, 0.1, true, None, &[]).is_err());
    }
}
