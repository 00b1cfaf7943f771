"""The demo, ``make demo``: the paper's protocol, short, on a memory task (``saac.bench demo``).

    python -m saac.demo                        # A3C-LSTM vs SA3C vs NN-A3C on saac/CueRecall-v0 (6 cues, delay 3)
    python -m saac.demo --runs 3 --frames 1000000 --results results/demo3

Each model trains 2 runs of 500k frames (16 envs x 20 steps per update, LSTM 64) on a local
Ray, validated every 10 updates on a seed no training env sees; the best checkpoint of each run
is tested on 10 further seeds; then Table 2 (Best / Avg), Table 3 (MAP / 1 / 5 / 50 samples)
and Fig. 2-5 are written under the results folder (default ``results/demo``). A finished folder
is reported again without training; delete it to train anew.
"""

from __future__ import annotations

import sys

from saac.bench.__main__ import main

if __name__ == "__main__":
    sys.exit(main(["demo", *sys.argv[1:]]))
