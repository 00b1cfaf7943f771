site_name: saac
site_description: Stochastic activation actor-critic methods for Gymnasium and stable-baselines3
docs_dir: docs
site_dir: site
strict: true

theme:
  name: material
  font: false            # system fonts: the built site loads nothing from the internet
  features:
    - navigation.sections
    - content.code.copy

plugins:
  - search
  - mkdocstrings:
      default_handler: python
      handlers:
        python:
          paths: [sb3_plugin]
          options:
            docstring_style: sphinx
            docstring_options:
              warn_unknown_params: false   # classes document the keywords their **kwargs pass on
            show_source: false
            show_root_heading: true
            heading_level: 3
            members_order: source
            show_signature_annotations: true
            separate_signature: true
            filters: ["!^_"]

markdown_extensions:
  - admonition
  - tables
  - toc:
      permalink: true
  - pymdownx.highlight
  - pymdownx.superfences

validation:
  omitted_files: info
  absolute_links: warn
  unrecognized_links: warn

nav:
  - Home: index.md
  - Getting started: getting-started.md
  - Choosing a variant: variants.md
  - Environments: environments.md
  - Algorithms:
      - A3C family: algorithms/a3c.md
      - Feed-forward A2C / PPO: algorithms/feedforward.md
      - DDPG family: algorithms/ddpg.md
      - ACER family: algorithms/acer.md
      - DQN family: algorithms/dqn.md
      - saac beside the paper's code: paper-code.md
  - Stochastic weights and activations: stochastic-weights.md
  - Live TensorBoard: live-tensorboard.md
  - The protocol tool: protocol.md
  - Many runs in one process: many-runs.md
  - Ray cluster: cluster.md
  - The rl-zoo3 route: zoo.md
  - Results:
      - results.md
      - DDPG family where exploration decides: results/ddpg_explore/README.md
      - DDPG on BipedalWalker: results/ddpg_bipedal/README.md
      - A3C family on MinAtar at the paper's noise (s = 4): results/minatar_s4_2m/README.md
      - The noise sweep (SA3C at s = 2, 3, 4, 6): results/sweep/README.md
      - A3C family on MinAtar (s = 6, 600k frames): results/minatar_s6_600k/README.md
      - MinAtar, 16 or 64 envs: results/minatar_batch/README.md
      - ACER family on CarRacing: results/acer_carracing/README.md
      - ACER family on MinAtar (t_max 5): results/acer_minatar_t5/README.md
      - ACER family on MinAtar (t_max 20, stopped): results/acer_minatar_t20/README.md
      - DQN family on MinAtar (beyond the paper): results/minatar_dqn/README.md
      - Grouped runs against runs alone (A3C-LSTM, MinAtar Breakout): results/group_check/README.md
  - API reference: api.md
