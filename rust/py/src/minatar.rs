//! The MinAtar games of the core: their list (`minatar_games`, behind `saac.envs.minatar.GAMES`),
//! one environment (`MinAtarCore`, behind `saac.MinAtarEnv`) and a vector of them stepped in one
//! call with the GIL released (`MinAtarVecCore`, behind `saac.MinAtarVecEnv`).

use numpy::ndarray::{Array1, Array4};
use numpy::{PyArray1, PyArray3, PyArray4, PyArrayMethods, PyReadonlyArray1};
use pyo3::prelude::*;
use pyo3::types::PyBytes;
use saac_core::minatar::{Environment, GameKind, StepBuffers, VecEnvironment};

use crate::errors::CoreResult;

/// The native games, in saac's order: (name, observation channels, minimal action set as indices
/// into the full set) each.
#[pyfunction]
fn minatar_games() -> Vec<(&'static str, usize, Vec<usize>)> {
    GameKind::ALL.iter().map(|g| (g.name(), g.channels(), g.minimal_actions().to_vec())).collect()
}

/// One MinAtar game with the package's `Environment` semantics (sticky actions, one generator).
#[pyclass(module = "saac._core")]
struct MinAtarCore(Environment);

#[pymethods]
impl MinAtarCore {
    #[new]
    fn new(game: &str, sticky_action_prob: f64, difficulty_ramping: bool, seed: u32) -> CoreResult<Self> {
        Ok(MinAtarCore(Environment::new(GameKind::from_name(game)?, sticky_action_prob, difficulty_ramping, seed)?))
    }

    fn reset(&mut self) {
        self.0.reset()
    }

    /// One step with an action of the full set (0..6): (reward, terminal).
    fn act(&mut self, action: usize) -> CoreResult<(i32, bool)> {
        Ok(self.0.act(action)?)
    }

    /// The state, float32 (C, 10, 10).
    fn state<'py>(&self, py: Python<'py>) -> CoreResult<Bound<'py, PyArray3<f32>>> {
        let c = self.0.kind().channels();
        let out = PyArray3::<f32>::zeros(py, [c, 10, 10], false);
        // SAFETY: a fresh array nothing else references.
        self.0.state_into(unsafe { out.as_slice_mut() }.expect("a fresh array is contiguous"))?;
        Ok(out)
    }

    fn difficulty_ramp(&self) -> Option<i32> {
        self.0.difficulty_ramp()
    }

    #[getter]
    fn channels(&self) -> usize {
        self.0.kind().channels()
    }

    #[getter]
    fn minimal_action_set(&self) -> Vec<usize> {
        self.0.kind().minimal_actions().to_vec()
    }
}

/// (obs, rewards, terminated, truncated, ended, final_obs, episode_return, episode_length): the
/// step's arrays for all envs, then for the `k` envs whose episode ended (their indices, last
/// observations, returns and lengths).
type VecStep<'py> = (
    Bound<'py, PyArray4<f32>>,
    Bound<'py, PyArray1<f32>>,
    Bound<'py, PyArray1<bool>>,
    Bound<'py, PyArray1<bool>>,
    Bound<'py, PyArray1<i64>>,
    Bound<'py, PyArray4<f32>>,
    Bound<'py, PyArray1<f64>>,
    Bound<'py, PyArray1<i64>>,
);

/// `n_envs` MinAtar games of one kind stepped in one native call: auto-reset, a step limit and
/// the finished episodes' returns and lengths.
#[pyclass(module = "saac._core")]
struct MinAtarVecCore {
    v: VecEnvironment,
    final_obs: Vec<f32>,
    returns: Vec<f64>,
    lengths: Vec<u64>,
}

#[pymethods]
impl MinAtarVecCore {
    #[new]
    #[pyo3(signature = (game, seeds, sticky_action_prob=0.1, difficulty_ramping=true, max_episode_steps=None))]
    fn new(game: &str, seeds: Vec<u32>, sticky_action_prob: f64, difficulty_ramping: bool, max_episode_steps: Option<u64>) -> CoreResult<Self> {
        let kind = GameKind::from_name(game)?;
        let n = seeds.len();
        let v = VecEnvironment::new(kind, n, sticky_action_prob, difficulty_ramping, max_episode_steps, &seeds)?;
        Ok(MinAtarVecCore { v, final_obs: vec![0.0; n * kind.obs_len()], returns: vec![0.0; n], lengths: vec![0; n] })
    }

    #[getter]
    fn num_envs(&self) -> usize {
        self.v.num_envs()
    }

    #[getter]
    fn channels(&self) -> usize {
        self.v.kind().channels()
    }

    /// Resets every env (`seeds[i]` None: its next episode; an int: a fresh env seeded so) and
    /// returns the observations, float32 (n, C, 10, 10).
    fn reset<'py>(&mut self, py: Python<'py>, seeds: Vec<Option<u32>>) -> CoreResult<Bound<'py, PyArray4<f32>>> {
        let (n, c, len) = (self.v.num_envs(), self.v.kind().channels(), self.v.kind().obs_len());
        if seeds.len() != n {
            return Err(saac_core::CoreError::Shape { what: "seeds", got: seeds.len(), expected: n }.into());
        }
        let mut obs = vec![0f32; n * len];
        for (i, (seed, o)) in seeds.into_iter().zip(obs.chunks_exact_mut(len)).enumerate() {
            self.v.reset_env(i, seed, o)?;
        }
        Ok(PyArray4::from_owned_array(py, Array4::from_shape_vec((n, c, 10, 10), obs).expect("n * C * 100 floats")))
    }

    /// The current observations without stepping, float32 (n, C, 10, 10).
    fn observe<'py>(&self, py: Python<'py>) -> CoreResult<Bound<'py, PyArray4<f32>>> {
        let (n, c) = (self.v.num_envs(), self.v.kind().channels());
        let obs = PyArray4::<f32>::zeros(py, [n, c, 10, 10], false);
        // SAFETY: a fresh array nothing else references.
        self.v.observe(unsafe { obs.as_slice_mut() }.expect("a fresh array is contiguous"))?;
        Ok(obs)
    }

    /// Every env's state (its episode's generator, sticky action and actions so far) as bytes,
    /// for `set_state` on a vector of the same game, size and settings.
    fn get_state<'py>(&self, py: Python<'py>) -> Bound<'py, PyBytes> {
        PyBytes::new(py, &self.v.state())
    }

    /// Restores what `get_state` returned: every env continues as the saved one would have.
    fn set_state(&mut self, state: &[u8]) -> CoreResult<()> {
        Ok(self.v.set_state(state)?)
    }

    /// One step of every env with `actions` (int64, one minimal-set index per env), with the GIL
    /// released while the games run.
    fn step<'py>(&mut self, py: Python<'py>, actions: PyReadonlyArray1<'py, i64>) -> CoreResult<VecStep<'py>> {
        let (n, c, len) = (self.v.num_envs(), self.v.kind().channels(), self.v.kind().obs_len());
        let actions: Vec<i64> = match actions.as_slice() {
            Ok(s) => s.to_vec(),
            Err(_) => actions.as_array().iter().copied().collect(),
        };
        let obs = PyArray4::<f32>::zeros(py, [n, c, 10, 10], false);
        let rewards = PyArray1::<f32>::zeros(py, n, false);
        let terminated = PyArray1::<bool>::zeros(py, n, false);
        let truncated = PyArray1::<bool>::zeros(py, n, false);
        {
            // SAFETY: fresh arrays that nothing else references until this function returns.
            let (o, r, te, tr) = unsafe { (obs.as_slice_mut(), rewards.as_slice_mut(), terminated.as_slice_mut(), truncated.as_slice_mut()) };
            let bufs = StepBuffers {
                obs: o.expect("contiguous"),
                rewards: r.expect("contiguous"),
                terminated: te.expect("contiguous"),
                truncated: tr.expect("contiguous"),
                final_obs: &mut self.final_obs,
                episode_return: &mut self.returns,
                episode_length: &mut self.lengths,
            };
            let v = &mut self.v;
            py.detach(|| v.step(&actions, bufs))?;
        }
        let te = terminated.readonly();
        let tr = truncated.readonly();
        let ended: Vec<usize> = te.as_slice().expect("contiguous").iter().zip(tr.as_slice().expect("contiguous")).enumerate().filter(|(_, (a, b))| **a || **b).map(|(i, _)| i).collect();
        let k = ended.len();
        let mut fin = Vec::with_capacity(k * len);
        for &i in &ended {
            fin.extend_from_slice(&self.final_obs[i * len..(i + 1) * len]);
        }
        Ok((
            obs,
            rewards,
            terminated,
            truncated,
            PyArray1::from_owned_array(py, Array1::from_iter(ended.iter().map(|&i| i as i64))),
            PyArray4::from_owned_array(py, Array4::from_shape_vec((k, c, 10, 10), fin).expect("k * C * 100 floats")),
            PyArray1::from_owned_array(py, Array1::from_iter(ended.iter().map(|&i| self.returns[i]))),
            PyArray1::from_owned_array(py, Array1::from_iter(ended.iter().map(|&i| self.lengths[i] as i64))),
        ))
    }
}

pub(crate) fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(minatar_games, m)?)?;
    m.add_class::<MinAtarCore>()?;
    m.add_class::<MinAtarVecCore>()
}
