//! Many MinAtar environments stepped in one call: actions in, observations, rewards, episode
//! ends and finished episodes' statistics out, auto-reset and a step limit included (what
//! SB3's `DummyVecEnv` over `Monitor(TimeLimit(env))` does, without a Python object per env).

use super::rng::{self, RandomState};
use super::{Environment, GameKind, N_ACTIONS};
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

/// What replays an env's current episode: its generator and sticky action just before the
/// episode's reset, and the actions asked for since (full-set indices, before the sticky draw).
/// A game's state is a function of these (a reset starts every game afresh from its generator),
/// so a few kilobytes per env save the whole vector exactly ([`VecEnvironment::state`]).
#[derive(Clone)]
struct EpisodeRecord {
    rng: RandomState,
    last_action: usize,
    actions: Vec<u8>,
}

/// `n` independent environments of one game, each with its own generator.
pub struct VecEnvironment {
    kind: GameKind,
    sticky_action_prob: f64,
    difficulty_ramping: bool,
    max_episode_steps: Option<u64>,
    envs: Vec<Environment<RandomState>>,
    records: Vec<EpisodeRecord>,
    returns: Vec<f64>,
    lengths: Vec<u64>,
}

/// The first bytes of a [`VecEnvironment::state`], with the format's version.
const STATE_MAGIC: &[u8; 8] = b"SAACMAV1";

/// Starts a new episode of `env`, first noting what replays it into `record`.
fn begin_episode(env: &mut Environment<RandomState>, record: &mut EpisodeRecord) {
    record.rng.clone_from(&env.rng);
    record.last_action = env.last_action;
    record.actions.clear();
    env.reset();
}

/// Reads a [`VecEnvironment::state`] front to back; every read past the end is an error.
struct Reader<'a> {
    bytes: &'a [u8],
}

impl Reader<'_> {
    fn take(&mut self, n: usize) -> Result<&[u8]> {
        if self.bytes.len() < n {
            return Err(bad_state("it ends early"));
        }
        let (head, rest) = self.bytes.split_at(n);
        self.bytes = rest;
        Ok(head)
    }

    fn u64(&mut self) -> Result<u64> {
        Ok(u64::from_le_bytes(self.take(8)?.try_into().expect("8 bytes")))
    }

    fn usize(&mut self) -> Result<usize> {
        usize::try_from(self.u64()?).map_err(|_| bad_state("a count is too large"))
    }
}

fn bad_state(why: impl std::fmt::Display) -> CoreError {
    CoreError::invalid("state", why, "the bytes of MinAtarVecCore.get_state() of the same game, envs and settings")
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
        let mut envs = seeds.iter().map(|&s| Environment::new(kind, sticky_action_prob, difficulty_ramping, s)).collect::<Result<Vec<_>>>()?;
        let mut records = vec![EpisodeRecord { rng: RandomState::new(0), last_action: 0, actions: Vec::new() }; n_envs];
        for (e, r) in envs.iter_mut().zip(&mut records) {
            begin_episode(e, r);
        }
        Ok(VecEnvironment { kind, sticky_action_prob, difficulty_ramping, max_episode_steps, envs, records, returns: vec![0.0; n_envs], lengths: vec![0; n_envs] })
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
        begin_episode(&mut self.envs[i], &mut self.records[i]);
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

    /// Every env's state as bytes (its episode's record: the generator before the episode's
    /// reset, the sticky action then and the actions since), with the game and settings they
    /// belong to; [`VecEnvironment::set_state`] takes them back. The returns and lengths of the
    /// episodes under way follow from replaying them.
    pub fn state(&self) -> Vec<u8> {
        let steps: usize = self.records.iter().map(|r| r.actions.len()).sum();
        let mut out = Vec::with_capacity(64 + self.envs.len() * (rng::N * 4 + 24) + steps);
        out.extend_from_slice(STATE_MAGIC);
        let kind = GameKind::ALL.iter().position(|&k| k == self.kind).expect("one of the five") as u64;
        let limit = self.max_episode_steps.unwrap_or(0);
        for word in [kind, self.sticky_action_prob.to_bits(), self.difficulty_ramping as u64, limit, self.envs.len() as u64] {
            out.extend_from_slice(&word.to_le_bytes());
        }
        for r in &self.records {
            let (key, pos) = r.rng.words();
            out.extend_from_slice(&(pos as u64).to_le_bytes());
            key.iter().for_each(|w| out.extend_from_slice(&w.to_le_bytes()));
            out.extend_from_slice(&(r.last_action as u64).to_le_bytes());
            out.extend_from_slice(&(r.actions.len() as u64).to_le_bytes());
            out.extend_from_slice(&r.actions);
        }
        out
    }

    /// Restores a [`VecEnvironment::state`] of a vector of the same game, size and settings:
    /// each env's episode is replayed from its record, so every env continues exactly as the
    /// saved one would have. Nothing changes when `bytes` are not such a state.
    pub fn set_state(&mut self, bytes: &[u8]) -> Result<()> {
        let mut r = Reader { bytes };
        if r.take(STATE_MAGIC.len())? != STATE_MAGIC {
            return Err(bad_state("not a MinAtar vector state of this version"));
        }
        let kind = GameKind::ALL.get(r.usize()?).copied().ok_or_else(|| bad_state("an unknown game"))?;
        let (sticky, ramping, limit, n) = (f64::from_bits(r.u64()?), r.u64()? != 0, r.u64()?, r.usize()?);
        let ours = (self.kind, self.sticky_action_prob.to_bits(), self.difficulty_ramping, self.max_episode_steps.unwrap_or(0), self.envs.len());
        if (kind, sticky.to_bits(), ramping, limit, n) != ours {
            return Err(bad_state(format!(
                "it is of {} x {n} (sticky_action_prob {sticky}, difficulty_ramping {ramping}, max_episode_steps {limit}), this vector {} x {} \
                 (sticky_action_prob {}, difficulty_ramping {}, max_episode_steps {})",
                kind.name(), self.kind.name(), ours.4, self.sticky_action_prob, self.difficulty_ramping, ours.3
            )));
        }
        let (mut envs, mut records, mut returns, mut lengths) = (Vec::with_capacity(n), Vec::with_capacity(n), vec![0.0; n], vec![0; n]);
        for i in 0..n {
            let pos = r.usize()?;
            let key: Vec<u32> = r.take(rng::N * 4)?.chunks_exact(4).map(|b| u32::from_le_bytes(b.try_into().expect("4 bytes"))).collect();
            let last_action = r.usize()?;
            let steps = r.usize()?;
            let actions = r.take(steps)?.to_vec();
            if last_action >= N_ACTIONS || actions.iter().any(|&a| a as usize >= N_ACTIONS) {
                return Err(bad_state(format!("env {i} holds an action outside 0..{N_ACTIONS}")));
            }
            let record = EpisodeRecord { rng: RandomState::from_words(&key, pos)?, last_action, actions };
            let mut env = Environment::with_rng(kind, sticky, ramping, record.rng.clone())?;
            env.last_action = last_action;
            env.reset();
            for (t, &a) in record.actions.iter().enumerate() {
                let (reward, terminal) = env.act_unchecked(a as usize);
                returns[i] += reward as f64;
                if terminal || (limit > 0 && t as u64 + 1 >= limit) {
                    return Err(bad_state(format!("env {i}'s episode ends within its recorded {steps} steps")));
                }
            }
            lengths[i] = steps as u64;
            envs.push(env);
            records.push(record);
        }
        if !r.bytes.is_empty() {
            return Err(bad_state(format!("{} bytes follow the last env", r.bytes.len())));
        }
        (self.envs, self.records, self.returns, self.lengths) = (envs, records, returns, lengths);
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
        for (i, (((env, record), o), fin)) in self.envs.iter_mut().zip(&mut self.records).zip(obs).zip(finals).enumerate() {
            let action = minimal[actions[i] as usize];
            record.actions.push(action as u8);
            let (r, terminal) = env.act_unchecked(action);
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
                begin_episode(env, record);
            }
            env.write_state(o);
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::minatar::rng::GameRng;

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

    fn step_all(v: &mut VecEnvironment, actions: &[i64]) -> (Vec<f32>, Vec<f32>, Vec<bool>, Vec<bool>, Vec<f64>, Vec<u64>) {
        let (mut obs, mut rew, mut term, mut trunc, mut fin, mut ret, mut lens) = buffers(actions.len(), v.kind().obs_len());
        v.step(actions, StepBuffers { obs: &mut obs, rewards: &mut rew, terminated: &mut term, truncated: &mut trunc, final_obs: &mut fin, episode_return: &mut ret, episode_length: &mut lens }).unwrap();
        (obs, rew, term, trunc, ret, lens)
    }

    #[test]
    fn a_restored_state_continues_exactly_as_the_saved_vector_in_every_game() {
        for kind in GameKind::ALL {
            let n_actions = kind.minimal_actions().len() as i64;
            let mut pick = RandomState::new(11);
            let mut actions = |n: usize| -> Vec<i64> { (0..n).map(|_| pick.randint(0, n_actions)).collect() };
            let mut v = VecEnvironment::new(kind, 3, 0.25, true, Some(300), &[1, 2, 3]).unwrap();
            let mut ends = 0;
            for _ in 0..900 {
                let a = actions(3);
                ends += step_all(&mut v, &a).2.iter().filter(|&&t| t).count();
            }
            let saved = v.state();
            let mut restored = VecEnvironment::new(kind, 3, 0.25, true, Some(300), &[7, 8, 9]).unwrap();
            restored.set_state(&saved).unwrap();
            assert_eq!(restored.state(), saved, "{kind:?}: the restored state reads back the same");
            let (mut a_obs, mut b_obs) = (vec![0f32; 3 * kind.obs_len()], vec![0f32; 3 * kind.obs_len()]);
            v.observe(&mut a_obs).unwrap();
            restored.observe(&mut b_obs).unwrap();
            assert_eq!(a_obs, b_obs, "{kind:?}: the observation after the restore");
            for t in 0..2000 {
                let a = actions(3);
                let (x, y) = (step_all(&mut v, &a), step_all(&mut restored, &a));
                assert!(x == y, "{kind:?}: step {t} after the restore differs");
                ends += x.2.iter().chain(&x.3).filter(|&&t| t).count();
            }
            assert!(ends > 3, "{kind:?}: the check crossed only {ends} episode ends");
        }
    }

    #[test]
    fn a_state_of_other_settings_or_broken_bytes_is_refused_and_changes_nothing() {
        let mut v = VecEnvironment::new(GameKind::Breakout, 2, 0.1, true, None, &[0, 1]).unwrap();
        step_all(&mut v, &[1, 2]);
        let before = v.state();
        for other in [
            VecEnvironment::new(GameKind::Asterix, 2, 0.1, true, None, &[0, 1]).unwrap(),
            VecEnvironment::new(GameKind::Breakout, 3, 0.1, true, None, &[0, 1, 2]).unwrap(),
            VecEnvironment::new(GameKind::Breakout, 2, 0.0, true, None, &[0, 1]).unwrap(),
            VecEnvironment::new(GameKind::Breakout, 2, 0.1, true, Some(50), &[0, 1]).unwrap(),
        ] {
            let e = v.set_state(&other.state()).unwrap_err().to_string();
            assert!(e.contains("invalid state") && e.contains("this vector Breakout x 2"), "{e}");
        }
        for broken in [&before[..before.len() - 1], &before[1..], &[before.clone(), vec![0]].concat()[..], b"SAACMAV1"] {
            assert!(v.set_state(broken).unwrap_err().to_string().contains("invalid state"));
        }
        assert_eq!(v.state(), before);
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
